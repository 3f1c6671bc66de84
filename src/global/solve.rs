//! Gathering and push–pull (paper §2, after Hanrahan et al.), with
//! leaf-consistent form factors.
//!
//! Every link lives on some node A and carries F_A,S, the form factor
//! averaged over A. Plain hierarchical radiosity gathers F_A,S·V·B_S at A
//! and pushes the result down unchanged, so a leaf L under A receives A's
//! average; summed over the links on L's path those averages come from
//! different regions and need not add up to the form factors seen from L
//! (in a closed furnace the row sums drift by several per cent at
//! tolerance 0.05). Here each leaf gathers itself: for every link on its
//! root-to-leaf path the point form factor to the link's source is averaged
//! over the leaf (degree-2 rule, [`polygon_mean`]) and multiplied by the
//! link's visibility. The links and their refinement stay those of the
//! paper; only the weights are evaluated on the leaf, so the leaf's row sums
//! are those of its own region (1 in a closed scene) and energy is still
//! conserved (the leaf weights integrate to the link's F over A).
//!
//! The coefficients are built once per solve ([`leaf_rows`]); a sweep is then
//! a sparse product (Jacobi: every leaf reads the previous sweep's source
//! radiosities, so the order of polygons does not matter), followed by a
//! pull of area-weighted averages up each tree.

use super::link::{Link, NodeIndex, NodeRef};
use super::node::Tree;
use super::refine::Snapshot;
use crate::formfactor::{
    Visibility, centroid3, node_to_node, point_polygon, polygon_mean, separated_by,
};
use crate::geom::DVec3;

/// Whether a vertex of `points` lies on (or behind) the plane through
/// `origin` with normal `normal`, relative to the polygon's extent.
fn touches_plane(points: &[DVec3], origin: DVec3, normal: DVec3) -> bool {
    let extent = points
        .iter()
        .map(|&p| (p - points[0]).length())
        .fold(0.0, f64::max);
    let eps = 1e-9 * extent.max(f64::MIN_POSITIVE);
    points.iter().any(|&p| (p - origin).dot(normal) <= eps)
}
use crate::scene::Spectrum;

/// One leaf's gather: B_leaf = E + ρ Σ coefficient · B_source.
///
/// Each coefficient is a geometric factor times the visibility of the link
/// it came from; `origins` remembers which link (node, index) and the
/// factor, so a change of visibility alone ([`refresh_visibility`]) does
/// not recompute the factors, which is most of the cost of a row.
#[derive(Clone, Debug)]
pub(crate) struct LeafRow {
    pub leaf: NodeIndex,
    pub terms: Vec<(NodeRef, f64)>,
    origins: Vec<(NodeIndex, u32, f64)>,
}

