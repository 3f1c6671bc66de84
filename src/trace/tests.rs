//! The BVH against a brute-force reference over the same exact polygon test.

use proptest::prelude::*;

use super::*;
use crate::scene::{Material, Spectrum};

/// Brute-force versions of every query (the seed implementation), over the
/// same prepared polygons.
mod oracle {
    use super::*;

    pub fn closest_hit(
        tr: &Tracer,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        ignore: &[PolygonId],
    ) -> Option<(f64, usize)> {
        let span = ray_span(
            REL_EPS * tr.size / dir.length().max(f64::MIN_POSITIVE),
            t_max,
        );
        let mut best: Option<(f64, u32, usize)> = None;
        for k in 0..tr.set.prims.len() {
            let id = tr.set.prims[k].id;
            if id == DUMMY || ignore.contains(&(id as usize)) {
                continue;
            }
            if let Some(t) = tr.set.intersect(k, origin, dir, &span)
                && best.is_none_or(|b| (t, id) < (b.0, b.1))
            {
                best = Some((t, id, k));
            }
        }
        let (t, id, k) = best?;
        if t > span.lo && !tr.contacts[id as usize].is_empty() && dir.dot(tr.set.prims[k].n) < 0.0 {
            let near = prim::Span {
                lo: t - span.lo,
                hi: t + span.lo,
                contact: false,
                target: false,
            };
            let back = (0..tr.set.prims.len())
                .filter(|&j| {
                    let p = &tr.set.prims[j];
                    p.id != DUMMY && !ignore.contains(&(p.id as usize)) && dir.dot(p.n) > 0.0
                })
                .filter_map(|j| {
                    tr.set
                        .intersect(j, origin, dir, &near)
                        .map(|tb| (tr.set.prims[j].id, tb))
                })
                .min_by_key(|b| b.0);
            if let Some((bid, tb)) = back {
                return Some((tb, bid as usize));
            }
        }
        Some((t, id as usize))
    }

    /// Every polygon the open segment a → b meets.
    pub fn blockers(tr: &Tracer, a: DVec3, b: DVec3, ignore: &[PolygonId]) -> Vec<usize> {
        let d = b - a;
        let span = segment_span(REL_EPS * tr.size / d.length().max(f64::MIN_POSITIVE));
        let mut out: Vec<usize> = (0..tr.set.prims.len())
            .filter(|&k| {
                let id = tr.set.prims[k].id;
                id != DUMMY
                    && !ignore.contains(&(id as usize))
                    && tr.set.intersect(k, a, d, &span).is_some()
            })
            .map(|k| tr.set.prims[k].id as usize)
            .collect();
        out.sort_unstable();
        out
    }

    /// Per polygon, the polygons in its plane, facing the other way, whose
    /// intersection has an area (by clipping, not by the separating-axis
    /// test the tracer uses).
    pub fn contacts(scene: &Scene, eps: f64) -> Vec<Vec<usize>> {
        let n = scene.polygons.len();
        let mut out = vec![Vec::new(); n];
        for (i, row) in out.iter_mut().enumerate() {
            let p = &scene.polygons[i];
            for j in 0..n {
                let q = &scene.polygons[j];
                if i == j
                    || p.frame.n.dot(q.frame.n) >= -1.0 + 1e-9
                    || q.vertices.iter().any(|&x| p.frame.height(x).abs() > eps)
                {
                    continue;
                }
                let mut pts: Vec<_> = q.vertices.iter().map(|&x| p.frame.to_local(x)).collect();
                pts.reverse();
                let area = p
                    .outline
                    .intersection(&ConvexPolygon2::new(pts), eps)
                    .map_or(0.0, |x| x.area());
                if area > 1e-9 * p.area.min(q.area) {
                    row.push(j);
                }
            }
        }
        out
    }

    pub fn query_aabb(tr: &Tracer, bounds: &Aabb) -> Vec<usize> {
        let eps = REL_EPS * tr.size;
        (0..tr.len())
            .filter(|&i| tr.bounds[i].overlaps(bounds, eps))
            .collect()
    }
}

