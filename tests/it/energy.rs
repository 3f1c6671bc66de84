//! Energy balance of global solutions on open scenes (issue 4 item 8):
//! power emitted = power absorbed + power escaped, with the escaped power
//! computed from the geometry alone, independently of the solver's links.
//!
//! The bookkeeping, per leaf of every polygon (area A, radiosity B,
//! emission E, reflectance ρ > 0 in every channel):
//! - emitted  = Σ E A;
//! - absorbed = Σ (1 − ρ)/ρ · (B − E) A, since the irradiance of the leaf is
//!   H = (B − E)/ρ and a fraction 1 − ρ of it is absorbed;
//! - leaving  = Σ B A goes from the front of each leaf into its hemisphere,
//!   where it reaches the front of another polygon (part of some H), the
//!   back of one (polygons are one-sided: their backs absorb everything and
//!   the solver never gathers there), or nothing at all (escaped).
//!
//! Summing B = E + ρH over the scene gives emitted = absorbed + back +
//! escaped exactly; the solver meets it only as well as its form factors
//! and visibility are consistent, which is what the tests measure.
//!
//! Two independent estimates of where the light goes:
//! - [`escaped_to_opening`]: the exact point-to-polygon form factor to a
//!   virtual polygon closing a convex open box, integrated over each leaf
//!   (inside a convex box nothing occludes the opening);
//! - [`trace_balance`]: stratified cosine-distributed rays from every
//!   leaf, classified as escaped, landing on a back face, or on a front
//!   face (any scene).

use penumbra::control::Control;
use penumbra::formfactor::{SplitMix64, point_polygon, polygon_mean, sample_convex, seed_from};
use penumbra::geom::DVec3;
use penumbra::global::{Accuracy, GlobalOptions, GlobalSolution, global_pass};
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Per-channel power figures (W) of one solution.
#[derive(Clone, Debug, Default)]
pub struct Balance {
    /// Σ E A.
    pub emitted: Spectrum,
    /// Σ (1 − ρ)/ρ (B − E) A over front faces.
    pub absorbed: Spectrum,
    /// Σ B A: everything leaving the front faces.
    pub leaving: Spectrum,
    /// Σ H A = Σ (B − E)/ρ A: everything the solver says arrives at front
    /// faces.
    pub incident: Spectrum,
    /// Power reaching back faces (traced; zero for the opening estimate).
    pub back: Spectrum,
    /// Power leaving the parts of leaves that lie under a polygon in
    /// contact (a box's bottom on the floor), absorbed there ungathered,
    /// beyond what the leaves' exposed areas leave out (traced; see
    /// [`trace_balance`]; its noise may make it negative). It is what a
    /// leaf's constant radiosity spreads over a covered part it does not
    /// know of: a discretisation loss, not an imbalance.
    pub contact: Spectrum,
    /// Power leaving the scene.
    pub escaped: Spectrum,
    /// Power reaching front faces by the tracer (a cross-check of Σ H A;
    /// zero for the opening estimate).
    pub front: Spectrum,
    /// `front` per receiving polygon (traced only).
    pub front_per_polygon: Vec<Spectrum>,
    /// Σ H A per polygon.
    pub incident_per_polygon: Vec<Spectrum>,
}

impl Balance {
    /// Worst relative imbalance |absorbed + back + escaped − emitted| /
    /// emitted over the channels that emit.
    pub fn error(&self) -> f64 {
        (0..3)
            .filter(|&c| self.emitted[c] > 0.0)
            .map(|c| {
                (self.absorbed[c] + self.back[c] + self.contact[c] + self.escaped[c]
                    - self.emitted[c])
                    .abs()
                    / self.emitted[c]
            })
            .fold(0.0, f64::max)
    }
}

