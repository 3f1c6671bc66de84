//! Ray tracing core: one acceleration structure over all polygons serving
//! closest-hit rays (rendering), occlusion segments (visibility), shaft
//! queries (candidate occluders between two convex polygons) and box queries
//! (wedge and contact candidates).
//!
//! Every query is two-sided: a shadow ray is blocked by a polygon whichever
//! side it meets.
//!
//! The structure is an obvhs CWBVH (8-wide, f32, compressed nodes) used only
//! to find candidates, with enlarged boxes so it never drops one; the hit
//! test itself is exact f64 on our convex polygons, shared with a
//! brute-force reference the tests compare against. Answers therefore do not
//! depend on the tree's layout: closest hits are the minimum of (t, id),
//! candidate lists are sorted by id.

mod bvh;
mod prim;
mod shaft;
#[cfg(test)]
mod tests;

use rayon::prelude::*;

use crate::control::{Cancelled, Control};
use crate::geom::{Aabb, ConvexPolygon2, DVec3};
use crate::scene::{PolygonId, Scene};
use bvh::Bvh;
use prim::{DUMMY, PrimSet, Span};
use shaft::Shaft;

/// The nearest intersection along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The polygon hit.
    pub polygon: PolygonId,
    /// Ray parameter of the hit (distance when the direction is unit).
    pub t: f64,
    /// World-space hit point.
    pub point: DVec3,
    /// Whether the ray left its origin straight into this polygon's front,
    /// the origin lying on it (t ≈ 0): a ray from the floor where a box's
    /// bottom lies on it. No form factor reaches such a hit (the two are
    /// coplanar), so light there is absorbed without being gathered.
    pub contact: bool,
}

/// Size figures of a built [`Tracer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TracerStats {
    /// Polygons indexed.
    pub polygons: usize,
    /// CWBVH nodes (8-wide).
    pub nodes: usize,
    /// Approximate heap memory of the structure and the prepared polygons.
    pub bytes: usize,
}

/// Relative tolerance (times the scene size) of ray end points, box
/// overlaps and shaft planes.
const REL_EPS: f64 = 1e-9;
/// Relative tolerance (times the scene size) by which a hit may fall outside
/// a polygon edge and still count: closes cracks between polygons sharing an
/// edge without visibly growing any polygon.
const REL_EDGE_EPS: f64 = 1e-12;

/// True when the box `[min, max]` comes within `eps` of the plane through
/// `origin` with unit normal `n`.
pub fn box_meets_plane(min: DVec3, max: DVec3, n: DVec3, origin: DVec3, eps: f64) -> bool {
    let (lo, hi) = box_heights(min, max, n, origin);
    lo <= eps && hi >= -eps
}

/// The least and greatest height of the box `[min, max]` above the plane
/// through `origin` with unit normal `n`.
pub fn box_heights(min: DVec3, max: DVec3, n: DVec3, origin: DVec3) -> (f64, f64) {
    let centre = 0.5 * (min + max) - origin;
    let reach = (0.5 * (max - min)).dot(n.abs());
    let h = centre.dot(n);
    (h - reach, h + reach)
}

/// The span of a ray query: (eps, t_max), with contact at the origin.
fn ray_span(eps: f64, t_max: f64) -> Span {
    Span {
        lo: eps,
        hi: t_max,
        contact: true,
        target: false,
    }
}

/// The span of a segment query: (eps, 1 − eps), with contact at both ends.
fn segment_span(eps: f64) -> Span {
    Span {
        lo: eps,
        hi: 1.0 - eps,
        contact: true,
        target: true,
    }
}