fn grey() -> Material {
    Material::diffuse(Spectrum::splat(0.5))
}

fn v(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

/// A scene of random triangles and parallelograms inside a closed room.
fn random_scene(seed: u64, count: usize, room: bool) -> Scene {
    let mut rng = Lcg(seed);
    let mut s = Scene::new();
    if room {
        s.add_room(v(-1.0, -1.0, -1.0), v(11.0, 11.0, 11.0), grey())
            .unwrap();
    }
    for _ in 0..count {
        let o = v(rng.f(0.0, 10.0), rng.f(0.0, 10.0), rng.f(0.0, 10.0));
        let a = v(rng.f(-2.0, 2.0), rng.f(-2.0, 2.0), rng.f(-2.0, 2.0));
        let b = v(rng.f(-2.0, 2.0), rng.f(-2.0, 2.0), rng.f(-2.0, 2.0));
        if a.cross(b).length() < 1e-3 {
            continue;
        }
        if rng.f(0.0, 1.0) < 0.5 {
            let _ = s.add_polygon(&[o, o + a, o + b], grey());
        } else {
            let _ = s.add_quad(o, a, b, grey());
        }
    }
    s
}

/// A small deterministic generator (tests need no rand crate).
struct Lcg(u64);

impl Lcg {
    fn f(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A random point of a convex polygon (barycentric over a fan).
fn point_in(p: &[DVec3], rng: &mut Lcg) -> DVec3 {
    let mut w: Vec<f64> = p.iter().map(|_| rng.f(0.0, 1.0).powi(3)).collect();
    let s: f64 = w.iter().sum::<f64>().max(1e-300);
    w.iter_mut().for_each(|x| *x /= s);
    p.iter().zip(&w).map(|(q, w)| *q * *w).sum()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn bvh_equals_brute_force(seed in any::<u64>(), count in 0usize..120, room in any::<bool>()) {
        let scene = random_scene(seed, count, room);
        let tr = Tracer::new(&scene);
        let mut rng = Lcg(seed ^ 0x9e37);
        for _ in 0..60 {
            let o = v(rng.f(-2.0, 12.0), rng.f(-2.0, 12.0), rng.f(-2.0, 12.0));
            let e = v(rng.f(-2.0, 12.0), rng.f(-2.0, 12.0), rng.f(-2.0, 12.0));
            let ignore: Vec<usize> = if !tr.is_empty() && rng.f(0.0, 1.0) < 0.3 {
                vec![(rng.f(0.0, tr.len() as f64) as usize).min(tr.len() - 1)]
            } else {
                vec![]
            };
            let d = e - o;
            let t_max = if rng.f(0.0, 1.0) < 0.5 { f64::INFINITY } else { 1.0 };
            let got = tr.closest_hit(o, d, t_max, &ignore).map(|h| (h.t, h.polygon));
            prop_assert_eq!(got, oracle::closest_hit(&tr, o, d, t_max, &ignore));
            let blocked = !oracle::blockers(&tr, o, e, &ignore).is_empty();
            prop_assert_eq!(tr.occluded(o, e, &ignore), blocked);
            let q = Aabb::of_points([o, o + (e - o) * 0.2]);
            prop_assert_eq!(tr.query_aabb(&q), oracle::query_aabb(&tr, &q));
            // Restricted to the boxes meeting a plane through o.
            let n = d.normalize_or(DVec3::Y);
            let near = |min, max| box_meets_plane(min, max, n, o, 0.1);
            let want: Vec<usize> = oracle::query_aabb(&tr, &q)
                .into_iter()
                .filter(|&i| near(tr.bounds[i].min, tr.bounds[i].max))
                .collect();
            prop_assert_eq!(tr.query_where(&q, near), want);
        }
    }

    #[test]
    fn shaft_is_conservative(seed in any::<u64>(), count in 1usize..120, room in any::<bool>()) {
        let scene = random_scene(seed, count, room);
        let tr = Tracer::new(&scene);
        let mut rng = Lcg(seed ^ 0x51);
        let n = scene.polygons.len();
        for _ in 0..8 {
            let i = (rng.f(0.0, n as f64) as usize).min(n - 1);
            let j = (rng.f(0.0, n as f64) as usize).min(n - 1);
            if i == j {
                continue;
            }
            let (a, b) = (&scene.polygons[i].vertices, &scene.polygons[j].vertices);
            let ignore = [i, j];
            let cand = tr.shaft_candidates(a, b, &ignore);
            // Never more than the plain bounding-box shaft.
            let bx = Aabb::of_points(a.iter().chain(b.iter()).copied());
            let boxed = oracle::query_aabb(&tr, &bx);
            prop_assert!(cand.iter().all(|c| boxed.contains(c) && !ignore.contains(c)));
            for _ in 0..40 {
                let p = point_in(a, &mut rng);
                let q = point_in(b, &mut rng);
                for hit in oracle::blockers(&tr, p, q, &ignore) {
                    prop_assert!(cand.contains(&hit), "missed occluder {} between {} and {}", hit, i, j);
                }
            }
            // `shaft_any` answers "some candidate satisfies pred" whatever
            // the traversal order: one chosen candidate, then none.
            if let Some(&chosen) = cand.get(rng.f(0.0, cand.len() as f64) as usize) {
                prop_assert!(tr.shaft_any(a, b, &ignore, |c| c == chosen), "shaft_any missed {}", chosen);
            }
            prop_assert!(!tr.shaft_any(a, b, &ignore, |_| false));
            prop_assert_eq!(tr.shaft_any(a, b, &ignore, |_| true), !cand.is_empty());
        }
    }
}

#[test]
fn empty_scene_answers_nothing() {
    let tr = Tracer::new(&Scene::new());
    assert!(tr.is_empty());
    assert_eq!(
        tr.closest_hit(DVec3::ZERO, DVec3::X, f64::INFINITY, &[]),
        None
    );
    assert!(!tr.occluded(DVec3::ZERO, DVec3::X, &[]));
    assert!(
        tr.shaft_candidates(&[DVec3::ZERO], &[DVec3::X], &[])
            .is_empty()
    );
    assert!(
        tr.query_aabb(&Aabb::of_points([DVec3::ZERO, DVec3::ONE]))
            .is_empty()
    );
    assert_eq!(tr.stats().nodes, 0);
}

#[test]
fn prim_test_matches_frame_and_outline() {
    // The prepared edge planes agree with the polygon's own 2D outline test
    // away from the boundary.
    let scene = random_scene(7, 60, true);
    let tr = Tracer::new(&scene);
    let mut rng = Lcg(99);
    for k in 0..tr.set.prims.len() {
        let id = tr.set.prims[k].id;
        if id == DUMMY {
            continue;
        }
        let p = &scene.polygons[id as usize];
        for _ in 0..20 {
            let o = v(rng.f(-1.0, 11.0), rng.f(-1.0, 11.0), rng.f(-1.0, 11.0));
            let d = v(rng.f(-1.0, 1.0), rng.f(-1.0, 1.0), rng.f(-1.0, 1.0));
            let denom = d.dot(p.frame.n);
            let t = -p.frame.height(o) / denom;
            let x = p.frame.to_local(o + d * t);
            let inside = p.outline.contains(x, 1e-9);
            let outside = !p.outline.contains(x, -1e-9);
            let all = prim::Span {
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
                contact: false,
                target: false,
            };
            let got = tr.set.intersect(k, o, d, &all);
            if inside {
                assert_eq!(got, Some(t));
            } else if outside {
                assert_eq!(got, None);
            }
        }
    }
}

#[test]
fn negative_zero_directions_hit() {
    // Regression: −0.0 direction components made obvhs miss every box.
    let mut s = Scene::new();
    s.add_room(v(0.0, 0.0, 0.0), v(4.0, 3.0, 5.0), grey())
        .unwrap();
    let tr = Tracer::new(&s);
    for d in [
        -DVec3::X,
        -DVec3::Y,
        -DVec3::Z,
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
    ] {
        let h = tr.closest_hit(v(1.0, 1.0, 1.0), d, f64::INFINITY, &[]);
        assert_eq!(
            h.map(|h| h.polygon),
            oracle::closest_hit(&tr, v(1.0, 1.0, 1.0), d, f64::INFINITY, &[]).map(|h| h.1)
        );
        assert!(h.is_some());
    }
}

/// Adds a disc of `n` fan triangles about the origin in the plane y = 0,
/// facing up, and when `both` the same triangles facing down; returns the
/// first id.
fn fan(s: &mut Scene, n: usize, both: bool) -> usize {
    let first = s.polygon_count();
    let rim = |k: usize| {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        v(a.cos(), 0.0, -a.sin())
    };
    for k in 0..n {
        let (p, q) = (rim(k), rim(k + 1));
        s.add_polygon(&[v(0.0, 0.0, 0.0), p, q], grey()).unwrap();
        if both {
            s.add_polygon(&[v(0.0, 0.0, 0.0), q, p], grey()).unwrap();
        }
    }
    first
}

#[test]
fn contacts_are_the_face_to_face_pairs_that_overlap() {
    // A two-sided fan (each triangle's box holds the centre, so every
    // pair's boxes overlap), a box standing on a floor, a quad half over
    // the floor's edge and one beside it touching only along an edge.
    let mut s = Scene::new();
    let fan0 = fan(&mut s, 64, true);
    let floor = s
        .add_quad(v(2.0, 0.0, 2.0), v(0.0, 0.0, 4.0), v(4.0, 0.0, 0.0), grey())
        .unwrap();
    let sides = s
        .add_box(v(3.0, 0.0, 3.0), v(4.0, 1.0, 4.0), grey())
        .unwrap();
    let half = s
        .add_quad(v(5.5, 0.0, 5.5), v(1.0, 0.0, 0.0), v(0.0, 0.0, 1.0), grey())
        .unwrap();
    let beside = s
        .add_quad(v(6.0, 0.0, 2.0), v(1.0, 0.0, 0.0), v(0.0, 0.0, 1.0), grey())
        .unwrap();
    let tr = Tracer::new(&s);
    let eps = REL_EPS * tr.size;
    let want = oracle::contacts(&s, eps);
    for (i, w) in want.iter().enumerate() {
        assert_eq!(tr.contacts(i), w.as_slice(), "polygon {i}");
    }
    // Each fan triangle lies on its twin only, not on its neighbours.
    for k in 0..64 {
        assert_eq!(tr.contacts(fan0 + 2 * k), &[fan0 + 2 * k + 1]);
    }
    let bottom = sides
        .iter()
        .copied()
        .find(|&b| s.polygons[b].frame.n.y < -0.5)
        .unwrap();
    assert_eq!(tr.contacts(floor), &[bottom, half]);
    assert!(tr.contacts(beside).is_empty());
}

#[test]
fn contact_search_stops_when_cancelled() {
    let mut s = Scene::new();
    fan(&mut s, 16, true);
    let control = Control::none();
    control.cancel();
    assert!(Tracer::build(&s, &control).is_err());
    assert_eq!(
        Tracer::build(&s, &Control::none()).unwrap().contacts(0),
        &[1]
    );
}

#[test]
fn polygons_face_to_face_in_contact_block_each_other() {
    // A floor (id 0, facing up), a box's bottom lying on it (id 1, facing
    // down), a lamp beneath the floor facing up (id 2) and a same-facing
    // cover left coincident with the floor (id 3).
    let mut s = Scene::new();
    let floor = s
        .add_quad(
            v(-5.0, 0.0, -5.0),
            v(0.0, 0.0, 10.0),
            v(10.0, 0.0, 0.0),
            grey(),
        )
        .unwrap();
    let bottom = s
        .add_quad(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 0.0, 1.0), grey())
        .unwrap();
    let lamp = s
        .add_quad(
            v(0.0, -1.0, 0.0),
            v(0.0, 0.0, 1.0),
            v(1.0, 0.0, 0.0),
            grey(),
        )
        .unwrap();
    let cover = s
        .add_quad(v(2.0, 0.0, 2.0), v(0.0, 0.0, 1.0), v(1.0, 0.0, 0.0), grey())
        .unwrap();
    let tr = Tracer::new(&s);
    let on_bottom = v(0.5, 0.0, 0.5);
    let on_lamp = v(0.4, -1.0, 0.6);
    // The bottom's rays go through the floor it lies on, both ways.
    assert!(tr.occluded(on_bottom, on_lamp, &[bottom, lamp]));
    assert!(tr.occluded(on_lamp, on_bottom, &[bottom, lamp]));
    // The floor under the bottom sees nothing above through it...
    let above = v(0.5, 2.0, 0.5);
    assert!(tr.occluded(on_bottom, above, &[floor]));
    assert!(tr.occluded(above, on_bottom, &[floor]));
    // ... but the floor elsewhere does, and the bottom's back is no
    // obstacle to what lies above it.
    assert!(!tr.occluded(v(3.0, 0.0, -3.0), above, &[floor]));
    assert!(!tr.occluded(v(0.5, 1e-3, 0.5), above, &[]));
    // A same-facing coplanar cover does not hide the floor's front side.
    let on_cover = v(2.5, 0.0, 2.5);
    assert!(!tr.occluded(on_cover, v(2.5, 2.0, 2.5), &[floor]));
    assert!(!tr.occluded(on_cover, v(2.5, 2.0, 2.5), &[cover]));
    // From inside the box a ray down meets the bottom's back, not the
    // floor's front beyond it (the floor has the lower id); from below,
    // the floor's back.
    let down = tr.closest_hit(v(0.5, 0.5, 0.5), -DVec3::Y, f64::INFINITY, &[]);
    assert_eq!(down.map(|h| h.polygon), Some(bottom));
    assert_eq!(
        oracle::closest_hit(&tr, v(0.5, 0.5, 0.5), -DVec3::Y, f64::INFINITY, &[]).map(|h| h.1),
        Some(bottom)
    );
    let up = tr.closest_hit(v(0.5, -0.5, 0.5), DVec3::Y, f64::INFINITY, &[]);
    assert_eq!(up.map(|h| h.polygon), Some(floor));
    assert_eq!(up.map(|h| h.contact), Some(false));
    // A ray leaving the floor beneath the bottom stops there at once, a
    // contact, and the oracle agrees; the same ray from the floor beside
    // the bottom goes on.
    let leaving = tr.closest_hit(on_bottom, v(0.1, 1.0, 0.2), f64::INFINITY, &[floor]);
    assert_eq!(
        leaving.map(|h| (h.polygon, h.contact)),
        Some((bottom, true))
    );
    assert!(leaving.is_some_and(|h| h.t.abs() < 1e-6));
    assert_eq!(
        oracle::closest_hit(&tr, on_bottom, v(0.1, 1.0, 0.2), f64::INFINITY, &[floor]).map(|h| h.1),
        Some(bottom)
    );
    let beside = tr.closest_hit(v(3.0, 0.0, -3.0), v(0.1, 1.0, 0.2), f64::INFINITY, &[floor]);
    assert_eq!(beside, None);
    // Without the floor the bottom sees the lamp.
    let mut open = Scene::new();
    open.add_quad(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 0.0, 1.0), grey())
        .unwrap();
    open.add_quad(
        v(0.0, -1.0, 0.0),
        v(0.0, 0.0, 1.0),
        v(1.0, 0.0, 0.0),
        grey(),
    )
    .unwrap();
    let tr = Tracer::new(&open);
    assert!(!tr.occluded(on_bottom, on_lamp, &[0, 1]));
}
