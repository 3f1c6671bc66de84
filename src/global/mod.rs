//! The global pass (paper §2, §5): hierarchical radiosity on 2D BSP trees
//! whose nodes are split along discontinuity segments.
//!
//! Every input polygon is the root of a [`Tree`]; initial links
//! ([`crate::linking`]) join the roots; refinement (eq. 2, see
//! [`refine`](self#refinement)) splits receivers or sources until every
//! link's error bound is below ε = tolerance × the brightest reflected radiosity ([`ToleranceScale`]) or its
//! nodes reach the minimum area; gathering and push–pull solve for the
//! radiosity; refine and solve alternate until refinement changes nothing.
//!
//! # Refinement
//!
//! The rule choosing which end of a link to split is documented on the
//! `refine` module: split the receiver when the form-factor variation
//! dominates, the source when its radiosity variation does, and under
//! partial visibility the receiver if it still carries discontinuity
//! segments, else the larger node. A link is accepted when its eq. 2 bound
//! is below ε, when the energy it carries is negligible (ρ B F A_r ≤ ε A_min),
//! or when neither end can be split.
//!
//! # What the local pass uses
//!
//! [`GlobalSolution::hierarchy`] holds the public node arenas: each
//! [`Node`] has its region, [`Node::cut`] and [`Node::children`], its
//! gathering [`Node::links`] (each [`Link`] with F, F_min/F_max, F at the
//! receiver centre, V, V_min/V_max) and its radiosity with leaf bounds
//! [`Node::b_min`]/[`Node::b_max`]. [`GlobalSolution::path_links`] walks
//! root → leaf (the paper's Shade, Figure 5).

mod link;
mod node;
mod query;
mod refine;
mod solve;
mod stats;

pub use link::{Link, LinkEnd, NodeIndex, NodeRef, estimate_link, estimate_visibility};
pub use node::{Node, Subdivision, Tree};
pub use query::visibility_in;
pub use solve::SOURCE_DESCENT;
pub use stats::GlobalStats;

use crate::control::{Cancelled, Control};
use crate::disc::DiscontinuitySet;
use crate::formfactor::MAX_VISIBILITY_RAYS;
use crate::geom::{ConvexPolygon2, DVec2};
use crate::linking::{InitialLinks, LinkingOptions, initial_links};
use crate::scene::{PolygonId, Scene, Spectrum};
use crate::trace::Tracer;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Why a global pass (or initial linking) stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GlobalError {
    /// The user cancelled.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
    /// A budget was exceeded before the solution converged.
    #[error(
        "the global pass needs more than {limit} {what}; raise max_{what} or relax the accuracy (larger tolerance or min_area)"
    )]
    Budget {
        /// "nodes" or "links".
        what: &'static str,
        /// The limit that was hit.
        limit: usize,
    },
    /// The leaves' gather rows (each leaf gathers every link of its
    /// ancestors) would exceed [`GATHER_ENTRIES_PER_LINK`] × `max_links`.
    #[error(
        "the global pass's gather rows need {entries} entries, more than {limit} (a leaf gathers \
         every link of its ancestors); raise max_links or relax the accuracy (larger tolerance \
         or min_area)"
    )]
    GatherBudget {
        /// Entries the rows would hold.
        entries: usize,
        /// The limit.
        limit: usize,
    },
    /// An option is out of range.
    #[error("option `{name}`: {message}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// What was expected and what was given.
        message: String,
    },
    /// Initial links made for another scene.
    #[error("the initial links cover {got} polygons but the scene has {expected}")]
    LinksMismatch {
        /// Polygons in the scene.
        expected: usize,
        /// Receivers in the links.
        got: usize,
    },
}

/// Accuracy presets: (tolerance, minimum node area relative to the scene).
///
/// The tolerance bounds every link's eq. 2 term relative to the brightest
/// reflected radiosity ([`ToleranceScale`]). That bound is conservative: it
/// charges each link its whole variation over the receiver. The presets are
/// calibrated on the paper's exhibit room (Table 1: 97 / 425 / 3,044 leaves
/// at low / medium / high), where they give 201 / 877 / 2,420 leaves; in the
/// closed-cube furnace the leaf radiosities are then within 5e-4 of exact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Accuracy {
    /// tolerance 0.5, min_area 1e-4 × size².
    Low,
    /// tolerance 0.3, min_area 2e-5 × size².
    #[default]
    Medium,
    /// tolerance 0.2, min_area 4e-6 × size².
    High,
}

impl Accuracy {
    /// (tolerance relative to the brightest reflected radiosity, min_area as
    /// a fraction of the squared scene size).
    pub fn preset(self) -> (f64, f64) {
        match self {
            Accuracy::Low => (0.5, 1e-4),
            Accuracy::Medium => (0.3, 2e-5),
            Accuracy::High => (0.2, 4e-6),
        }
    }