/// Ray, segment, shaft and box queries over a scene's polygons.
///
/// The tracer copies what it needs from the scene, so it has no lifetime and
/// can be shared between threads and stages.
#[derive(Clone, Debug)]
pub struct Tracer {
    /// Prepared polygons in the tree's leaf order (plus two padding entries).
    set: PrimSet,
    /// `None` for an empty scene.
    bvh: Option<Bvh>,
    /// Per polygon id: bounding box.
    bounds: Vec<Aabb>,
    /// Per polygon id: range of its vertices in `verts`.
    vert_ranges: Vec<(u32, u32)>,
    verts: Vec<DVec3>,
    /// Per polygon id: the polygons lying face to face on it (see
    /// [`Tracer::contacts`]).
    contacts: Vec<Vec<PolygonId>>,
    /// Scene size (bounding-box diagonal) for relative epsilons.
    size: f64,
}

impl Tracer {
    /// Builds the structure over every polygon of `scene`.
    pub fn new(scene: &Scene) -> Tracer {
        match Tracer::build(scene, &Control::none()) {
            Ok(t) => t,
            Err(Cancelled) => unreachable!("a control that is never cancelled"),
        }
    }

    /// [`Tracer::new`], checking `control` between batches of the contact
    /// search: polygons lying face to face in one plane may number in the
    /// tens of thousands (a two-sided disc of 20,000 fan triangles, every
    /// one touching the centre, meets 40,000² box overlaps).
    pub fn build(scene: &Scene, control: &Control) -> Result<Tracer, Cancelled> {
        let size = scene.size();
        let n = scene.polygons.len();
        let mut input = PrimSet {
            edge_tol: REL_EDGE_EPS * size,
            ..PrimSet::default()
        };
        let mut verts = Vec::new();
        let mut vert_ranges = Vec::with_capacity(n);
        let mut bounds = Vec::with_capacity(n);
        for (i, p) in scene.polygons.iter().enumerate() {
            input.push(i as u32, &p.vertices, p.frame.n, p.frame.origin);
            let s = verts.len() as u32;
            verts.extend_from_slice(&p.vertices);
            vert_ranges.push((s, verts.len() as u32));
            bounds.push(p.bounds());
        }
        if n == 0 {
            return Ok(Tracer {
                set: input,
                bvh: None,
                bounds,
                vert_ranges,
                verts,
                contacts: Vec::new(),
                size,
            });
        }
        let bvh = Bvh::build(&bounds, scene.bounds(), size);
        // Reorder the prepared polygons into leaf order for locality.
        let mut set = PrimSet {
            prims: Vec::with_capacity(n + 2),
            edges: input.edges,
            edge_tol: input.edge_tol,
        };
        for &k in &bvh.tree.primitive_indices {
            match input.prims.get(k as usize) {
                Some(p) => set.prims.push(p.clone()),
                None => set.push_dummy(),
            }
        }
        let mut tracer = Tracer {
            set,
            bvh: Some(bvh),
            bounds,
            vert_ranges,
            verts,
            contacts: vec![Vec::new(); n],
            size,
        };
        tracer.contacts = tracer.find_contacts(scene, control)?;
        Ok(tracer)
    }

    /// Per polygon: the polygons in its plane (within [`REL_EPS`]), facing
    /// the other way, whose interiors overlap its own, ascending. The tree
    /// search skips boxes away from the plane; the interior test keeps a
    /// fan's triangles, which all share the centre, from listing each other.
    fn find_contacts(
        &self,
        scene: &Scene,
        control: &Control,
    ) -> Result<Vec<Vec<PolygonId>>, Cancelled> {
        const BATCH: usize = 1024;
        let n = scene.polygons.len();
        let eps = REL_EPS * self.size;
        let mut contacts = vec![Vec::new(); n];
        let ids: Vec<PolygonId> = (0..n).collect();
        for batch in ids.chunks(BATCH) {
            control.check()?;
            let found: Vec<Vec<PolygonId>> = batch
                .par_iter()
                .map(|&i| self.contacts_of(scene, i, eps))
                .collect();
            for (&i, js) in batch.iter().zip(found) {
                for j in js {
                    contacts[i].push(j);
                    contacts[j].push(i);
                }
            }
        }
        for c in &mut contacts {
            c.sort_unstable();
        }
        Ok(contacts)
    }

