//! Discontinuity location (paper §3–4): D0 contacts and the D1/D2 traces of
//! EV/VE visual events of the primary sources, per receiver polygon, in the
//! receiver's 2D frame.

use crate::geom::DVec2;
use crate::scene::PolygonId;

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