    /// Parses "low", "medium", "high" (case-insensitive).
    pub fn parse(s: &str) -> Option<Accuracy> {
        match s.to_ascii_lowercase().as_str() {
            "low" => Some(Accuracy::Low),
            "medium" => Some(Accuracy::Medium),
            "high" => Some(Accuracy::High),
            _ => None,
        }
    }
}

/// Options of the global pass. Every field has a default; `tolerance` and
/// `min_area` override the preset's.
#[derive(Clone, Debug, PartialEq)]
pub struct GlobalOptions {
    /// The preset.
    pub accuracy: Accuracy,
    /// Link error tolerance relative to the brightest reflected radiosity
    /// ([`ToleranceScale`]).
    pub tolerance: Option<f64>,
    /// Minimum node area in the scene's units (m²).
    pub min_area: Option<f64>,
    /// Discontinuity-driven or regular splits.
    pub subdivision: Subdivision,
    /// Initial linking options (primary sources, culling, rays). When the
    /// primary sources are not given, those of the discontinuity set are
    /// used, else the emitters.
    pub linking: LinkingOptions,
    /// Rays per visibility estimate of refined links.
    pub visibility_rays: u32,
    /// Rays per visibility estimate of the partially visible links that
    /// carry significant light once refinement is done (0: keep the
    /// refinement's estimates). 16 rays leave ±10 % noise on V; on the
    /// Cornell box at medium that was a 12 % error in the floor's average.
    pub final_visibility_rays: u32,
    /// Most nodes in all trees together.
    pub max_nodes: usize,
    /// Most links in all trees together.
    pub max_links: usize,
    /// Most refine/solve iterations.
    pub max_iterations: usize,
    /// A solve stops when its estimated remaining error (the last sweep's
    /// largest leaf change extrapolated over the geometric tail of the
    /// Jacobi iteration) is below this fraction of the tolerance scale
    /// ([`ToleranceScale`]). Independent of `tolerance`: a coarse mesh
    /// still gets a converged solve.
    pub solve_fraction: f64,
    /// Most gather sweeps per solve.
    pub max_sweeps: usize,
}

impl Default for GlobalOptions {
    fn default() -> Self {
        GlobalOptions {
            accuracy: Accuracy::Medium,
            tolerance: None,
            min_area: None,
            subdivision: Subdivision::Discontinuity,
            linking: LinkingOptions::default(),
            visibility_rays: 16,
            final_visibility_rays: 256,
            max_nodes: 2_000_000,
            max_links: 8_000_000,
            max_iterations: 30,
            solve_fraction: 1e-4,
            max_sweeps: 500,
        }
    }
}

impl GlobalOptions {
    /// Options with a preset.
    pub fn with_accuracy(accuracy: Accuracy) -> GlobalOptions {
        GlobalOptions {
            accuracy,
            ..Default::default()
        }
    }

    /// The tolerance in effect.
    pub fn resolved_tolerance(&self) -> f64 {
        self.tolerance.unwrap_or(self.accuracy.preset().0)
    }

    /// The minimum node area in effect for `scene`.
    pub fn resolved_min_area(&self, scene: &Scene) -> f64 {
        self.min_area.unwrap_or_else(|| {
            let s = scene.size();
            self.accuracy.preset().1 * s * s
        })
    }

    fn validate(&self) -> Result<(), GlobalError> {
        let bad =
            |name: &'static str, message: String| Err(GlobalError::InvalidOption { name, message });
        let t = self.resolved_tolerance();
        if !(t > 0.0 && t.is_finite()) {
            return bad("tolerance", format!("expected a finite value > 0, got {t}"));
        }
        if let Some(a) = self.min_area
            && !(a >= 0.0 && a.is_finite())
        {
            return bad("min_area", format!("expected a finite value ≥ 0, got {a}"));
        }
        for (name, rays) in [
            ("visibility_rays", self.visibility_rays),
            ("final_visibility_rays", self.final_visibility_rays),
        ] {
            if rays > MAX_VISIBILITY_RAYS || (rays == 0 && name == "visibility_rays") {
                return bad(
                    name,
                    format!("expected 1 to {MAX_VISIBILITY_RAYS} rays, got {rays}"),
                );
            }
        }
        if self.max_iterations == 0 || self.max_sweeps == 0 {
            return bad(
                "max_iterations",
                "expected at least 1 iteration and sweep".into(),
            );
        }
        if !(self.solve_fraction > 0.0 && self.solve_fraction <= 1.0) {
            return bad(
                "solve_fraction",
                format!("expected a value in (0, 1], got {}", self.solve_fraction),
            );
        }
        Ok(())
    }
}

