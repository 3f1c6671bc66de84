//! Integration tests of the render stage: golden images, exposure and sRGB
//! round trips, overlays, plane views, difference images, atomic writes,
//! determinism across thread counts, mesh export and plots.

use std::path::{Path, PathBuf};

use penumbra::control::Control;
use penumbra::disc::{DiscontinuitySet, Order, Segment};
use penumbra::geom::{DVec2, DVec3};
use penumbra::render::*;
use penumbra::scene::{Material, PolygonId, Scene, Spectrum};
use penumbra::trace::Tracer;

fn grey() -> Material {
    Material::diffuse(Spectrum::splat(0.5))
}

/// A 4 × 3 × 5 room (floor first) with a 1 m box standing on the floor.
fn room_with_box() -> Scene {
    let mut s = Scene::new();
    s.add_room(DVec3::ZERO, DVec3::new(4.0, 3.0, 5.0), grey())
        .unwrap();
    s.add_box(DVec3::new(1.5, 0.0, 2.0), DVec3::new(2.5, 1.0, 3.0), grey())
        .unwrap();
    s
}

/// A distinct constant radiosity per polygon.
fn constant_radiosity(id: PolygonId, _x: DVec3) -> Spectrum {
    let k = (id + 1) as f64;
    Spectrum::new(0.3 * k, 0.2 * k, 0.1 * k + 0.5)
}

fn camera(width: u32, height: u32) -> Camera {
    Camera::new(
        DVec3::new(2.0, 2.0, 4.9),
        DVec3::new(2.0, 0.3, 2.5),
        DVec3::Y,
        70.0,
        width,
        height,
    )
    .unwrap()
}

fn opts(spp: u32) -> RenderOptions {
    RenderOptions {
        samples_per_pixel: spp,
        ..RenderOptions::default()
    }
}

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name)
}

/// Compares 8-bit sRGB encodings against a committed golden PNG
/// (regenerated with `UPDATE_GOLDEN=1`).
fn check_golden(image: &Image, options: &SaveOptions, name: &str) {
    let path = golden(name);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        image.save(&path, options).unwrap();
    }
    let want =
        Image::load(&path).unwrap_or_else(|e| panic!("{e}; run with UPDATE_GOLDEN=1 to create it"));
    let got = image.to_display(options).unwrap();
    // PNG round trip is exact to the code, so compare the codes.
    let exact = SaveOptions {
        exposure: Some(0.0),
        tonemap: Tonemap::Linear,
    };
    let a = got.to_srgb8(&exact).unwrap();
    let b = want.to_srgb8(&exact).unwrap();
    assert_eq!(a.len(), b.len(), "{name}: size changed");
    let diffs: Vec<i32> = a
        .iter()
        .zip(&b)
        .map(|(&x, &y)| (i32::from(x) - i32::from(y)).abs())
        .collect();
    let max = diffs.iter().copied().max().unwrap_or(0);
    let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
    // Tolerate edge pixels moving by a code or two under float changes.
    assert!(max <= 64 && mean < 0.5, "{name}: max {max} mean {mean}");
}

#[test]
fn constant_radiosity_room_matches_golden() {
    let s = room_with_box();
    let t = Tracer::new(&s);
    let img = render(
        &t,
        &s,
        &camera(48, 32),
        &opts(4),
        constant_radiosity,
        &Control::none(),
    )
    .unwrap();
    check_golden(
        &img,
        &SaveOptions {
            exposure: Some(-1.0),
            tonemap: Tonemap::Reinhard,
        },
        "room_box_48x32.png",
    );
}

#[test]
fn centre_pixel_is_exactly_b_over_pi() {
    // Looking straight at the back wall (z = 0, id 4) from inside: every
    // sample of the centre pixel hits it, so the value is exactly B/π.
    let mut s = Scene::new();
    s.add_room(DVec3::ZERO, DVec3::new(4.0, 3.0, 5.0), grey())
        .unwrap();
    let t = Tracer::new(&s);
    let cam = Camera::new(
        DVec3::new(2.0, 1.5, 4.0),
        DVec3::new(2.0, 1.5, 0.0),
        DVec3::Y,
        40.0,
        9,
        9,
    )
    .unwrap();
    let img = render(
        &t,
        &s,
        &cam,
        &opts(16),
        constant_radiosity,
        &Control::none(),
    )
    .unwrap();
    let want = constant_radiosity(4, DVec3::ZERO) * std::f64::consts::FRAC_1_PI;
    let got = img.pixel(4, 4).unwrap();
    for c in 0..3 {
        assert!((f64::from(got[c]) - want[c]).abs() < 1e-6 * want[c]);
    }
}

