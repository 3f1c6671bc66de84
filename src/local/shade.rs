//! The paper's Shade (Figure 5) over a global solution, for shading methods
//! A–D, and the per-point error bounds of eqs. 2–4.

use super::visible::visible_form_factor;
use crate::formfactor::{VisNode, Visibility, point_polygon, ray_visibility, seed_from};
use crate::geom::{DVec2, DVec3};
use crate::global::{
    GlobalSolution, LeafVisibility, Link, NodeIndex, NodeRef, Tree, visibility_in,
};
use crate::scene::{Polygon, PolygonId, Scene, Spectrum};
use crate::trace::Tracer;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Relative distance (of the way to the centroid) by which Shade moves a
/// point lying on its polygon's outline inside, see `Shader::off_outline`.
const OUTLINE_NUDGE: f64 = 1e-12;

/// Secondary sources (links with stored visibility) are descended while a
/// part's radiosity spread, weighted by its point form factor and the
/// receiver's reflectance, exceeds this fraction of the global pass's ε
/// (the global pass's gather descends the same way, per leaf, at
/// [`crate::global::SOURCE_DESCENT`]).
const SOURCE_DESCENT: f64 = 0.05;

/// Rays from a shading point to each part of a descended partially
/// visible source (see `Shader::stored_visibility_term`).
const PART_RAYS: u32 = 8;

/// How Shade evaluates a point (paper §6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Method {
    /// The radiosity of the global leaf holding the point (averaged on leaf
    /// boundaries).
    A,
    /// Point form factors recomputed at the point, the links' stored
    /// visibility.
    B,
    /// Point form factors to the visible part of every source (exact
    /// visibility from the point).
    C,
    /// C for links from primary sources, B for the others (the paper's
    /// choice).
    #[default]
    D,
}

impl Method {
    /// Parses "a".."d" (case-insensitive).
    pub fn parse(s: &str) -> Option<Method> {
        match s.to_ascii_lowercase().as_str() {
            "a" => Some(Method::A),
            "b" => Some(Method::B),
            "c" => Some(Method::C),
            "d" => Some(Method::D),
            _ => None,
        }
    }
}

/// Counters of shading work (paper Tables 1–3); atomics so parallel shading
/// can share one, sums of integers so the totals are deterministic.
#[derive(Debug, Default)]
pub struct ShadeCounters {
    /// Shade calls.
    pub calls: AtomicUsize,
    /// Point form factors recomputed (methods B, D).
    pub form_factors: AtomicUsize,
    /// Visibility terms recomputed (visible form factors, methods C, D).
    pub visibility: AtomicUsize,
}

/// Shade over one global solution.
pub struct Shader<'a> {
    scene: &'a Scene,
    tracer: &'a Tracer,
    global: &'a GlobalSolution,
    method: Method,
    /// World outlines of every node, `[polygon][node]`: method B's point
    /// factors need them at every shading call, and building them there
    /// was a tenth of the gallery's shading time.
    outlines: Vec<Vec<Vec<DVec3>>>,
    /// `[polygon][node][link]`: the link's stored F·B_s when it is shaded
    /// with its average (smooth, from a source too uniform to descend; see
    /// [`SMOOTH_FRACTION`]), decided once per link instead of at every
    /// point: half the gallery's links, whose source nodes at every point
    /// were the shading's main cache misses.
    averaged: Vec<Vec<Vec<Option<Spectrum>>>>,
    /// Work counters.
    pub counters: ShadeCounters,
}

/// The transfer a link contributes at a point, with what the bounds need.
struct Transfer {
    /// F(x, source)·V as used.
    fv: f64,
    /// Point form factor F_xs (unoccluded).
    f: f64,
    /// Visibility used (link's V or recomputed V_xs).
    v: f64,
    /// Whether V was recomputed exactly.
    exact: bool,
    /// Whether the link's average over its receiver node was used instead
    /// of a point factor (see [`SMOOTH_FRACTION`]).
    averaged: bool,
}

