//! Soak test (issue 8 item 8): 500 seeded random scenes through the whole
//! pipeline — scene → discontinuities → global pass → local pass (method
//! D) → a small render — with small budgets. Zero panics (each scene runs
//! under `catch_unwind`; a failure names its seed), energy balance within
//! 1 % for every solved scene (traced escape, see `energy.rs`), peak memory
//! reported from `/proc/self/status`.
//!
//! Ignored by default (about 4 minutes in release at low on an idle
//! 2-core machine): `cargo test --release --test it soak -- --ignored --nocapture`.
//! `SOAK_SCENES=n` and `SOAK_FIRST=k` pick other seeds; `SOAK_ACCURACY`,
//! `SOAK_TOLERANCE`, `SOAK_VIS_RAYS`, `SOAK_MIN_RHO`, `SOAK_NO_COINCIDENT`,
//! `SOAK_NO_STACK` (z-fighting left unresolved) and `SOAK_DETAIL=channel`
//! (per-polygon arrivals) are probes for the energy balance.
//!
//! Scenes with coincident overlapping polygons (z-fighting: 201 of seeds
//! 0..500, a quad in the floor's plane) are stacked first
//! (`Scene::stack_coincident`, as the script layer and the OBJ importer
//! do: the later lies on the earlier) and held to 1 % like the others;
//! they are also summarised apart.
//!
//! Session 26 build, seeds 0..500 at low (422 s on a 2-core machine, a
//! fuzz campaign on the other core): 0 panics, 0 stage errors, none
//! stopped at a budget, 10,409 polygons, 205,031 leaves, 848,521
//! elements, VmHWM 36.8 MB, slowest scene 4.99 s (seed 493). Energy
//! balance: median 0.19 %, 90th percentile 0.45 %, **500 of 500 within
//! 1 %** (466 within 0.5 %), worst 0.94 % (seed 16); the 201 stacked
//! ones: 201 within 1 %. Power lost into contacts: worst 0.08 % (seed
//! 277), 15 scenes above 1e-4.
//!
//! Session 12 build, seeds 0..500 at low (414 s on a 2-core machine, a
//! fuzzer running beside it): 0 panics, 0 stage errors, none stopped at a
//! budget, 10,409 polygons, 205,031 leaves, 848,517 elements, VmHWM 36 MB,
//! slowest scene 5.5 s (seed 151).
//! Energy balance: median 0.18 %, 90th percentile 0.45 %, **500 of 500
//! within 1 %** (465 within 0.5 %), worst 0.94 % (seed 16); the 201
//! stacked ones: 201 within 1 %. Power lost into contacts: worst 0.08 %
//! (seed 277), 15 scenes above 1e-4 (session 11: worst 0.61 %, 73 scenes
//! above 0). The change: contacts below `global::CONTACT_SPLIT_AREA` are
//! left out of the exposed area of the leaves they cover
//! (`Tree::cover_by_area`) instead of ignored.
//!
//! Session 11 build, seeds 0..500 at low (478 s on a 2-core machine):
//! 0 panics, 0 stage errors, none stopped at a budget, 10,409 polygons,
//! 205,080 leaves, 848,678 elements, VmHWM 37 MB, slowest scene 6.8 s
//! (seed 363). Energy balance: median 0.18 %, 90th percentile 0.45 %,
//! **500 of 500 within 1 %** (462 within 0.5 %), worst 0.94 % (seed 16);
//! the 201 stacked ones: 201 within 1 %. Power lost into contacts (the
//! part of a leaf under a box's bottom, which sends its light nowhere):
//! median 0, worst 0.61 % (seed 243), in 73 scenes, from contacts below
//! `global::CONTACT_SPLIT_AREA`; before the contact splits up to 4.9 %
//! (seed 69), counted then as back-face light. The changes since session
//! 10: a closest hit from a covered point stops at the contact, trees are
//! split around contacts, significant ancestor links and piercing shares
//! get the adaptive rule, more rays for the heaviest terms.
//!
//! Session 10 build, seeds 0..500 at low (401 s on a 2-core machine):
//! 0 panics, 0 stage errors, none stopped at a budget, 10,409 polygons,
//! 216,733 leaves, 865,170 elements, VmHWM 37 MB, slowest scene 5.6 s
//! (seed 210). Energy balance: median 0.18 %, 90th percentile 0.52 %,
//! 498 of 500 within 1 % (444 within 0.5 %), worst 3.5 % (seed 484). The
//! change since session 9 is the gather's energy criterion
//! (`global::solve`, "Energy": terms refined by the power they bring, more
//! rays and the adaptive rule for the ones carrying the most). The two
//! misses are contact leaks: a box's bottom lying on the floor gathers a
//! tilted lamp's light from below the floor (seeds 484 and 420).
//!
//! Session 9 build, seeds 0..500 at low (238 s on an idle 2-core
//! machine; 362 s beside two fuzzers, same figures): 0 panics, 0 stage
//! errors, none stopped at a budget, 10,409 polygons, 216,694 leaves,
//! 865,136 elements, VmHWM 45 MB, slowest scene 4.2 s (seed 493). Energy balance over the 500: median
//! 0.39 %, 90th percentile 1.12 %, 434 within 1 % (305 within 0.5 %),
//! worst 3.9 % (seed 332); the 201 stacked ones alone: median 0.44 %,
//! 165 within 1 %, worst 3.6 %. Before stacking, those 200 (lit on both
//! copies, and not held to 1 %) had median 1.2 % and worst 27 %, and the
//! other 299 were as now: 269 within 1 %, median 0.34 %. Seeds 0..80 at
//! medium before stacking (one thread): 49 of the 52 without z-fighting
//! within 1 %, median 0.46 %, worst 1.5 % (seed 7), VmHWM 182 MB.
//!
//! The session-9 misses had both signs (about two deficits to one surplus) and sat
//! on receivers left as one large leaf at the low preset: seed 332's
//! floor (8 m², one leaf) gathered 9 % too much indirect light, most of it
//! from a wall's hot spot, and 64 descent rays per part instead of 8
//! brought it within 1 % — the noise of the few rays
//! that weight a non-uniform source's parts, which does not average out
//! over one leaf. 64 rays everywhere cost 2.8× the soak's time (49 of 52
//! within 1 % at low on seeds 0..80); rays by the power a term brings
//! (session 10) cost a fraction of that.
//!
//! Session 7, seeds 0..80: low 44 s, 42 of 52 within 1 %, median 0.52 %,
//! worst 2.0 %; medium 45 of 52, median 0.61 %, worst 2.2 %.
//!
//! Session 6, seeds 0..80 over all scenes: low median imbalance 1.19 %,
//! 34 of 80 within 1 %, worst 12.3 %; medium median 0.98 %, 41 of 80
//! within 1 %, worst 11.6 %.
//!
//! Last full run (seeds 0..500, low accuracy, session 5, load ≈ 2–3): 491 s,
//! 10,409 polygons, 226,024 leaves, 876,628 elements (the local pass now
//! refines adaptively); no panic, no stage error, one scene stopped at a
//! budget; peak memory (VmHWM) 100 MB; slowest scene 14.8 s (seed 390).
//! The energy promise is *not* met for every scene: median imbalance
//! 0.94 %, 90th percentile 3.9 %, worst 27 % (seed 125, a quad coincident
//! with the floor: both receive the light, the tracer's rays hit only
//! one); 262 of 499 within 1 %, 142 within 0.5 %. Session 4's: median
//! 0.96 %, 261 within 1 %, 430 s. Session 3's run: median 1.8 %, 90th percentile 5.3 %,
//! 159 within 1 %, 126 s; the difference is the gather's descent into
//! non-uniform sources (global::solve, "Non-uniform sources"), which also
//! costs the time. What remains is mostly large polygons left as one leaf
//! at the low preset, whose node-average radiosity and visibility the
//! eq. 2 oracle accepts.

