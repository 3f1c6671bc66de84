//! Queries on a global solution: radiosity at a point (method A: the leaf
//! holding it, averaged across leaf boundaries), polygon averages, leaves,
//! and the root-to-leaf walk the local pass's Shade (paper Figure 5) needs.

use super::link::{Link, NodeIndex};
use super::node::Tree;
use super::{GlobalSolution, LeafVisibility};
use crate::geom::{DVec2, DVec3};
use crate::scene::{PolygonId, Spectrum};

/// The visibility of the source of link `link` of node `holder` in one
/// leaf's entries (from [`GlobalSolution::leaf_visibilities`]), if the
/// global pass computed it for the leaf itself.
pub fn visibility_in(leaf: &[LeafVisibility], holder: NodeIndex, link: u32) -> Option<f64> {
    leaf.binary_search_by_key(&(holder, link), |&((_, h, j), _)| (h, j))
        .ok()
        .map(|i| leaf[i].1)
}

impl GlobalSolution {
    /// The visibility leaf `leaf` of polygon `polygon` had of the source of
    /// link `link` of its ancestor `holder` in the last gather, when it was
    /// computed for the leaf itself (see [`GlobalSolution::leaf_visibility`]).
    pub fn leaf_visibility_of(
        &self,
        polygon: PolygonId,
        leaf: NodeIndex,
        holder: NodeIndex,
        link: u32,
    ) -> Option<f64> {
        visibility_in(self.leaf_visibilities(polygon, leaf), holder, link)
    }

    /// The own visibilities of leaf `leaf` of polygon `polygon` (see
    /// [`GlobalSolution::leaf_visibility_of`]), sorted by (holder, link):
    /// look one up with [`visibility_in`].
    pub fn leaf_visibilities(&self, polygon: PolygonId, leaf: NodeIndex) -> &[LeafVisibility] {
        let Some(list) = self.leaf_visibility.get(polygon) else {
            return &[];
        };
        let a = list.partition_point(|&((l, _, _), _)| l < leaf);
        let b = a + list[a..].partition_point(|&((l, _, _), _)| l == leaf);
        &list[a..b]
    }

    /// The tree of polygon `id`.
    pub fn tree(&self, id: PolygonId) -> Option<&Tree> {
        self.hierarchy.trees.get(id)
    }

    /// Radiosity at the world point `p` of polygon `id` (projected onto its
    /// plane): the leaf holding it, or the average of the leaves meeting
    /// there when it lies on a cut (method A). `None` for an unknown id or a
    /// point outside the polygon (beyond 1e-6 of its size).
    pub fn radiosity(&self, id: PolygonId, p: DVec3) -> Option<Spectrum> {
        let tree = self.tree(id)?;
        let q = tree.frame.to_local(p);
        let root = &tree.nodes[0].region;
        if !root.contains(q, 1e-6 * root.size()) {
            return None;
        }
        self.radiosity_local(id, q)
    }

    /// Like [`GlobalSolution::radiosity`] with a point in the polygon's
    /// frame, without the inside test.
    pub fn radiosity_local(&self, id: PolygonId, q: DVec2) -> Option<Spectrum> {
        let tree = self.tree(id)?;
        let tol = 1e-9 * tree.nodes[0].region.size();
        let mut sum = Spectrum::ZERO;
        let mut count = 0usize;
        let mut stack: Vec<NodeIndex> = vec![0];
        while let Some(i) = stack.pop() {
            let n = &tree.nodes[i as usize];
            match (n.children, n.cut) {
                (Some([l, r]), Some(cut)) => {
                    let d = cut.signed_distance(q);
                    if d >= -tol {
                        stack.push(l);
                    }
                    if d <= tol {
                        stack.push(r);
                    }
                }
                _ => {
                    sum += n.radiosity;
                    count += 1;
                }
            }
        }
        (count > 0).then(|| sum / count as f64)
    }

    /// Area-weighted average radiosity of polygon `id`.
    pub fn average_radiosity(&self, id: PolygonId) -> Option<Spectrum> {
        Some(self.tree(id)?.nodes[0].radiosity)
    }

    /// The leaves of polygon `id`: world outline and radiosity, in arena
    /// order (empty for an unknown id).
    pub fn leaves(&self, id: PolygonId) -> Vec<(Vec<DVec3>, Spectrum)> {
        let Some(tree) = self.tree(id) else {
            return Vec::new();
        };
        tree.leaves()
            .map(|i| (tree.world_outline(i), tree.nodes[i as usize].radiosity))
            .collect()
    }

    /// The links gathered on the path from the root of polygon `id` to the
    /// leaf holding the local point `q` (ties on a cut go left), root first.
    /// Shade(x) is E + ρ Σ over these links of F(x, source)·V·B_source; to
    /// average across a cut, walk both sides with [`Tree::nodes`] and
    /// [`super::Node::cut`] directly.
    pub fn path_links(&self, id: PolygonId, q: DVec2) -> impl Iterator<Item = &Link> + '_ {
        let tree = self.tree(id);
        let path = tree.map(|t| t.path(q)).unwrap_or_default();
        path.into_iter()
            .flat_map(move |i| tree.map_or(&[][..], |t| &t.nodes[i as usize].links[..]))
    }

    /// Radiosity of a source node as the gather uses it (its area average).
    pub fn node_radiosity(&self, node: super::NodeRef) -> Option<Spectrum> {
        Some(
            self.tree(node.polygon)?
                .nodes
                .get(node.node as usize)?
                .radiosity,
        )
    }

    /// World outline of a node (e.g. the source of a link, for point form
    /// factors in Shade).
    pub fn node_outline(&self, node: super::NodeRef) -> Option<Vec<DVec3>> {
        let t = self.tree(node.polygon)?;
        ((node.node as usize) < t.nodes.len()).then(|| t.world_outline(node.node))
    }
}