/// Gather-row entries allowed per link of the `max_links` budget (about 40
/// bytes each against a link's 140; 128 million entries, some 5 GB, at
/// the default): the gallery at medium has 2.7 entries per link it holds
/// (996,283 for 370,031), the exhibit room at high 18.9 (105,498 for 5,584).
pub const GATHER_ENTRIES_PER_LINK: usize = 16;

/// The radiosity a relative tolerance refers to.
///
/// The brightest *reflected* radiosity of the first solve (initial links
/// only): a lighting designer's "1 % of the brightest lit surface". The
/// brightest source exitance, the obvious alternative, makes the same
/// tolerance mean very different things in different scenes: small bright
/// luminaires (the exhibit room's, E = 60, lighting walls to B ≈ 0.3) would
/// never refine at 1 % of E, while a furnace (E = 1, B = 2) refines to the
/// minimum area. The exitance is the fallback when nothing reflects light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ToleranceScale {
    /// Largest ρ·H (radiosity minus emission) of any leaf, largest channel.
    Reflected(f64),
    /// Largest exitance of any emitter (nothing reflected any light).
    Exitance(f64),
}

impl ToleranceScale {
    /// The radiosity value.
    pub fn value(self) -> f64 {
        match self {
            ToleranceScale::Reflected(v) | ToleranceScale::Exitance(v) => v,
        }
    }

    fn of(hierarchy: &Hierarchy, emission: &[Spectrum]) -> Option<ToleranceScale> {
        let best = hierarchy.brightest_reflected(emission);
        (best > 0.0 && best.is_finite()).then_some(ToleranceScale::Reflected(best))
    }
}

/// The smallest polygon lying face to face on another, as a fraction of
/// the other's area, that the hierarchy splits around
/// ([`Hierarchy::split_contacts`]): a smaller one is accounted for by area
/// ([`Tree::cover_by_area`]), as splitting around the gallery floors'
/// hundreds of small feet and bases made its global pass 1.7× slower.
pub const CONTACT_SPLIT_AREA: f64 = 0.01;

/// The BSP trees of all polygons, indexed by [`PolygonId`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hierarchy {
    /// One tree per input polygon.
    pub trees: Vec<Tree>,
}

impl Hierarchy {
    /// One root per polygon holding its discontinuity segments (clipped),
    /// no links, radiosity = emission.
    pub fn new(scene: &Scene, discontinuities: Option<&DiscontinuitySet>) -> Hierarchy {
        let trees = scene
            .polygons
            .par_iter()
            .enumerate()
            .map(|(id, p)| {
                let segs = discontinuities.map_or(&[][..], |d| d.segments(id));
                let mut t = Tree::new(id, p.frame, p.outline.clone(), segs);
                let root = &mut t.nodes[0];
                root.radiosity = p.material.emission;
                root.b_min = p.material.emission;
                root.b_max = p.material.emission;
                t
            })
            .collect();
        Hierarchy { trees }
    }

    /// Splits every tree around the polygons lying face to face on it
    /// ([`Tracer::contacts`], [`Tree::split_around`]), so that the parts
    /// they cover are leaves of their own, which gather and send nothing;
    /// those below [`CONTACT_SPLIT_AREA`] of its area are accounted for by
    /// area instead ([`Tree::cover_by_area`]). Returns the number of splits.
    pub fn split_contacts(&mut self, scene: &Scene, tracer: &Tracer) -> usize {
        self.trees
            .par_iter_mut()
            .enumerate()
            .map(|(id, t)| {
                let mut splits = 0;
                let mut small = Vec::new();
                for &c in tracer.contacts(id) {
                    let Some(q) = scene.polygons.get(c) else {
                        continue;
                    };
                    let mut points: Vec<DVec2> =
                        q.vertices.iter().map(|&v| t.frame.to_local(v)).collect();
                    // Facing the other way, it winds clockwise in this frame.
                    if ConvexPolygon2::new(points.clone()).area() < 0.0 {
                        points.reverse();
                    }
                    let contact = ConvexPolygon2::new(points);
                    if q.area < CONTACT_SPLIT_AREA * scene.polygons[id].area {
                        small.push(contact);
                    } else {
                        splits += t.split_around(&contact);
                    }
                }
                t.cover_by_area(small);
                splits
            })
            .sum()
    }

    /// The largest reflected radiosity (radiosity minus `emission`, largest
    /// channel) of any leaf; 0 when nothing reflects light.
    pub fn brightest_reflected(&self, emission: &[Spectrum]) -> f64 {
        let mut best = 0.0f64;
        for (t, e) in self.trees.iter().zip(emission) {
            for n in t.nodes.iter().filter(|n| n.is_leaf()) {
                best = best.max((n.radiosity - *e).max_channel());
            }
        }
        best
    }