use crate::energy::trace_balance;
use penumbra::control::Control;
use penumbra::disc::{DiscontinuityOptions, locate};
use penumbra::formfactor::SplitMix64;
use penumbra::geom::DVec3;
use penumbra::global::{Accuracy, GlobalError, GlobalOptions, global_pass};
use penumbra::local::{LocalOptions, Method, local_pass};
use penumbra::render::{Camera, RenderOptions, render};
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

/// Uniform numbers for scene building.
struct Rng(SplitMix64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(SplitMix64::new(
            seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x5EED,
        ))
    }
    fn f(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.next_f64()
    }
    fn n(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.0.next_u64() % (hi - lo + 1) as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        self.0.next_f64() < p
    }
    fn colour(&mut self, lo: f64, hi: f64) -> Spectrum {
        Spectrum([self.f(lo, hi), self.f(lo, hi), self.f(lo, hi)])
    }
    fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.f(-1.0, 1.0), self.f(-1.0, 1.0), self.f(-1.0, 1.0));
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

/// What kind of enclosure a scene has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Enclosure {
    /// A closed room (inward faces).
    Room,
    /// A room without its ceiling.
    OpenBox,
    /// Just a floor.
    Floor,
}

/// Every reflectance channel is at least this, so the energy bookkeeping
/// can recover irradiance from radiosity.
const MIN_RHO: f64 = 0.05;

