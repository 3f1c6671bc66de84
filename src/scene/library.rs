//! Scenes of the paper, built in Rust for tests, benchmarks and examples:
//! the pyramid on a floor (Figures 3–4), the exhibit room (Figure 8) and a
//! furnished gallery of about 1,700 polygons standing in for the paper's
//! 1,688-polygon room (§7).

use super::{Material, Scene, SceneError, Spectrum};
use crate::geom::DVec3;

fn grey(r: f64) -> Material {
    Material::diffuse(Spectrum::splat(r))
}

/// A horizontal convex polygon facing down (a ceiling light), from its
/// corners listed counter-clockwise seen from above.
fn facing_down(points_ccw_from_above: &[DVec3]) -> Vec<DVec3> {
    points_ccw_from_above.iter().rev().copied().collect()
}

/// A 10 × 10 floor (y = 0, facing up), a square pyramid standing on it and
/// two small triangular sources facing down above it (paper Figures 3–4).
pub fn pyramid_floor() -> Result<Scene, SceneError> {
    let mut s = Scene::new();
    s.add_quad(
        DVec3::new(-5.0, 0.0, -5.0),
        DVec3::new(0.0, 0.0, 10.0),
        DVec3::new(10.0, 0.0, 0.0),
        grey(0.6),
    )?;
    let base = [
        DVec3::new(-1.0, 0.0, -1.0),
        DVec3::new(-1.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, -1.0),
    ];
    // Apex 2.5 m: at 1.5 m the line from either source over the apex lands
    // inside the base, so the floor had no visible shadow.
    s.add_pyramid(&base, DVec3::new(0.0, 2.5, 0.0), grey(0.5))?;
    let light = Material::emitter(Spectrum::splat(100.0));
    for (cx, cz) in [(-1.5, -0.5), (1.2, 0.8)] {
        let y = 4.0;
        let tri = [
            DVec3::new(cx - 0.3, y, cz - 0.25),
            DVec3::new(cx, y, cz + 0.35),
            DVec3::new(cx + 0.3, y, cz - 0.25),
        ];
        // Listed counter-clockwise seen from above; reversed to face down.
        s.add_polygon(&facing_down(&tri), light)?;
    }
    Ok(s)
}

/// A 6 × 3 × 6 room, a sculpture of boxes, prisms and a pyramid on a
/// pedestal, and two small square sources facing down near the ceiling
/// (47 polygons; paper Figure 8).
pub fn exhibit_room() -> Result<Scene, SceneError> {
    let mut s = Scene::new();
    s.add_room(DVec3::ZERO, DVec3::new(6.0, 3.0, 6.0), grey(0.7))?;
    let stone = grey(0.55);
    // Pedestal.
    s.add_box(DVec3::new(2.4, 0.0, 2.4), DVec3::new(3.6, 0.6, 3.6), stone)?;
    // Sculpture: stacked, offset boxes.
    s.add_box(
        DVec3::new(2.6, 0.6, 2.6),
        DVec3::new(3.2, 1.0, 3.3),
        grey(0.4),
    )?;
    s.add_box(
        DVec3::new(2.9, 1.0, 2.8),
        DVec3::new(3.4, 1.5, 3.2),
        grey(0.45),
    )?;
    s.add_box(
        DVec3::new(2.7, 1.5, 2.9),
        DVec3::new(3.0, 2.0, 3.1),
        grey(0.5),
    )?;
    // A triangular prism leaning out and a tall thin prism.
    s.add_prism(
        &[
            DVec3::new(3.25, 0.6, 3.35),
            DVec3::new(3.5, 0.6, 3.55),
            DVec3::new(3.55, 0.6, 3.3),
        ],
        DVec3::new(0.05, 0.7, 0.0),
        grey(0.35),
    )?;
    s.add_prism(
        &[
            DVec3::new(2.45, 0.6, 2.45),
            DVec3::new(2.45, 0.6, 2.6),
            DVec3::new(2.6, 0.6, 2.45),
        ],
        DVec3::new(0.0, 1.1, 0.0),
        grey(0.6),
    )?;
    // A pyramid on top.
    s.add_pyramid(
        &[
            DVec3::new(2.9, 1.5, 2.8),
            DVec3::new(2.9, 1.5, 3.2),
            DVec3::new(3.4, 1.5, 3.2),
            DVec3::new(3.4, 1.5, 2.8),
        ],
        DVec3::new(3.2, 1.9, 3.0),
        grey(0.5),
    )?;
    let light = Material::emitter(Spectrum::splat(60.0));
    for (x, z) in [(1.5, 1.8), (4.2, 4.0)] {
        let y = 2.9;
        let h = 0.2;
        s.add_polygon(
            &facing_down(&[
                DVec3::new(x - h, y, z + h),
                DVec3::new(x + h, y, z + h),
                DVec3::new(x + h, y, z - h),
                DVec3::new(x - h, y, z - h),
            ]),
            light,
        )?;
    }
    Ok(s)
}

