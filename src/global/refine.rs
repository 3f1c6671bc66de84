//! Link refinement (paper eq. 2).
//!
//! # The rule
//!
//! A link s → r is **accepted** when either
//!
//! 1. its error bound is small: ρ_r (B_s^max F^max V^max − B_s^min F^min
//!    V^min) ≤ ε (largest channel), with B_s^min/max the extreme leaf
//!    radiosities under s and F^min/F^max the sampled bounds of the point
//!    form factor over r ([`crate::formfactor::FormFactorEstimate`]); or
//! 2. the energy it carries is negligible: ρ_r B_s^max F^max V^max · A_r ≤
//!    ε · A_min (all of it, spread over a minimum-area node, would stay
//!    below ε), the usual "BFA" floor that stops links carrying nothing
//!    from being refined to the minimum area; or
//! 3. neither end can be split (both at the minimum area or too thin).
//!
//! Otherwise one end is subdivided, by these terms (largest channel):
//!
//! - dF = ρ B^max (F^max − F^min) V^max (form-factor variation over r),
//! - dB = ρ (B^max − B^min) F^max V^max (radiosity variation over s),
//! - dV = ρ B^max F^max (V^max − V^min) (visibility variation).
//!
//! When dV is the largest (partial visibility), the receiver is split if it
//! still holds discontinuity segments (they resolve the penumbra, §5), else
//! the larger of the two nodes; otherwise the receiver when dF ≥ dB, else the
//! source. If the chosen node cannot be split (below the minimum area) the
//! other is tried.
//!
//! The gathered F of every link is an accurate area average (adaptive
//! quadrature graded towards shared edges), so Σ_s F_rs = 1 holds for every
//! receiver node of a closed scene to the quadrature tolerance whatever the
//! refinement did; and because the sampled bounds never evaluate on a shared
//! edge (where the point factor drops to 0), F^max − F^min shrinks with the
//! node and refinement terminates.
//!
//! Refinement runs per receiver polygon in parallel and only mutates that
//! polygon's tree. Sources are read from a snapshot; a source that must be
//! split but is still a leaf is queued, split serially between passes, and
//! its links are refined in the next pass. Results do not depend on the
//! thread count.

use super::link::{LinkEnd, NodeIndex, NodeRef, estimate_link};
use super::node::{Subdivision, Tree};
use super::{GlobalError, Link};
use crate::geom::DVec3;
use crate::scene::{Scene, Spectrum};
use crate::trace::Tracer;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What a source node looks like to the receivers during one pass.
#[derive(Clone, Debug)]
pub(crate) struct SourceView {
    pub children: Option<[NodeIndex; 2]>,
    pub splittable: bool,
    pub area: f64,
    pub b_min: Spectrum,
    pub b_max: Spectrum,
    pub outline: Vec<DVec3>,
    /// [`super::Node::exposed_fraction`].
    pub exposed: f64,
}

/// Read-only state of every tree for one pass.
pub(crate) struct Snapshot {
    pub trees: Vec<Vec<SourceView>>,
    pub normals: Vec<DVec3>,
}

impl Snapshot {
    pub fn take(trees: &[Tree], min_area: f64) -> Snapshot {
        use rayon::prelude::*;
        let views = trees
            .par_iter()
            .map(|t| {
                (0..t.nodes.len())
                    .map(|i| {
                        let n = &t.nodes[i];
                        SourceView {
                            children: n.children,
                            splittable: t.can_split(i as NodeIndex, min_area),
                            area: n.area,
                            b_min: n.b_min,
                            b_max: n.b_max,
                            outline: t.world_outline(i as NodeIndex),
                            exposed: n.exposed_fraction(),
                        }
                    })
                    .collect()
            })
            .collect();
        Snapshot {
            trees: views,
            normals: trees.iter().map(|t| t.frame.n).collect(),
        }
    }

    pub fn view(&self, r: NodeRef) -> &SourceView {
        &self.trees[r.polygon][r.node as usize]
    }
}

/// Parameters of a refinement pass.
pub(crate) struct RefineContext<'a> {
    pub scene: &'a Scene,
    pub tracer: &'a Tracer,
    pub snapshot: &'a Snapshot,
    pub epsilon: f64,
    pub min_area: f64,
    pub mode: Subdivision,
    pub rays: u32,
    /// Nodes in all trees, shared by the trees refining in parallel: a
    /// tree's own count against what the others had at the start let every
    /// tree grow to the whole budget, T times it in all.
    pub nodes: &'a AtomicUsize,
    /// Links decided so far in this pass over all trees (and those of
    /// trees not refined), shared likewise.
    pub links: &'a AtomicUsize,
    /// The budgets (nodes, links).
    pub budget: (usize, usize),
    /// Checked every [`CHECK_EVERY`] links: one tree's refinement can take
    /// millions of links, tens of seconds.
    pub control: &'a crate::control::Control,
}

/// Links decided between two cancellation checks in [`refine_tree`].
const CHECK_EVERY: usize = 256;

/// Result of refining one receiver tree.
#[derive(Default)]
pub(crate) struct PassOutcome {
    /// Links replaced by finer ones.
    pub changed: bool,
    /// Source leaves that must be split before their links can be refined.
    pub requests: Vec<NodeRef>,
}

/// The error bound of eq. 2 and its three variation terms, largest channel.
pub(crate) fn oracle(link: &Link, rho: Spectrum, b_min: Spectrum, b_max: Spectrum) -> [f64; 4] {
    let mut out = [0.0f64; 4];
    for c in 0..3 {
        let (lo, hi) = (b_min[c].max(0.0), b_max[c].max(0.0));
        let r = rho[c];
        let err = r * (hi * link.f_max * link.v_max - lo * link.f_min * link.v_min);
        let df = r * hi * (link.f_max - link.f_min) * link.v_max;
        let db = r * (hi - lo) * link.f_max * link.v_max;
        let dv = r * hi * link.f_max * (link.v_max - link.v_min);
        for (o, v) in out.iter_mut().zip([err, df, db, dv]) {
            *o = o.max(v);
        }
    }
    out
}