    /// A node.
    pub fn node(&self, r: NodeRef) -> Option<&Node> {
        self.trees.get(r.polygon)?.nodes.get(r.node as usize)
    }

    /// Nodes of all trees.
    pub fn node_count(&self) -> usize {
        self.trees.iter().map(|t| t.nodes.len()).sum()
    }

    /// Links of all trees.
    pub fn link_count(&self) -> usize {
        self.trees
            .iter()
            .flat_map(|t| &t.nodes)
            .map(|n| n.links.len())
            .sum()
    }
}

/// The result of the global pass: everything the local pass and the
/// queries need.
#[derive(Clone, Debug, PartialEq)]
pub struct GlobalSolution {
    /// The trees, with links and radiosities.
    pub hierarchy: Hierarchy,
    /// The primary sources (sorted).
    pub primary_sources: Vec<PolygonId>,
    /// Fully occluded initial links with a primary source at one end
    /// (root to root): not gathered, kept so exact visibility can revisit
    /// them.
    pub occluded_primary: Vec<Link>,
    /// Reflectance per polygon.
    pub reflectance: Vec<Spectrum>,
    /// Emission per polygon.
    pub emission: Vec<Spectrum>,
    /// Tolerance used (relative).
    pub tolerance: f64,
    /// Absolute link error threshold ε = tolerance × [`Self::tolerance_scale`].
    pub epsilon: f64,
    /// The radiosity the tolerance is relative to.
    pub tolerance_scale: ToleranceScale,
    /// Minimum node area used.
    pub min_area: f64,
    /// Subdivision mode used.
    pub subdivision: Subdivision,
    /// Per polygon, the visibility its leaves have of the sources of
    /// significant partial links held by their ancestors, as the last
    /// gather used it: sorted ((leaf, node holding the link, link index),
    /// V). The local pass's stored visibility is this where it exists, so
    /// a box's footprint does not receive the visibility its ancestor node
    /// averaged over the floor around it.
    pub leaf_visibility: Vec<Vec<LeafVisibility>>,
    /// Statistics.
    pub stats: GlobalStats,
}

/// One entry of [`GlobalSolution::leaf_visibility`]: ((leaf, node holding
/// the link, link index), V).
pub type LeafVisibility = ((NodeIndex, NodeIndex, u32), f64);

/// Runs initial linking, then [`global_pass_with_links`].
///
/// The scene is solved as given: coincident overlapping polygons light
/// both copies unless [`Scene::stack_coincident`] has put one on the other
/// (the OBJ importer and the script layer do).
pub fn global_pass(
    scene: &Scene,
    tracer: &Tracer,
    discontinuities: Option<&DiscontinuitySet>,
    options: &GlobalOptions,
    control: &Control,
) -> Result<GlobalSolution, GlobalError> {
    options.validate()?;
    let mut lopts = options.linking.clone();
    lopts.max_links = options.max_links;
    if lopts.primary_sources.is_none()
        && let Some(d) = discontinuities.filter(|d| !d.sources.is_empty())
    {
        lopts.primary_sources = Some(d.sources.clone());
    }
    let links = initial_links(scene, tracer, &lopts, control)?;
    global_pass_with_links(scene, tracer, &links, discontinuities, options, control)
}