/// Emitted, absorbed and leaving power from the leaves of `g`.
///
/// Panics when a polygon has a zero reflectance channel: its irradiance
/// cannot be recovered from B (give test emitters some reflectance).
pub fn leaf_powers(scene: &Scene, g: &GlobalSolution) -> Balance {
    let mut b = Balance {
        incident_per_polygon: vec![Spectrum::ZERO; scene.polygons.len()],
        front_per_polygon: vec![Spectrum::ZERO; scene.polygons.len()],
        ..Balance::default()
    };
    for (id, p) in scene.polygons.iter().enumerate() {
        let m = p.material;
        assert!(
            m.reflectance.min_channel() > 0.0,
            "polygon {id}: reflectance {:?} has a zero channel",
            m.reflectance
        );
        let tree = g.tree(id).expect("a tree per polygon");
        for leaf in tree.leaves() {
            let n = &tree.nodes[leaf as usize];
            for c in 0..3 {
                let (rho, e, bl) = (m.reflectance[c], m.emission[c], n.radiosity[c]);
                // Over the exposed part: under a polygon lying face to face
                // on it nothing arrives or leaves (see `trace_balance`).
                let a = n.exposed_area;
                b.emitted.0[c] += e * a;
                b.absorbed.0[c] += (1.0 - rho) / rho * (bl - e) * a;
                b.leaving.0[c] += bl * a;
                b.incident.0[c] += (bl - e) / rho * a;
                b.incident_per_polygon[id].0[c] += (bl - e) / rho * a;
            }
        }
    }
    b
}

/// Mean of `f` over the convex world polygon `points` (normal `n`): each
/// fan triangle split `4^levels` times, each piece by [`polygon_mean`].
fn fine_mean(points: &[DVec3], n: DVec3, levels: u32, f: &impl Fn(DVec3) -> f64) -> f64 {
    fn tri(t: [DVec3; 3], n: DVec3, level: u32, f: &impl Fn(DVec3) -> f64) -> (f64, f64) {
        let area = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).dot(n);
        if level == 0 {
            return (area * polygon_mean(&t, n, f), area);
        }
        let (a, b, c) = (
            0.5 * (t[0] + t[1]),
            0.5 * (t[1] + t[2]),
            0.5 * (t[2] + t[0]),
        );
        [[t[0], a, c], [a, t[1], b], [c, b, t[2]], [b, c, a]]
            .into_iter()
            .map(|k| tri(k, n, level - 1, f))
            .fold((0.0, 0.0), |s, x| (s.0 + x.0, s.1 + x.1))
    }
    let (mut acc, mut area) = (0.0, 0.0);
    for i in 1..points.len().saturating_sub(1) {
        let (s, a) = tri([points[0], points[i], points[i + 1]], n, levels, f);
        acc += s;
        area += a;
    }
    if area > 0.0 { acc / area } else { 0.0 }
}

/// The balance of a solution inside a convex open box: everything that
/// leaves a leaf either reaches another face of the box from the front or
/// passes the `opening` (a virtual polygon closing the box, counter-
/// clockwise about its normal `opening_normal`, which points into the
/// box). Escaped = Σ B A F(leaf → opening), F the exact point form factor
/// averaged over the leaf.
pub fn escaped_to_opening(
    scene: &Scene,
    g: &GlobalSolution,
    opening: &[DVec3],
    opening_normal: DVec3,
) -> Balance {
    let mut b = leaf_powers(scene, g);
    let jobs: Vec<(usize, u32)> = (0..scene.polygons.len())
        .flat_map(|id| g.tree(id).unwrap().leaves().map(move |l| (id, l)))
        .collect();
    let per_leaf: Vec<Spectrum> = jobs
        .par_iter()
        .map(|&(id, leaf)| {
            let tree = g.tree(id).unwrap();
            let node = &tree.nodes[leaf as usize];
            let n = scene.polygons[id].normal();
            let outline = tree.world_outline(leaf);
            let f = fine_mean(&outline, n, 3, &|x| {
                point_polygon(x, n, opening, opening_normal)
            });
            node.radiosity * (node.exposed_area * f)
        })
        .collect();
    for s in per_leaf {
        b.escaped += s;
    }
    b
}

/// What one leaf's rays found: power escaped, onto back faces, onto front
/// faces and into contacts, and the front-face power per receiving polygon.
type LeafRays = ([Spectrum; 4], Vec<(usize, Spectrum)>);