#[test]
fn back_faces_and_misses_are_black() {
    // A single quad facing away from the camera, and nothing else.
    let mut s = Scene::new();
    s.add_quad(
        DVec3::new(-1.0, -1.0, 0.0),
        DVec3::Y * 2.0,
        DVec3::X * 2.0,
        grey(),
    )
    .unwrap();
    assert!(s.polygons[0].normal().z < 0.0);
    let t = Tracer::new(&s);
    let cam = Camera::new(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, DVec3::Y, 30.0, 8, 8).unwrap();
    let img = render(
        &t,
        &s,
        &cam,
        &opts(1),
        |_, _| Spectrum::ONE,
        &Control::none(),
    )
    .unwrap();
    assert!(img.pixels().iter().all(|p| *p == [0.0; 3]));
    // Seen from the other side it is lit.
    let cam = Camera::new(
        DVec3::new(0.0, 0.0, -3.0),
        DVec3::ZERO,
        DVec3::Y,
        30.0,
        8,
        8,
    )
    .unwrap();
    let img = render(
        &t,
        &s,
        &cam,
        &opts(1),
        |_, _| Spectrum::ONE,
        &Control::none(),
    )
    .unwrap();
    let c = img.pixel(4, 4).unwrap();
    assert!((f64::from(c[0]) - std::f64::consts::FRAC_1_PI).abs() < 1e-6);
}

#[test]
fn identical_bytes_on_one_and_two_threads() {
    let s = room_with_box();
    let t = Tracer::new(&s);
    let cam = camera(40, 30);
    let shade =
        |id: PolygonId, x: DVec3| Spectrum::new(x.x + 0.1 * id as f64, x.y, x.z.sin().abs());
    let run = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        pool.install(|| {
            let mut img = render(&t, &s, &cam, &opts(4), shade, &Control::none()).unwrap();
            draw_overlay(
                &mut img,
                &t,
                &cam,
                &polygon_edge_segments(&s),
                &Control::none(),
            )
            .unwrap();
            img
        })
    };
    let (a, b) = (run(1), run(2));
    let bits =
        |i: &Image| -> Vec<u32> { i.pixels().iter().flatten().map(|v| v.to_bits()).collect() };
    assert_eq!(bits(&a), bits(&b));
    let o = SaveOptions::default();
    assert_eq!(a.to_srgb8(&o).unwrap(), b.to_srgb8(&o).unwrap());
}

#[test]
fn camera_and_budget_errors() {
    let e = DVec3::ZERO;
    assert!(matches!(
        Camera::new(e, e, DVec3::Y, 60.0, 4, 4),
        Err(CameraError::NoDirection(_))
    ));
    assert!(matches!(
        Camera::new(e, DVec3::Y, DVec3::Y, 60.0, 4, 4),
        Err(CameraError::BadUp(_))
    ));
    assert!(matches!(
        Camera::new(e, DVec3::Z, DVec3::Y, 180.0, 4, 4),
        Err(CameraError::Fov(_))
    ));
    assert!(matches!(
        Camera::new(e, DVec3::Z, DVec3::Y, 60.0, 0, 4),
        Err(CameraError::Size { .. })
    ));
    assert!(matches!(
        Camera::new(DVec3::splat(f64::NAN), DVec3::Z, DVec3::Y, 60.0, 4, 4),
        Err(CameraError::NonFinite { .. })
    ));
    let s = room_with_box();
    let t = Tracer::new(&s);
    let small = RenderOptions {
        samples_per_pixel: 1,
        max_image_pixels: 100,
    };
    let r = render(
        &t,
        &s,
        &camera(20, 10),
        &small,
        constant_radiosity,
        &Control::none(),
    );
    assert!(matches!(r, Err(RenderError::Budget { .. })), "{r:?}");
    let r = render(
        &t,
        &s,
        &camera(4, 4),
        &opts(0),
        constant_radiosity,
        &Control::none(),
    );
    assert!(matches!(r, Err(RenderError::Samples(0))));
    let c = Control::none();
    c.cancel();
    let r = render(&t, &s, &camera(4, 4), &opts(1), constant_radiosity, &c);
    assert!(matches!(r, Err(RenderError::Cancelled(_))));
}