/// The global pass from given initial links (reuse one linking for several
/// settings).
pub fn global_pass_with_links(
    scene: &Scene,
    tracer: &Tracer,
    links: &InitialLinks,
    discontinuities: Option<&DiscontinuitySet>,
    options: &GlobalOptions,
    control: &Control,
) -> Result<GlobalSolution, GlobalError> {
    let start = Instant::now();
    options.validate()?;
    control.progress("global pass", 0, None);
    let n = scene.polygons.len();
    if links.per_receiver.len() != n {
        return Err(GlobalError::LinksMismatch {
            expected: n,
            got: links.per_receiver.len(),
        });
    }
    let tolerance = options.resolved_tolerance();
    let min_area = options.resolved_min_area(scene);
    let mode = options.subdivision;
    let reflectance: Vec<Spectrum> = scene
        .polygons
        .iter()
        .map(|p| p.material.reflectance)
        .collect();
    let emission: Vec<Spectrum> = scene.polygons.iter().map(|p| p.material.emission).collect();

    let mut hierarchy = Hierarchy::new(scene, discontinuities);
    for (t, l) in hierarchy.trees.iter_mut().zip(&links.per_receiver) {
        t.nodes[0].links = l.clone();
    }
    let mut stats = GlobalStats {
        input_polygons: n,
        discontinuity_segments: hierarchy
            .trees
            .iter()
            .map(|t| t.nodes[0].segments.len())
            .sum(),
        initial_links: links.stats.initial_links,
        links_after_culling: links.count(),
        seconds_linking: links.stats.seconds,
        seconds_setup: start.elapsed().as_secs_f64(),
        ..Default::default()
    };
    // A discontinuity-meshing feature (the contact outline is a D0 line):
    // plain HR, the paper's baseline, subdivides regularly only.
    if mode == Subdivision::Discontinuity {
        hierarchy.split_contacts(scene, tracer);
    }

    // The first solve uses the initial links only; it gives the oracle real
    // source radiosities and fixes the radiometric scale of ε.
    let mut rows: Vec<Option<Vec<solve::LeafRow>>> = vec![None; n];
    let bootstrap = ToleranceScale::Exitance(scene.brightest_exitance());
    let emitted = scene.emitted_power();
    let row_rays = AtomicU64::new(0);
    let first_solve = |hierarchy: &mut Hierarchy,
                       rows: &mut [Option<Vec<solve::LeafRow>>],
                       stats: &mut GlobalStats| {
        solve_all(
            hierarchy,
            rows,
            &reflectance,
            &emission,
            options.solve_fraction * bootstrap.value(),
            min_area,
            solve::Descent::never(tracer, &row_rays, emitted),
            options,
            control,
            stats,
        )
    };
    first_solve(&mut hierarchy, &mut rows, &mut stats)?;
    let mut scale = ToleranceScale::of(&hierarchy, &emission).unwrap_or(bootstrap);
    // The scale is only as good as the first solve's visibilities. A
    // partial link whose rays all found V = 0 but which, visible, would
    // light its receiver above the scale may be what sets the scale: left
    // dark, ε comes out orders of magnitude too small and refinement runs to
    // the minimum area wherever light falls. Such links are tested again
    // with many more rays and the first solve is repeated.
    let dark = resample_visibility(
        scene,
        tracer,
        &mut hierarchy,
        &mut rows,
        &reflectance,
        Significance {
            radiosity: scale.value(),
            emitted,
            dark_only: true,
        },
        RETEST_RAYS,
        min_area,
        solve::Descent::never(tracer, &row_rays, emitted),
        control,
    )?;
    if dark > 0 {
        first_solve(&mut hierarchy, &mut rows, &mut stats)?;
        scale = ToleranceScale::of(&hierarchy, &emission).unwrap_or(bootstrap);
    }
    let epsilon = tolerance * scale.value();
    let solve_threshold = options.solve_fraction * scale.value();
    let descent = solve::Descent::new(tracer, &row_rays, solve::SOURCE_DESCENT * epsilon, emitted);
    for _ in 0..options.max_iterations {
        control.check()?;
        let t0 = Instant::now();
        let changed = refine_all(
            scene,
            tracer,
            &mut hierarchy,
            &mut rows,
            &reflectance,
            epsilon,
            min_area,
            mode,
            options,
            control,
        )?;
        stats.seconds_refine += t0.elapsed().as_secs_f64();
        stats.refinement_iterations += 1;
        if !changed {
            break;
        }
        solve_all(
            &mut hierarchy,
            &mut rows,
            &reflectance,
            &emission,
            solve_threshold,
            min_area,
            descent,
            options,
            control,
            &mut stats,
        )?;
        control.progress("global pass", stats.refinement_iterations as u64, None);
    }
    let t2 = Instant::now();
    stats.visibility_resampled = dark
        + resample_visibility(
            scene,
            tracer,
            &mut hierarchy,
            &mut rows,
            &reflectance,
            Significance {
                radiosity: 0.05 * epsilon,
                emitted,
                dark_only: false,
            },
            options.final_visibility_rays,
            min_area,
            descent,
            control,
        )?;
    stats.seconds_refine += t2.elapsed().as_secs_f64();
    // Rows descend sources by the radiosities of the solve before them
    // (solve::SOURCE_DESCENT); rows cached since an early iteration saw
    // sources still dark, so the last solve descends every row again (the
    // geometric factors, most of a row's cost, are kept).
    {
        let t3 = Instant::now();
        let snapshot = refine::Snapshot::take(&hierarchy.trees, min_area);
        hierarchy
            .trees
            .par_iter()
            .zip(rows.par_iter_mut())
            .enumerate()
            .for_each(|(p, (t, r))| {
                if let Some(r) = r {
                    solve::redescend(t, reflectance[p], r, &snapshot, descent);
                }
            });
        // Building rows is the solve's cost (`solve_all` times its own).
        stats.seconds_solve += t3.elapsed().as_secs_f64();
        solve_all(
            &mut hierarchy,
            &mut rows,
            &reflectance,
            &emission,
            solve_threshold,
            min_area,
            descent,
            options,
            control,
            &mut stats,
        )?;
    }
    stats.converged = stats.final_change <= solve_threshold;
    stats.row_rays = row_rays.load(Ordering::Relaxed);
    // The final report (done = total) ends the stage's spinner.
    let iterations = stats.refinement_iterations as u64;
    control.progress("global pass", iterations, Some(iterations));

    let mut leaf_depth = 0u64;
    for t in &hierarchy.trees {
        for nd in &t.nodes {
            stats.total_nodes += 1;
            stats.total_links += nd.links.len();
            stats.node_bytes += std::mem::size_of::<Node>()
                + nd.region.points.capacity() * std::mem::size_of::<crate::geom::DVec2>()
                + nd.segments.capacity() * std::mem::size_of::<crate::disc::Segment>();
            stats.link_bytes += nd.links.capacity() * std::mem::size_of::<Link>();
            if nd.is_leaf() {
                stats.leaf_nodes += 1;
                leaf_depth += nd.depth as u64;
            }
        }
    }
    stats.average_depth = if stats.leaf_nodes > 0 {
        leaf_depth as f64 / stats.leaf_nodes as f64
    } else {
        0.0
    };
    stats.seconds_total = start.elapsed().as_secs_f64() + stats.seconds_linking;
    let leaf_visibility = rows
        .iter()
        .map(|r| r.as_deref().map_or_else(Vec::new, solve::leaf_visibilities))
        .collect();
    Ok(GlobalSolution {
        hierarchy,
        primary_sources: links.primary_sources.clone(),
        occluded_primary: links.occluded_primary.clone(),
        reflectance,
        emission,
        tolerance,
        epsilon,
        tolerance_scale: scale,
        min_area,
        subdivision: mode,
        leaf_visibility,
        stats,
    })
}