/// Where the light leaving each leaf goes, by stratified cosine-weighted
/// rays (about `rays` in all, shared by leaves in proportion to their
/// power, at least 64 each): escaped, onto a back face, onto a front face,
/// or straight into a polygon lying face to face on the leaf
/// ([`penumbra::trace::Hit::contact`]). Deterministic (seeded per leaf, summed in leaf order).
pub fn trace_balance(scene: &Scene, tracer: &Tracer, g: &GlobalSolution, rays: usize) -> Balance {
    let mut b = leaf_powers(scene, g);
    let jobs: Vec<(usize, u32, f64)> = (0..scene.polygons.len())
        .flat_map(|id| {
            let tree = g.tree(id).unwrap();
            tree.leaves().map(move |l| {
                let n = &tree.nodes[l as usize];
                (id, l, n.radiosity.max_channel() * n.exposed_area)
            })
        })
        .collect();
    let total: f64 = jobs.iter().map(|j| j.2).sum();
    let reach = 1e3 * scene.size();
    let per_leaf: Vec<LeafRays> = jobs
        .par_iter()
        .map(|&(id, leaf, power)| {
            let tree = g.tree(id).unwrap();
            let node = &tree.nodes[leaf as usize];
            if power <= 0.0 {
                return ([Spectrum::ZERO; 4], Vec::new());
            }
            let share = (rays as f64 * power / total).ceil() as usize;
            let side = (share.max(64) as f64).sqrt().ceil() as usize;
            let count = side * side;
            let p = &scene.polygons[id];
            let (u, v, n) = (p.frame.u, p.frame.v, p.frame.n);
            let outline = tree.world_outline(leaf);
            let mut rng = SplitMix64::new(seed_from(&[id as u64, u64::from(leaf)]));
            // Positions stratum k, directions stratum perm[k].
            let mut perm: Vec<usize> = (0..count).collect();
            for i in (1..count).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                perm.swap(i, j);
            }
            let (mut esc, mut back, mut front, mut contact) = (0usize, 0usize, 0usize, 0usize);
            let mut hits: Vec<(usize, usize)> = Vec::new();
            for (k, &dk) in perm.iter().enumerate() {
                let su = ((k / side) as f64 + rng.next_f64()) / side as f64;
                let sv = ((k % side) as f64 + rng.next_f64()) / side as f64;
                let x = sample_convex(&outline, su, sv);
                let r1 = ((dk / side) as f64 + rng.next_f64()) / side as f64;
                let r2 = ((dk % side) as f64 + rng.next_f64()) / side as f64;
                let (r, phi) = (r1.sqrt(), 2.0 * PI * r2);
                let dir = u * (r * phi.cos()) + v * (r * phi.sin()) + n * (1.0 - r1).sqrt();
                match tracer.closest_hit(x, dir, reach, &[id]) {
                    None => esc += 1,
                    // Light from the part of a leaf that lies under a box's
                    // bottom: the solver's receivers gather none of it
                    // (every segment from there is blocked at the contact),
                    // so, like light on back faces, it is absorbed ungathered.
                    Some(h) if h.contact => contact += 1,
                    Some(h) if dir.dot(scene.polygons[h.polygon].normal()) < 0.0 => {
                        front += 1;
                        match hits.iter_mut().find(|e| e.0 == h.polygon) {
                            Some(e) => e.1 += 1,
                            None => hits.push((h.polygon, 1)),
                        }
                    }
                    Some(_) => back += 1,
                }
            }
            // The rays start all over the leaf, so those from its covered
            // part (straight into the contact) carry what the solver says
            // is not there: B × (area − exposed area) is taken off below.
            let w = node.area / count as f64;
            let hits = hits
                .into_iter()
                .map(|(p, k)| (p, node.radiosity * (w * k as f64)))
                .collect();
            (
                [
                    node.radiosity * (w * esc as f64),
                    node.radiosity * (w * back as f64),
                    node.radiosity * (w * front as f64),
                    node.radiosity * (w * contact as f64 - (node.area - node.exposed_area)),
                ],
                hits,
            )
        })
        .collect();
    for ([e, k, f, c], hits) in per_leaf {
        b.escaped += e;
        b.back += k;
        b.front += f;
        b.contact += c;
        for (p, power) in hits {
            b.front_per_polygon[p] += power;
        }
    }
    b
}

