//! Integration tests: OBJ/MTL import and the scene layer's bad-input
//! promises (see `tests/BAD_INPUTS.md`, which names these tests).

use penumbra::geom::{DVec3, newell_normal};
use penumbra::scene::obj::{ObjError, load_obj, load_obj_from_str};
use penumbra::scene::{
    MAX_FACE_VERTICES, MAX_NONCONVEX_FACE_VERTICES, Material, Scene, SceneError, Spectrum,
};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data")).join(name)
}

fn load(name: &str) -> Result<Scene, ObjError> {
    load_obj(&data(name))
}

fn has_diag(s: &Scene, needle: &str) -> bool {
    s.diagnostics.iter().any(|d| d.to_string().contains(needle))
}

fn total_area(s: &Scene) -> f64 {
    s.polygons.iter().map(|p| p.area).sum()
}

// ---------------------------------------------------------------- good files

#[test]
fn cube_with_mtl_and_lamp() {
    let s = load("cube.obj").unwrap();
    assert_eq!(s.polygon_count(), 6);
    assert!(s.diagnostics.is_empty(), "{:?}", s.diagnostics);
    assert_eq!(s.emitters(), vec![5]);
    let centre = DVec3::splat(0.5);
    for (i, p) in s.polygons.iter().enumerate() {
        assert!((p.area - 1.0).abs() < 1e-12, "face {i} area {}", p.area);
        // Outward: the normal points away from the cube's centre.
        let out = (p.centroid - centre).normalize();
        assert!((p.normal() - out).length() < 1e-12, "face {i}");
        let want = if i == 5 { 0.2 } else { 0.7 };
        assert_eq!(p.material.reflectance, Spectrum::splat(want));
    }
    assert_eq!(s.polygons[5].material.emission, Spectrum::splat(10.0));
    assert!((s.polygons[5].normal() - DVec3::Y).length() < 1e-12);
    // Faces keep file order across objects: face 0 is `f 1 4 3 2` (z = 0).
    assert!((s.polygons[0].centroid - DVec3::new(0.5, 0.5, 0.0)).length() < 1e-12);
}

#[test]
fn all_triangle_file_loads() {
    // tobj reports no face arities when every face is a triangle.
    let s = load("tetra.obj").unwrap();
    assert_eq!(s.polygon_count(), 4);
    let want = 1.5 + 0.75f64.sqrt();
    assert!((total_area(&s) - want).abs() < 1e-12);
    for p in &s.polygons {
        assert_eq!(p.material, Material::DEFAULT_GREY);
        assert!(p.normal().dot(p.centroid - DVec3::splat(0.25)) > 0.0);
    }
}

#[test]
fn non_convex_face_pieces_follow_all_faces() {
    let s = load("nonconvex.obj").unwrap();
    assert!(s.polygon_count() >= 3);
    // Id 1 is the second face of the file even though face 0 was split.
    let sq = &s.polygons[1];
    assert!((sq.area - 1.0).abs() < 1e-12);
    assert!((sq.centroid - DVec3::new(0.5, 0.5, 1.0)).length() < 1e-12);
    // Id 0 and ids 2.. are the L's pieces: convex, in z = 0, area 3.
    let l: Vec<_> = std::iter::once(0)
        .chain(2..s.polygon_count())
        .map(|i| &s.polygons[i])
        .collect();
    let area: f64 = l.iter().map(|p| p.area).sum();
    assert!((area - 3.0).abs() < 1e-12);
    for p in l {
        assert!(p.outline.is_convex());
        assert!(p.vertices.iter().all(|v| v.z == 0.0));
        assert!((p.normal() - DVec3::Z).length() < 1e-12);
    }
    assert!(has_diag(&s, "nonconvex.obj:8"));
    assert!(has_diag(&s, "polygon 0: non-convex face split"));
    assert!(has_diag(&s, "others take ids 2..="));
}

#[test]
fn non_planar_quad_becomes_triangles() {
    let s = load("nonplanar.obj").unwrap();
    assert_eq!(s.polygon_count(), 2);
    assert!(s.polygons.iter().all(|p| p.vertices.len() == 3));
    assert!(has_diag(&s, "non-planar face"));
    assert!(has_diag(&s, "nonplanar.obj:6"));
    // Each triangle faces the same side as the quad's best-fit normal (+z).
    assert!(s.polygons.iter().all(|p| p.normal().z > 0.9));
}