/// A partial link's share of the emitted power above which its visibility
/// is resampled whatever the tolerance. At the coarse presets a lamp's
/// link to a floor left whole is far below the radiosity criterion yet
/// carries a fifth of the scene's power, and 16 rays leave its V ±10 %:
/// random rooms missed their energy balance by up to 3 % that way.
pub(crate) const SIGNIFICANT_POWER: f64 = 2e-3;

/// Rays of a second visibility test of a link whose first rays all found
/// V = 0 (before the power boost, as the final visibility rays): initial
/// linking's primary pairs and the links that could set the tolerance
/// scale.
pub(crate) const RETEST_RAYS: u32 = 256;

/// The share of the emitted power per which a resampled link gets its rays
/// again (at most [`MAX_RAY_BOOST`] times): the noise of 256 rays, ±3 % on
/// V, is then ±0.3 % of the emitted power or less per link.
const POWER_PER_RAY_SET: f64 = 0.01;

/// Most multiples of the final visibility rays one link gets.
const MAX_RAY_BOOST: f64 = 64.0;

/// How many times the final visibility rays a link carrying `share` of the
/// emitted power gets: 1 from [`SIGNIFICANT_POWER`], then one more set
/// per [`POWER_PER_RAY_SET`], at most [`MAX_RAY_BOOST`].
pub(crate) fn ray_boost(share: f64) -> f64 {
    (share / POWER_PER_RAY_SET).clamp(1.0, MAX_RAY_BOOST)
}

/// Which partial links [`resample_visibility`] re-estimates.
#[derive(Clone, Copy, Debug)]
struct Significance {
    /// Radiosity a link can deliver, ρ B_max F_max.
    radiosity: f64,
    /// The scene's emitted power (largest channel), which the power a link
    /// delivers, A_r F B_max, is measured against.
    emitted: f64,
    /// Only partial links whose rays all found V = 0 and that, visible,
    /// would deliver ρ B_max F of at least `radiosity` on average: the
    /// check of the tolerance scale.
    dark_only: bool,
}