/// A link whose point factor can vary over its receiver node by at most
/// this fraction of the global pass's ε, in radiosity delivered
/// (ρ B_s^max (F^max − F^min) V^max), is shaded with its stored average
/// F·V instead of a recomputed point factor: the difference is invisible
/// next to the tolerance the global solution was computed to, and such
/// links (far, small sources) are most of a large room's links. Their
/// share of the error bound is eq. 2's, which covers the difference.
const SMOOTH_FRACTION: f64 = 1e-3;

impl<'a> Shader<'a> {
    /// A shader for `method`.
    pub fn new(
        scene: &'a Scene,
        tracer: &'a Tracer,
        global: &'a GlobalSolution,
        method: Method,
    ) -> Shader<'a> {
        let outlines = if method == Method::A {
            Vec::new()
        } else {
            global
                .hierarchy
                .trees
                .iter()
                .map(Tree::world_outlines)
                .collect()
        };
        let mut shader = Shader {
            scene,
            tracer,
            global,
            method,
            outlines,
            averaged: Vec::new(),
            counters: ShadeCounters::default(),
        };
        if matches!(method, Method::B | Method::D) {
            shader.averaged = global
                .hierarchy
                .trees
                .iter()
                .map(|t| {
                    t.nodes
                        .iter()
                        .map(|node| node.links.iter().map(|l| shader.averaged_term(l)).collect())
                        .collect()
                })
                .collect();
        }
        shader
    }

    /// The receiver's reflectance (largest channel) and the threshold of
    /// ρ F (B_max − B_min) above which a secondary source is descended.
    fn descent_scale(&self, l: &Link) -> (f64, f64) {
        let rho = self
            .global
            .reflectance
            .get(l.receiver.polygon)
            .map_or(1.0, |r| r.max_channel());
        (rho, SOURCE_DESCENT * self.global.epsilon)
    }

    /// F·B_s of a link shaded with its stored average (see
    /// [`Shader::averaged`]), or `None` when it needs point factors.
    fn averaged_term(&self, l: &Link) -> Option<Spectrum> {
        let node = self.global.hierarchy.node(l.source)?;
        let (rho, threshold) = self.descent_scale(l);
        // The exposed part only when V knows nothing of it (see
        // `Shader::transfer`).
        let seen = if l.visibility == Visibility::Full {
            node.exposed_fraction()
        } else {
            1.0
        };
        (self.smooth(l) && rho * l.f_max * (node.b_max - node.b_min).max_channel() <= threshold)
            .then(|| node.radiosity * (l.f * seen))
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    fn tree(&self, id: PolygonId) -> Option<&'a Tree> {
        self.global.hierarchy.trees.get(id)
    }

    fn tol(tree: &Tree) -> f64 {
        1e-9 * tree.nodes[0].region.size()
    }

    /// `q`, or, when it lies on the polygon's outline, `q` moved a relative
    /// [`OUTLINE_NUDGE`] of the way towards the centroid.
    ///
    /// A point on a shared edge (floor meets wall) lies in the neighbour's
    /// plane, where the point form factor to it is 0 (the polygon is seen
    /// edge-on) although its limit from inside is not (1/2 for a wall along
    /// a long edge). Shading the limit keeps the boundary nodes of the mesh,
    /// and the elements interpolated from them, from losing the light of
    /// every neighbour they touch.
    fn off_outline(tree: &Tree, q: DVec2) -> DVec2 {
        let outline = &tree.nodes[0].region;
        let pts = &outline.points;
        let tol = Self::tol(tree);
        let on = (0..pts.len()).any(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            let len = (b - a).length();
            len > 0.0 && ((b - a).perp_dot(q - a) / len).abs() <= tol && {
                let t = (q - a).dot(b - a) / (len * len);
                (-1e-9..=1.0 + 1e-9).contains(&t)
            }
        });
        if on {
            q + (outline.centroid() - q) * OUTLINE_NUDGE
        } else {
            q
        }
    }

    /// B(x) at the local point `q` of polygon `id`: E + ρ Σ over the links on
    /// the root → leaf path (both children averaged on a shared boundary).
    /// Zero for an unknown id.
    pub fn shade(&self, id: PolygonId, q: DVec2) -> Spectrum {
        self.counters.calls.fetch_add(1, Ordering::Relaxed);
        let Some(tree) = self.tree(id) else {
            return Spectrum::ZERO;
        };
        let emission = self.global.emission[id];
        if self.method == Method::A {
            return self.global.radiosity_local(id, q).unwrap_or(Spectrum::ZERO);
        }
        let q = Self::off_outline(tree, q);
        let x = tree.frame.to_world(q);
        let n = tree.frame.n;
        let at = tree.locate(q);
        let leaf = self.global.leaf_visibilities(id, at);
        let mut sum = if tree.nodes[at as usize].is_covered() {
            // Under a polygon lying face to face on this one: nothing
            // reaches it (exact visibility agrees, `visible::in_contact`).
            Spectrum::ZERO
        } else {
            self.gather(tree, 0, q, x, n, leaf)
        };
        // Occluded initial links to primary sources: the global pass's
        // sampling found them blocked; exact visibility may disagree.
        if matches!(self.method, Method::C | Method::D) {
            for l in self.occluded_links(id) {
                if let Some(t) = self.transfer(l, x, n, true) {
                    sum += self.source_radiosity(l.source) * t.fv;
                }
            }
        }
        emission + self.global.reflectance[id] * sum
    }

    fn occluded_links(&self, id: PolygonId) -> &'a [Link] {
        // Sorted by (receiver, source).
        let all = &self.global.occluded_primary;
        let a = all.partition_point(|l| l.receiver.polygon < id);
        let b = a + all[a..].partition_point(|l| l.receiver.polygon == id);
        &all[a..b]
    }

    /// The links on the path from node `i` down to `q`; `leaf` holds the
    /// own visibilities of the leaf holding `q` (ties on a cut go left),
    /// which, where the global pass computed one for an ancestor's partial
    /// source, stand for the link's stored V.
    #[allow(clippy::too_many_arguments)]
    fn gather(
        &self,
        tree: &Tree,
        i: NodeIndex,
        q: DVec2,
        x: DVec3,
        n: DVec3,
        leaf: &[LeafVisibility],
    ) -> Spectrum {
        let node = &tree.nodes[i as usize];
        let averaged = self
            .averaged
            .get(tree.polygon)
            .and_then(|t| t.get(i as usize));
        let mut s = Spectrum::ZERO;
        for (k, l) in node.links.iter().enumerate() {
            let exact = match self.method {
                Method::C => true,
                Method::D => self.is_primary(l.source.polygon),
                _ => false,
            };
            if exact {
                if let Some(t) = self.transfer(l, x, n, true) {
                    s += self.source_radiosity(l.source) * t.fv;
                }
            } else {
                let v = visibility_in(leaf, i, k as u32)
                    .unwrap_or_else(|| node.exposed_visibility(l.v));
                s += match averaged.and_then(|a| a.get(k)).copied().flatten() {
                    Some(fb) => fb * v,
                    None => self.stored_visibility_term(l, x, n, v),
                };
            }
        }
        if let (Some([a, b]), Some(cut)) = (node.children, node.cut) {
            let d = cut.signed_distance(q);
            let tol = Self::tol(tree);
            s += if d.abs() <= tol {
                (self.gather(tree, a, q, x, n, leaf) + self.gather(tree, b, q, x, n, leaf)) * 0.5
            } else if d > 0.0 {
                self.gather(tree, a, q, x, n, leaf)
            } else {
                self.gather(tree, b, q, x, n, leaf)
            };
        }
        s
    }

    /// Σ F(x, S')·V·B_S' for a link with its stored visibility `v`, over
    /// the parts S' of the source node.
    ///
    /// `v` is the visibility the global pass gathered the link with at the
    /// leaf holding `x`: the leaf's own for a significant partial link held
    /// by an ancestor, else the link's. The link's alone is an average over
    /// its receiver node, so a box's footprint on the floor got the floor's
    /// visibility, and the floor around it less than its own: Cornell box at
    /// tolerance 0.05, 4.4 → 3.2 % from the path tracer (floor 0.972 →
    /// 0.998, ceiling 0.927 → 0.971 of it).
    ///
    /// The source is descended while its
    /// leaves' radiosity varies enough, seen from `x`, to matter (ρ F
    /// (B_max − B_min) above [`SOURCE_DESCENT`] × ε).
    ///
    /// The point form factors of the parts add up to the node's, so this is
    /// the node's F·V·B when the source is uniform; when it is not, it
    /// weights each part's radiosity by how much of it `x` sees. That
    /// matters next to a shared edge, where the adjacent source's near part
    /// carries half of `x`'s form factor but a coarse node average would
    /// credit it with the radiosity of the source's far side (a sun patch
    /// across the floor lighting the foot of a wall).
    fn stored_visibility_term(&self, l: &Link, x: DVec3, n: DVec3, v: f64) -> Spectrum {
        let Some(tree) = self.tree(l.source.polygon) else {
            return Spectrum::ZERO;
        };
        let (rho, threshold) = self.descent_scale(l);
        let Some(outlines) = self.outlines.get(l.source.polygon) else {
            return Spectrum::ZERO;
        };
        // Part i's point factor (None when x sees none of it) and, when it
        // is to be descended, its children.
        let visit = |i: NodeIndex| -> Option<(f64, Option<[NodeIndex; 2]>)> {
            let (node, outline) = (tree.nodes.get(i as usize)?, outlines.get(i as usize)?);
            self.counters.form_factors.fetch_add(1, Ordering::Relaxed);
            let f = point_polygon(x, n, outline, tree.frame.n);
            let spread = (node.b_max - node.b_min).max_channel();
            (f > 0.0).then(|| (f, node.children.filter(|_| rho * f * spread > threshold)))
        };
        // Most sources are not descended: one part, no allocation.
        let Some((f, children)) = visit(l.source.node) else {
            return Spectrum::ZERO;
        };
        // Of a fully visible link's source, the exposed part only (see
        // `Shader::transfer`).
        let radiosity = |i: NodeIndex| {
            let node = &tree.nodes[i as usize];
            if l.visibility == Visibility::Full {
                node.radiosity * node.exposed_fraction()
            } else {
                node.radiosity
            }
        };
        let Some([a, b]) = children else {
            return radiosity(l.source.node) * (f * v);
        };
        // (part, its point factor)
        let mut parts: Vec<(NodeIndex, f64)> = Vec::new();
        let mut stack = vec![b, a];
        while let Some(i) = stack.pop() {
            match visit(i) {
                Some((_, Some([a, b]))) => {
                    stack.push(b);
                    stack.push(a);
                }
                Some((f, None)) => parts.push((i, f)),
                None => {}
            }
        }
        let plain = || {
            parts
                .iter()
                .fold(Spectrum::ZERO, |s, &(i, f)| s + radiosity(i) * (f * v))
        };
        if l.visibility != Visibility::Partial || parts.len() < 2 {
            return plain();
        }
        // A partial link: the parts x cannot see are mostly the dark ones
        // (a box's footprint, its shadow), so weighting them by their form
        // factor alone counts that darkness twice, once in V and once in
        // the average. The parts' shares follow what rays from x see; V
        // stays the stored one. Cornell box at tolerance 0.1: 7.1 → 6.3 %
        // from the path tracer (ceiling 0.88 → 0.91 of it at 0.05), for
        // 12.6 → 17.8 s of method D on the gallery.
        let (mut f_all, mut w_all) = (0.0, 0.0);
        let mut weighted = Spectrum::ZERO;
        for &(i, f) in &parts {
            let seed = seed_from(&[
                x.x.to_bits(),
                x.y.to_bits(),
                x.z.to_bits(),
                l.source.polygon as u64,
                u64::from(i),
            ]);
            self.counters.visibility.fetch_add(1, Ordering::Relaxed);
            let seen = ray_visibility(
                self.tracer,
                VisNode {
                    polygon: l.receiver.polygon,
                    outline: &[x],
                    normal: n,
                },
                VisNode {
                    polygon: l.source.polygon,
                    outline: &outlines[i as usize],
                    normal: tree.frame.n,
                },
                PART_RAYS,
                seed,
            )
            .fraction(PART_RAYS);
            f_all += f;
            w_all += f * seen;
            weighted += radiosity(i) * (f * seen);
        }
        if w_all > 0.0 {
            weighted * (f_all * v / w_all)
        } else {
            plain()
        }
    }

    fn is_primary(&self, p: PolygonId) -> bool {
        self.global.primary_sources.binary_search(&p).is_ok()
    }

    fn source_radiosity(&self, s: NodeRef) -> Spectrum {
        self.global.node_radiosity(s).unwrap_or(Spectrum::ZERO)
    }

    /// The source node as a polygon (for the visible form factor).
    fn source_polygon(&self, s: NodeRef) -> Option<Polygon> {
        let tree = self.tree(s.polygon)?;
        let node = tree.nodes.get(s.node as usize)?;
        let vertices = tree.world_outline(s.node);
        let material = self.scene.polygons.get(s.polygon)?.material;
        Some(Polygon {
            centroid: tree.frame.to_world(node.region.centroid()),
            vertices,
            frame: tree.frame,
            outline: node.region.clone(),
            area: node.area,
            material,
        })
    }

    fn transfer(&self, l: &Link, x: DVec3, n: DVec3, exact: bool) -> Option<Transfer> {
        let t = self.transfer_to_source(l, x, n, exact)?;
        // The source node's radiosity is its exposed part's. Exact
        // visibility drops occluders in the source's plane, and a fully
        // visible link took no rays, so neither knows of a polygon lying
        // face to face on the source (`Tree::cover_by_area`); a stored V
        // from rays does (a ray into the covered part is blocked there).
        let covered = exact || l.visibility == Visibility::Full;
        let k = match self.global.hierarchy.node(l.source) {
            Some(node) if covered => node.exposed_fraction(),
            _ => 1.0,
        };
        Some(Transfer {
            fv: t.fv * k,
            v: t.v * k,
            ..t
        })
    }

    /// [`Shader::transfer`] over the whole source node.
    fn transfer_to_source(&self, l: &Link, x: DVec3, n: DVec3, exact: bool) -> Option<Transfer> {
        if exact && l.visibility == Visibility::Full {
            // The global pass found no candidate occluder in the shaft from
            // the whole receiver node to the source node, and x lies in the
            // receiver node: the source is entirely visible from x, so the
            // exact visible form factor is the unoccluded one, with no
            // shaft query of our own (most of method C's links).
            self.counters.visibility.fetch_add(1, Ordering::Relaxed);
            let f = self.point_factor(l.source, x, n)?;
            return Some(Transfer {
                fv: f,
                f,
                v: 1.0,
                exact: true,
                averaged: false,
            });
        }
        if exact {
            let src = self.source_polygon(l.source)?;
            self.counters.visibility.fetch_add(1, Ordering::Relaxed);
            let r = 1e-7 * self.tracer.scene_size().max(f64::MIN_POSITIVE);
            let f = self.tree(l.receiver.polygon)?.frame;
            let patch = [x + f.u * r, x + f.v * r, x - (f.u + f.v) * r];
            let ids = self.tracer.shaft_candidates(
                &patch,
                &src.vertices,
                &[l.receiver.polygon, l.source.polygon],
            );
            let occ: Vec<&[DVec3]> = ids
                .iter()
                .filter_map(|&k| self.scene.polygons.get(k))
                .map(|p| p.vertices.as_slice())
                .collect();
            let vf = visible_form_factor(x, n, &src, &occ);
            Some(Transfer {
                fv: vf.visible,
                f: vf.unoccluded,
                v: vf.visibility(),
                exact: true,
                averaged: false,
            })
        } else if self.smooth(l) {
            Some(Transfer {
                fv: l.f * l.v,
                f: l.f,
                v: l.v,
                exact: false,
                averaged: true,
            })
        } else {
            self.counters.form_factors.fetch_add(1, Ordering::Relaxed);
            let f = self.point_factor(l.source, x, n)?;
            Some(Transfer {
                fv: f * l.v,
                f,
                v: l.v,
                exact: false,
                averaged: false,
            })
        }
    }

    /// The unoccluded point form factor from `x` (normal `n`) to node `s`.
    fn point_factor(&self, s: NodeRef, x: DVec3, n: DVec3) -> Option<f64> {
        let tree = self.tree(s.polygon)?;
        let outline = self.outlines.get(s.polygon)?.get(s.node as usize)?;
        Some(point_polygon(x, n, outline, tree.frame.n))
    }

    /// Whether `l` qualifies for its stored average (see
    /// [`SMOOTH_FRACTION`]).
    fn smooth(&self, l: &Link) -> bool {
        let Some(node) = self.global.hierarchy.node(l.source) else {
            return false;
        };
        let rho = self.global.reflectance[l.receiver.polygon].max_channel();
        let spread = rho * node.b_max.max_channel().max(0.0) * (l.f_max - l.f_min) * l.v_max;
        spread <= SMOOTH_FRACTION * self.global.epsilon
    }

    /// The error bound of Shade at the local point `q` of polygon `id`: the
    /// sum over the contributing links on the path (ties on a cut go left)
    /// of eq. 2 (method A: ρ (B_s^max F^max V^max − B_s^min F^min V^min)),
    /// eq. 3 (B, and D's secondary links: ρ F_xs (B_s^max V^max − B_s^min
    /// V^min)) or eq. 4 (C, D's primary links: ρ F_xs V_xs (B_s^max −
    /// B_s^min)), evaluated at the point.
    pub fn bound(&self, id: PolygonId, q: DVec2) -> Spectrum {
        let Some(tree) = self.tree(id) else {
            return Spectrum::ZERO;
        };
        let q = Self::off_outline(tree, q);
        let x = tree.frame.to_world(q);
        let n = tree.frame.n;
        let rho = self.global.reflectance[id];
        let mut sum = Spectrum::ZERO;
        let range = |s: NodeRef| {
            self.global
                .hierarchy
                .node(s)
                .map_or((Spectrum::ZERO, Spectrum::ZERO), |nd| (nd.b_min, nd.b_max))
        };
        let mut add = |l: &Link, exact: bool| {
            let (bmin, bmax) = range(l.source);
            match self.method {
                Method::A => {
                    sum += bmax * (l.f_max * l.v_max) - bmin * (l.f_min * l.v_min);
                }
                _ => {
                    if let Some(t) = self.transfer(l, x, n, exact) {
                        sum += if t.averaged {
                            bmax * (l.f_max * l.v_max) - bmin * (l.f_min * l.v_min)
                        } else if t.exact {
                            (bmax - bmin) * (t.f * t.v)
                        } else {
                            (bmax * l.v_max - bmin * l.v_min) * t.f
                        };
                    }
                }
            }
        };
        for l in self.global.path_links(id, q) {
            let exact = match self.method {
                Method::C => true,
                Method::D => self.is_primary(l.source.polygon),
                _ => false,
            };
            add(l, exact);
        }
        if matches!(self.method, Method::C | Method::D) {
            for l in self.occluded_links(id) {
                add(l, true);
            }
        }
        rho * sum
    }
}