fn material(rho: f64, e: f64) -> Material {
    Material {
        reflectance: Spectrum::splat(rho),
        emission: Spectrum::splat(e),
    }
}

/// A 2 × 2 box 1 high without a lid: the floor is a 3 × 3 grid of tiles
/// whose centre tile emits; walls facing inward. Returns the scene and the
/// opening (the missing lid, facing down into the box).
fn open_box() -> (Scene, [DVec3; 4]) {
    let mut s = Scene::new();
    let t = 2.0 / 3.0;
    for i in 0..3 {
        for j in 0..3 {
            let m = if (i, j) == (1, 1) {
                material(0.3, 10.0)
            } else {
                material(0.6, 0.0)
            };
            let o = DVec3::new(i as f64 * t, 0.0, j as f64 * t);
            // Front = u × v = +y: u along z, v along x.
            s.add_quad(o, DVec3::new(0.0, 0.0, t), DVec3::new(t, 0.0, 0.0), m)
                .unwrap();
        }
    }
    let h = DVec3::new(0.0, 1.0, 0.0);
    let (x, z) = (DVec3::new(2.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 2.0));
    let walls = [
        (DVec3::ZERO, h, z, 0.7), // x = 0, facing +x
        (x, z, h, 0.5),           // x = 2, facing −x
        (DVec3::ZERO, x, h, 0.4), // z = 0, facing +z
        (z, h, x, 0.8),           // z = 2, facing −z
    ];
    for (o, u, v, rho) in walls {
        let id = s.add_quad(o, u, v, material(rho, 0.0)).unwrap();
        let inward = DVec3::new(1.0, 0.5, 1.0) - s.polygons[id].centroid;
        assert!(s.polygons[id].normal().dot(inward) > 0.0);
    }
    // The lid, counter-clockwise about −y.
    let opening = [h, h + x, h + x + z, h + z];
    (s, opening)
}

fn solve(s: &Scene, tracer: &Tracer, accuracy: Accuracy) -> GlobalSolution {
    let c = Control::none();
    let d = penumbra::disc::locate(s, tracer, &Default::default(), &c).unwrap();
    global_pass(
        s,
        tracer,
        Some(&d),
        &GlobalOptions::with_accuracy(accuracy),
        &c,
    )
    .unwrap()
}

/// Issue 4 item 8: power absorbed + escaped = power emitted within 0.5 %
/// on an open box, escaped power by the exact form factor to the opening.
#[test]
fn open_box_absorbed_plus_escaped_equals_emitted() {
    let (s, opening) = open_box();
    let tracer = Tracer::new(&s);
    let g = solve(&s, &tracer, Accuracy::Medium);
    let exact = escaped_to_opening(&s, &g, &opening, -DVec3::Y);
    let traced = trace_balance(&s, &tracer, &g, 400_000);
    eprintln!(
        "open box: {} leaves; emitted {:.5}, absorbed {:.5}, escaped (form factor) {:.5}, \
         escaped (rays) {:.5}, back {:.2e}; error {:.2e} (form factor), {:.2e} (rays); \
         front (rays) {:.5} vs Σ H A {:.5}",
        g.stats.leaf_nodes,
        exact.emitted[0],
        exact.absorbed[0],
        exact.escaped[0],
        traced.escaped[0],
        traced.back[0],
        exact.error(),
        traced.error(),
        traced.front[0],
        exact.incident[0],
    );
    // Light really escapes and really interreflects: the test means something.
    assert!(exact.escaped[0] > 0.2 * exact.emitted[0], "{exact:?}");
    assert!(exact.absorbed[0] > 0.2 * exact.emitted[0], "{exact:?}");
    // Nothing reaches a back face inside the box; both estimates agree.
    assert!(traced.back[0] < 1e-9 * exact.emitted[0], "{traced:?}");
    assert!(
        (traced.escaped[0] - exact.escaped[0]).abs() < 2e-3 * exact.emitted[0],
        "rays {traced:?} vs form factor {exact:?}"
    );
    assert!(exact.error() < 0.005, "{exact:?}");
}