#[test]
fn png_exposure_and_srgb_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let vals: Vec<[f32; 3]> = (0..64)
        .map(|i| {
            let v = i as f32 / 100.0;
            [v, 0.5 * v, 0.01 + v * v]
        })
        .collect();
    let img = Image::from_pixels(8, 8, vals.clone(), ImageKind::Radiance).unwrap();
    let path = dir.path().join("a.png");
    let o = SaveOptions {
        exposure: Some(1.0),
        tonemap: Tonemap::Linear,
    };
    img.save(&path, &o).unwrap();
    let back = Image::load(&path).unwrap();
    assert_eq!((back.width(), back.height()), (8, 8));
    for (p, q) in vals.iter().zip(back.pixels()) {
        for c in 0..3 {
            // One stop doubles; compare in the encoded domain within 1/255.
            let want = srgb_encode((2.0 * f64::from(p[c])).min(1.0));
            let got = srgb_encode(f64::from(q[c]));
            assert!((want - got).abs() <= 0.5 / 255.0 + 1e-9, "{want} {got}");
        }
    }
    // Automatic exposure puts the log-average at mid-grey (code 118).
    let flat = Image::from_pixels(2, 2, vec![[7.5; 3]; 4], ImageKind::Radiance).unwrap();
    let bytes = flat.to_srgb8(&SaveOptions::default()).unwrap();
    assert!(bytes.iter().all(|&b| b == 118), "{bytes:?}");
}

#[test]
fn exr_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let vals: Vec<[f32; 3]> = (0..12).map(|i| [i as f32 * 12.5, 1e-3, 3e4]).collect();
    let img = Image::from_pixels(4, 3, vals.clone(), ImageKind::Radiance).unwrap();
    let path = dir.path().join("a.exr");
    img.save(&path, &SaveOptions::default()).unwrap();
    let back = Image::load(&path).unwrap();
    assert_eq!(back.pixels(), &vals[..]);
    let cmp = img.compare(&back).unwrap();
    assert_eq!((cmp.rms, cmp.max), (0.0, 0.0));
    // Explicit exposure scales the stored values.
    img.save(
        &path,
        &SaveOptions {
            exposure: Some(2.0),
            ..Default::default()
        },
    )
    .unwrap();
    let back = Image::load(&path).unwrap();
    assert_eq!(back.pixel(1, 0).unwrap()[0], 50.0);
}

#[test]
fn compare_reports_rms_and_max() {
    let a = Image::from_pixels(2, 1, vec![[0.0; 3], [1.0; 3]], ImageKind::Radiance).unwrap();
    let b = Image::from_pixels(2, 1, vec![[0.0; 3], [0.0, 1.0, 1.0]], ImageKind::Radiance).unwrap();
    let c = a.compare(&b).unwrap();
    assert_eq!(c.max, 1.0);
    assert!((c.rms - (1.0f64 / 6.0).sqrt()).abs() < 1e-12);
    let d = Image::new(3, 1);
    assert!(matches!(
        a.compare(&d),
        Err(ImageError::SizeMismatch { .. })
    ));
}

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn failed_writes_leave_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let img = Image::new(4, 4);
    // A folder that does not exist.
    let missing = dir.path().join("nope/out.png");
    let e = img.save(&missing, &SaveOptions::default()).unwrap_err();
    assert!(matches!(e, ImageError::Io { .. }), "{e}");
    assert!(!missing.exists());
    // The target is a non-empty directory: the final rename fails, and the
    // temporary file must be gone.
    let blocker = dir.path().join("taken.png");
    std::fs::create_dir(&blocker).unwrap();
    std::fs::write(blocker.join("keep"), b"x").unwrap();
    assert!(img.save(&blocker, &SaveOptions::default()).is_err());
    let mesh = DisplayMesh {
        positions: vec![DVec3::ZERO, DVec3::X, DVec3::Y],
        radiosity: vec![Spectrum::ONE; 3],
        triangles: vec![[0, 1, 2]],
    };
    let blocker2 = dir.path().join("taken.glb");
    std::fs::create_dir(&blocker2).unwrap();
    std::fs::write(blocker2.join("keep"), b"x").unwrap();
    assert!(save_mesh(&mesh, &blocker2, &MeshSaveOptions::default()).is_err());
    let mut names = leftovers(dir.path());
    names.sort();
    assert_eq!(names, vec!["taken.glb", "taken.png"]);
    // A wrong extension is refused, naming the valid ones.
    let e = img
        .save(dir.path().join("x.jpg"), &SaveOptions::default())
        .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("png") && msg.contains("exr"), "{msg}");
    // A good write replaces an existing file completely.
    let good = dir.path().join("ok.png");
    std::fs::write(&good, vec![0u8; 100_000]).unwrap();
    img.save(&good, &SaveOptions::default()).unwrap();
    assert!(Image::load(&good).is_ok());
}

