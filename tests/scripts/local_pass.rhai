// The local pass binding. Reference: a unit square emitter (E = 1) one unit
// above a unit square floor (ρ = 0.5), no occluder, so B(x) = ρ·E·F(x) with
// F the point-to-parallel-rectangle form factor, computed here from
// Howell's corner formula by inclusion–exclusion (independent of the
// library's form factor code).
import "testing" as t;

fn error_of(f) {
    try { f.call(); } catch (e) { return e; }
    throw "expected an error";
}

/// Howell: a point below one corner of a parallel |a| × |b| rectangle at
/// height c, signed by the signs of a and b.
fn corner(a, b, c) {
    if a == 0.0 || b == 0.0 { return 0.0; }
    let sign = if (a < 0.0) != (b < 0.0) { -1.0 } else { 1.0 };
    let x = a.abs() / c;
    let y = b.abs() / c;
    let sx = (1.0 + x * x).sqrt();
    let sy = (1.0 + y * y).sqrt();
    sign * (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * 3.141592653589793)
}

/// Exact B at floor point (x, 0, z) under the emitter [0,1]² at height 1.
fn exact(x, z) {
    0.5 * (corner(1.0 - x, 1.0 - z, 1.0) - corner(-x, 1.0 - z, 1.0)
         - corner(1.0 - x, -z, 1.0) + corner(-x, -z, 1.0))
}

/// A grid of interior points of the unit floor.
fn grid() {
    let pts = [];
    for i in 0..9 {
        for j in 0..9 {
            pts.push([0.03 + 0.117 * i, 0.0, 0.05 + 0.113 * j]);
        }
    }
    pts
}