/// The reflectance range of the scene's diffuse surfaces: [0.05, 0.9], or
/// [`SOAK_MIN_RHO`, 0.9] (a probe of how dark surfaces affect the balance).
fn rho_range() -> (f64, f64) {
    let lo = std::env::var("SOAK_MIN_RHO")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(MIN_RHO);
    (lo, 0.9)
}

fn diffuse(r: &mut Rng) -> Material {
    let (lo, hi) = rho_range();
    Material::diffuse(r.colour(lo, hi))
}

/// A seeded random scene: an enclosure, 1–6 objects (boxes, prisms,
/// pyramids, free quads; some resting on the floor, some intersecting each
/// other or the walls, now and then a quad coincident with the floor) and
/// 1–3 emitters (with some reflectance). Returns the scene and its kind.
pub fn random_scene(seed: u64) -> (Scene, Enclosure) {
    let mut r = Rng::new(seed);
    let mut s = Scene::new();
    let kind = match r.n(0, 9) {
        0..=4 => Enclosure::Room,
        5..=7 => Enclosure::OpenBox,
        _ => Enclosure::Floor,
    };
    let size = DVec3::new(r.f(1.5, 6.0), r.f(1.5, 4.0), r.f(1.5, 6.0));
    match kind {
        Enclosure::Room => {
            let ids = s.add_room(DVec3::ZERO, size, diffuse(&mut r)).unwrap();
            for id in ids {
                s.polygons[id].material = diffuse(&mut r);
            }
        }
        Enclosure::OpenBox => {
            let ids = s.add_room(DVec3::ZERO, size, diffuse(&mut r)).unwrap();
            // add_room lists the ceiling second; drop it (the last polygon
            // ids stay dense because the ceiling is not the last one: move
            // the last face into its slot).
            let ceiling = ids[1];
            s.polygons.swap_remove(ceiling);
            for p in &mut s.polygons {
                p.material = diffuse(&mut r);
            }
        }
        Enclosure::Floor => {
            s.add_quad(
                DVec3::ZERO,
                DVec3::new(0.0, 0.0, size.z),
                DVec3::new(size.x, 0.0, 0.0),
                diffuse(&mut r),
            )
            .unwrap();
        }
    }
    let inside = |r: &mut Rng, margin: f64| {
        DVec3::new(
            r.f(margin, size.x - margin),
            0.0,
            r.f(margin, size.z - margin),
        )
    };
    let scale = size.x.min(size.z).min(size.y);
    for _ in 0..r.n(1, 6) {
        let m = diffuse(&mut r);
        let base = inside(&mut r, 0.05 * scale);
        // Resting on the floor, or floating (possibly crossing a wall or
        // another object).
        let lift = if r.chance(0.6) {
            0.0
        } else {
            r.f(0.0, 0.6 * size.y)
        };
        let o = base + DVec3::new(0.0, lift, 0.0);
        let ext = DVec3::new(
            r.f(0.05, 0.4) * scale,
            r.f(0.05, 0.5) * scale,
            r.f(0.05, 0.4) * scale,
        );
        let _ = match r.n(0, 4) {
            0 => s.add_box(
                o - ext * 0.5 + DVec3::new(0.0, ext.y * 0.5, 0.0),
                o + ext * 0.5 + DVec3::new(0.0, ext.y * 0.5, 0.0),
                m,
            ),
            1 | 2 => {
                let k = r.n(3, 6);
                let a0 = r.f(0.0, 1.0);
                let base: Vec<DVec3> = (0..k)
                    .map(|i| {
                        // Counter-clockwise about +y: angle decreasing in
                        // the x–z plane.
                        let a = -std::f64::consts::TAU * (i as f64 + a0) / k as f64;
                        o + DVec3::new(ext.x * a.cos(), 0.0, ext.z * a.sin())
                    })
                    .collect();
                if r.chance(0.5) {
                    s.add_prism(&base, DVec3::new(0.0, ext.y, 0.0), m)
                } else {
                    s.add_pyramid(&base, o + DVec3::new(r.f(-0.3, 0.3) * ext.x, ext.y, 0.0), m)
                }
            }
            3 => {
                // A free quad in any orientation.
                let (u, v) = (r.unit() * ext.x * 2.0, r.unit() * ext.z * 2.0);
                s.add_quad(o + DVec3::new(0.0, ext.y, 0.0), u, v, m)
                    .map(|id| vec![id])
            }
            _ => {
                // A quad coincident with the floor (z-fighting) or standing
                // upright through whatever is there. `SOAK_NO_COINCIDENT`
                // makes them all upright (coincident surfaces both absorb
                // the same light, which the traced balance counts once).
                if r.chance(0.5) && std::env::var("SOAK_NO_COINCIDENT").is_err() {
                    s.add_quad(
                        base,
                        DVec3::new(0.0, 0.0, ext.z * 2.0),
                        DVec3::new(ext.x * 2.0, 0.0, 0.0),
                        m,
                    )
                    .map(|id| vec![id])
                } else {
                    s.add_quad(
                        base - DVec3::new(0.0, 0.2 * ext.y, 0.0),
                        DVec3::new(ext.x * 2.0, 0.0, ext.z),
                        DVec3::new(0.0, ext.y * 1.5, 0.0),
                        m,
                    )
                    .map(|id| vec![id])
                }
            }
        };
    }
    for _ in 0..r.n(1, 3) {
        let e = Material {
            reflectance: r.colour(MIN_RHO, 0.5),
            emission: r.colour(0.5, 20.0),
        };
        let w = r.f(0.05, 0.3) * scale;
        let c = inside(&mut r, w);
        if r.chance(0.7) {
            // A ceiling lamp facing down, a little below the top.
            let y = size.y * r.f(0.8, 0.98);
            let o = DVec3::new(c.x - w / 2.0, y, c.z - w / 2.0);
            let _ = s.add_quad(o, DVec3::new(w, 0.0, 0.0), DVec3::new(0.0, 0.0, w), e);
        } else {
            // A tilted panel somewhere in the room.
            let o = c + DVec3::new(0.0, r.f(0.1, 0.7) * size.y, 0.0);
            let _ = s.add_quad(o, r.unit() * w, r.unit() * w, e);
        }
    }
    (s, kind)
}