#[test]
fn degenerate_faces_are_skipped_with_warnings_and_ids_stay_dense() {
    let s = load("degenerate.obj").unwrap();
    assert_eq!(s.polygon_count(), 2);
    for line in [7, 8, 9, 10] {
        assert!(
            has_diag(&s, &format!("degenerate.obj:{line}: face")),
            "line {line}: {:?}",
            s.diagnostics
        );
    }
    assert_eq!(
        s.diagnostics
            .iter()
            .filter(|d| d.message.contains("skipped"))
            .count(),
        4
    );
    // Polygon 1 is the last face (`f 2 3 1`), the second one kept: the
    // same triangle as polygon 0, so it is stacked on it (lifted by
    // `STACK_LIFT` of the scene size).
    assert_eq!(s.stacked, vec![(0, 1)]);
    let lift = penumbra::scene::STACK_LIFT * s.size();
    assert!(
        (s.polygons[1].vertices[0] - DVec3::X - s.polygons[1].normal() * lift).length() < 1e-15
    );
}

#[test]
fn mtl_given_as_text_is_used_without_mtllib() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl lamp\nf 1 2 3\n";
    let mtl = "newmtl lamp\nKd 0.25\nKe 2 3 4\n";
    let s = load_obj_from_str(obj, Some(mtl), "mem").unwrap();
    assert_eq!(s.polygons[0].material.reflectance, Spectrum::splat(0.25));
    assert_eq!(
        s.polygons[0].material.emission,
        Spectrum::new(2.0, 3.0, 4.0)
    );
    assert!(s.diagnostics.is_empty());
}

#[test]
fn unused_bad_material_is_not_an_error() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl ok\nf 1 2 3\n";
    let mtl = "newmtl ok\nKd 0.5\nnewmtl white\nKd 1 1 1\n";
    assert!(load_obj_from_str(obj, Some(mtl), "mem").is_ok());
}

#[test]
fn five_thousand_vertex_convex_face() {
    let n = 5000;
    let mut obj = String::new();
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        obj.push_str(&format!("v {} {} 0\n", a.cos(), a.sin()));
    }
    obj.push('f');
    for k in 1..=n {
        obj.push_str(&format!(" {k}"));
    }
    obj.push('\n');
    let s = load_obj_from_str(&obj, None, "circle").unwrap();
    assert_eq!(s.polygon_count(), 1);
    assert_eq!(s.polygons[0].vertices.len(), n);
    let want = 0.5 * n as f64 * (std::f64::consts::TAU / n as f64).sin();
    assert!((s.polygons[0].area - want).abs() < 1e-9);
}

#[test]
fn five_thousand_vertex_star_face() {
    // Non-convex: alternate radii 1 and 0.8; must finish quickly, conserve
    // area and give convex pieces.
    let n = 5000;
    let pts: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let r = if k % 2 == 0 { 1.0 } else { 0.8 };
            (r * a.cos(), r * a.sin())
        })
        .collect();
    let mut obj = String::new();
    for (x, y) in &pts {
        obj.push_str(&format!("v {x} {y} 0\n"));
    }
    obj.push('f');
    for k in 1..=n {
        obj.push_str(&format!(" {k}"));
    }
    let want: f64 = 0.5
        * (0..n)
            .map(|i| {
                let (a, b) = (pts[i], pts[(i + 1) % n]);
                a.0 * b.1 - a.1 * b.0
            })
            .sum::<f64>();
    let t = std::time::Instant::now();
    let s = load_obj_from_str(&obj, None, "star").unwrap();
    assert!(t.elapsed().as_secs_f64() < 20.0, "{:?}", t.elapsed());
    assert!((total_area(&s) - want).abs() < 1e-9 * want);
    assert!(s.polygons.iter().all(|p| p.outline.is_convex()));
}

// ---------------------------------------------------------------- warnings

#[test]
fn missing_mtl_file_warns_and_uses_default_grey() {
    let s = load("missing_mtl.obj").unwrap();
    assert_eq!(s.polygons[0].material, Material::DEFAULT_GREY);
    assert!(has_diag(&s, "does_not_exist.mtl"));
    assert!(has_diag(&s, "missing_mtl.obj:1"));
    assert!(has_diag(&s, "unknown material `red`"));
}