    /// The contacts `j > i` of polygon `i` (see [`Tracer::find_contacts`]).
    fn contacts_of(&self, scene: &Scene, i: PolygonId, eps: f64) -> Vec<PolygonId> {
        let Some(bvh) = self.bvh.as_ref() else {
            return Vec::new();
        };
        let p = &scene.polygons[i];
        let (ni, oi) = (p.frame.n, p.frame.origin);
        let bounds = &self.bounds[i];
        let mut out = Vec::new();
        bvh.boxes(
            |min, max| {
                Aabb { min, max }.overlaps(bounds, eps) && box_meets_plane(min, max, ni, oi, eps)
            },
            |k| {
                let id = self.set.prims[k].id;
                if id == DUMMY || (id as usize) <= i {
                    return true;
                }
                let j = id as usize;
                let q = &scene.polygons[j];
                if self.bounds[j].overlaps(bounds, eps)
                    && ni.dot(q.frame.n) < -1.0 + 1e-9
                    && q.vertices.iter().all(|&v| (v - oi).dot(ni).abs() <= eps)
                {
                    // Facing the other way, it winds clockwise in i's frame.
                    let mut points: Vec<_> =
                        q.vertices.iter().map(|&v| p.frame.to_local(v)).collect();
                    points.reverse();
                    if p.outline
                        .interiors_overlap(&ConvexPolygon2::new(points), eps)
                    {
                        out.push(j);
                    }
                }
                true
            },
        );
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The polygons lying face to face on polygon `id`: in its plane
    /// (within the tracer's tolerance), facing the other way, their
    /// interiors overlapping its own; ascending. Where one does (a box's
    /// bottom on the floor) each sees nothing through the other.
    pub fn contacts(&self, id: PolygonId) -> &[PolygonId] {
        self.contacts.get(id).map_or(&[], |c| c.as_slice())
    }

    /// Number of polygons indexed.
    pub fn len(&self) -> usize {
        self.bounds.len()
    }

    /// True when no polygon is indexed.
    pub fn is_empty(&self) -> bool {
        self.bounds.is_empty()
    }

    /// The scene size the relative epsilons are based on.
    pub fn scene_size(&self) -> f64 {
        self.size
    }

    /// Node count and memory of the structure.
    pub fn stats(&self) -> TracerStats {
        let prims = self.set.prims.len() * std::mem::size_of::<prim::Prim>()
            + self.set.edges.len() * std::mem::size_of::<prim::Edge>();
        let side = self.bounds.len() * (std::mem::size_of::<Aabb>() + 8)
            + self.verts.len() * std::mem::size_of::<DVec3>();
        TracerStats {
            polygons: self.len(),
            nodes: self.bvh.as_ref().map_or(0, |b| b.tree.nodes.len()),
            bytes: prims + side + self.bvh.as_ref().map_or(0, |b| b.bytes()),
        }
    }

    /// World vertices of polygon `id`.
    fn vertices(&self, id: usize) -> &[DVec3] {
        let (s, e) = self.vert_ranges[id];
        &self.verts[s as usize..e as usize]
    }

    /// The closest polygon hit by `origin + t·dir` with `t` in (ε, t_max)
    /// or in contact at the origin (below), skipping the polygons in
    /// `ignore`. Ties in `t` go to the lower id, except that a polygon met from behind within ε of a front hit comes
    /// first: of two polygons face to face at zero distance (a box's bottom
    /// on the floor) a ray meets the back of the one on its side, not,
    /// by roundoff or by id, the front of the one beyond it. Only polygons
    /// with a coplanar, opposite-facing neighbour pay for that second look.
    ///
    /// As for [`Tracer::occluded`], a polygon in contact with the origin
    /// (lying face to face on it, the origin inside it) is hit at once, and
    /// the hit says so ([`Hit::contact`]). Passing through it instead, light
    /// leaving a floor beneath a box would reach whatever pokes into the
    /// box's inside (soak seed 69), which no segment from the floor can.
    pub fn closest_hit(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        ignore: &[PolygonId],
    ) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let span = ray_span(
            REL_EPS * self.size / dir.length().max(f64::MIN_POSITIVE),
            t_max,
        );
        let (lo, hi) = span.range();
        let r = bvh.ray(origin, dir, lo, hi)?;
        let mut best: Option<(f64, u32)> = None;
        let mut best_k = 0usize;
        let mut hit = obvhs::ray::RayHit::none();
        bvh.tree.ray_traverse(r.ray, &mut hit, |_, k| {
            let id = self.set.prims[k].id;
            if id == DUMMY || ignore.contains(&(id as usize)) {
                return f32::INFINITY;
            }
            match self.set.intersect(k, origin, dir, &span) {
                Some(t) if best.is_none_or(|b| (t, id) < b) => {
                    best = Some((t, id));
                    best_k = k;
                    r.to_f32(t)
                }
                _ => f32::INFINITY,
            }
        });
        let (mut t, mut id) = best?;
        let contact = t <= span.lo;
        if !contact
            && !self.contacts[id as usize].is_empty()
            && dir.dot(self.set.prims[best_k].n) < 0.0
        {
            let tol = span.lo;
            let near = Span {
                lo: t - tol,
                hi: t + tol,
                contact: false,
                target: false,
            };
            if let Some(r) = bvh.ray(origin, dir, near.lo, near.hi) {
                let mut back: Option<(u32, f64)> = None;
                let mut hit = obvhs::ray::RayHit::none();
                bvh.tree.ray_traverse(r.ray, &mut hit, |_, k| {
                    let p = &self.set.prims[k];
                    if p.id == DUMMY || ignore.contains(&(p.id as usize)) || dir.dot(p.n) <= 0.0 {
                        return f32::INFINITY;
                    }
                    if let Some(tb) = self.set.intersect(k, origin, dir, &near)
                        && back.is_none_or(|b| p.id < b.0)
                    {
                        back = Some((p.id, tb));
                    }
                    f32::INFINITY
                });
                if let Some((bid, tb)) = back {
                    (t, id) = (tb, bid);
                }
            }
        }
        Some(Hit {
            polygon: id as usize,
            t,
            point: origin + dir * t,
            contact,
        })
    }

