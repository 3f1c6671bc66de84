//! The VE and EV wedges of a primary source (paper §3): their generation and
//! the validity tests (the source on one side of the wedge plane, a
//! silhouette edge or vertex of the occluder) and their order (D1 when the
//! plane also holds a source edge and an occluder edge, else D2).

use super::topology::Topology;
use super::{DiscontinuityError, Order};
use crate::control::Control;
use crate::geom::DVec3;
use crate::scene::{PolygonId, Scene};

/// How the rays of a wedge's fan are laid out around its apex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Fan {
    /// VE: rays from the source vertex (the apex) through the points of the
    /// occluder edge `apex + d(u)`; the event lies beyond the edge (`t > 1`),
    /// and anything in the triangle `(apex, apex + d0, apex + d1)` hides it.
    Forward,
    /// EV: rays from the points of the source edge through the occluder
    /// vertex (the apex) with direction `d(u)`; the event lies beyond the
    /// vertex (`t > 0`), and anything in the triangle `(apex, apex − d0,
    /// apex − d1)` (between the vertex and the source edge) hides it.
    Pivot,
}

/// One valid wedge: rays `apex + t·d(u)` with `d(u) = d0 + u (d1 − d0)`,
/// `u ∈ [0, 1]`.
#[derive(Clone, Debug)]
pub(crate) struct Wedge {
    /// The primary source.
    pub source: PolygonId,
    /// A polygon holding the occluder edge or vertex (the first by id).
    pub occluder: PolygonId,
    /// D1 or D2.
    pub order: Order,
    /// Fan apex (the source vertex for VE, the occluder vertex for EV).
    pub apex: DVec3,
    /// Direction at `u = 0`.
    pub d0: DVec3,
    /// Direction at `u = 1`.
    pub d1: DVec3,
    /// Fan layout.
    pub fan: Fan,
    /// Polygons whose trace in the wedge plane is only the generator itself
    /// (the source and the polygons around the occluder edge or vertex).
    pub exclude: Vec<PolygonId>,
}

/// Counts of a wedge enumeration.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WedgeCounts {
    /// Candidate (source feature, occluder feature) pairs considered.
    pub tried: usize,
    /// Pairs that passed the validity tests.
    pub valid: usize,
}

/// Enumerates the valid VE and EV wedges of `source`, in a deterministic
/// order (VE by source vertex then edge, then EV by source edge then
/// vertex), keeping only the wanted orders.
#[allow(clippy::too_many_arguments)]
pub(crate) fn wedges_of(
    scene: &Scene,
    topo: &Topology,
    source: PolygonId,
    eps: f64,
    want_d1: bool,
    want_d2: bool,
    counts: &mut WedgeCounts,
    out: &mut Vec<Wedge>,
    (max_wedges, control): (usize, &Control),
) -> Result<(), DiscontinuityError> {
    // Candidates are sources' vertices × the scene's edges: check the
    // budget as wedges are kept, and cancellation every few thousand tried.
    let tick = |counts: &mut WedgeCounts, kept: usize| -> Result<(), DiscontinuityError> {
        counts.tried += 1;
        if counts.tried.is_multiple_of(4096) {
            control.check()?;
        }
        if kept >= max_wedges {
            return Err(DiscontinuityError::Budget { limit: max_wedges });
        }
        Ok(())
    };
    let s = &scene.polygons[source];
    let sv = &s.vertices;
    let k = sv.len();
    let hs = |x: DVec3| s.frame.height(x);
    let keep = |order: Order| match order {
        Order::D1 => want_d1,
        Order::D2 => want_d2,
        Order::D0 => false,
    };
    // VE: source vertex × occluder edge.
    for i in 0..k {
        let v = sv[i];
        let (prev, next) = (sv[(i + k - 1) % k], sv[(i + 1) % k]);
        for e in &topo.edges {
            let faces: Vec<PolygonId> = e.faces.iter().copied().filter(|&f| f != source).collect();
            if faces.is_empty() {
                continue;
            }
            tick(counts, out.len())?;
            let (mut qa, mut qb) = (topo.vertices[e.a as usize], topo.vertices[e.b as usize]);
            let (ha, hb) = (hs(qa), hs(qb));
            if ha <= eps && hb <= eps {
                continue;
            }
            // Only the part of the edge in front of the source can be lit.
            if ha < 0.0 {
                qa += (qb - qa) * (ha / (ha - hb));
            } else if hb < 0.0 {
                qb += (qa - qb) * (hb / (hb - ha));
            }
            let (d0, d1) = (qa - v, qb - v);
            let n = d0.cross(d1);
            let nl = n.length();
            if nl.is_nan() || nl <= eps * (d0.length() + d1.length()) {
                continue;
            }
            let n = n / nl;
            let h = |x: DVec3| (x - v).dot(n);
            if !one_side(sv.iter().map(|&x| h(x)), eps) {
                continue;
            }
            if faces.len() == 2 {
                let f1 = &scene.polygons[faces[0]];
                let f2 = &scene.polygons[faces[1]];
                let (h1, h2) = (f1.frame.height(v), f2.frame.height(v));
                let silhouette = (h1 > eps && h2 < -eps) || (h1 < -eps && h2 > eps);
                if !silhouette {
                    continue;
                }
            }
            let order = if h(prev).abs() <= eps || h(next).abs() <= eps {
                Order::D1
            } else {
                Order::D2
            };
            counts.valid += 1;
            if !keep(order) {
                continue;
            }
            let mut exclude = faces.clone();
            exclude.push(source);
            out.push(Wedge {
                source,
                occluder: faces[0],
                order,
                apex: v,
                d0,
                d1,
                fan: Fan::Forward,
                exclude,
            });
        }
    }
    // EV: source edge × occluder vertex.
    for j in 0..k {
        let (a, b) = (sv[j], sv[(j + 1) % k]);
        for (wi, corners) in topo.corners.iter().enumerate() {
            if corners.iter().all(|c| c.polygon == source) {
                continue;
            }
            tick(counts, out.len())?;
            let w = topo.vertices[wi];
            if hs(w) <= eps {
                continue;
            }
            let n = (b - a).cross(w - a);
            let nl = n.length();
            if nl.is_nan() || nl <= 0.0 {
                continue;
            }
            let n = n / nl;
            let h = |x: DVec3| (x - w).dot(n);
            let around = corners.iter().filter(|c| c.polygon != source);
            let heights = around.clone().flat_map(|c| {
                [
                    h(topo.vertices[c.prev as usize]),
                    h(topo.vertices[c.next as usize]),
                ]
            });
            if !one_side(heights.clone(), eps) {
                continue;
            }
            let order = if heights.clone().any(|x| x.abs() <= eps) {
                Order::D1
            } else {
                Order::D2
            };
            counts.valid += 1;
            if !keep(order) {
                continue;
            }
            let mut exclude: Vec<PolygonId> = around.map(|c| c.polygon).collect();
            exclude.push(source);
            exclude.sort_unstable();
            exclude.dedup();
            let occluder = exclude
                .iter()
                .copied()
                .find(|&p| p != source)
                .unwrap_or(source);
            out.push(Wedge {
                source,
                occluder,
                order,
                apex: w,
                d0: w - a,
                d1: w - b,
                fan: Fan::Pivot,
                exclude,
            });
        }
    }
    Ok(())
}

/// True when all heights are ≥ −eps or all are ≤ eps.
fn one_side(heights: impl Iterator<Item = f64>, eps: f64) -> bool {
    let (mut pos, mut neg) = (false, false);
    for h in heights {
        pos |= h > eps;
        neg |= h < -eps;
        if pos && neg {
            return false;
        }
    }
    true
}