#[test]
fn unknown_material_warns_and_uses_default_grey() {
    let s = load("unknown_material.obj").unwrap();
    assert_eq!(s.polygons[0].material, Material::DEFAULT_GREY);
    assert!(s.polygons[1].material.is_emitter());
    assert!(has_diag(
        &s,
        "unknown_material.obj:5: unknown material `no_such_material`"
    ));
    // The file's two faces are the same triangle: z-fighting, reported.
    assert!(has_diag(&s, "polygons 0 and 1"));
    assert_eq!(s.diagnostics.len(), 2);
}

#[test]
fn empty_file_gives_empty_scene_with_warning() {
    let s = load("empty.obj").unwrap();
    assert_eq!(s.polygon_count(), 0);
    assert!(has_diag(&s, "no faces"));
}

#[test]
fn unknown_statements_are_counted_in_one_warning() {
    let s = load_obj_from_str("hello world\nfoo\nv 0 0 0\n", None, "junk").unwrap();
    assert!(has_diag(&s, "junk:1: 2 line(s) with unknown statements"));
}

// ---------------------------------------------------------------- errors

fn syntax_error(r: Result<Scene, ObjError>) -> (String, usize, String) {
    match r {
        Err(ObjError::Syntax {
            path,
            line,
            message,
        }) => (path.display().to_string(), line, message),
        other => panic!("expected a syntax error, got {other:?}"),
    }
}

#[test]
fn out_of_range_index_is_an_error_with_line() {
    let (path, line, msg) = syntax_error(load("bad_index_range.obj"));
    assert!(path.ends_with("bad_index_range.obj"));
    assert_eq!(line, 5);
    assert!(msg.contains("vertex index 4 is out of range"), "{msg}");
    assert!(msg.contains("expected 1..=3"), "{msg}");
}

#[test]
fn zero_index_is_an_error_with_line() {
    let (_, line, msg) = syntax_error(load("bad_index_zero.obj"));
    assert_eq!(line, 5);
    assert!(msg.contains("index 0 is invalid"), "{msg}");
}

#[test]
fn negative_index_beyond_range_is_an_error() {
    let (_, line, msg) = syntax_error(load("bad_index_negative.obj"));
    assert_eq!(line, 5);
    assert!(msg.contains("vertex index -4 is out of range"), "{msg}");
}

#[test]
fn normal_index_without_normals_is_an_error() {
    let (_, line, msg) = syntax_error(load("bad_index_normal.obj"));
    assert_eq!(line, 5);
    assert!(msg.contains("normal index 1 is out of range"), "{msg}");
}

#[test]
fn nan_and_inf_coordinates_are_errors_naming_the_vertex_line() {
    for (file, vline) in [("nan.obj", 3), ("inf.obj", 2)] {
        match load(file) {
            Err(e @ ObjError::NonFinite { .. }) => {
                let ObjError::NonFinite {
                    line, vertex_line, ..
                } = e
                else {
                    unreachable!()
                };
                assert_eq!((line, vertex_line), (4, vline), "{file}");
                assert!(e.to_string().contains(file));
            }
            other => panic!("{file}: {other:?}"),
        }
    }
}

#[test]
fn truncated_file_is_an_error_at_its_last_line() {
    let (_, line, msg) = syntax_error(load("truncated.obj"));
    assert_eq!(line, 7);
    assert!(msg.contains("expected `v x y z`"), "{msg}");
}

#[test]
fn binary_garbage_is_an_error() {
    let (path, line, msg) = syntax_error(load("garbage.bin"));
    assert!(path.ends_with("garbage.bin"));
    assert_eq!(line, 1);
    assert!(msg.contains("not UTF-8"), "{msg}");
}

#[test]
fn short_mtl_colour_line_is_an_error_not_a_panic() {
    let (path, line, msg) = syntax_error(load("short_ke.obj"));
    assert!(path.ends_with("short_ke.mtl"));
    assert_eq!(line, 4);
    assert!(msg.contains("`Ke` expects three numbers"), "{msg}");
}