    /// Closest hits of many rays `(origin, dir)` in parallel, in input order
    /// (identical to calling [`Tracer::closest_hit`] on each).
    pub fn closest_hits(
        &self,
        rays: &[(DVec3, DVec3)],
        t_max: f64,
        ignore: &[PolygonId],
    ) -> Vec<Option<Hit>> {
        rays.par_iter()
            .with_min_len(64)
            .map(|&(o, d)| self.closest_hit(o, d, t_max, ignore))
            .collect()
    }

    /// True when some polygon not in `ignore` blocks the open segment a → b
    /// (its two ends excluded by a relative epsilon), or lies in contact with
    /// an end on the segment's side (see `prim::Span`; the answer is the
    /// same for b → a).
    pub fn occluded(&self, a: DVec3, b: DVec3, ignore: &[PolygonId]) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let d = b - a;
        let span = segment_span(REL_EPS * self.size / d.length().max(f64::MIN_POSITIVE));
        let (lo, hi) = span.range();
        let Some(r) = bvh.ray(a, d, lo, hi) else {
            return false;
        };
        !bvh.tree.ray_traverse_miss(r.ray, |_, k| {
            let id = self.set.prims[k].id;
            if id == DUMMY || ignore.contains(&(id as usize)) {
                return f32::INFINITY;
            }
            match self.set.intersect(k, a, d, &span) {
                Some(_) => 0.0,
                None => f32::INFINITY,
            }
        })
    }

    /// [`Tracer::occluded`] for many segments `(a, b)` in parallel, in input
    /// order.
    pub fn occluded_many(&self, segments: &[(DVec3, DVec3)], ignore: &[PolygonId]) -> Vec<bool> {
        segments
            .par_iter()
            .with_min_len(64)
            .map(|&(a, b)| self.occluded(a, b, ignore))
            .collect()
    }

    /// Polygons (not in `ignore`) that may block some segment from a point of
    /// convex polygon `a` to a point of convex polygon `b`: a conservative
    /// superset of the true occluders, sorted by id. An empty answer means
    /// the two are fully visible to each other.
    ///
    /// The shaft is the bounding box of both polygons cut by planes of their
    /// convex hull (Haines–Wallace); see the `shaft` module.
    pub fn shaft_candidates(
        &self,
        a: &[DVec3],
        b: &[DVec3],
        ignore: &[PolygonId],
    ) -> Vec<PolygonId> {
        let mut out = Vec::new();
        self.visit_shaft(a, b, ignore, |id| {
            out.push(id);
            true
        });
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Whether any shaft candidate (as [`Tracer::shaft_candidates`] would
    /// list it) satisfies `pred`; stops at the first that does. The answer
    /// does not depend on the traversal order.
    pub fn shaft_any(
        &self,
        a: &[DVec3],
        b: &[DVec3],
        ignore: &[PolygonId],
        pred: impl Fn(PolygonId) -> bool,
    ) -> bool {
        let mut found = false;
        self.visit_shaft(a, b, ignore, |id| {
            found = found || pred(id);
            !found
        });
        found
    }

    /// Calls `visit` for each shaft candidate (possibly more than once)
    /// until it returns false.
    fn visit_shaft(
        &self,
        a: &[DVec3],
        b: &[DVec3],
        ignore: &[PolygonId],
        mut visit: impl FnMut(PolygonId) -> bool,
    ) {
        let Some(bvh) = self.bvh.as_ref() else {
            return;
        };
        let eps = REL_EPS * self.size;
        let shaft = Shaft::new(a, b, eps);
        let bx = shaft.bounds;
        bvh.boxes(
            |min, max| Aabb { min, max }.overlaps(&bx, eps) && shaft.box_may_meet(min, max),
            |k| {
                let id = self.set.prims[k].id;
                if id == DUMMY {
                    return true;
                }
                let id = id as usize;
                if ignore.contains(&id)
                    || !self.bounds[id].overlaps(&bx, eps)
                    || !shaft.polygon_may_meet(self.vertices(id))
                {
                    return true;
                }
                visit(id)
            },
        );
    }

    /// Polygons whose bounding boxes overlap `bounds` (relative tolerance),
    /// sorted by id.
    pub fn query_aabb(&self, bounds: &Aabb) -> Vec<PolygonId> {
        self.query_where(bounds, |_, _| true)
    }

    /// [`Tracer::query_aabb`] restricted to boxes passing `keep` (a test on
    /// world boxes `min, max`, applied to the tree's nodes and to each
    /// polygon's own box): a search for polygons near a plane skips the
    /// subtrees away from it.
    pub fn query_where(
        &self,
        bounds: &Aabb,
        keep: impl Fn(DVec3, DVec3) -> bool,
    ) -> Vec<PolygonId> {
        let Some(bvh) = self.bvh.as_ref() else {
            return Vec::new();
        };
        let eps = REL_EPS * self.size;
        let mut out = Vec::new();
        bvh.boxes(
            |min, max| Aabb { min, max }.overlaps(bounds, eps) && keep(min, max),
            |k| {
                let id = self.set.prims[k].id;
                if id != DUMMY {
                    let b = &self.bounds[id as usize];
                    if b.overlaps(bounds, eps) && keep(b.min, b.max) {
                        out.push(id as usize);
                    }
                }
                true
            },
        );
        out.sort_unstable();
        out.dedup();
        out
    }
}
