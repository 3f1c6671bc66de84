// Parametrised test scenes. `import "scenes" as scenes;`
//
// pyramid_floor, exhibit_room and gallery are thin wrappers over the Rust
// definitions (`scene_library`, src/scene/library.rs) so there is one
// definition; cornell_box is built here from the published data.

/// The pyramid on a floor under two triangular sources (paper Figs. 3–4).
fn pyramid_floor() { scene_library("pyramid_floor") }

/// The exhibit room (paper Fig. 8).
fn exhibit_room() { scene_library("exhibit_room") }

/// The furnished gallery (~1,700 polygons: window, distant sun, ceiling
/// light, furniture). Options: `#{ seed, groups, shelves }`.
fn gallery(options) { scene_library("gallery", options) }

/// The default gallery.
fn gallery() { scene_library("gallery") }

// Adds `pts` (mm) scaled to metres, turned so its normal faces `inside`.
fn cornell_face(s, pts, inside, mat) {
    let p = [];
    for q in pts { p.push(vec3(q[0] * 0.001, q[1] * 0.001, q[2] * 0.001)); }
    let n = cross(p[1] - p[0], p[2] - p[0]);
    if dot(n, inside - p[0]) < 0.0 { p.reverse(); }
    s.add_polygon(p, mat)
}

// A block from its top quad (mm): top, then sides down to the floor.
fn cornell_block(s, top, mat) {
    let base = [];
    for q in top { base.push([q[0] * 0.001, 0.0, q[2] * 0.001]); }
    let n = cross(vec3(base[1]) - vec3(base[0]), vec3(base[2]) - vec3(base[0]));
    if n.y < 0.0 { base.reverse(); }
    s.add_prism(base, top[0][1] * 0.001, mat)
}

/// The Cornell box (published geometry from the Cornell Program of Computer
/// Graphics, millimetres converted to metres; RGB approximations of the
/// measured reflectances). `light` is the lamp's exitance [r,g,b].
/// Returns `#{ scene, light, floor }`.
fn cornell_box(light) {
    let s = scene();
    let white = material(#{ reflectance: [0.73, 0.73, 0.73] });
    let red = material(#{ reflectance: [0.65, 0.05, 0.05] });
    let green = material(#{ reflectance: [0.12, 0.45, 0.15] });
    let c = vec3(0.278, 0.274, 0.2796);
    let floor = cornell_face(s, [[552.8, 0, 0], [0, 0, 0], [0, 0, 559.2], [549.6, 0, 559.2]], c, white);
    cornell_face(s, [[556, 548.8, 0], [556, 548.8, 559.2], [0, 548.8, 559.2], [0, 548.8, 0]], c, white);
    cornell_face(s, [[549.6, 0, 559.2], [0, 0, 559.2], [0, 548.8, 559.2], [556, 548.8, 559.2]], c, white);
    cornell_face(s, [[0, 0, 559.2], [0, 0, 0], [0, 548.8, 0], [0, 548.8, 559.2]], c, green);
    cornell_face(s, [[552.8, 0, 0], [549.6, 0, 559.2], [556, 548.8, 559.2], [556, 548.8, 0]], c, red);
    // The lamp hangs 0.1 mm below the ceiling so the two do not coincide.
    let lamp = cornell_face(s, [[343, 548.7, 227], [343, 548.7, 332], [213, 548.7, 332], [213, 548.7, 227]],
                            c, material(#{ emission: light }));
    cornell_block(s, [[130, 165, 65], [82, 165, 225], [240, 165, 272], [290, 165, 114]], white);
    cornell_block(s, [[423, 330, 247], [265, 330, 296], [314, 330, 456], [472, 330, 406]], white);
    #{ scene: s, light: lamp, floor: floor }
}

/// The Cornell box with a warm lamp of exitance [18.4, 15.6, 8.0] W/m².
fn cornell_box() { cornell_box([18.4, 15.6, 8.0]) }