/// An open scene with occluders (a floor, a box, a pyramid and a lamp
/// facing down), escaped and back-face power by the tracer.
///
/// Every preset is within 0.5 %: 1.2e-3 at low (19 leaves), 8.2e-4 at
/// medium (77), 3.9e-4 at high (141); 1.1e-3 at tolerance 0.05 (2,073).
/// Before the gather descended non-uniform sources (global::solve,
/// "Non-uniform sources") medium missed by 7.2e-3 and high by 8.2e-3: the
/// box's and pyramid's sides gathered from large floor nodes at the node's
/// *average* radiosity, while the part of the floor a face sees is brighter
/// (faces towards the lamp: +x side 0.107 W gathered vs 0.136 W traced) or
/// dimmer (faces away: −x side 0.023 vs 0.012) than that average; each such
/// link's error is below ε, so the eq. 2 oracle left it.
#[test]
fn open_scene_with_occluders_balances() {
    let s = occluder_scene();
    let tracer = Tracer::new(&s);
    let c = Control::none();
    let d = penumbra::disc::locate(&s, &tracer, &Default::default(), &c).unwrap();
    let run = |opts: &GlobalOptions| {
        let g = global_pass(&s, &tracer, Some(&d), opts, &c).unwrap();
        let b = trace_balance(&s, &tracer, &g, 400_000);
        eprintln!(
            "open scene (tolerance {}): {} leaves; emitted {:.5}, absorbed {:.5}, escaped {:.5}, \
             back {:.5}; error {:.2e}; front (rays) {:.5} vs Σ H A {:.5}",
            opts.resolved_tolerance(),
            g.stats.leaf_nodes,
            b.emitted[0],
            b.absorbed[0],
            b.escaped[0],
            b.back[0],
            b.error(),
            b.front[0],
            b.incident[0],
        );
        b
    };
    // Every preset: within 0.5 % (see above).
    for accuracy in [Accuracy::Low, Accuracy::Medium, Accuracy::High] {
        let b = run(&GlobalOptions::with_accuracy(accuracy));
        assert!(b.escaped[0] > 0.1 * b.emitted[0], "{b:?}");
        assert!(b.error() < 0.005, "{accuracy:?}: {b:?}");
    }
    // Refined until the side faces' links are fine: within 0.5 %.
    let mut fine = GlobalOptions::with_accuracy(Accuracy::High);
    fine.tolerance = Some(0.05);
    let b = run(&fine);
    assert!(b.error() < 0.005, "{b:?}");
}

fn occluder_scene() -> Scene {
    let mut s = Scene::new();
    s.add_quad(
        DVec3::new(-2.0, 0.0, -2.0),
        DVec3::new(0.0, 0.0, 4.0),
        DVec3::new(4.0, 0.0, 0.0),
        material(0.5, 0.0),
    )
    .unwrap();
    s.add_box(
        DVec3::new(-0.8, 0.0, -0.6),
        DVec3::new(-0.1, 0.7, 0.3),
        material(0.6, 0.0),
    )
    .unwrap();
    let base = [
        DVec3::new(0.3, 0.0, 0.2),
        DVec3::new(1.2, 0.0, 0.5),
        DVec3::new(0.6, 0.0, -0.7),
    ];
    s.add_pyramid(&base, DVec3::new(0.7, 1.0, 0.0), material(0.4, 0.0))
        .unwrap();
    // Lamp at y = 1.8 facing down.
    s.add_quad(
        DVec3::new(-0.3, 1.8, -0.3),
        DVec3::new(0.6, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 0.6),
        material(0.2, 20.0),
    )
    .unwrap();
    s
}

