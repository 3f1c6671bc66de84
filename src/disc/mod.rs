//! Discontinuity location (paper §3–4): D0 contacts and the D1/D2 traces of
//! EV/VE visual events of the primary sources, per receiver polygon, in the
//! receiver's 2D frame.

mod cleanup;
mod contact;
mod topology;
mod visibility;
mod wedge;

use std::time::Instant;

use rayon::prelude::*;

use crate::control::{Cancelled, Control};
use crate::geom::{Aabb, DVec2, DVec3};
use crate::scene::{PolygonId, Scene};
use crate::trace::Tracer;

use cleanup::CleanupTolerances;
use visibility::{Context, RawSegment};

/// Order of a discontinuity: the radiosity function itself jumps (D0), or
/// its first (D1) or second (D2) derivative does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Order {
    /// Value discontinuity: contact or intersection of surfaces.
    D0,
    /// First-derivative discontinuity: wedge holding a source edge and a
    /// parallel occluder edge.
    D1,
    /// Second-derivative discontinuity: general EV/VE event.
    D2,
}

impl Order {
    /// "D0", "D1" or "D2".
    pub fn name(self) -> &'static str {
        match self {
            Order::D0 => "D0",
            Order::D1 => "D1",
            Order::D2 => "D2",
        }
    }

    /// Parses "D0", "D1", "D2" (case-insensitive).
    pub fn parse(s: &str) -> Option<Order> {
        match s.to_ascii_uppercase().as_str() {
            "D0" => Some(Order::D0),
            "D1" => Some(Order::D1),
            "D2" => Some(Order::D2),
            _ => None,
        }
    }
}

/// One discontinuity segment on a receiver, in the receiver's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// First end (receiver frame).
    pub a: DVec2,
    /// Second end (receiver frame).
    pub b: DVec2,
    /// Order of the discontinuity.
    pub order: Order,
    /// The primary source whose visual event made it (for D0: the receiver
    /// itself is not a source; this is the touching polygon).
    pub source: PolygonId,
    /// The occluder of the event (for D0: the touching polygon).
    pub occluder: PolygonId,
}

impl Segment {
    /// Length in the receiver's units.
    pub fn length(&self) -> f64 {
        (self.b - self.a).length()
    }
}

/// Counters of a location run (paper §7.1 and the statistics).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiscontinuityStats {
    /// Candidate wedges generated (VE + EV).
    pub wedges_tried: usize,
    /// Wedges that passed the validity tests.
    pub wedges_valid: usize,
    /// Segments found before clean-up.
    pub segments_raw: usize,
    /// Segments kept after clean-up.
    pub segments: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// The discontinuity segments of every polygon of a scene, for a chosen set
/// of primary sources and orders.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiscontinuitySet {
    /// Segments per receiver polygon, indexed by [`PolygonId`], in a
    /// deterministic order.
    pub per_polygon: Vec<Vec<Segment>>,
    /// The primary sources used.
    pub sources: Vec<PolygonId>,
    /// The orders located.
    pub orders: Vec<Order>,
    /// Counters.
    pub stats: DiscontinuityStats,
}

impl DiscontinuitySet {
    /// An empty set for a scene of `n` polygons.
    pub fn empty(n: usize) -> DiscontinuitySet {
        DiscontinuitySet {
            per_polygon: vec![Vec::new(); n],
            ..Default::default()
        }
    }

    /// Total number of segments.
    pub fn count(&self) -> usize {
        self.per_polygon.iter().map(Vec::len).sum()
    }

    /// Number of segments of one order.
    pub fn count_order(&self, order: Order) -> usize {
        self.per_polygon
            .iter()
            .flatten()
            .filter(|s| s.order == order)
            .count()
    }

    /// The segments of one polygon (empty for an unknown id).
    pub fn segments(&self, id: PolygonId) -> &[Segment] {
        self.per_polygon.get(id).map_or(&[], Vec::as_slice)
    }

    /// The world-space ends of a segment of polygon `id`, or `None` for an
    /// unknown polygon.
    pub fn segment_world(scene: &Scene, id: PolygonId, seg: &Segment) -> Option<(DVec3, DVec3)> {
        let p = scene.polygons.get(id)?;
        Some((p.frame.to_world(seg.a), p.frame.to_world(seg.b)))
    }