/// Parameters of [`gallery_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GalleryOptions {
    /// Seed of the furniture jitter (same seed, same scene).
    pub seed: u64,
    /// Table-and-four-chairs groups (174 polygons each).
    pub groups: usize,
    /// Shelves along the walls (42 polygons each).
    pub shelves: usize,
}

impl Default for GalleryOptions {
    fn default() -> Self {
        GalleryOptions {
            seed: 1993,
            groups: 8,
            shelves: 7,
        }
    }
}

/// The default gallery: 1,733 polygons (see [`gallery_with`]).
pub fn gallery() -> Result<Scene, SceneError> {
    gallery_with(&GalleryOptions::default())
}

/// Deterministic generator of small jitters (SplitMix64).
struct Jitter(u64);

impl Jitter {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [−a, a].
    fn sym(&mut self, a: f64) -> f64 {
        a * (2.0 * self.next() - 1.0)
    }
}

/// A box rotated by `angle` about the vertical through its centre
/// (footprint centre `(cx, cz)`, half sizes `hx`, `hz`, from `y0` to `y1`).
fn rotated_box(
    s: &mut Scene,
    (cx, cz): (f64, f64),
    (hx, hz): (f64, f64),
    (y0, y1): (f64, f64),
    angle: f64,
    m: Material,
) -> Result<(), SceneError> {
    let (sn, cs) = angle.sin_cos();
    let corner = |x: f64, z: f64| DVec3::new(cx + cs * x + sn * z, y0, cz - sn * x + cs * z);
    // Counter-clockwise seen from +y: −x−z, −x+z, +x+z, +x−z.
    let base = [
        corner(-hx, -hz),
        corner(-hx, hz),
        corner(hx, hz),
        corner(hx, -hz),
    ];
    s.add_prism(&base, DVec3::new(0.0, y1 - y0, 0.0), m)?;
    Ok(())
}