/// What one scene gave.
#[derive(Debug)]
struct Outcome {
    polygons: usize,
    leaves: usize,
    elements: usize,
    /// `None` when the global pass hit a budget.
    energy_error: Option<f64>,
    /// The figures behind it (channel 0).
    energy_detail: String,
    /// The scene had coincident overlapping polygons (z-fighting), which
    /// `Scene::stack_coincident` stacked (or, with `SOAK_NO_STACK`, left
    /// lighting both copies); also summarised apart.
    coincident: bool,
    /// Power lost into contacts over emitted power, in magnitude (the
    /// worst channel; see `Balance::contact`, whose ray noise may make it
    /// negative).
    contact_loss: f64,
    seconds: f64,
}

fn run_scene(seed: u64) -> Result<Outcome, String> {
    let start = Instant::now();
    let (mut scene, kind) = random_scene(seed);
    if std::env::var("SOAK_NO_STACK").is_err() {
        scene.stack_coincident();
    }
    let c = Control::none();
    let tracer = Tracer::new(&scene);
    let mut laps = Vec::new();
    let mut lap = |what: &str| laps.push(format!("{what} {:.1} s", start.elapsed().as_secs_f64()));
    let d = locate(&scene, &tracer, &DiscontinuityOptions::default(), &c)
        .map_err(|e| format!("discontinuities: {e}"))?;
    let opts = GlobalOptions {
        max_nodes: 30_000,
        max_links: 300_000,
        tolerance: std::env::var("SOAK_TOLERANCE")
            .ok()
            .and_then(|t| t.parse().ok()),
        ..GlobalOptions::with_accuracy(accuracy())
    };
    let mut opts = opts;
    if let Some(rays) = std::env::var("SOAK_VIS_RAYS")
        .ok()
        .and_then(|t| t.parse::<u32>().ok())
    {
        opts.visibility_rays = rays;
        opts.linking.visibility_rays = rays;
        opts.final_visibility_rays = opts.final_visibility_rays.max(rays);
    }
    lap("discontinuities");
    let g = match global_pass(&scene, &tracer, Some(&d), &opts, &c) {
        Ok(g) => g,
        Err(GlobalError::Budget { .. }) => {
            return Ok(Outcome {
                polygons: scene.polygons.len(),
                leaves: 0,
                elements: 0,
                energy_error: None,
                energy_detail: String::new(),
                coincident: false,
                contact_loss: 0.0,
                seconds: start.elapsed().as_secs_f64(),
            });
        }
        Err(e) => return Err(format!("global pass: {e}")),
    };
    let mut lopts = LocalOptions {
        method: Method::D,
        ..LocalOptions::default()
    };
    lopts.mesh.max_triangles = 64;
    lap("global");
    let l = local_pass(&scene, &tracer, &g, Some(&d), &lopts, &c)
        .map_err(|e| format!("local pass: {e}"))?;
    let b = scene.bounds();
    let centre = 0.5 * (b.min + b.max);
    let eye = centre + DVec3::new(0.31, 0.2, 0.43) * (b.max - b.min);
    let cam =
        Camera::new(eye, centre, DVec3::Y, 70.0, 24, 16).map_err(|e| format!("camera: {e}"))?;
    lap("local");
    let img = render(
        &tracer,
        &scene,
        &cam,
        &RenderOptions {
            samples_per_pixel: 1,
            ..RenderOptions::default()
        },
        |id, x| l.radiosity(id, x).unwrap_or(Spectrum::ZERO),
        &c,
    )
    .map_err(|e| format!("render: {e}"))?;
    drop(img);
    lap("render");
    let bal = trace_balance(&scene, &tracer, &g, 60_000);
    lap("balance");
    if start.elapsed().as_secs_f64() > 10.0 {
        eprintln!(
            "seed {seed}: slow ({} polygons, {} leaves, {} elements); cumulative: {}",
            scene.polygons.len(),
            g.stats.leaf_nodes,
            l.stats.elements,
            laps.join(", ")
        );
    }
    if let Ok(ch) = std::env::var("SOAK_DETAIL") {
        // The channel to detail: `SOAK_DETAIL=1` is green.
        let ch = ch.parse::<usize>().unwrap_or(0).min(2);
        for (id, p) in scene.polygons.iter().enumerate() {
            let (h, t) = (
                bal.incident_per_polygon[id][ch],
                bal.front_per_polygon[id][ch],
            );
            if (h - t).abs() > 1e-3 * bal.emitted[ch] || p.material.emission[ch] > 0.0 {
                eprintln!(
                    "seed {seed} polygon {id}: solver {h:.4}, traced {t:.4}, normal {:.2?}, centroid {:.2?}, area {:.3}, rho {:.2}, E {:.2}, {} leaves",
                    p.normal(),
                    p.centroid,
                    p.area,
                    p.material.reflectance[ch],
                    p.material.emission[ch],
                    g.tree(id).unwrap().leaves().count()
                );
            }
        }
    }
    Ok(Outcome {
        polygons: scene.polygons.len(),
        leaves: g.stats.leaf_nodes,
        elements: l.stats.elements,
        energy_error: Some(bal.error()),
        contact_loss: (0..3)
            .filter(|&c| bal.emitted[c] > 0.0)
            .map(|c| (bal.contact[c] / bal.emitted[c]).abs())
            .fold(0.0, f64::max),
        coincident: !scene.coincident_overlaps().unwrap().is_empty() || !scene.stacked.is_empty(),
        energy_detail: format!(
            "{kind:?}, {} polygons, {} leaves; per channel {:.1e}/{:.1e}/{:.1e}; red: emitted {:.4}, \
             absorbed {:.4}, back {:.4}, contact {:.4}, escaped {:.4}; arriving at front faces: solver {:.4}, traced {:.4}",
            scene.polygons.len(),
            g.stats.leaf_nodes,
            channel_error(&bal, 0),
            channel_error(&bal, 1),
            channel_error(&bal, 2),
            bal.emitted[0],
            bal.absorbed[0],
            bal.back[0],
            bal.contact[0],
            bal.escaped[0],
            bal.incident[0],
            bal.front[0]
        ),
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn channel_error(b: &crate::energy::Balance, c: usize) -> f64 {
    (b.absorbed[c] + b.back[c] + b.contact[c] + b.escaped[c] - b.emitted[c]) / b.emitted[c]
}

/// The accuracy preset: `SOAK_ACCURACY` (low, medium, high), default low.
fn accuracy() -> Accuracy {
    std::env::var("SOAK_ACCURACY")
        .ok()
        .and_then(|a| Accuracy::parse(&a))
        .unwrap_or(Accuracy::Low)
}

/// Peak resident memory of this process (VmHWM, kB).
fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
#[ignore = "soak: 500 random scenes through the whole pipeline, minutes in release"]
fn soak_random_scenes_through_the_whole_pipeline() {
    let first = env_u64("SOAK_FIRST", 0);
    let count = env_u64("SOAK_SCENES", 500);
    let start = Instant::now();
    let mut failures = Vec::new();
    let mut worst = (0.0f64, first);
    let mut slowest = (0.0f64, first);
    let (mut budget, mut polygons, mut leaves, mut elements) = (0, 0, 0, 0);
    let mut energy: Vec<f64> = Vec::new();
    let mut energy_coincident: Vec<f64> = Vec::new();
    let mut contact_loss: Vec<f64> = Vec::new();
    let mut worst_contact = (0.0f64, first);
    let mut other_failures = 0usize;
    // Panics are caught and reported by seed; keep the default hook's
    // message (it names the location) but not a backtrace per scene.
    for seed in first..first + count {
        match catch_unwind(AssertUnwindSafe(|| run_scene(seed))) {
            Ok(Ok(o)) => {
                polygons += o.polygons;
                leaves += o.leaves;
                elements += o.elements;
                if o.seconds > slowest.0 {
                    slowest = (o.seconds, seed);
                }
                match o.energy_error {
                    Some(e) => {
                        energy.push(e);
                        contact_loss.push(o.contact_loss);
                        if o.contact_loss > worst_contact.0 {
                            worst_contact = (o.contact_loss, seed);
                        }
                        if o.coincident {
                            energy_coincident.push(e);
                        }
                        if e > worst.0 {
                            worst = (e, seed);
                        }
                        if e.is_nan() || e > 0.01 {
                            failures.push(format!(
                                "seed {seed}: energy balance off by {e:.3e} ({})",
                                o.energy_detail
                            ));
                        }
                    }
                    None => budget += 1,
                }
            }
            Ok(Err(e)) => {
                other_failures += 1;
                failures.push(format!("seed {seed}: {e}"));
            }
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                other_failures += 1;
                failures.push(format!("seed {seed}: panic: {msg}"));
            }
        }
    }
    let peak = peak_rss_kb();
    let summary = |energy: &mut Vec<f64>| {
        energy.sort_by(f64::total_cmp);
        let pct = |q: f64| {
            energy
                .get(((energy.len() as f64 - 1.0) * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        format!(
            "{} solved scenes: median {:.2e}, 90th percentile {:.2e}, within 0.5 % {}, \
             within 1 % {}, worst {:.2e}",
            energy.len(),
            pct(0.5),
            pct(0.9),
            energy.iter().filter(|&&e| e <= 0.005).count(),
            energy.iter().filter(|&&e| e <= 0.01).count(),
            pct(1.0),
        )
    };
    eprintln!(
        "soak: energy balance over {}; {other_failures} panics or stage errors",
        summary(&mut energy)
    );
    eprintln!(
        "soak: of which with coincident polygons stacked (z-fighting): {}",
        summary(&mut energy_coincident)
    );
    contact_loss.sort_by(f64::total_cmp);
    eprintln!(
        "soak: power lost into contacts (leaves partly under a box's bottom), of emitted: \
         median {:.2e}, worst {:.2e} (seed {}), {} scenes above 1e-4",
        contact_loss
            .get(contact_loss.len() / 2)
            .copied()
            .unwrap_or(0.0),
        worst_contact.0,
        worst_contact.1,
        contact_loss.iter().filter(|&&l| l > 1e-4).count()
    );
    eprintln!(
        "soak: {count} scenes (seeds {first}..{}) in {:.1} s; {polygons} polygons, {leaves} leaves, \
         {elements} elements; {budget} stopped at a budget; worst energy balance {:.3e} (seed {}); \
         slowest scene {:.2} s (seed {}); peak memory (VmHWM) {} MB; {} failures",
        first + count,
        start.elapsed().as_secs_f64(),
        worst.0,
        worst.1,
        slowest.0,
        slowest.1,
        peak.map_or("?".into(), |k| format!("{:.1}", k as f64 / 1024.0)),
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The generator itself is deterministic and makes every kind of scene.
#[test]
fn soak_scenes_are_deterministic_and_varied() {
    let (a, _) = random_scene(7);
    let (b, _) = random_scene(7);
    assert_eq!(a.polygons, b.polygons);
    let kinds: Vec<Enclosure> = (0..40).map(|s| random_scene(s).1).collect();
    for k in [Enclosure::Room, Enclosure::OpenBox, Enclosure::Floor] {
        assert!(kinds.contains(&k), "{k:?} missing");
    }
    for seed in 0..40 {
        let (s, _) = random_scene(seed);
        assert!(!s.emitters().is_empty(), "seed {seed}");
    }
}