#[test]
fn reflectance_above_one_is_an_error_naming_the_material() {
    match load("kd_high.obj") {
        Err(e @ ObjError::Material { .. }) => {
            let text = e.to_string();
            assert!(text.contains("kd_high.mtl:2"), "{text}");
            assert!(text.contains("`too_bright`"), "{text}");
            let ObjError::Material { source, .. } = e else {
                unreachable!()
            };
            assert_eq!(
                source,
                SceneError::Reflectance {
                    channel: 0,
                    value: 1.5
                }
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn negative_emission_in_mtl_is_an_error() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n";
    let r = load_obj_from_str(obj, Some("newmtl m\nKe 1 -1 1\n"), "neg");
    match r {
        Err(ObjError::Material {
            line,
            material,
            source: SceneError::Emission { channel: 1, .. },
            ..
        }) => assert_eq!((line, material.as_str()), (2, "m")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn self_intersecting_face_is_an_error() {
    match load("bowtie.obj") {
        Err(ObjError::Face {
            line: 5,
            face: 0,
            source: SceneError::SelfIntersecting,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_obj_file_is_an_io_error() {
    let e = load("no_such_file.obj").unwrap_err();
    assert!(matches!(e, ObjError::Io { .. }));
    assert!(e.to_string().contains("no_such_file.obj"));
}

#[test]
fn face_beyond_vertex_limit_is_an_error() {
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    for k in 0..=MAX_FACE_VERTICES {
        obj.push_str(if k % 3 == 0 {
            " 1"
        } else if k % 3 == 1 {
            " 2"
        } else {
            " 3"
        });
    }
    match load_obj_from_str(&obj, None, "long") {
        Err(ObjError::Face {
            source: SceneError::TooManyVertices { .. },
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_statements_name_their_line() {
    let cases = [
        ("v 1 2\n", 1, "expected `v x y z`"),
        ("v 1 2 3 0\n", 1, "non-zero weight"),
        ("v 0 0 0\nvt 1\n", 2, "expected `vt u v`"),
        ("vn 1 x 2\n", 1, "expected `vn x y z`"),
        ("v 0 0 0\nf 1/2/3/4\n", 2, "expected a face vertex"),
        ("v 0 0 0\nf one\n", 2, "expected an integer index"),
        ("usemtl\n", 1, "expected `usemtl"),
    ];
    for (obj, line, want) in cases {
        let (_, l, msg) = syntax_error(load_obj_from_str(obj, None, "m"));
        assert_eq!(l, line, "{obj:?}");
        assert!(msg.contains(want), "{obj:?}: {msg}");
    }
}

// ---------------------------------------------------------------- no panics

#[test]
fn no_fixture_panics() {
    let dir = data("");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let r = std::panic::catch_unwind(|| load_obj(&path));
        assert!(r.is_ok(), "{} panicked", path.display());
    }
}

#[test]
fn every_prefix_of_the_cube_loads_or_errors_without_panic() {
    let obj = std::fs::read_to_string(data("cube.obj")).unwrap();
    let mtl = std::fs::read_to_string(data("cube.mtl")).unwrap();
    for cut in 0..=obj.len() {
        let o = &obj[..cut];
        for m in [None, Some(&mtl[..cut.min(mtl.len())])] {
            let r = std::panic::catch_unwind(|| load_obj_from_str(o, m, "prefix"));
            assert!(r.is_ok(), "panicked at cut {cut}");
        }
    }
}

#[test]
fn hostile_snippets_do_not_panic() {
    // Inputs tobj mishandles, and shapes fuzzing tends to produce.
    let snippets = [
        "f\n",
        "f 1\n",
        "v 0 0 0\nf 1 1\n",
        "o\ng\ns off\n",
        "mtllib\n",
        "v 1e400 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n",
        "v 0 0 0 1 2 3\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -9223372036854775808 1 2\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 99999999999999999999 1 2\n",
        "\u{feff}v 0 0 0\n",
        "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n",
    ];
    for s in snippets {
        let r = std::panic::catch_unwind(|| load_obj_from_str(s, Some("Ke 1 2\nKd\n"), "h"));
        assert!(r.is_ok(), "{s:?} panicked");
    }
}

/// Fuzz crash 0538890a (the `obj_import` target, session 12): a face
/// whose vertex lies 1e11 away from the others reads as planar at that
/// size, and straight-angle removal left a ring the convex decomposition
/// returned no pieces for; the importer then indexed the first piece of
/// none. Such a face is degenerate: skipped with a diagnostic.
#[test]
fn a_face_with_no_convex_piece_is_skipped_not_a_panic() {
    let obj = "v 0 0 0\nv 2 0 0\nv 1 2 0\nv 0 1 0\nv 0 0 99999909991\nv 1 0 1\n\
               f 2 2 6 5 4 3 2\nf 1 2 3\n";
    let r = std::panic::catch_unwind(|| load_obj_from_str(obj, None, "crash"));
    let l = r.expect("no panic").expect("the file loads");
    assert_eq!(l.polygons.len(), 1, "{:?}", l.polygons);
    assert!(
        l.diagnostics.iter().any(|d| d.location == "crash:7"
            && d.message.starts_with("face 0 is degenerate")
            && d.message.ends_with(": skipped")),
        "{:?}",
        l.diagnostics
    );
    let bytes = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fuzz/corpus/obj_import/crash-0538890a4a015a9c651a6778d6237b95455fb937"),
    )
    .unwrap();
    let text = String::from_utf8_lossy(&bytes);
    let r = std::panic::catch_unwind(|| load_obj_from_str(&text, None, "crash"));
    assert!(r.is_ok(), "the fuzz input panicked");
}

/// Malformed and truncated MTL statements: each an error naming the MTL
/// file, its line and what was expected (not only "no panic").
#[test]
fn malformed_mtl_statements_name_the_line_and_what_was_expected() {
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 0 1\nusemtl a\nf 1 2 3\n";
    let cases = [
        (
            "newmtl a\nKd 0.5 0.5\n",
            "x.mtl:2: `Kd` expects three numbers `r g b` or one grey value, got `0.5 0.5`",
        ),
        (
            "newmtl a\nKd x y z\n",
            "x.mtl:2: `Kd` expects three numbers `r g b` or one grey value, got `x y z`",
        ),
        (
            "newmtl a\nKe 1 1\n",
            "x.mtl:2: `Ke` expects three numbers `r g b` or one grey value, got `1 1`",
        ),
        (
            "newmtl a\nKd 0.5 0.5 0.5 0.5\n",
            "x.mtl:2: `Kd` expects three numbers",
        ),
        (
            "newmtl\nKd 0.5 0.5 0.5\n",
            "x.mtl:1: expected `newmtl <material name>`",
        ),
        (
            "Kd 0.5 0.5 0.5\n",
            "x.mtl:1: `Kd` before any `newmtl`; expected `newmtl <name>` first",
        ),
        (
            "newmtl a\nKd 1 0.5 0.5\n",
            "x.mtl:2: material `a`: reflectance channel 0 is 1; expected a value in [0, 1)",
        ),
    ];
    for (mtl, want) in cases {
        let e = load_obj_from_str(obj, Some(mtl), "x")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(want), "{mtl:?}: {e}");
    }
    // A grey value alone is a colour; the file loads.
    let s = load_obj_from_str(obj, Some("newmtl a\nKd 0.5\n"), "x").unwrap();
    assert_eq!(s.polygons[0].material.reflectance, Spectrum::splat(0.5));
}

/// A coordinate beyond f64's range reads as infinite: an error naming the
/// face's line, the vertex's line and the value, not a scene with an
/// infinite box.
#[test]
fn a_coordinate_beyond_the_range_of_f64_is_a_non_finite_vertex() {
    let e = load_obj_from_str("v 1e400 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n", None, "big").unwrap_err();
    assert!(
        matches!(
            e,
            ObjError::NonFinite {
                line: 4,
                face: 0,
                vertex: 0,
                vertex_line: 1,
                ..
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.starts_with("big:4: face 0: vertex 0 (defined on line 1) has a non-finite coordinate")
            && msg.contains("inf")
            && msg.ends_with("expected finite numbers"),
        "{msg}"
    );
}

// ---------------------------------------------------------------- scene level

fn tri() -> [DVec3; 3] {
    [DVec3::ZERO, DVec3::X, DVec3::Y]
}

#[test]
fn scene_rejects_nan_and_inf() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut p = tri().to_vec();
        p[1].y = bad;
        let e = Scene::new()
            .add_polygon(&p, Material::DEFAULT_GREY)
            .unwrap_err();
        assert!(matches!(e, SceneError::NonFinite { index: 1, .. }), "{e:?}");
    }
}

/// Coordinates beyond ±1e30 are refused before they can overflow a scene's
/// size (vertices at 1e300 made it infinite, and the tracer's tree build
/// panicked), from a builder and from an OBJ file alike.
#[test]
fn scene_rejects_coordinates_beyond_the_range() {
    for bad in [1.0001e30, -1e300, f64::MAX] {
        let mut p = tri().to_vec();
        p[2].z = bad;
        let e = Scene::new()
            .add_polygon(&p, Material::DEFAULT_GREY)
            .unwrap_err();
        assert!(
            matches!(e, SceneError::OutOfRange { index: 2, .. }),
            "{e:?}"
        );
        assert!(e.to_string().contains("beyond ±1e30"), "{e}");
    }
    let edge = [
        DVec3::ZERO,
        DVec3::new(1e30, 0.0, 0.0),
        DVec3::new(0.0, -1e30, 0.0),
    ];
    assert!(
        Scene::new()
            .add_polygon(&edge, Material::DEFAULT_GREY)
            .is_ok()
    );
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 1e300\nf 1 2 3\n";
    let e = penumbra::scene::obj::load_obj_from_str(obj, None, "far.obj").unwrap_err();
    let text = e.to_string();
    assert!(
        text.starts_with("far.obj:4: face 0:") && text.contains("beyond ±1e30"),
        "{text}"
    );
}

#[test]
fn scene_rejects_degenerate_and_collinear() {
    let mut s = Scene::new();
    let g = Material::DEFAULT_GREY;
    let collinear = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0, DVec3::X * 3.0];
    assert_eq!(s.add_polygon(&collinear, g), Err(SceneError::Degenerate));
    let same = [DVec3::ONE; 4];
    assert_eq!(s.add_polygon(&same, g), Err(SceneError::Degenerate));
    let repeated = [DVec3::ZERO, DVec3::X, DVec3::X, DVec3::ZERO];
    assert_eq!(
        s.add_polygon(&repeated, g),
        Err(SceneError::TooFewVertices(2))
    );
    assert_eq!(
        s.add_polygon(&[DVec3::ZERO, DVec3::X], g),
        Err(SceneError::TooFewVertices(2))
    );
    assert_eq!(s.polygon_count(), 0);
}

#[test]
fn scene_splits_non_planar_into_triangles_with_note() {
    let mut s = Scene::new();
    let quad = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.3), DVec3::Y];
    let ids = s.add_polygon(&quad, Material::DEFAULT_GREY).unwrap();
    assert_eq!(ids, vec![0, 1]);
    assert!(has_diag(&s, "polygon 0: non-planar"));
    // Slightly non-planar (below the tolerance) stays one polygon, projected flat.
    let quad = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 1e-9), DVec3::Y];
    let ids = s.add_polygon(&quad, Material::DEFAULT_GREY).unwrap();
    assert_eq!(ids, vec![2]);
    let p = &s.polygons[2];
    let n = newell_normal(&p.vertices).normalize();
    for v in &p.vertices {
        assert!((v - p.vertices[0]).dot(n).abs() < 1e-15);
    }
}

#[test]
fn scene_rejects_reflectance_at_or_above_one_and_negative() {
    let mut s = Scene::new();
    for r in [1.0, 1.5, -0.1, f64::NAN] {
        let m = Material::diffuse(Spectrum::new(0.5, r, 0.5));
        let e = s.add_polygon(&tri(), m).unwrap_err();
        assert!(
            matches!(e, SceneError::Reflectance { channel: 1, .. }),
            "{r}: {e:?}"
        );
    }
    assert!(
        s.add_polygon(&tri(), Material::diffuse(Spectrum::splat(0.999)))
            .is_ok()
    );
}

#[test]
fn scene_rejects_negative_or_non_finite_emission() {
    let mut s = Scene::new();
    for e in [-1.0, f64::NAN, f64::INFINITY] {
        let m = Material::emitter(Spectrum::new(e, 1.0, 1.0));
        let err = s.add_polygon(&tri(), m).unwrap_err();
        assert!(
            matches!(err, SceneError::Emission { channel: 0, .. }),
            "{e}: {err:?}"
        );
    }
    assert_eq!(s.polygon_count(), 0);
}

#[test]
fn scene_rejects_self_intersecting() {
    // Unequal lobes: a symmetric bowtie has zero signed area and is degenerate.
    let bowtie = [
        DVec3::ZERO,
        DVec3::new(3.0, 2.0, 0.0),
        DVec3::new(3.0, 0.0, 0.0),
        DVec3::Y,
    ];
    assert_eq!(
        Scene::new().add_polygon(&bowtie, Material::DEFAULT_GREY),
        Err(SceneError::SelfIntersecting)
    );
}

#[test]
fn scene_rejects_too_many_vertices_and_accepts_thousands() {
    let ring = |n: usize| -> Vec<DVec3> {
        (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                DVec3::new(a.cos(), 0.0, -a.sin())
            })
            .collect()
    };
    let mut s = Scene::new();
    let e = s
        .add_polygon(&ring(MAX_FACE_VERTICES + 1), Material::DEFAULT_GREY)
        .unwrap_err();
    assert!(matches!(e, SceneError::TooManyVertices { .. }));
    let ids = s.add_polygon(&ring(5000), Material::DEFAULT_GREY).unwrap();
    assert_eq!(ids, vec![0]);
    // Counter-clockwise seen from +y, so the front is +y.
    assert!((s.polygons[0].normal() - DVec3::Y).length() < 1e-9);
    // A convex face may have more than MAX_NONCONVEX_FACE_VERTICES; a
    // non-convex one (a star: every other vertex pulled in) may not, its
    // split being quadratic. (A regular polygon beyond about 31,000
    // vertices has straight angles only, within 1e-12 of its size².)
    let star = |n: usize| -> Vec<DVec3> {
        let mut r = ring(n);
        for p in r.iter_mut().skip(1).step_by(2) {
            *p *= 0.5;
        }
        r
    };
    let big = s.add_polygon(&ring(30_000), Material::DEFAULT_GREY);
    assert_eq!(big.unwrap().len(), 1);
    let e = s
        .add_polygon(
            &star(MAX_NONCONVEX_FACE_VERTICES + 2),
            Material::DEFAULT_GREY,
        )
        .unwrap_err();
    assert_eq!(
        e,
        SceneError::TooManyNonConvexVertices {
            count: MAX_NONCONVEX_FACE_VERTICES + 2,
            limit: MAX_NONCONVEX_FACE_VERTICES
        }
    );
    assert!(e.to_string().contains("split it into smaller faces"), "{e}");
}

#[test]
fn empty_scene_has_unit_scales_and_no_emitters() {
    let s = Scene::new();
    assert_eq!(s.polygon_count(), 0);
    assert!(s.emitters().is_empty());
    assert_eq!(s.size(), 1.0);
    assert_eq!(s.brightest_exitance(), 1.0);
    assert!(s.bounds().is_empty());
}

#[test]
fn single_polygon_scene() {
    let mut s = Scene::new();
    let id = s
        .add_quad(
            DVec3::ZERO,
            DVec3::X * 2.0,
            DVec3::Y,
            Material::emitter(Spectrum::splat(5.0)),
        )
        .unwrap();
    assert_eq!(id, 0);
    assert_eq!(s.emitters(), vec![0]);
    assert!((s.size() - 5f64.sqrt()).abs() < 1e-15);
    assert_eq!(s.brightest_exitance(), 5.0);
    assert!((s.polygons[0].area - 2.0).abs() < 1e-15);
}

#[test]
fn scene_non_convex_pieces_are_consecutive() {
    let mut s = Scene::new();
    let l = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(2.0, 0.0, 0.0),
        DVec3::new(2.0, 1.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(1.0, 2.0, 0.0),
        DVec3::new(0.0, 2.0, 0.0),
    ];
    let ids = s.add_polygon(&l, Material::DEFAULT_GREY).unwrap();
    assert!(ids.len() >= 2);
    assert_eq!(ids, (0..ids.len()).collect::<Vec<_>>());
    assert!((total_area(&s) - 3.0).abs() < 1e-12);
    assert!(has_diag(&s, "non-convex face split"));
}