fn is_red(p: [f32; 3]) -> bool {
    p[0] > 0.99 && p[1] < 0.01 && p[2] < 0.01
}

#[test]
fn d0_edges_are_red_and_hidden_edges_are_not_drawn() {
    let s = room_with_box();
    let t = Tracer::new(&s);
    let cam = camera(160, 120);
    let mut img = render(&t, &s, &cam, &opts(1), constant_radiosity, &Control::none()).unwrap();
    // D0 lines where the box stands on the floor, as the disc stage gives
    // them: segments in the floor's frame.
    // add_room stores −x, +x, floor, ...: the floor is polygon 2.
    let floor_id = 2;
    let floor = &s.polygons[floor_id];
    assert!(floor.normal().y > 0.99);
    let corners = [
        DVec3::new(1.5, 0.0, 3.0),
        DVec3::new(2.5, 0.0, 3.0),
        DVec3::new(2.5, 0.0, 2.0),
        DVec3::new(1.5, 0.0, 2.0),
    ];
    let mut set = DiscontinuitySet::empty(s.polygon_count());
    for i in 0..4 {
        set.per_polygon[floor_id].push(Segment {
            a: floor.frame.to_local(corners[i]),
            b: floor.frame.to_local(corners[(i + 1) % 4]),
            order: Order::D0,
            source: 6,
            occluder: 6,
        });
    }
    let mut segs = polygon_edge_segments(&s);
    segs.extend(segments_from_discontinuities(&s, &set));
    draw_overlay(&mut img, &t, &cam, &segs, &Control::none()).unwrap();
    let shown = img
        .to_display(&SaveOptions {
            exposure: Some(-2.0),
            tonemap: Tonemap::Reinhard,
        })
        .unwrap();
    let at = |p: DVec3| {
        let (px, _) = cam.project(p).unwrap().unwrap();
        shown.pixel(px.x as u32, px.y as u32).unwrap()
    };
    // Front bottom edge (z = 3, facing the camera): visible, red.
    assert!(
        is_red(at(DVec3::new(2.0, 0.0, 3.0))),
        "{:?}",
        at(DVec3::new(2.0, 0.0, 3.0))
    );
    // Back bottom edge (z = 2) is hidden by the box: not red.
    assert!(!is_red(at(DVec3::new(2.0, 0.0, 2.0))));
    // A grey mesh edge: the box's top front edge.
    let g = at(DVec3::new(2.0, 1.0, 3.0));
    assert!(
        (g[0] - 0.35).abs() < 1e-6 && g[0] == g[1] && g[1] == g[2],
        "{g:?}"
    );
    // Away from every edge the radiance shows through (box front face, id 11).
    let (px, _) = cam.project(DVec3::new(2.0, 0.5, 3.0)).unwrap().unwrap();
    assert!(img.overlay_pixel(px.x as u32, px.y as u32).unwrap()[3] == 0.0);
    assert!(shown.pixel(px.x as u32, px.y as u32).unwrap()[0] > 0.0);
}

