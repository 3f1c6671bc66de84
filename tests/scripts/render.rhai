// Rendering bindings: camera, g.render, save, difference, plot.
import "testing" as t;

fn error_of(f) {
    try { f.call(); } catch (e) { return e; }
    throw "expected an error";
}

let s = scene();
let floor = s.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], material(#{ reflectance: [0.5, 0.5, 0.5] }));
s.add_quad([0, 1, 0], [1, 0, 0], [0, 0, 1], material(#{ emission: [1, 1, 1] }));
let g = global_pass(s, #{ accuracy: "low", discontinuities: "none" });

let cam = camera(#{ eye: [0.5, 0.5, 3], target: [0.5, 0.3, 0.5], fov: 50, width: 32, height: 24 });
let img = g.render(cam);
t::assert_eq(img.width, 32, "width");
t::assert_eq(img.height, 24, "height");
img.save(out_path("g.png"));
img.save(out_path("g.exr"), #{ exposure: 1.0 });
let lines = g.render(cam, #{ samples: 1, overlay: "leaves" });
lines.save(out_path("leaves.png"), #{ tonemap: "reinhard" });
let diff = difference(img, lines);
t::assert_true(diff.rms >= 0.0, "difference statistics");
diff.image.save(out_path("diff.png"));

let p = plot(#{ x: [1, 2, 3], y: [[1, 4, 9], [1, 2, 3]], labels: ["square", "line"], title: "t" });
p.save(out_path("plot.png"));

let e = error_of(|| camera(#{ eye: [0, 0, 0], target: [0, 0, 1], feild: 3 }));
t::assert_true(e.contains("unknown option `feild`") && e.contains("`fov`"), e);
e = error_of(|| g.render(cam, #{ overlay: "grid" }));
t::assert_true(e.contains("\"leaves\""), e);
e = error_of(|| img.save(out_path("g.bmp")));
t::assert_true(e.contains("png"), e);