/// A lamp over a floor receives the light of the floor's bright spot
/// beneath it: the floor is refined under the lamp, but the link from the
/// floor's root to the lamp gathers the floor's *average* radiosity unless
/// the gather descends to the parts the lamp faces (global::solve,
/// "Non-uniform sources"). Before that the lamp here received 7.1 % less
/// than rays from the floor's leaves deliver (now 2.4 %), and 40 % less in
/// one random room of the soak.
#[test]
fn a_lamp_gathers_the_bright_spot_it_faces() {
    let mut s = Scene::new();
    // A 6 × 6 floor facing up, a 0.4 × 0.4 lamp 0.6 above its centre
    // facing down (reflecting, so it gathers).
    s.add_quad(
        DVec3::new(-3.0, 0.0, -3.0),
        DVec3::new(0.0, 0.0, 6.0),
        DVec3::new(6.0, 0.0, 0.0),
        material(0.7, 0.0),
    )
    .unwrap();
    let lamp = s
        .add_quad(
            DVec3::new(-0.2, 0.6, -0.2),
            DVec3::new(0.4, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 0.4),
            material(0.5, 20.0),
        )
        .unwrap();
    assert!(s.polygons[lamp].normal().y < 0.0);
    let tracer = Tracer::new(&s);
    let g = solve(&s, &tracer, Accuracy::Low);
    let b = trace_balance(&s, &tracer, &g, 400_000);
    let (solver, traced) = (
        b.incident_per_polygon[lamp][0],
        b.front_per_polygon[lamp][0],
    );
    eprintln!(
        "lamp: {} floor leaves; incident {solver:.5} (solver), {traced:.5} (rays from the floor)",
        g.tree(0).unwrap().leaves().count()
    );
    assert!(
        g.tree(0).unwrap().leaves().count() > 4,
        "the floor is refined"
    );
    assert!(
        (solver - traced).abs() < 0.04 * traced,
        "lamp incident {solver} vs traced {traced}"
    );
}

/// A 2 m room (reflectance 0.7) with a box on the floor and a 0.4 m lamp
/// (E = 30) facing down at height `lamp_y`, solved at medium with its
/// discontinuities: (scene, room faces, tracer, discontinuities, solution).
fn lamp_room(
    lamp_y: f64,
) -> (
    Scene,
    Vec<usize>,
    Tracer,
    penumbra::disc::DiscontinuitySet,
    GlobalSolution,
) {
    let mut s = Scene::new();
    let room = s
        .add_room(DVec3::ZERO, DVec3::new(2.0, 2.0, 2.0), material(0.7, 0.0))
        .unwrap();
    let lamp = s
        .add_quad(
            DVec3::new(0.8, lamp_y, 0.8),
            DVec3::new(0.4, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 0.4),
            material(0.0, 30.0),
        )
        .unwrap();
    assert!(s.polygons[lamp].normal().y < 0.0);
    s.add_box(
        DVec3::new(0.5, 0.0, 0.6),
        DVec3::new(1.3, 0.7, 1.4),
        material(0.7, 0.0),
    )
    .unwrap();
    let tracer = Tracer::new(&s);
    let c = Control::none();
    let d = penumbra::disc::locate(&s, &tracer, &Default::default(), &c).unwrap();
    let opts = GlobalOptions::with_accuracy(Accuracy::Medium);
    let g = global_pass(&s, &tracer, Some(&d), &opts, &c).unwrap();
    (s, room, tracer, d, g)
}

/// A floor leaf straddling a small box bottom (0.75 % of the floor, below
/// `global::CONTACT_SPLIT_AREA`, so not split around) gathers over and
/// sends from its exposed part only: the light traced from its covered
/// part is what its exposed area leaves out, not a loss.
#[test]
fn a_leaf_under_a_small_contact_loses_nothing_there() {
    let v = DVec3::new;
    let mut s = Scene::new();
    let floor = s
        .add_quad(
            v(0.0, 0.0, 0.0),
            v(0.0, 0.0, 4.0),
            v(4.0, 0.0, 0.0),
            material(0.8, 0.0),
        )
        .unwrap();
    // A 0.3 × 0.4 box bottom lying on the floor, facing down.
    let bottom = s
        .add_quad(
            v(1.85, 0.0, 1.8),
            v(0.3, 0.0, 0.0),
            v(0.0, 0.0, 0.4),
            material(0.5, 0.0),
        )
        .unwrap();
    assert!(s.polygons[bottom].normal().y < 0.0);
    s.add_quad(
        v(1.0, 1.0, 1.0),
        v(2.0, 0.0, 0.0),
        v(0.0, 0.0, 2.0),
        material(0.1, 1.0),
    )
    .unwrap();
    let tracer = Tracer::new(&s);
    assert_eq!(tracer.contacts(floor), &[bottom]);
    let g = solve(&s, &tracer, Accuracy::Medium);
    let tree = g.tree(floor).unwrap();
    let (mut exposed, mut left_out) = (0.0, 0.0);
    for l in tree.leaves() {
        let n = &tree.nodes[l as usize];
        exposed += n.exposed_area;
        left_out += n.radiosity[0] * (n.area - n.exposed_area);
    }
    assert!((exposed - (16.0 - 0.12)).abs() < 1e-9, "{exposed}");
    let b = trace_balance(&s, &tracer, &g, 400_000);
    // What the leaves would lose under the bottom with their whole area:
    // the size of the effect the test must see.
    let emitted = b.emitted[0];
    assert!(left_out > 2e-3 * emitted, "{left_out} of {emitted}");
    assert!(
        b.contact[0].abs() < 2e-4 * emitted,
        "contact {} of {emitted} (left out {left_out})",
        b.contact[0]
    );
    assert!(b.error() < 5e-3, "{}: {b:?}", b.error());
}