/// The gather rows of every leaf of `tree` (none carry terms when the
/// polygon reflects nothing).
pub(crate) fn leaf_rows(tree: &Tree, rho: Spectrum, snapshot: &Snapshot) -> Vec<LeafRow> {
    let reflects = rho.max_channel() > 0.0;
    let normal = tree.frame.n;
    let mut rows = Vec::new();
    // Links on the current path: (node holding it, its index there).
    let mut path: Vec<(NodeIndex, u32)> = Vec::new();
    // (node, number of ancestor links above it)
    let mut stack: Vec<(NodeIndex, usize)> = vec![(0, 0)];
    while let Some((i, above)) = stack.pop() {
        path.truncate(above);
        let n = &tree.nodes[i as usize];
        if let Some([l, r]) = n.children {
            path.extend((0..n.links.len() as u32).map(|k| (i, k)));
            stack.push((r, path.len()));
            stack.push((l, path.len()));
            continue;
        }
        let mut origins = Vec::new();
        if reflects {
            origins.reserve(path.len() + n.links.len());
            let outline = tree.world_outline(i);
            let centre = centroid3(&outline);
            for &(a, k) in &path {
                let link = &tree.nodes[a as usize].links[k as usize];
                if !may_transfer(link) {
                    continue;
                }
                let src = snapshot.view(link.source);
                let sn = snapshot.normals[link.source.polygon];
                // Far sources: the centroid rule (degree 1, error ~
                // (radius/gap)²: 25 radii keep it near 1e-4); nearer ones
                // the degree-2 rule.
                let f = if separated_by(&outline, centre, &src.outline, 25.0) {
                    point_polygon(centre, normal, &src.outline, sn)
                } else if touches_plane(&outline, src.outline[0], sn) {
                    // Next to a shared edge or contact the factor is not
                    // smooth over the leaf: the graded adaptive rule.
                    node_to_node(&outline, normal, &src.outline, sn).f
                } else {
                    polygon_mean(&outline, normal, |x| {
                        point_polygon(x, normal, &src.outline, sn)
                    })
                };
                if f > 0.0 {
                    origins.push((a, k, f));
                }
            }
            for (k, link) in n.links.iter().enumerate() {
                if may_transfer(link) && link.f > 0.0 {
                    origins.push((i, k as u32, link.f));
                }
            }
        }
        let mut row = LeafRow {
            leaf: i,
            terms: Vec::with_capacity(origins.len()),
            origins,
        };
        fill_terms(tree, &mut row);
        rows.push(row);
    }
    rows
}

/// Whether a link can carry light now or after its visibility is
/// re-estimated (partial links keep their term even at V = 0).
fn may_transfer(link: &Link) -> bool {
    link.f_max > 0.0 && (link.v > 0.0 || link.visibility == Visibility::Partial)
}

fn fill_terms(tree: &Tree, row: &mut LeafRow) {
    row.terms.clear();
    row.terms.extend(row.origins.iter().map(|&(a, k, f)| {
        let link = &tree.nodes[a as usize].links[k as usize];
        (link.source, f * link.v)
    }));
}

/// Recomputes the coefficients of `rows` from the current visibilities of
/// the links they came from; valid while the tree's nodes and links are
/// otherwise unchanged.
pub(crate) fn refresh_visibility(tree: &Tree, rows: &mut [LeafRow]) {
    for row in rows {
        fill_terms(tree, row);
    }
}

/// One gather sweep of `tree` given every node's radiosity of the previous
/// sweep (`previous[polygon][node]`), then the pull. Returns the largest
/// change of a leaf radiosity (largest channel).
pub(crate) fn sweep_tree(
    tree: &mut Tree,
    rows: &[LeafRow],
    rho: Spectrum,
    emission: Spectrum,
    previous: &[Vec<Spectrum>],
) -> f64 {
    let mut change = 0.0f64;
    for row in rows {
        let mut g = Spectrum::ZERO;
        for &(s, c) in &row.terms {
            g += previous[s.polygon][s.node as usize] * c;
        }
        let b = emission + rho * g;
        let n = &mut tree.nodes[row.leaf as usize];
        change = change.max((b - n.radiosity).abs().max_channel());
        n.radiosity = b;
        n.b_min = b;
        n.b_max = b;
    }
    pull(tree);
    change
}

/// Interior nodes take the area average of their children and the extremes
/// of their leaves. Children are appended after their parent, so a reverse
/// scan sees every child before its parent.
fn pull(tree: &mut Tree) {
    for i in (0..tree.nodes.len()).rev() {
        let Some([l, r]) = tree.nodes[i].children else {
            continue;
        };
        let (a, b) = (&tree.nodes[l as usize], &tree.nodes[r as usize]);
        let w = a.area + b.area;
        let avg = if w > 0.0 {
            (a.radiosity * a.area + b.radiosity * b.area) / w
        } else {
            (a.radiosity + b.radiosity) * 0.5
        };
        let (lo, hi) = (a.b_min.min(b.b_min), a.b_max.max(b.b_max));
        let n = &mut tree.nodes[i];
        n.radiosity = avg;
        n.b_min = lo;
        n.b_max = hi;
    }
}
