// Peer comparison (issue 7 item 4): builds a scene, exports its polygons and
// cameras as JSON for tools/peers/mitsuba_compare.py, solves it with
// penumbra timing each stage, and renders two views to linear EXR (B/π).
//
//   penumbra --out out/peers/SCENE run tools/peers/export_scene.rhai SCENE SIZE SAMPLES [ACCURACY [MESH]]
//
// SCENE: "simple" (one emitter over a floor), "cornell", "gallery".
// SIZE: image width = height in pixels (256). SAMPLES: penumbra samples/pixel (4).
// ACCURACY: the global pass accuracy, "low"/"medium"/"high" (default "medium"),
// or a number: the global pass tolerance (with medium's min_area), e.g. 0.03.
// MESH: "default" (the local pass's quality mesh, refined adaptively) or
// "paper" (the paper's plain discontinuity mesh: min_angle 0, no adaptive
// refinement, as in the benchmark).
import "scenes" as scenes;

let which = if ARGS.len() > 0 { ARGS[0] } else { "cornell" };
let size = if ARGS.len() > 1 { parse_int(ARGS[1]) } else { 256 };
let spp = if ARGS.len() > 2 { parse_int(ARGS[2]) } else { 4 };
let accuracy = if ARGS.len() > 3 { ARGS[3] } else { "medium" };
let mesh = if ARGS.len() > 4 { ARGS[4] } else { "default" };
if mesh != "default" && mesh != "paper" {
    throw `unknown mesh ${mesh}; expected "default" or "paper"`;
}

let t0 = timestamp();
let s = ();
let cam = #{};
let cam2 = #{};
if which == "simple" {
    // A 2 × 2 floor (ρ = 0.5) under a 0.5 × 0.5 lamp (E = 10) at height 1,
    // off-centre towards +x, plus a small red upright tile at −x so the
    // renderers' left/right and up/down can be checked.
    s = scene();
    s.add_quad([-1, 0, -1], [0, 0, 2], [2, 0, 0], material(#{ reflectance: [0.5, 0.5, 0.5] }));
    s.add_quad([0.2, 1, -0.25], [0.5, 0, 0], [0, 0, 0.5], material(#{ emission: [10.0, 10.0, 10.0] }));
    s.add_quad([-0.8, 0, -0.3], [0, 0, 0.6], [0, 0.4, 0], material(#{ reflectance: [0.7, 0.1, 0.1] }));
    cam = #{ eye: [0.0, 1.6, 2.4], target: [0.0, 0.0, 0.0], up: [0, 1, 0], fov: 60.0, width: size, height: size };
    cam2 = #{ eye: [1.8, 1.2, 1.8], target: [0.0, 0.2, 0.0], up: [0, 1, 0], fov: 55.0, width: size, height: size };
} else if which == "cornell" {
    s = scenes::cornell_box().scene;
    // The classic Cornell view: from z < 0 looking along +z.
    cam = #{ eye: [0.278, 0.273, -0.800], target: [0.278, 0.273, 0.0], up: [0, 1, 0], fov: 39.3, width: size, height: size };
    cam2 = #{ eye: [0.45, 0.40, -0.30], target: [0.20, 0.15, 0.40], up: [0, 1, 0], fov: 55.0, width: size, height: size };
} else if which == "gallery" {
    s = scenes::gallery();
    // From the far corner towards the window wall (z = 0).
    cam = #{ eye: [12.5, 2.6, 11.2], target: [6.5, 1.0, 2.0], up: [0, 1, 0], fov: 70.0, width: size, height: size };
    cam2 = #{ eye: [1.5, 1.7, 1.5], target: [8.0, 0.8, 8.0], up: [0, 1, 0], fov: 70.0, width: size, height: size };
} else {
    throw `unknown scene ${which}; expected "simple", "cornell" or "gallery"`;
}
let t_build = t0.elapsed;

// Geometry and cameras as JSON.
let polys = [];
for i in 0..s.polygon_count() {
    let p = s.polygon(i);
    polys.push(#{ id: p.id, vertices: p.vertices, normal: p.normal,
                  reflectance: p.reflectance, emission: p.emission });
}

// Solve: discontinuities → global pass → local pass, each timed.
let t = timestamp();
let d = discontinuities(s, #{ sources: "emitters" });
let t_disc = t.elapsed;
t = timestamp();
let gopts = if ["low", "medium", "high"].contains(accuracy) {
    #{ accuracy: accuracy, discontinuities: d }
} else {
    #{ tolerance: parse_float(accuracy), discontinuities: d }
};
let g = global_pass(s, gopts);
let t_global = t.elapsed;
t = timestamp();
let m = if mesh == "paper" {
    local_pass(g, #{ method: "D", min_angle: 0, adaptive: false })
} else {
    local_pass(g, #{ method: "D" })
};
let t_local = t.elapsed;

t = timestamp();
let img = m.render(camera(cam), #{ samples: spp });
let t_render = t.elapsed;
img.save(out_path("penumbra.exr"));
img.save(out_path("penumbra.png"));

t = timestamp();
let img2 = m.render(camera(cam2), #{ samples: spp });
let t_render2 = t.elapsed;
img2.save(out_path("penumbra_view2.exr"));
img2.save(out_path("penumbra_view2.png"));

let timing = #{ build: t_build, discontinuities: t_disc, global_pass: t_global,
                local_pass: t_local, render: t_render, render_view2: t_render2,
                solve_total: t_disc + t_global + t_local,
                total: t_disc + t_global + t_local + t_render };
let out = #{ scene: which, accuracy: accuracy, polygons: polys, camera: cam, camera2: cam2, samples: spp,
             timing: timing, disc_segments: d.count(),
             global_stats: g.stats(), local_stats: m.stats() };
write_text(out_path("scene.json"), out.to_json());
print(`${which}: ${s.polygon_count()} polygons, ${d.count()} segments; disc ${t_disc} s, global ${t_global} s, local ${t_local} s, render ${t_render} s, view 2 ${t_render2} s`);