/// Method B (D's secondary links) does not light the floor under a box:
/// the footprint's leaves see nothing of the walls, and Shade uses the
/// visibility the global gather gave those leaves, not the average over
/// the floor node holding the wall's link (which lit the footprint with
/// the floor's visibility, and left the floor around it darker than its
/// leaves).
#[test]
fn method_b_does_not_light_the_floor_under_a_box() {
    let (s, room, tracer, d, g) = lamp_room(1.9);
    let floor = room[0];
    let c = Control::none();
    let average = g.average_radiosity(floor).unwrap()[0];
    for method in [penumbra::local::Method::B, penumbra::local::Method::D] {
        let lopts = penumbra::local::LocalOptions {
            method,
            ..Default::default()
        };
        let l = penumbra::local::local_pass(&s, &tracer, &g, Some(&d), &lopts, &c).unwrap();
        for p in [
            DVec3::new(0.9, 0.0, 1.0),
            DVec3::new(0.6, 0.0, 0.7),
            DVec3::new(1.2, 0.0, 1.3),
        ] {
            let b = l.radiosity(floor, p).unwrap()[0];
            assert!(
                b < 0.02 * average,
                "method {method:?} under the box at {p}: {b} (floor average {average})"
            );
        }
    }
}

/// Method D shades an indirectly lit ceiling with what the global
/// solution's own leaves send it: a cosine-weighted ray gather of the
/// leaf radiosities (method A values at the hit points) from ceiling
/// points, against the local pass's value there.
///
/// The ceiling sees the floor over a box whose footprint and shadow are the
/// floor's darkest parts and exactly the parts it cannot see.
///
/// The deficit this found was the mesh, not the shading: the global pass
/// leaves the ceiling one leaf (its light is far below the tolerance, which
/// is relative to the brightest reflected radiosity), so the initial local
/// mesh was two quadratic triangles, and method D was 8–14 % below the
/// gather (0.282–0.304 vs 0.325–0.330). Adaptive refinement relative to
/// the local value (`local::ADAPTIVE_TOLERANCE`) brings it to 4–6 %. What
/// remains is method B's stored visibility: the ceiling's links average
/// the darkness right above the lamp (1 mm under the ceiling) into every
/// point; a point's own ray visibility closes the gap to 2 % here but
/// blackens the Cornell box ceiling around its light, which the mesh does
/// not resolve.
#[test]
fn an_indirectly_lit_ceiling_gathers_what_the_leaves_send() {
    // The lamp just under the ceiling, so the ceiling gets indirect light only.
    let (s, room, tracer, d, g) = lamp_room(1.999);
    let ceiling = room[1];
    let c = Control::none();
    let lopts = penumbra::local::LocalOptions {
        method: penumbra::local::Method::D,
        ..Default::default()
    };
    let l = penumbra::local::local_pass(&s, &tracer, &g, Some(&d), &lopts, &c).unwrap();
    let n = s.polygons[ceiling].normal();
    assert!(n.y < 0.0);
    let (u, v) = (s.polygons[ceiling].frame.u, s.polygons[ceiling].frame.v);
    let mut worst = 0.0f64;
    for p in [
        DVec3::new(0.4, 2.0, 0.4),
        DVec3::new(1.6, 2.0, 0.5),
        DVec3::new(0.5, 2.0, 1.6),
        DVec3::new(1.5, 2.0, 1.5),
    ] {
        let side = 96;
        let mut rng = SplitMix64::new(seed_from(&[p.x.to_bits(), p.z.to_bits()]));
        let mut sum = 0.0;
        for k in 0..side * side {
            let r1 = ((k / side) as f64 + rng.next_f64()) / side as f64;
            let r2 = ((k % side) as f64 + rng.next_f64()) / side as f64;
            let (r, phi) = (r1.sqrt(), 2.0 * PI * r2);
            let dir = u * (r * phi.cos()) + v * (r * phi.sin()) + n * (1.0 - r1).sqrt();
            if let Some(h) = tracer.closest_hit(p, dir, 10.0, &[ceiling])
                && dir.dot(s.polygons[h.polygon].normal()) < 0.0
            {
                sum += g.radiosity(h.polygon, h.point).unwrap()[0];
            }
        }
        let reference = 0.7 * sum / (side * side) as f64;
        let local = l.radiosity(ceiling, p).unwrap()[0];
        eprintln!("ceiling {p}: local D {local:.5}, gathered from the leaves {reference:.5}");
        worst = worst.max((local - reference).abs() / reference);
    }
    assert!(worst < 0.07, "worst relative difference {worst}");
}

