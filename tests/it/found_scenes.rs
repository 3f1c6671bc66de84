//! Scenes the fuzzers found slow or wrong, shared by the integration tests
//! and the benchmarks (`benches/global.rs` includes this file), so a
//! speed fix is both held by a test and measured by a bench.

use penumbra::geom::DVec3;
use penumbra::global::GlobalOptions;
use penumbra::linking::LinkingOptions;
use penumbra::scene::{Material, Scene, Spectrum};

/// A box, a prism standing against its +x face (one prism side lies on
/// it) and a lamp whose plane cuts that face: the 15-polygon scene of a
/// generated script (session 17) whose global pass at "low" took 10 s and
/// 124,000 links. Only the part of the face in front of the lamp's plane
/// sees the lamp, past the prism, so the first 16 rays between face and
/// lamp that passed all started behind the plane and weighed nothing:
/// V = 0, and the tolerance scale came from the next brightest polygon,
/// 7,500 times too dark.
pub fn lamp_plane_cutting_a_shadowed_face() -> (Scene, usize, usize) {
    let v = DVec3::new;
    let mut s = Scene::new();
    let grey = Material::diffuse(Spectrum::splat(0.5));
    let lamp = Material {
        reflectance: Spectrum::new(0.99, 0.2, 0.8),
        emission: Spectrum::splat(1e6),
    };
    let face = s
        .add_box(v(-2.0, -1.75, -0.75), v(-1.5, 0.5, 0.75), grey)
        .expect("the box")[1];
    s.add_prism(
        &[
            v(-1.0, -1.25, 1.75),
            v(-0.75, 0.25, 1.25),
            v(-1.5, 0.75, -0.75),
            v(-1.5, 0.75, 1.25),
        ],
        v(0.0, -1.25, 0.0),
        grey,
    )
    .expect("the prism");
    let e = s
        .add_quad(
            v(1.0, -0.75, -0.5),
            v(0.0, 1.75, -1.25),
            v(-1.75, 0.25, 0.25),
            lamp,
        )
        .expect("the lamp");
    (s, face, e)
}

/// Two prisms of blue ρ = 0.99, the second glowing with E = 1: the blue light reflected is
/// about 100 times the emitted power, so nearly every row term counts as
/// significant and gets the most rays per estimate. Found by the
/// `script_api` fuzzer.
pub fn bright_blue_prisms() -> Scene {
    let v = DVec3::new;
    let mut s = Scene::new();
    let blue = Material::diffuse(Spectrum::new(0.2, 0.5, 0.99));
    // What a prism on a base with a repeated point left before builders
    // were all-or-nothing: base and top (two triangles each) and three of
    // its four sides, open on the fourth.
    let faces = [
        [
            v(-2.0, 1.25, -2.0),
            v(-2.0, -2.0, -2.0),
            v(1.75, 0.5, -0.25),
        ]
        .to_vec(),
        [v(1.75, 0.5, -0.25), v(2.0, 0.0, 1.25), v(-2.0, 1.25, -2.0)].to_vec(),
        [
            v(-2.0, -0.75, -2.0),
            v(2.0, -2.0, 1.25),
            v(1.75, -1.5, -0.25),
        ]
        .to_vec(),
        [
            v(-2.0, -0.75, -2.0),
            v(1.75, -1.5, -0.25),
            v(-2.0, -4.0, -2.0),
        ]
        .to_vec(),
        [
            v(-2.0, 1.25, -2.0),
            v(2.0, 0.0, 1.25),
            v(2.0, -2.0, 1.25),
            v(-2.0, -0.75, -2.0),
        ]
        .to_vec(),
        [
            v(2.0, 0.0, 1.25),
            v(1.75, 0.5, -0.25),
            v(1.75, -1.5, -0.25),
            v(2.0, -2.0, 1.25),
        ]
        .to_vec(),
        [
            v(1.75, 0.5, -0.25),
            v(-2.0, -2.0, -2.0),
            v(-2.0, -4.0, -2.0),
            v(1.75, -1.5, -0.25),
        ]
        .to_vec(),
    ];
    for face in &faces {
        s.add_polygon(face, blue).expect("a face");
    }
    let glowing = Material {
        reflectance: Spectrum::new(0.2, 0.2, 0.99),
        emission: Spectrum::splat(1.0),
    };
    s.add_prism(
        &[
            v(1.25, 0.5, 0.0),
            v(1.25, 1.0, -0.25),
            v(2.0, 2.0, -0.25),
            v(1.5, 1.0, 1.25),
            v(-1.5, 2.0, 0.0),
        ],
        v(0.0, 0.25, 0.0),
        glowing,
    )
    .expect("the glowing prism");
    s
}

/// The options of the fuzzer's program for [`bright_blue_prisms`]:
/// "medium", `min_area` 0.05, no primary source, no culling.
pub fn bright_blue_prisms_options() -> GlobalOptions {
    GlobalOptions {
        min_area: Some(0.05),
        linking: LinkingOptions {
            primary_sources: Some(Vec::new()),
            cull_threshold: 0.0,
            ..Default::default()
        },
        ..Default::default()
    }
}
