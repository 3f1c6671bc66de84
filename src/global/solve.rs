//! Gathering and push–pull (paper §2, after Hanrahan et al.): every node
//! gathers ρ Σ F·V·B_source over its links from the previous sweep's
//! radiosities (Jacobi, so the order of polygons does not matter), then each
//! tree pushes gathered radiosity down to its leaves (adding emission there)
//! and pulls area-weighted averages back up.

use super::link::NodeIndex;
use super::node::Tree;
use crate::scene::Spectrum;

/// One gather + push–pull sweep of `tree` given every node's radiosity of
/// the previous sweep (`previous[polygon][node]`). Returns the largest
/// change of a leaf radiosity (largest channel).
pub(crate) fn sweep_tree(
    tree: &mut Tree,
    rho: Spectrum,
    emission: Spectrum,
    previous: &[Vec<Spectrum>],
) -> f64 {
    for node in &mut tree.nodes {
        let mut g = Spectrum::ZERO;
        for l in &node.links {
            let t = l.transfer();
            if t != 0.0 {
                g += previous[l.source.polygon][l.source.node as usize] * t;
            }
        }
        node.gathered = rho * g;
    }
    let mut change = 0.0f64;
    push_pull(tree, 0, Spectrum::ZERO, emission, &mut change);
    change
}

/// Recursion depth is bounded by the tree depth, which the minimum area
/// bounds; an explicit stack keeps deep trees safe anyway.
fn push_pull(
    tree: &mut Tree,
    root: NodeIndex,
    down: Spectrum,
    emission: Spectrum,
    change: &mut f64,
) {
    // Post-order traversal with the pushed-down radiosity carried along.
    let mut stack: Vec<(NodeIndex, Spectrum, bool)> = vec![(root, down, false)];
    while let Some((i, down, visited)) = stack.pop() {
        let idx = i as usize;
        let here = down + tree.nodes[idx].gathered;
        match tree.nodes[idx].children {
            None => {
                let b = emission + here;
                let d = (b - tree.nodes[idx].radiosity).abs().max_channel();
                *change = change.max(d);
                let n = &mut tree.nodes[idx];
                n.radiosity = b;
                n.b_min = b;
                n.b_max = b;
            }
            Some([l, r]) => {
                if !visited {
                    stack.push((i, down, true));
                    stack.push((r, here, false));
                    stack.push((l, here, false));
                } else {
                    let (a, b) = (&tree.nodes[l as usize], &tree.nodes[r as usize]);
                    let w = a.area + b.area;
                    let avg = if w > 0.0 {
                        (a.radiosity * a.area + b.radiosity * b.area) / w
                    } else {
                        (a.radiosity + b.radiosity) * 0.5
                    };
                    let lo = a.b_min.min(b.b_min);
                    let hi = a.b_max.max(b.b_max);
                    let n = &mut tree.nodes[idx];
                    n.radiosity = avg;
                    n.b_min = lo;
                    n.b_max = hi;
                }
            }
        }
    }
}