#[test]
fn polygon_image_samples_in_the_polygon_frame() {
    let mut s = Scene::new();
    // A 2 × 1 floor facing up: x in [0, 2], z in [0, 1].
    s.add_quad(DVec3::ZERO, DVec3::Z, DVec3::X * 2.0, grey())
        .unwrap();
    assert!(s.polygons[0].normal().y > 0.99);
    let o = PlaneOptions {
        width: 64,
        height: 64,
        render: RenderOptions {
            samples_per_pixel: 1,
            ..Default::default()
        },
        margin: 0.0,
    };
    let linear = |_: PolygonId, x: DVec3| Spectrum::splat(x.x + 10.0 * x.z);
    let seg = Segment {
        a: s.polygons[0].frame.to_local(DVec3::new(1.0, 0.0, 0.0)),
        b: s.polygons[0].frame.to_local(DVec3::new(1.0, 0.0, 1.0)),
        order: Order::D0,
        source: 0,
        occluder: 0,
    };
    let (img, view) =
        polygon_image(&s, 0, &o, linear, &plane_segments(&[seg]), &Control::none()).unwrap();
    let f = s.polygons[0].frame;
    // Every pixel centre inside the polygon shows B/π at its world point.
    let mut inside = 0;
    for y in 0..64 {
        for x in 0..64 {
            let q = view.to_frame(DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
            let w = f.to_world(q);
            let v = f64::from(img.pixel(x, y).unwrap()[0]);
            if s.polygons[0].outline.contains(q, -1e-9) {
                inside += 1;
                let want = (w.x + 10.0 * w.z) / std::f64::consts::PI;
                assert!(
                    (v - want).abs() < 1e-5 * want.max(1.0),
                    "{x} {y}: {v} vs {want}"
                );
            } else if !s.polygons[0].outline.contains(q, 1e-9) {
                assert_eq!(v, 0.0);
            }
        }
    }
    // The 1 × 2 frame outline fills half the width and the full height.
    assert!((inside - 64 * 32_i32).abs() <= 64, "{inside}");
    // The D0 overlay crosses the middle in red.
    let p = view.to_pixel(f.to_local(DVec3::new(1.0, 0.0, 0.5)));
    let shown = img.to_display(&SaveOptions::default()).unwrap();
    assert!(is_red(shown.pixel(p.x as u32, p.y as u32).unwrap()));
    assert!(matches!(
        polygon_image(&s, 7, &o, linear, &[], &Control::none()),
        Err(RenderError::UnknownPolygon { id: 7, .. })
    ));
}

#[test]
fn difference_image_colours_and_legend() {
    let a = Image::from_pixels(60, 2, vec![[0.5; 3]; 120], ImageKind::Radiance).unwrap();
    let mut px = vec![[0.5f32; 3]; 120];
    px[0] = [0.0; 3]; // a > b: red
    px[1] = [1.0; 3]; // a < b: blue
    let b = Image::from_pixels(60, 2, px, ImageKind::Radiance).unwrap();
    let (d, stats) = difference_image(&a, &b, &DiffOptions::default()).unwrap();
    assert_eq!((d.width(), d.height()), (60, 2 + 34));
    assert_eq!(d.kind(), ImageKind::Display);
    assert!((stats.max - 0.5).abs() < 1e-6 && (stats.scale - 0.5).abs() < 1e-6);
    assert_eq!(d.pixel(0, 0).unwrap(), [1.0, 0.0, 0.0]);
    assert_eq!(d.pixel(1, 0).unwrap(), [0.0, 0.0, 1.0]);
    assert_eq!(d.pixel(2, 0).unwrap(), [1.0, 1.0, 1.0]);
    // The colour bar runs from blue on the left to red on the right.
    let l = d.pixel(0, 2 + 8).unwrap();
    let r = d.pixel(59, 2 + 8).unwrap();
    assert!(
        l[2] > 0.9 && l[0] < 0.1 && r[0] > 0.9 && r[2] < 0.1,
        "{l:?} {r:?}"
    );
    // Labels drew dark pixels under the bar.
    let dark = (18..34)
        .flat_map(|y| (0..60).map(move |x| (x, y)))
        .filter(|&(x, y)| d.pixel(x, 2 + y).unwrap()[0] < 0.3)
        .count();
    assert!(dark > 5, "{dark}");

    // A solution against a reference over one polygon.
    let mut s = Scene::new();
    s.add_quad(DVec3::ZERO, DVec3::Z, DVec3::X, grey()).unwrap();
    let o = PlaneOptions {
        width: 16,
        height: 16,
        ..Default::default()
    };
    let (_, st) = polygon_difference_image(
        &s,
        0,
        &o,
        |_, _| Spectrum::splat(std::f64::consts::PI),
        |_, _| Spectrum::ZERO,
        &DiffOptions::default(),
        &Control::none(),
    )
    .unwrap();
    assert!((st.max - 1.0).abs() < 1e-6, "{st:?}");
}

#[test]
fn glb_parses_with_counts_bounds_and_colours() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = DisplayMesh {
        positions: vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(2.0, 3.0, 0.0),
            DVec3::new(0.0, 3.0, -1.0),
        ],
        radiosity: vec![
            Spectrum::ZERO,
            Spectrum::splat(std::f64::consts::PI * 0.5),
            Spectrum::new(std::f64::consts::PI, 0.0, 0.0),
            Spectrum::splat(100.0),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    };
    let o = MeshSaveOptions {
        exposure: Some(0.0),
        ..Default::default()
    };
    let path = dir.path().join("m.glb");
    save_mesh(&mesh, &path, &o).unwrap();
    let (doc, buffers, _) = gltf::import(&path).unwrap();
    assert!(doc.extensions_used().any(|e| e == "KHR_materials_unlit"));
    let m = doc.meshes().next().unwrap();
    let prim = m.primitives().next().unwrap();
    let mat = &doc.as_json().materials[0];
    assert!(
        mat.extensions
            .as_ref()
            .and_then(|e| e.unlit.as_ref())
            .is_some()
    );
    let bb = prim.bounding_box();
    assert_eq!(bb.min, [0.0, 0.0, -1.0]);
    assert_eq!(bb.max, [2.0, 3.0, 0.0]);
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    assert_eq!(reader.read_positions().unwrap().count(), 4);
    let idx: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx, vec![0, 1, 2, 0, 2, 3]);
    let cols: Vec<[f32; 3]> = reader.read_colors(0).unwrap().into_rgb_f32().collect();
    assert_eq!(cols[0], [0.0; 3]);
    assert!((cols[1][0] - 0.5).abs() < 1e-6);
    assert!((cols[2][0] - 1.0).abs() < 1e-6 && cols[2][1] == 0.0);
    assert_eq!(cols[3], [1.0; 3]); // clipped by the linear curve

    // PLY, binary and ASCII: headers and sizes.
    let ply = dir.path().join("m.ply");
    save_mesh(&mesh, &ply, &o).unwrap();
    let bytes = std::fs::read(&ply).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.starts_with("ply\nformat binary_little_endian 1.0\n"));
    assert!(text.contains("element vertex 4\n") && text.contains("element face 2\n"));
    let header = text.find("end_header\n").unwrap() + "end_header\n".len();
    assert_eq!(bytes.len() - header, 4 * 15 + 2 * 13);
    save_mesh(
        &mesh,
        &ply,
        &MeshSaveOptions {
            ply_ascii: true,
            ..o
        },
    )
    .unwrap();
    let text = std::fs::read_to_string(&ply).unwrap();
    assert!(text.contains("\n2 0 0 255 255 255\n") || text.contains("\n0 3 -1 255 255 255\n"));
    assert!(text.ends_with("3 0 2 3\n"));

    // Invalid meshes and extensions are refused.
    let mut bad = mesh.clone();
    bad.triangles.push([0, 1, 9]);
    assert!(matches!(
        save_mesh(&bad, &path, &o),
        Err(MeshError::Invalid(_))
    ));
    let e = save_mesh(&mesh, dir.path().join("m.obj"), &o).unwrap_err();
    assert!(e.to_string().contains("glb"), "{e}");
}