    /// Every segment with its receiver, in receiver order.
    pub fn iter(&self) -> impl Iterator<Item = (PolygonId, &Segment)> {
        self.per_polygon
            .iter()
            .enumerate()
            .flat_map(|(i, v)| v.iter().map(move |s| (i, s)))
    }

    /// The subset keeping only the given orders.
    pub fn filter_orders(&self, orders: &[Order]) -> DiscontinuitySet {
        DiscontinuitySet {
            per_polygon: self
                .per_polygon
                .iter()
                .map(|v| {
                    v.iter()
                        .filter(|s| orders.contains(&s.order))
                        .copied()
                        .collect()
                })
                .collect(),
            sources: self.sources.clone(),
            orders: self
                .orders
                .iter()
                .filter(|o| orders.contains(o))
                .copied()
                .collect(),
            stats: self.stats.clone(),
        }
    }
}

/// What to locate.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscontinuityOptions {
    /// Primary sources whose EV/VE events are located; `None` means every
    /// emitter of the scene.
    pub sources: Option<Vec<PolygonId>>,
    /// Orders to locate (D0 contacts, D1 and D2 wedges).
    pub orders: Vec<Order>,
    /// Shortest segment kept, relative to the receiver's size (its outline's
    /// bounding-box diagonal); ends closer than this to the receiver's
    /// boundary are snapped onto it. In (0, 0.5).
    pub length_tolerance: f64,
    /// Most VE/EV wedges kept (about 150 bytes each before any is traced):
    /// their count is sources' vertices times the scene's edges, so a
    /// ceiling of lamp tiles over a furnished room can reach 1e8.
    pub max_wedges: usize,
}

impl Default for DiscontinuityOptions {
    fn default() -> Self {
        DiscontinuityOptions {
            sources: None,
            orders: vec![Order::D0, Order::D1, Order::D2],
            length_tolerance: 1e-4,
            max_wedges: 4_000_000,
        }
    }
}

/// Why location failed.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DiscontinuityError {
    /// The user cancelled the run.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
    /// More wedges than [`DiscontinuityOptions::max_wedges`].
    #[error(
        "more than {limit} D1/D2 wedges (source vertices × occluder edges and source edges × \
         occluder vertices); raise max_wedges, or choose fewer primary sources or orders"
    )]
    Budget {
        /// The limit.
        limit: usize,
    },
    /// A source id outside the scene.
    #[error("source {id} does not exist: the scene has {count} polygons (ids 0..{count})")]
    UnknownSource {
        /// The id given.
        id: PolygonId,
        /// Polygons in the scene.
        count: usize,
    },
    /// The tracer was built over another scene.
    #[error(
        "the tracer indexes {tracer} polygons but the scene has {scene}; build it from this scene"
    )]
    TracerMismatch {
        /// Polygons in the tracer.
        tracer: usize,
        /// Polygons in the scene.
        scene: usize,
    },
    /// A tolerance outside its range.
    #[error("length_tolerance is {0}; expected a number in (0, 0.5)")]
    Tolerance(f64),
}

/// Wedges solved between two cancellation checks.
const CHUNK: usize = 512;

/// Relative coincidence tolerance (times the scene size).
const EPS_REL: f64 = 1e-9;