/// A room 14 × 4 × 12 with a window in its z = 0 wall (the wall is a grid of
/// 1 m tiles around a 4 × 2 m opening), a small bright "sun" far outside
/// shining in through it, an octagonal ceiling light, `groups` tables with
/// four chairs each (legs, seats, backs: all boxes standing on the floor,
/// jittered by the seed) and `shelves` bookshelves along the walls.
pub fn gallery_with(o: &GalleryOptions) -> Result<Scene, SceneError> {
    let (w, h, d) = (14.0, 4.0, 12.0);
    let mut s = Scene::new();
    let wall = grey(0.7);
    // Floor, ceiling and three plain walls (inward).
    s.add_quad(
        DVec3::ZERO,
        DVec3::new(0.0, 0.0, d),
        DVec3::new(w, 0.0, 0.0),
        grey(0.5),
    )?;
    s.add_quad(
        DVec3::new(0.0, h, 0.0),
        DVec3::new(w, 0.0, 0.0),
        DVec3::new(0.0, 0.0, d),
        grey(0.8),
    )?;
    s.add_quad(
        DVec3::ZERO,
        DVec3::new(0.0, h, 0.0),
        DVec3::new(0.0, 0.0, d),
        wall,
    )?;
    s.add_quad(
        DVec3::new(w, 0.0, 0.0),
        DVec3::new(0.0, 0.0, d),
        DVec3::new(0.0, h, 0.0),
        wall,
    )?;
    s.add_quad(
        DVec3::new(0.0, 0.0, d),
        DVec3::new(0.0, h, 0.0),
        DVec3::new(w, 0.0, 0.0),
        wall,
    )?;
    // Window wall z = 0, facing +z, tiles of 1 m; the opening spans
    // x ∈ [5, 9], y ∈ [1, 3].
    for i in 0..(w as usize) {
        for j in 0..(h as usize) {
            let (x, y) = (i as f64, j as f64);
            if (5.0..9.0).contains(&x) && (1.0..3.0).contains(&y) {
                continue;
            }
            s.add_quad(
                DVec3::new(x, y, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
                wall,
            )?;
        }
    }
    // Sun: a 1 m square 40 m away, facing the window.
    let to_room = DVec3::new(0.15, -0.55, 1.0).normalize();
    let centre = DVec3::new(7.0, 2.0, 0.0) - to_room * 40.0;
    let a = to_room.cross(DVec3::Y).normalize();
    let b = to_room.cross(a);
    let (a, b) = (a * 0.5, b * 0.5);
    // Counter-clockwise about `to_room`: a × b = to_room · |a||b|.
    let sun = if a.cross(b).dot(to_room) > 0.0 {
        [
            centre - a - b,
            centre + a - b,
            centre + a + b,
            centre - a + b,
        ]
    } else {
        [
            centre - a - b,
            centre - a + b,
            centre + a + b,
            centre + a - b,
        ]
    };
    s.add_polygon(&sun, Material::emitter(Spectrum::splat(3000.0)))?;
    // Octagonal ceiling light.
    let (lx, lz, ly, r) = (7.0, 7.0, h - 0.05, 0.4);
    let oct: Vec<DVec3> = (0..8)
        .map(|k| {
            let t = std::f64::consts::TAU * (k as f64 + 0.5) / 8.0;
            DVec3::new(lx + r * t.cos(), ly, lz - r * t.sin())
        })
        .collect();
    s.add_polygon(&facing_down(&oct), Material::emitter(Spectrum::splat(80.0)))?;

    let mut j = Jitter(o.seed);
    let wood = grey(0.45);
    // Tables with four chairs, on a grid.
    let cols = 4usize;
    for g in 0..o.groups {
        let (gx, gz) = ((g % cols) as f64, (g / cols) as f64);
        let cx = 2.0 + gx * 3.3 + j.sym(0.2);
        let cz = 3.0 + gz * 3.5 + j.sym(0.2);
        let (tx, tz, th) = (0.6, 0.45, 0.75);
        s.add_box(
            DVec3::new(cx - tx, th - 0.05, cz - tz),
            DVec3::new(cx + tx, th, cz + tz),
            wood,
        )?;
        for (sx, sz) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (1.0, -1.0)] {
            let (lx, lz) = (cx + sx * (tx - 0.08), cz + sz * (tz - 0.08));
            s.add_box(
                DVec3::new(lx - 0.03, 0.0, lz - 0.03),
                DVec3::new(lx + 0.03, th - 0.05, lz + 0.03),
                wood,
            )?;
        }
        for (k, (ox, oz, facing)) in [
            (-0.9, 0.0, 0.0),
            (0.9, 0.0, 1.0),
            (0.0, -0.75, 0.5),
            (0.0, 0.75, 1.5),
        ]
        .into_iter()
        .enumerate()
        {
            let ang = facing * std::f64::consts::PI + j.sym(0.3);
            let (px, pz) = (cx + ox + j.sym(0.05), cz + oz + j.sym(0.05));
            chair(&mut s, (px, pz), ang, wood, k)?;
        }
    }
    // Shelves along the far (z = d) and side walls.
    for k in 0..o.shelves {
        let (cx, cz, ang) = if k < 4 {
            (1.8 + k as f64 * 3.2, d - 0.25, 0.0)
        } else {
            (
                0.25,
                2.5 + (k - 4) as f64 * 3.0,
                std::f64::consts::FRAC_PI_2,
            )
        };
        shelf(&mut s, (cx, cz), ang, grey(0.5))?;
    }
    Ok(s)
}

/// A chair: four legs, a seat and a back, rotated by `ang` about its centre.
fn chair(
    s: &mut Scene,
    (cx, cz): (f64, f64),
    ang: f64,
    m: Material,
    _k: usize,
) -> Result<(), SceneError> {
    let (sn, cs) = ang.sin_cos();
    let at = |x: f64, z: f64| (cx + cs * x + sn * z, cz - sn * x + cs * z);
    let (hs, seat) = (0.2, 0.45);
    for (sx, sz) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (1.0, -1.0)] {
        rotated_box(
            s,
            at(sx * (hs - 0.03), sz * (hs - 0.03)),
            (0.02, 0.02),
            (0.0, seat - 0.04),
            ang,
            m,
        )?;
    }
    rotated_box(s, at(0.0, 0.0), (hs, hs), (seat - 0.04, seat), ang, m)?;
    rotated_box(
        s,
        at(-hs + 0.02, 0.0),
        (0.02, hs),
        (seat, seat + 0.45),
        ang,
        m,
    )?;
    Ok(())
}

/// A bookshelf: two sides and five boards, rotated by `ang`.
fn shelf(s: &mut Scene, (cx, cz): (f64, f64), ang: f64, m: Material) -> Result<(), SceneError> {
    let (sn, cs) = ang.sin_cos();
    let at = |x: f64, z: f64| (cx + cs * x + sn * z, cz - sn * x + cs * z);
    let (hw, hd, top) = (0.6, 0.18, 1.9);
    for sx in [-1.0, 1.0] {
        rotated_box(s, at(sx * (hw - 0.02), 0.0), (0.02, hd), (0.0, top), ang, m)?;
    }
    for b in 0..5 {
        let y = 0.1 + b as f64 * 0.42;
        rotated_box(s, at(0.0, 0.0), (hw - 0.04, hd), (y, y + 0.03), ang, m)?;
    }
    Ok(())
}