/// Re-estimates, with `rays` rays, the visibility of every link not proven
/// fully visible that is `significant` by what it could deliver; returns
/// how many. Refinement needs only a coarse V to classify; the gather needs
/// an accurate one.
///
/// Links whose first rays were all blocked are among them: left at V = 0
/// while the partial ones were re-estimated, they biased the gather low
/// (a link of true V is kept at 0 with probability (1 − V)¹⁶, 18 % at
/// V = 0.1). Random rooms lost up to 2 % of their power that way; a floor
/// lit through a narrow slit, all of it. One found visible after all
/// becomes partial, and its origins join the cached rows.
#[allow(clippy::too_many_arguments)]
fn resample_visibility(
    scene: &Scene,
    tracer: &Tracer,
    hierarchy: &mut Hierarchy,
    rows: &mut [Option<Vec<solve::LeafRow>>],
    reflectance: &[Spectrum],
    significant: Significance,
    rays: u32,
    min_area: f64,
    descent: solve::Descent<'_>,
    control: &Control,
) -> Result<usize, GlobalError> {
    if rays == 0 {
        return Ok(0);
    }
    // Outlines, radiosity bounds and normals as the rows' sources see them.
    let snapshot = refine::Snapshot::take(&hierarchy.trees, min_area);
    let snapshot = &snapshot;
    let counts = hierarchy
        .trees
        .par_iter_mut()
        .zip(rows.par_iter_mut())
        .enumerate()
        .map(|(p, (tree, rows))| -> Result<usize, GlobalError> {
            control.check()?;
            let rho = reflectance[p];
            let mut count = 0;
            let mut reopened = Vec::new();
            for (i, node) in tree.nodes.iter_mut().enumerate() {
                for (k, link) in node.links.iter_mut().enumerate() {
                    if link.visibility == crate::formfactor::Visibility::Full {
                        continue;
                    }
                    let b = snapshot.view(link.source).b_max;
                    let share = if significant.emitted > 0.0 {
                        node.area * link.f * b.max_channel() / significant.emitted
                    } else {
                        0.0
                    };
                    if significant.dark_only {
                        if link.visibility != crate::formfactor::Visibility::Partial
                            || link.v > 0.0
                            || (rho * b).max_channel() * link.f < significant.radiosity
                        {
                            continue;
                        }
                    } else if (rho * b).max_channel() * link.f_max < significant.radiosity
                        && share < SIGNIFICANT_POWER
                    {
                        continue;
                    }
                    let boost = ray_boost(share);
                    let v = estimate_visibility(
                        scene,
                        tracer,
                        LinkEnd {
                            node: link.receiver,
                            outline: &snapshot.trees[p][i].outline,
                            normal: snapshot.normals[p],
                        },
                        LinkEnd {
                            node: link.source,
                            outline: &snapshot.view(link.source).outline,
                            normal: snapshot.normals[link.source.polygon],
                        },
                        (f64::from(rays) * boost) as u32,
                    );
                    if link.visibility == crate::formfactor::Visibility::Occluded {
                        if v.class != crate::formfactor::Visibility::Occluded {
                            link.visibility = crate::formfactor::Visibility::Partial;
                            link.v = v.v;
                            link.v_min = 0.0;
                            link.v_max = 1.0;
                            reopened.push((i as NodeIndex, k as u32));
                        }
                    } else if v.class == crate::formfactor::Visibility::Partial {
                        link.v = v.v;
                    } else {
                        // All rays blocked: the first estimate saw a gap, so
                        // keep the link but with the finer estimate's V.
                        link.v = v.v.min(link.v);
                    }
                    count += 1;
                }
            }
            if count > 0
                && let Some(rows) = rows
            {
                if !reopened.is_empty() {
                    solve::add_origins(tree, rows, &reopened, snapshot, descent);
                }
                solve::refresh_visibility(tree, rows);
            }
            Ok(count)
        })
        .collect::<Result<Vec<usize>, GlobalError>>()?;
    Ok(counts.into_iter().sum())
}

/// Refinement passes until nothing changes; true when any link changed.
#[allow(clippy::too_many_arguments)]
fn refine_all(
    scene: &Scene,
    tracer: &Tracer,
    hierarchy: &mut Hierarchy,
    rows: &mut [Option<Vec<solve::LeafRow>>],
    reflectance: &[Spectrum],
    epsilon: f64,
    min_area: f64,
    mode: Subdivision,
    options: &GlobalOptions,
    control: &Control,
) -> Result<bool, GlobalError> {
    let mut any = false;
    // Each pass can only deepen sources by one level, so the depth of the
    // trees (bounded by min_area) bounds the passes; the cap is a guard.
    for _ in 0..256 {
        control.check()?;
        let snapshot = refine::Snapshot::take(&hierarchy.trees, min_area);
        let total_nodes = hierarchy.node_count();
        let link_counts: Vec<usize> = hierarchy
            .trees
            .iter()
            .map(|t| t.nodes.iter().map(|n| n.links.len()).sum())
            .collect();
        // Trees without reflectance keep their links; the others decide
        // theirs again and count them into `links_total` as they go.
        let kept_links: usize = link_counts
            .iter()
            .zip(reflectance.iter())
            .filter(|(_, rho)| rho.max_channel() <= 0.0)
            .map(|(&n, _)| n)
            .sum();
        let nodes_total = std::sync::atomic::AtomicUsize::new(total_nodes);
        let links_total = std::sync::atomic::AtomicUsize::new(kept_links);
        let outcomes: Vec<refine::PassOutcome> = hierarchy
            .trees
            .par_iter_mut()
            .enumerate()
            .map(|(p, tree)| {
                control.check()?;
                let ctx = refine::RefineContext {
                    scene,
                    tracer,
                    snapshot: &snapshot,
                    epsilon,
                    min_area,
                    mode,
                    rays: options.visibility_rays,
                    nodes: &nodes_total,
                    links: &links_total,
                    budget: (options.max_nodes, options.max_links),
                    control,
                };
                refine::refine_tree(tree, reflectance[p], &ctx)
            })
            .collect::<Result<_, GlobalError>>()?;
        let mut requests: Vec<NodeRef> = Vec::new();
        let mut changed = false;
        for (p, o) in outcomes.into_iter().enumerate() {
            if o.changed {
                rows[p] = None;
            }
            changed |= o.changed;
            requests.extend(o.requests);
        }
        requests.sort_unstable();
        requests.dedup();
        for r in &requests {
            hierarchy.trees[r.polygon].subdivide(r.node, min_area, mode);
            rows[r.polygon] = None;
        }
        let nodes = hierarchy.node_count();
        if nodes > options.max_nodes {
            return Err(GlobalError::Budget {
                what: "nodes",
                limit: options.max_nodes,
            });
        }
        if hierarchy.link_count() > options.max_links {
            return Err(GlobalError::Budget {
                what: "links",
                limit: options.max_links,
            });
        }
        any |= changed || !requests.is_empty();
        if !changed && requests.is_empty() {
            break;
        }
    }
    Ok(any)
}