/// A rug lying in the floor's plane (z-fighting) is counted once: stacked
/// (`Scene::stack_coincident`), the later polygon covers the floor, the
/// floor is dark beneath it, and power emitted = absorbed within 1 % by
/// traced rays. Left coincident, both are lit and the room absorbs more
/// than its lamp emits.
#[test]
fn a_rug_coincident_with_the_floor_is_counted_once() {
    let build = || {
        let mut s = Scene::new();
        let room = s
            .add_room(DVec3::ZERO, DVec3::new(2.0, 2.0, 2.0), material(0.6, 0.0))
            .unwrap();
        s.add_quad(
            DVec3::new(0.8, 1.9, 0.8),
            DVec3::new(0.4, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 0.4),
            material(0.2, 30.0),
        )
        .unwrap();
        let rug = s
            .add_quad(
                DVec3::new(0.3, 0.0, 0.3),
                DVec3::new(0.0, 0.0, 1.4),
                DVec3::new(1.4, 0.0, 0.0),
                material(0.3, 0.0),
            )
            .unwrap();
        assert!(s.polygons[rug].normal().y > 0.0);
        (s, room[0], rug)
    };
    let (mut s, floor, rug) = build();
    assert_eq!(s.coincident_overlaps().unwrap(), vec![(floor, rug)]);
    assert_eq!(s.stack_coincident(), 1);
    assert_eq!(s.stacked, vec![(floor, rug)]);
    assert!(s.coincident_overlaps().unwrap().is_empty());
    let tracer = Tracer::new(&s);
    let g = solve(&s, &tracer, Accuracy::Low);
    let bal = trace_balance(&s, &tracer, &g, 60_000);
    assert!(
        bal.error() < 0.01,
        "stacked: balance off by {}",
        bal.error()
    );
    let centre = DVec3::new(1.0, 0.0, 1.0);
    let under = g.radiosity(floor, centre).unwrap()[0];
    let on = g.radiosity(rug, centre).unwrap()[0];
    // ρ E F = 0.3 · 30 · 0.014 directly below the lamp, plus the room.
    assert!(on > 0.13, "rug {on}");
    assert!(under < 1e-3 * on, "floor under the rug {under}, rug {on}");
    let corner = g.radiosity(floor, DVec3::new(0.1, 0.0, 0.1)).unwrap()[0];
    assert!(
        corner > 0.2 * on,
        "floor outside the rug {corner}, rug {on}"
    );

    let (s, _, _) = build();
    let tracer = Tracer::new(&s);
    let g = solve(&s, &tracer, Accuracy::Low);
    let bal = trace_balance(&s, &tracer, &g, 60_000);
    assert!(
        bal.error() > 0.05,
        "coincident: balance off by only {}",
        bal.error()
    );
}