let s = scene();
let floor = s.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], material(#{ reflectance: [0.5, 0.5, 0.5] }));
let light = s.add_quad([0, 1, 0], [1, 0, 0], [0, 0, 1], material(#{ emission: [1, 1, 1] }));
t::assert_rel(exact(0.5, 0.5), 0.5 * 0.2394564705, 1e-6, "the reference itself at the centre");

let g = global_pass(s, #{ accuracy: "low", discontinuities: "none" });

// Methods B, C, D: exact at the element nodes, within 1% between them.
for method in ["B", "C", "D"] {
    let m = local_pass(g, #{ method: method });
    t::assert_eq(m.method(), method, "method is recorded");
    for p in grid() {
        let b = m.radiosity(floor, p);
        t::assert_eq(b.len(), 3, "radiosity is [r,g,b]");
        t::assert_rel(b[0], exact(p[0], p[2]), 0.01, `method ${method} at ${p}`);
        t::assert_near(b[2], b[0], 1e-12, "grey light stays grey");
    }
    let tris = m.triangles(floor);
    t::assert_true(tris.len() > 1, "the floor is meshed");
    for tri in tris {
        t::assert_eq(tri.local.len(), 3, "three 2D corners");
        t::assert_eq(tri.local[0].len(), 2, "2D corners are [u, v]");
        t::assert_eq(tri.world.len(), 3, "three 3D corners");
        t::assert_eq(tri.values.len(), 6, "six P2 values");
        t::assert_eq(tri.edges.len(), 3, "three edge classes");
        for e in tri.edges { t::assert_true(e == "mesh" || e == "boundary", `edge class ${e} without discontinuities`); }
        for k in 0..3 {
            let w = tri.world[k];
            t::assert_near(tri.values[k][0], exact(w[0], w[2]), 1e-9, `method ${method}, node value at ${w}`);
            // The Shade bound covers the node value's error.
            let bound = m.radiosity_bound(floor, w);
            t::assert_true(bound[0] + 1e-12 >= (tri.values[k][0] - exact(w[0], w[2])).abs(), `bound at node ${w}`);
        }
    }
    let st = m.stats();
    for k in ["method", "input_polygons", "discontinuity_segments", "cdt_elements", "nodes",
              "shading_calls", "recomputed_form_factors", "recomputed_visibility_terms",
              "lost_constraint_pieces", "seconds"] {
        t::assert_true(k in st, `stats has ${k}`);
    }
    for k in ["triangulation", "shading", "total"] { t::assert_true(k in st.seconds, `seconds has ${k}`); }
    t::assert_true(st.cdt_elements >= tris.len() && st.nodes > 0 && st.shading_calls > 0, `counts ${st}`);
    t::assert_true(st.seconds.total >= 0.0, "seconds");
    if method == "B" { t::assert_true(st.recomputed_form_factors > 0, "B recomputes form factors"); }
    if method != "B" { t::assert_true(st.recomputed_visibility_terms > 0, `${method} recomputes visibility`); }
}

// Method A (the leaf's flat value) differs from D; its bound (eq. 2) covers
// its error at every grid point.
let a = local_pass(g, #{ method: "A" });
let d = local_pass(g);
t::assert_eq(d.method(), "D", "the default method is D");
let most = 0.0;
for p in grid() {
    let ea = a.radiosity(floor, p)[0];
    let diff = (ea - d.radiosity(floor, p)[0]).abs();
    if diff > most { most = diff; }
    let err = (ea - exact(p[0], p[2])).abs();
    let bound = a.radiosity_bound(floor, p);
    t::assert_eq(bound.len(), 3, "the bound is [r,g,b]");
    t::assert_true(bound[0] >= err, `method A bound ${bound[0]} ≥ error ${err} at ${p}`);
}
t::assert_true(most > 1e-3, `methods A and D differ (by at most ${most})`);

// Mesh options: a finer mesh is more accurate; adaptive refinement adds elements.
let fine = local_pass(g, #{ max_area_fraction: 0.01, min_angle: 25 });
t::assert_true(fine.stats().cdt_elements > d.stats().cdt_elements, "max_area_fraction refines");
let worst = |m| { let w = 0.0; for p in grid() { let e = (m.radiosity(floor, p)[0] - exact(p[0], p[2])).abs(); if e > w { w = e; } } w };
t::assert_true(worst.call(fine) < worst.call(d), "the finer mesh is more accurate");
let plain = local_pass(g, #{ adaptive: false });
let adaptive = local_pass(g, #{ adaptive_tolerance: 1e-4, max_rounds: 3 });
t::assert_true(adaptive.stats().cdt_elements > plain.stats().cdt_elements, "adaptive refinement adds elements");
t::assert_true(d.stats().cdt_elements >= plain.stats().cdt_elements, "local_pass refines adaptively by default");
t::assert_true(worst.call(adaptive) <= worst.call(plain), "adaptive refinement is no less accurate");

// solve: every stage in one call.
let m = solve(s, #{ accuracy: "low", method: "C" });
t::assert_eq(m.method(), "C", "solve passes the method");
t::assert_rel(m.radiosity(floor, [0.5, 0, 0.5])[0], exact(0.5, 0.5), 0.01, "solve, centre");
t::assert_true(type_of(m.global()) == "GlobalSolution", "m.global()");
let m2 = solve(s);
t::assert_rel(m2.radiosity(floor, [0.25, 0, 0.75])[0], exact(0.25, 0.75), 0.01, "solve with defaults");

// An occluder: discontinuities constrain the mesh, the umbra is dark.
let o = scene();
let f2 = o.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], material(#{ reflectance: [0.5, 0.5, 0.5] }));
o.add_quad([0, 1, 0], [1, 0, 0], [0, 0, 1], material(#{ emission: [1, 1, 1] }));
o.add_quad([0.2, 0.5, 0.2], [0.6, 0, 0], [0, 0, 0.6], material(#{ reflectance: [0, 0, 0] }));   // black: no interreflection
let shadow = solve(o, #{ accuracy: "low" });
let st = shadow.stats();
t::assert_eq(st.discontinuities, "all", "solve meshes with every order");
t::assert_true(st.discontinuity_segments > 0, "segments constrain the mesh");
let classes = #{};
for tri in shadow.triangles(f2) { for e in tri.edges { classes[e] = true; } }
t::assert_true("D1" in classes && "boundary" in classes && "mesh" in classes, `edge classes ${classes.keys()}`);
t::assert_near(shadow.radiosity(f2, [0.5, 0, 0.5])[0], 0.0, 1e-9, "the umbra under the occluder's centre");
t::assert_true(type_of(shadow.discontinuities()) == "DiscontinuitySet", "m.discontinuities()");
let none = local_pass(shadow.global(), #{ discontinuities: "none" });
t::assert_eq(none.stats().discontinuity_segments, 0, "discontinuities: none");
let dset = discontinuities(o, #{ orders: ["D0", "D1"] });
let given = local_pass(shadow.global(), #{ discontinuities: dset, method: "C" });
t::assert_eq(given.stats().discontinuity_segments, dset.count(), "a given set");
let regular = global_pass(o, #{ accuracy: "low", subdivision: "regular" });
t::assert_true(local_pass(regular, #{ discontinuities: "all" }).stats().discontinuity_segments > 0, "\"all\" locates when the global pass had none");
t::assert_eq(local_pass(regular).stats().discontinuity_segments, 0, "default: the global pass's (no) set");

// Files: meshes through the sandbox; images.
let glb = d.save_mesh(out_path("x.glb"));
t::assert_true(file_exists(out_path("x.glb")), `glb written to ${glb}`);
shadow.save_mesh(out_path("x.ply"));
t::assert_true(file_exists(out_path("x.ply")), "ply written");
shadow.save_mesh(out_path("ascii.ply"), #{ ascii: true, subdivisions: 1 });
t::assert_true(read_text(out_path("ascii.ply")).starts_with("ply\nformat ascii"), "ascii ply");
let e = error_of(|| d.save_mesh("../x.glb"));
t::assert_true(e.contains("save_mesh") && e.contains("refused"), e);
e = error_of(|| d.save_mesh(out_path("x.obj")));
t::assert_true(e.contains(".glb or .ply"), e);
e = error_of(|| d.save_mesh(out_path("x.glb"), #{ subdivisions: 0 }));
t::assert_true(e.contains("`subdivisions`"), e);

let cam = camera(#{ eye: [0.5, 0.8, 2.5], target: [0.5, 0.2, 0.5], fov: 50, width: 32, height: 24 });
let img = shadow.render(cam);
t::assert_eq(img.width, 32, "render width");
img.save(out_path("local.png"));
let lines = shadow.render(cam, #{ overlay: true, samples: 1 });
lines.save(out_path("local_mesh.png"));
t::assert_true(difference(img, lines).max > 0.0, "the overlay draws something");
shadow.render(cam, #{ overlay: "discontinuities", samples: 1 }).save(out_path("local_disc.png"));
let plane = shadow.polygon_image(f2, #{ width: 40, height: 30, overlay: true });
t::assert_eq(plane.width, 40, "polygon image width");
plane.save(out_path("floor.png"));
shadow.polygon_image(f2).save(out_path("floor_plain.png"));

// Errors name the call and what was expected.
e = error_of(|| local_pass(g, #{ metod: "B" }));
t::assert_true(e.contains("local_pass: unknown option `metod`") && e.contains("did you mean `method`"), e);
t::assert_true(e.contains("`discontinuities`") && e.contains("`adaptive_tolerance`") && e.contains("`max_triangles`"), e);
e = error_of(|| local_pass(g, #{ method: "E" }));
t::assert_true(e.contains("\"A\", \"B\", \"C\", \"D\"") && e.contains("\"E\""), e);
e = error_of(|| local_pass(g, #{ method: 2 }));
t::assert_true(e.contains("for `method`"), e);
e = error_of(|| local_pass(g, #{ discontinuities: "some" }));
t::assert_true(e.contains("\"none\", \"d0\", \"all\""), e);
e = error_of(|| local_pass(g, #{ min_angle: 80 }));
t::assert_true(e.contains("`min_angle`"), e);
e = error_of(|| local_pass(g, #{ adaptive_tolerance: -1 }));
t::assert_true(e.contains("positive number for `adaptive_tolerance`"), e);
e = error_of(|| local_pass(g, #{ max_triangles: 0 }));
t::assert_true(e.contains("`max_triangles`"), e);
e = error_of(|| local_pass(g, #{ discontinuities: dset }));
t::assert_true(e.contains("another scene"), e);
e = error_of(|| solve(s, #{ acuracy: "low" }));
t::assert_true(e.contains("solve: unknown option `acuracy`") && e.contains("`method`") && e.contains("`tolerance`"), e);
e = error_of(|| solve(s, #{ method: "Z" }));
t::assert_true(e.contains("solve") && e.contains("`method`"), e);
e = error_of(|| d.radiosity(7, [0.5, 0, 0.5]));
t::assert_true(e.contains("radiosity: no polygon 7") && e.contains("0..=1"), e);
e = error_of(|| d.radiosity(floor, [0.5, 0]));
t::assert_true(e.contains("radiosity: expected a point") && e.contains("`point`"), e);
e = error_of(|| d.radiosity(floor, "here"));
t::assert_true(e.contains("expected a point"), e);
e = error_of(|| d.radiosity(floor, [5, 0, 5]));
t::assert_true(e.contains("not on polygon 0"), e);
e = error_of(|| d.radiosity_bound(-1, [0.5, 0, 0.5]));
t::assert_true(e.contains("radiosity_bound: no polygon -1"), e);
e = error_of(|| d.radiosity_bound(floor, [2, 0, 2]));
t::assert_true(e.contains("radiosity_bound") && e.contains("not on polygon"), e);
e = error_of(|| d.triangles(99));
t::assert_true(e.contains("triangles: no polygon 99"), e);
e = error_of(|| d.render(cam, #{ overlay: "grid" }));
t::assert_true(e.contains("\"mesh\"") && e.contains("`overlay`"), e);
e = error_of(|| d.polygon_image(floor, #{ width: -3 }));
t::assert_true(e.contains("polygon_image") && e.contains("`width`"), e);
e = error_of(|| d.polygon_image(floor, #{ zoom: 2 }));
t::assert_true(e.contains("unknown option `zoom`"), e);
e = error_of(|| d.triangles("a"));
t::assert_true(e.contains("triangles: expected an integer polygon id, got string"), e);
e = error_of(|| d.radiosity(1.5, [0.5, 0, 0.5]));
t::assert_true(e.contains("radiosity: expected an integer polygon id"), e);
e = error_of(|| d.radiosity(floor, [1 / 0.0, 0, 0]));
t::assert_true(e.contains("radiosity: expected a finite point"), e);
e = error_of(|| local_pass(s, #{ method: "D" }));
t::assert_true(e.contains("local_pass: expected a global solution"), e);