/// Locates the discontinuities of `scene` (paper §3–4): D0 where polygons
/// touch or intersect, and the D1/D2 traces of the VE and EV wedges of the
/// primary sources on the first surfaces they reach, per receiver, cleaned
/// up. The result does not depend on the number of threads.
pub fn locate(
    scene: &Scene,
    tracer: &Tracer,
    options: &DiscontinuityOptions,
    control: &Control,
) -> Result<DiscontinuitySet, DiscontinuityError> {
    let start = Instant::now();
    let n = scene.polygons.len();
    if tracer.len() != n {
        return Err(DiscontinuityError::TracerMismatch {
            tracer: tracer.len(),
            scene: n,
        });
    }
    let lt = options.length_tolerance;
    if !(lt > 0.0 && lt < 0.5) {
        return Err(DiscontinuityError::Tolerance(lt));
    }
    let mut sources = match &options.sources {
        Some(s) => s.clone(),
        None => scene.emitters(),
    };
    if let Some(&id) = sources.iter().find(|&&id| id >= n) {
        return Err(DiscontinuityError::UnknownSource { id, count: n });
    }
    sources.sort_unstable();
    sources.dedup();
    let mut orders = options.orders.clone();
    orders.sort_unstable();
    orders.dedup();
    let want = |o: Order| orders.contains(&o);

    let size = scene.size();
    let eps = EPS_REL * size;
    let sb = scene.bounds();
    let pad = DVec3::splat(1e-6 * size);
    let ctx = Context {
        eps,
        bounds: Aabb {
            min: sb.min - pad,
            max: sb.max + pad,
        },
        size,
    };
    let mut stats = DiscontinuityStats::default();
    let mut raw: Vec<RawSegment> = Vec::new();

    // The wedges are built first so that the progress total (D0 receivers
    // plus wedges) is known from the start.
    let mut wedges = Vec::new();
    if (want(Order::D1) || want(Order::D2)) && !sources.is_empty() {
        let topo = topology::Topology::new(scene, eps);
        let mut counts = wedge::WedgeCounts::default();
        for &s in &sources {
            wedge::wedges_of(
                scene,
                &topo,
                s,
                eps,
                want(Order::D1),
                want(Order::D2),
                &mut counts,
                &mut wedges,
                (options.max_wedges, control),
            )?;
        }
        stats.wedges_tried = counts.tried;
        stats.wedges_valid = counts.valid;
    }
    let d0_units = if want(Order::D0) { n } else { 0 };
    let total = (d0_units + wedges.len()) as u64;
    control.progress("discontinuities", 0, Some(total));

    if want(Order::D0) {
        control.check()?;
        let ids: Vec<PolygonId> = (0..n).collect();
        let mut hugs = Vec::with_capacity(n);
        for chunk in ids.chunks(CHUNK) {
            control.check()?;
            let found: Vec<(PolygonId, Vec<PolygonId>)> = chunk
                .par_iter()
                .map(|&b| (b, contact::hugged_by(scene, tracer, b, eps)))
                .collect();
            hugs.extend(found);
        }
        let hugs = contact::huggers(hugs, n);
        for (ci, chunk) in ids.chunks(CHUNK).enumerate() {
            control.check()?;
            let found: Vec<Vec<RawSegment>> = chunk
                .par_iter()
                .map(|&a| {
                    let mut out = Vec::new();
                    contact::contacts_on(scene, tracer, a, eps, &hugs[a], &mut out);
                    out
                })
                .collect();
            raw.extend(found.into_iter().flatten());
            control.progress(
                "discontinuities",
                ((ci + 1) * CHUNK).min(n) as u64,
                Some(total),
            );
        }
    }

    for (ci, chunk) in wedges.chunks(CHUNK).enumerate() {
        control.check()?;
        let found: Vec<Vec<RawSegment>> = chunk
            .par_iter()
            .map(|w| {
                let mut out = Vec::new();
                visibility::solve_wedge(w, scene, tracer, &ctx, &mut out);
                out
            })
            .collect();
        raw.extend(found.into_iter().flatten());
        control.progress(
            "discontinuities",
            (d0_units + ((ci + 1) * CHUNK).min(wedges.len())) as u64,
            Some(total),
        );
    }
    stats.segments_raw = raw.len();
    control.check()?;

    // Group by receiver, keeping the deterministic generation order.
    let mut per: Vec<Vec<Segment>> = vec![Vec::new(); n];
    for r in raw {
        per[r.receiver].push(r.segment);
    }
    let per_polygon: Vec<Vec<Segment>> = per
        .par_iter()
        .enumerate()
        .map(|(i, segs)| {
            if segs.is_empty() {
                return Ok(Vec::new());
            }
            let outline = &scene.polygons[i].outline;
            let s = outline.size();
            cleanup::clean(
                outline,
                segs,
                CleanupTolerances {
                    collinear: (1e-8 * s).max(eps),
                    length: lt * s,
                },
                control,
            )
        })
        .collect::<Result<_, Cancelled>>()?;
    stats.segments = per_polygon.iter().map(Vec::len).sum();
    stats.seconds = start.elapsed().as_secs_f64();
    Ok(DiscontinuitySet {
        per_polygon,
        sources,
        orders,
        stats,
    })
}