/// ρ B^max F^max V^max, the largest radiosity the link can deliver.
fn transported(link: &Link, rho: Spectrum, b_max: Spectrum) -> f64 {
    (0..3)
        .map(|c| rho[c] * b_max[c].max(0.0) * link.f_max * link.v_max)
        .fold(0.0, f64::max)
}

enum Split {
    Receiver,
    Source,
    Keep,
}

/// Refines every link gathered by `tree`'s nodes once.
pub(crate) fn refine_tree(
    tree: &mut Tree,
    rho: Spectrum,
    ctx: &RefineContext<'_>,
) -> Result<PassOutcome, GlobalError> {
    let mut out = PassOutcome::default();
    if rho.max_channel() <= 0.0 {
        return Ok(out);
    }
    let n0 = tree.nodes.len();
    let mut stack: Vec<(NodeIndex, Link)> = Vec::new();
    let mut links_here = 0usize;
    let mut decided = 0usize;
    // This tree's links (kept and still to decide) as last added to
    // `ctx.links`; only ever grows, as each decision replaces a link by
    // one or more.
    let mut reported = 0usize;
    for i in 0..n0 {
        let links = std::mem::take(&mut tree.nodes[i].links);
        // Process in stored order: push reversed onto the stack.
        stack.extend(links.into_iter().rev().map(|l| (i as NodeIndex, l)));
        while let Some((node, link)) = stack.pop() {
            decided += 1;
            if decided.is_multiple_of(CHECK_EVERY) {
                ctx.control.check()?;
            }
            let split = decide(tree, node, &link, rho, ctx);
            match split {
                Split::Keep => {
                    tree.nodes[node as usize].links.push(link);
                    links_here += 1;
                }
                Split::Receiver => {
                    let before = tree.nodes.len();
                    if !tree.subdivide(node, ctx.min_area, ctx.mode) {
                        tree.nodes[node as usize].links.push(link);
                        links_here += 1;
                        continue;
                    }
                    let added = tree.nodes.len() - before;
                    if ctx.nodes.fetch_add(added, Ordering::Relaxed) + added > ctx.budget.0 {
                        return Err(GlobalError::Budget {
                            what: "nodes",
                            limit: ctx.budget.0,
                        });
                    }
                    out.changed = true;
                    let Some(children) = tree.nodes[node as usize].children else {
                        continue;
                    };
                    let src = ctx.snapshot.view(link.source);
                    for &c in children.iter().rev() {
                        let outline = tree.world_outline(c);
                        let l = estimate_link(
                            ctx.scene,
                            ctx.tracer,
                            LinkEnd {
                                node: NodeRef {
                                    polygon: tree.polygon,
                                    node: c,
                                },
                                outline: &outline,
                                normal: tree.frame.n,
                            },
                            LinkEnd {
                                node: link.source,
                                outline: &src.outline,
                                normal: ctx.snapshot.normals[link.source.polygon],
                            },
                            ctx.rays,
                        );
                        stack.push((c, l));
                    }
                }
                Split::Source => {
                    let src = ctx.snapshot.view(link.source);
                    let Some(children) = src.children else {
                        out.requests.push(link.source);
                        tree.nodes[node as usize].links.push(link);
                        links_here += 1;
                        continue;
                    };
                    out.changed = true;
                    let outline = tree.world_outline(node);
                    for &c in children.iter().rev() {
                        let sref = NodeRef {
                            polygon: link.source.polygon,
                            node: c,
                        };
                        let l = estimate_link(
                            ctx.scene,
                            ctx.tracer,
                            LinkEnd {
                                node: link.receiver,
                                outline: &outline,
                                normal: tree.frame.n,
                            },
                            LinkEnd {
                                node: sref,
                                outline: &ctx.snapshot.view(sref).outline,
                                normal: ctx.snapshot.normals[sref.polygon],
                            },
                            ctx.rays,
                        );
                        stack.push((node, l));
                    }
                }
            }
            let pending = links_here + stack.len();
            if pending > reported {
                let total =
                    ctx.links.fetch_add(pending - reported, Ordering::Relaxed) + pending - reported;
                reported = pending;
                if total > ctx.budget.1 {
                    return Err(GlobalError::Budget {
                        what: "links",
                        limit: ctx.budget.1,
                    });
                }
            }
        }
    }
    Ok(out)
}

fn decide(
    tree: &Tree,
    node: NodeIndex,
    link: &Link,
    rho: Spectrum,
    ctx: &RefineContext<'_>,
) -> Split {
    let src = ctx.snapshot.view(link.source);
    let [err, df, db, dv] = oracle(link, rho, src.b_min, src.b_max);
    if err <= ctx.epsilon {
        return Split::Keep;
    }
    let r = &tree.nodes[node as usize];
    if transported(link, rho, src.b_max) * r.area <= ctx.epsilon * ctx.min_area {
        return Split::Keep;
    }
    let recv_ok = tree.can_split(node, ctx.min_area);
    let src_ok = src.splittable;
    let prefer_receiver = if dv > df.max(db) {
        (ctx.mode == Subdivision::Discontinuity && !r.segments.is_empty()) || r.area >= src.area
    } else {
        df >= db
    };
    match (prefer_receiver, recv_ok, src_ok) {
        (true, true, _) | (false, true, false) => Split::Receiver,
        (false, _, true) | (true, false, true) => Split::Source,
        _ => Split::Keep,
    }
}