#[test]
fn log_log_plot_png_has_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    let x: Vec<f64> = (1..=6).map(|i| 10f64.powi(i)).collect();
    let spec = PlotSpec {
        series: vec![
            ("regular".into(), x.iter().map(|v| 1.0 / v.sqrt()).collect()),
            ("discontinuity".into(), x.iter().map(|v| 0.3 / v).collect()),
        ],
        x,
        log_x: true,
        log_y: true,
        title: "RMS error against elements".into(),
        x_label: "elements".into(),
        y_label: "RMS error".into(),
        width: 640,
        height: 480,
    };
    let path = dir.path().join("fig3.png");
    plot(&spec, &path).unwrap();
    let img = Image::load(&path).unwrap();
    assert_eq!((img.width(), img.height()), (640, 480));
    // Not blank: text and lines drew dark pixels on the white background.
    let dark = img.pixels().iter().filter(|p| p[0] < 0.2).count();
    assert!(dark > 500, "{dark}");
    let mut bad = spec.clone();
    bad.series[0].1.pop();
    assert!(matches!(plot(&bad, &path), Err(PlotError::Length { .. })));
    assert!(matches!(
        plot(&spec, dir.path().join("fig.svg")),
        Err(PlotError::Extension { .. })
    ));
}

/// A small lit room solved and rendered from a script by the `penumbra`
/// binary with stderr piped; returns (exit code, stderr).
fn run_small_script(quiet: bool) -> (i32, String) {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("small.rhai");
    std::fs::write(
        &script,
        r#"import "shapes" as shapes;
let s = scene();
s.add_room(vec3(0, 0, 0), vec3(2, 2, 2), material(#{ reflectance: [0.5, 0.5, 0.5] }));
shapes::light_panel(s, [1.0, 1.999, 1.0], 0.5, [10.0, 10.0, 10.0]);
s.add_box([0.7, 0.0, 0.7], [1.3, 0.5, 1.3], material(#{ reflectance: [0.5, 0.5, 0.5] }));
let m = solve(s, #{ accuracy: "low", method: "D" });
let cam = camera(#{ eye: [1.0, 1.5, 1.9], target: [1.0, 0.3, 1.0], width: 24, height: 16 });
m.render(cam, #{ samples: 1 });
m.render(cam, #{ samples: 1 });
"#,
    )
    .unwrap();
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_penumbra"));
    c.current_dir(dir.path()).arg("--out").arg(dir.path());
    if quiet {
        c.arg("--quiet");
    }
    let o = c.arg("run").arg(&script).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn run_prints_one_stage_summary_line_unless_quiet() {
    let (code, err) = run_small_script(false);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("stages: ")).collect();
    assert_eq!(lines.len(), 1, "one summary line in:\n{err}");
    let line = lines[0];
    // Every stage the script ran, in order, once each (the two renders
    // are summed), each with a time in seconds.
    let stages = [
        "discontinuities",
        "initial linking",
        "global pass",
        "local pass",
        "render",
    ];
    let mut at = 0;
    for s in stages {
        let i = line[at..]
            .find(&format!("{s} "))
            .unwrap_or_else(|| panic!("{s} missing or out of order in {line:?}"));
        at += i + s.len();
        assert!(
            line[at..].trim_start().split(' ').nth(1) == Some("s"),
            "{line}"
        );
    }
    assert_eq!(line.matches(" · ").count(), stages.len() - 1, "{line}");
    // Piped stderr shows the stage milestones as lines.
    assert!(err.contains("[render] done (16)"), "{err}");

    let (code, err) = run_small_script(true);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("stages:"), "--quiet printed {err:?}");
    assert!(!err.contains("[render]"), "--quiet printed {err:?}");
}

#[test]
fn mesh_overlay_colours_on_a_known_mesh() {
    use penumbra::local::mesh::{EdgeClass as MeshClass, MeshConstraint, MeshOptions, build_mesh};
    // A 2 × 2 floor with a D0 line at x = 0.5 and a D1 line at x = 1.5
    // (world), meshed as the local pass meshes it.
    let mut s = Scene::new();
    s.add_quad(DVec3::ZERO, DVec3::Z * 2.0, DVec3::X * 2.0, grey())
        .unwrap();
    let poly = &s.polygons[0];
    let f = poly.frame;
    let line = |x: f64, class: MeshClass| MeshConstraint {
        a: f.to_local(DVec3::new(x, 0.0, 0.0)),
        b: f.to_local(DVec3::new(x, 0.0, 2.0)),
        class,
    };
    let cs = [line(0.5, MeshClass::D0), line(1.5, MeshClass::D1)];
    let mesh = build_mesh(&poly.outline, &cs, &[], &MeshOptions::default()).unwrap();
    // Every element edge as an overlay segment of its class (as
    // `m.polygon_image(id, #{ overlay: "mesh" })` draws them).
    let class = |c: MeshClass| match c {
        MeshClass::D0 => EdgeClass::D0,
        MeshClass::D1 => EdgeClass::D1,
        MeshClass::D2 => EdgeClass::D2,
        _ => EdgeClass::Mesh,
    };
    let mut segs = Vec::new();
    let mut plain = Vec::new();
    for t in 0..mesh.len() {
        let p = mesh.triangle_points(t);
        for i in 0..3 {
            let c = mesh.edge_class[t][i];
            segs.push(PlaneSegment {
                a: p[i],
                b: p[(i + 1) % 3],
                class: class(c),
            });
            if c == MeshClass::None {
                plain.push(0.5 * (p[i] + p[(i + 1) % 3]));
            }
        }
    }
    let o = PlaneOptions {
        width: 128,
        height: 128,
        render: RenderOptions {
            samples_per_pixel: 1,
            ..Default::default()
        },
        margin: 0.0,
    };
    // A blue surface, so grey, red and yellow lines stand out from it.
    let blue = |_: PolygonId, _: DVec3| Spectrum::new(0.05, 0.1, 1.0);
    let (img, view) = polygon_image(&s, 0, &o, blue, &segs, &Control::none()).unwrap();
    let shown = img.to_display(&SaveOptions::default()).unwrap();
    let at = |q: DVec2| {
        let p = view.to_pixel(q);
        shown.pixel(p.x as u32, p.y as u32).unwrap()
    };
    let world = |x: f64, z: f64| f.to_local(DVec3::new(x, 0.0, z));
    for z in [0.3, 1.0, 1.7] {
        let d0 = at(world(0.5, z));
        assert!(is_red(d0), "D0 at z = {z}: {d0:?}");
        let d1 = at(world(1.5, z));
        assert!(
            d1[0] > 0.99 && d1[1] > 0.99 && d1[2] < 0.01,
            "D1 at z = {z}: {d1:?}"
        );
    }
    // An ordinary interior edge well away from both lines and the outline:
    // thin grey.
    let px_per_unit = 128.0 / 2.0;
    let q = plain
        .iter()
        .copied()
        .find(|&q| {
            let w = f.to_world(q);
            let clear = 4.0 / px_per_unit;
            (w.x - 0.5).abs() > clear
                && (w.x - 1.5).abs() > clear
                && w.x > clear
                && w.x < 2.0 - clear
                && w.z > clear
                && w.z < 2.0 - clear
        })
        .expect("an interior mesh edge away from the lines");
    let g = at(q);
    assert!(
        (g[0] - 0.35).abs() < 1e-6 && g[0] == g[1] && g[1] == g[2],
        "mesh edge at {q:?}: {g:?}"
    );
    // Away from every edge the surface shows through, blue.
    let mut away = None;
    'search: for j in 1..16 {
        for i in 1..16 {
            let q = world(f64::from(i) / 8.0, f64::from(j) / 8.0);
            let p = view.to_pixel(q);
            if img.overlay_pixel(p.x as u32, p.y as u32).unwrap()[3] == 0.0 {
                away = Some(q);
                break 'search;
            }
        }
    }
    let b = at(away.expect("a pixel without overlay"));
    assert!(b[2] > b[1] && b[1] > b[0], "{b:?}");
}

/// Extreme values either plot or fail with `PlotError::Range`, in bounded
/// time: plotters' tick search never ended on an infinite padded range
/// (values near ±1e308, or up to 1e308 on a log axis), and the call has no
/// cancellation, so a hang there could not even be interrupted.
#[test]
fn plots_of_extreme_values_end_with_an_image_or_a_range_error() {
    let cases: Vec<(&str, Vec<f64>, bool)> = vec![
        ("±1e308", vec![-1e308, 1e308], false),
        ("1e308 on a log axis", vec![1e308, 1e308], true),
        ("1e-320 on a log axis", vec![1e-320, 1.0], true),
        ("1e299 flat", vec![1e299, 1e299], false),
        ("a span of one ulp", vec![1.0, 1.0 + f64::EPSILON], false),
        ("a span of 1e-9", vec![1.0, 1.0 + 1e-9], false),
        ("1e-300 to 1e300 on a log axis", vec![1e-300, 1e300], true),
        ("1e-150 to 1e150 on a log axis", vec![1e-150, 1e150], true),
        ("tiny values", vec![1e-300, 3e-300], false),
    ];
    let (tx, rx) = std::sync::mpsc::channel();
    for (name, y, log_y) in cases {
        let tx = tx.clone();
        std::thread::spawn(move || {
            let spec = PlotSpec {
                x: vec![1.0, 2.0],
                series: vec![("s".into(), y)],
                log_x: false,
                log_y,
                title: name.into(),
                x_label: String::new(),
                y_label: String::new(),
                width: 64,
                height: 64,
            };
            let _ = tx.send((name, plot_rgb(&spec).map(|b| b.len())));
        });
    }
    drop(tx);
    let mut errors = Vec::new();
    for _ in 0..9 {
        let (name, r) = rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("a plot of extreme values did not finish in 60 s");
        match r {
            Ok(n) => assert_eq!(n, 64 * 64 * 3, "{name}"),
            Err(PlotError::Range { .. }) => errors.push(name),
            Err(e) => panic!("{name}: {e}"),
        }
    }
    errors.sort();
    assert_eq!(
        errors,
        [
            "1e-300 to 1e300 on a log axis",
            "1e-320 on a log axis",
            "1e308 on a log axis",
            "±1e308"
        ]
    );
}

/// A difference image is taller than its inputs (the legend's rows), so a
/// script taking differences of differences grew an image without bound
/// past `--max-image-pixels`: each result is now held to the limit.
#[test]
fn differences_of_differences_stop_at_the_image_limit() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("grow.rhai");
    std::fs::write(
        &script,
        r#"let s = scene();
s.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], material(#{ reflectance: [0.5, 0.5, 0.5] }));
s.add_quad([0, 1, 0], [1, 0, 0], [0, 0, 1], material(#{ emission: [1, 1, 1] }));
let g = global_pass(s, #{ accuracy: "low" });
let d = g.render(camera(#{ eye: [0.5, 0.5, 2], target: [0.5, 0.5, 0], width: 40, height: 30 }));
let n = 0;
loop {
    d = difference(d, d).image;
    n += 1;
    print(n);
}
"#,
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .current_dir(dir.path())
        .args(["--quiet", "--max-image-pixels", "20000", "--out"])
        .arg(dir.path())
        .arg("run")
        .arg(&script)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("difference: 40×") && err.contains("more than the sandbox limit of 20000"),
        "{err}"
    );
}
