// The discontinuity binding: a box on a floor under a square light.
import "testing" as t;

fn error_of(f) {
    try { f.call(); } catch (e) { return e; }
    throw "expected an error";
}

let s = scene();
let grey = material(#{ reflectance: [0.5, 0.5, 0.5] });
let floor = s.add_quad([-2, 0, -2], [0, 0, 4], [4, 0, 0], grey);
let cube = s.add_box([-0.3, 0, -0.3], [0.3, 0.6, 0.3], grey);
let light = s.add_quad([-0.25, 2, -0.25], [0.5, 0, 0], [0, 0, 0.5], material(#{ emission: [5, 5, 5] }));

let d = discontinuities(s, #{ sources: "emitters", orders: ["D0", "D1", "D2"] });
t::assert_true(d.count() > 0, "segments found");
t::assert_eq(d.count(), d.count("D0") + d.count("D1") + d.count("D2"), "orders add up");
t::assert_true(d.count("D0") >= 4, "the box touches the floor on four edges");
let segs = d.segments(floor);
t::assert_true(segs.len() > 0, "segments on the floor");
for g in segs {
    t::assert_near(g.a[1], 0.0, 1e-9, "segment ends on the floor plane (world coordinates)");
    t::assert_near(g.b[1], 0.0, 1e-9, "segment ends on the floor plane");
    t::assert_true(["D0", "D1", "D2"].contains(g.order), g.order);
    t::assert_true(type_of(g.source) == "i64" && type_of(g.occluder) == "i64", "ids");
}
let st = d.stats();
for k in ["discontinuity_segments", "D0_segments", "D1_segments", "D2_segments", "seconds"] {
    t::assert_true(k in st, `stats has ${k}`);
}

let d0 = discontinuities(s, #{ orders: ["D0"] });
t::assert_eq(d0.count(), d0.count("D0"), "D0 only");

// A set feeds the global pass.
let g = global_pass(s, #{ accuracy: "low", discontinuities: d });
t::assert_eq(g.stats().discontinuity_segments > 0, true, "segments reach the hierarchy");

let e = error_of(|| discontinuities(s, #{ order: ["D0"] }));
t::assert_true(e.contains("did you mean `orders`"), e);
e = error_of(|| discontinuities(s, #{ orders: ["D3"] }));
t::assert_true(e.contains("\"D0\", \"D1\" or \"D2\""), e);
e = error_of(|| discontinuities(s, #{ sources: [99] }));
t::assert_true(e.contains("no polygon 99"), e);
e = error_of(|| d.segments(-1));
t::assert_true(e.contains("no polygon -1"), e);
