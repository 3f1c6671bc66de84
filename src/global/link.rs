//! Links: the interactions between nodes (paper §2 and §5). A link lives on
//! its receiver node and stores the form factor and visibility estimates
//! with the bounds the refinement oracle (eq. 2) and the local pass's error
//! bounds (eqs. 2–4) need.

use crate::formfactor::{
    self, FormFactorEstimate, VisNode, Visibility, VisibilityEstimate, seed_from,
};
use crate::geom::DVec3;
use crate::scene::{PolygonId, Scene};
use crate::trace::Tracer;

/// Index of a node in its polygon's arena ([`super::Tree::nodes`]); the
/// root is 0.
pub type NodeIndex = u32;

/// A node of the hierarchy: the polygon and the node's index in its tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeRef {
    /// The input polygon.
    pub polygon: PolygonId,
    /// The node within that polygon's tree (0 = the whole polygon).
    pub node: NodeIndex,
}

impl NodeRef {
    /// The root node of a polygon.
    pub fn root(polygon: PolygonId) -> NodeRef {
        NodeRef { polygon, node: 0 }
    }
}

/// Light transport from a source node to a receiver node: the receiver
/// gathers ρ_r · F · V · B_source over it.
///
/// F is the form factor from the receiver to the source (F_rs), V the
/// fraction of the source visible from the receiver (V_rs). The bounds are
/// sampled (see [`FormFactorEstimate`] and [`VisibilityEstimate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    /// The gathering node.
    pub receiver: NodeRef,
    /// The shooting node.
    pub source: NodeRef,
    /// Receiver-averaged form factor (used by the gather).
    pub f: f64,
    /// Point form factor at the receiver's centroid.
    pub f_center: f64,
    /// Sampled minimum of the point form factor over the receiver.
    pub f_min: f64,
    /// Sampled maximum of the point form factor over the receiver.
    pub f_max: f64,
    /// Visibility classification.
    pub visibility: Visibility,
    /// Visible fraction (unblocked rays; 1 when fully visible).
    pub v: f64,
    /// Lower visibility bound (1 for full, else 0).
    pub v_min: f64,
    /// Upper visibility bound (0 for occluded, else 1).
    pub v_max: f64,
}

impl Link {
    /// Builds a link from its estimates.
    pub fn from_estimates(
        receiver: NodeRef,
        source: NodeRef,
        f: FormFactorEstimate,
        v: VisibilityEstimate,
    ) -> Link {
        Link {
            receiver,
            source,
            f: f.f,
            f_center: f.f_center,
            f_min: f.f_min,
            f_max: f.f_max,
            visibility: v.class,
            v: v.v,
            v_min: v.v_min,
            v_max: v.v_max,
        }
    }

    /// The stored form-factor estimate.
    pub fn form_factor(&self) -> FormFactorEstimate {
        FormFactorEstimate {
            f: self.f,
            f_center: self.f_center,
            f_min: self.f_min,
            f_max: self.f_max,
        }
    }

    /// F·V, the coefficient the gather multiplies the source radiosity by.
    pub fn transfer(&self) -> f64 {
        self.f * self.v
    }
}

/// World outline and normal of one end of a link being estimated.
#[derive(Clone, Copy, Debug)]
pub struct LinkEnd<'a> {
    /// The node.
    pub node: NodeRef,
    /// Its world outline.
    pub outline: &'a [DVec3],
    /// Its front normal.
    pub normal: DVec3,
}

/// Estimates a link from scratch: F from point form factors at the
/// receiver's samples, V from the shaft and `rays` rays seeded by both node
/// ids (so the answer is the same on any thread).
pub fn estimate_link(
    scene: &Scene,
    tracer: &Tracer,
    receiver: LinkEnd<'_>,
    source: LinkEnd<'_>,
    rays: u32,
) -> Link {
    let f = formfactor::node_to_node(
        receiver.outline,
        receiver.normal,
        source.outline,
        source.normal,
    );
    let v = if f.f_max <= 0.0 {
        // Nothing can pass: skip the rays.
        VisibilityEstimate::FULL
    } else {
        estimate_visibility(scene, tracer, receiver, source, rays)
    };
    Link::from_estimates(receiver.node, source.node, f, v)
}

/// The visibility part of [`estimate_link`], symmetric in its two ends (the
/// seed is built from the unordered pair).
pub fn estimate_visibility(
    scene: &Scene,
    tracer: &Tracer,
    receiver: LinkEnd<'_>,
    source: LinkEnd<'_>,
    rays: u32,
) -> VisibilityEstimate {
    let (a, b) = if receiver.node <= source.node {
        (receiver, source)
    } else {
        (source, receiver)
    };
    let seed = seed_from(&[
        a.node.polygon as u64,
        a.node.node as u64,
        b.node.polygon as u64,
        b.node.node as u64,
    ]);
    formfactor::node_visibility(
        scene,
        tracer,
        VisNode {
            polygon: a.node.polygon,
            outline: a.outline,
            normal: a.normal,
        },
        VisNode {
            polygon: b.node.polygon,
            outline: b.outline,
            normal: b.normal,
        },
        rays,
        seed,
    )
}