/// Gather/push–pull sweeps until the estimated remaining error is below
/// `threshold`; adds the sweeps and seconds to `stats` and records that
/// estimate as its final change.
///
/// Jacobi converges geometrically: with r the ratio of successive largest
/// changes, the error left after a change d is about d·r/(1 − r). Stopping
/// on d alone left 20 % of the Cornell box's interreflection unconverged
/// (r ≈ 0.7 there; measured against Mitsuba 3).
#[allow(clippy::too_many_arguments)]
fn solve_all(
    hierarchy: &mut Hierarchy,
    rows: &mut [Option<Vec<solve::LeafRow>>],
    reflectance: &[Spectrum],
    emission: &[Spectrum],
    threshold: f64,
    min_area: f64,
    descent: solve::Descent<'_>,
    options: &GlobalOptions,
    control: &Control,
    stats: &mut GlobalStats,
) -> Result<(), GlobalError> {
    let start = Instant::now();
    // Rows are cached between solves: only trees whose nodes or links
    // changed are rebuilt (most trees keep theirs across iterations).
    if rows.iter().any(Option::is_none) {
        let limit = options.max_links.saturating_mul(GATHER_ENTRIES_PER_LINK);
        let entries = hierarchy
            .trees
            .iter()
            .fold(0usize, |sum, t| sum.saturating_add(solve::row_entries(t)));
        if entries > limit {
            return Err(GlobalError::GatherBudget { entries, limit });
        }
        let snapshot = refine::Snapshot::take(&hierarchy.trees, min_area);
        hierarchy
            .trees
            .par_iter()
            .zip(rows.par_iter_mut())
            .enumerate()
            .filter(|(_, (_, r))| r.is_none())
            .try_for_each(|(p, (t, r))| {
                control.check()?;
                *r = Some(solve::leaf_rows(t, reflectance[p], &snapshot, descent));
                Ok::<(), GlobalError>(())
            })?;
    }
    let mut change = f64::INFINITY;
    let mut remaining = f64::INFINITY;
    let mut last = f64::INFINITY;
    let mut sweeps = 0;
    while sweeps < options.max_sweeps {
        control.check()?;
        let previous: Vec<Vec<Spectrum>> = hierarchy
            .trees
            .par_iter()
            .map(|t| t.nodes.iter().map(|n| n.radiosity).collect())
            .collect();
        change = hierarchy
            .trees
            .par_iter_mut()
            .zip(&*rows)
            .enumerate()
            .map(|(p, (t, r))| {
                let r = r.as_deref().unwrap_or_default();
                solve::sweep_tree(t, r, reflectance[p], emission[p], &previous)
            })
            .collect::<Vec<f64>>()
            .into_iter()
            .fold(0.0, f64::max);
        sweeps += 1;
        remaining = if sweeps == 1 || !last.is_finite() || change >= last {
            if change == 0.0 { 0.0 } else { f64::INFINITY }
        } else {
            let r = change / last;
            change * r / (1.0 - r)
        };
        last = change;
        if remaining.max(change) <= threshold {
            break;
        }
    }
    stats.seconds_solve += start.elapsed().as_secs_f64();
    stats.solve_sweeps += sweeps;
    stats.final_change = remaining.min(f64::MAX).max(change);
    Ok(())
}
