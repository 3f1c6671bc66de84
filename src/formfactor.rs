//! Form factors: the exact unoccluded point-to-polygon form factor
//! (Lambert's contour formula with horizon clipping), the kernel every other
//! estimate and every shading method is built from; node-to-node form-factor
//! estimates with sampled bounds; and the visibility estimate between two
//! nodes (shaft culling, then stratified deterministic rays).

use crate::geom::DVec3;
use crate::scene::{PolygonId, Scene};
use crate::trace::Tracer;
use std::f64::consts::PI;

/// Exact unoccluded form factor from a differential area at `x` with unit
/// normal `n` to the planar polygon `vertices` (counter-clockwise about its
/// front normal `polygon_normal`).
///
/// The polygon is first clipped to the half-space in front of `x`, so parts
/// below the horizon do not contribute; a polygon that shows its back to
/// `x` gives 0. Lambert's formula: F = (1/2π) Σ θᵢ (n · ûᵢ), with θᵢ the
/// angle subtended by edge i and ûᵢ the unit normal of the triangle
/// (x, pᵢ, pᵢ₊₁).
pub fn point_polygon(x: DVec3, n: DVec3, vertices: &[DVec3], polygon_normal: DVec3) -> f64 {
    if vertices.len() < 3 {
        return 0.0;
    }
    // Back side (or edge-on) seen from x: no light leaves towards x.
    if (x - vertices[0]).dot(polygon_normal) <= 0.0 {
        return 0.0;
    }
    // Most polygons lie wholly above the horizon: sum over them directly,
    // without the clip's allocation (this is the innermost call of linking,
    // refinement and shading).
    let scale = vertices
        .iter()
        .map(|&p| (p - x).length())
        .fold(0.0, f64::max);
    let eps = HORIZON_EPS * scale;
    if vertices.iter().all(|&p| (p - x).dot(n) >= -eps) {
        let k = vertices.len();
        let mut sum = 0.0;
        for i in 0..k {
            sum += edge_term(vertices[i] - x, vertices[(i + 1) % k] - x, n);
        }
        return (-sum / (2.0 * PI)).max(0.0);
    }
    let mut rel: Vec<DVec3> = Vec::with_capacity(vertices.len() + 2);
    clip_to_horizon(vertices, x, n, &mut rel);
    if rel.len() < 3 {
        return 0.0;
    }
    contour_integral(&rel, n).max(0.0)
}

/// Points within this fraction of their distance from the horizon plane
/// count as on it: they contribute nothing, and keeping them avoids
/// spurious slivers.
const HORIZON_EPS: f64 = 1e-14;

/// One edge's term θ (n · û) of Lambert's sum, edge (a, b) relative to x.
#[inline]
fn edge_term(a: DVec3, b: DVec3, n: DVec3) -> f64 {
    let c = a.cross(b);
    let cl = c.length();
    if cl == 0.0 {
        return 0.0;
    }
    cl.atan2(a.dot(b)) * n.dot(c) / cl
}

/// Signed Lambert contour integral from a differential area at `x` (unit
/// normal `n`) over one closed ring lying in a plane with front normal
/// `polygon_normal`: positive when the ring runs counter-clockwise about
/// that normal, negative when clockwise, horizon clipped, not clamped.
///
/// The integral is additive over regions, so the form factor of a planar
/// region with holes is the sum over its rings with the outer ring
/// counter-clockwise and the holes clockwise (the local pass's visible part
/// of a source). A plane that shows its back to `x` gives 0 for every ring.
pub fn point_polygon_signed_contour(
    x: DVec3,
    n: DVec3,
    ring: &[DVec3],
    polygon_normal: DVec3,
) -> f64 {
    if ring.len() < 3 || (x - ring[0]).dot(polygon_normal) <= 0.0 {
        return 0.0;
    }
    let mut rel: Vec<DVec3> = Vec::with_capacity(ring.len() + 2);
    clip_to_horizon(ring, x, n, &mut rel);
    if rel.len() < 3 {
        return 0.0;
    }
    contour_integral(&rel, n)
}

/// Lambert's sum over a polygon given relative to the point (vertex − x),
/// ordered counter-clockwise about the polygon's front normal, which faces x.
fn contour_integral(rel: &[DVec3], n: DVec3) -> f64 {
    let k = rel.len();
    let mut sum = 0.0;
    for i in 0..k {
        sum += edge_term(rel[i], rel[(i + 1) % k], n);
    }
    // Seen from x the front-facing ring runs clockwise, so the raw sum is
    // negative.
    -sum / (2.0 * PI)
}

/// Sutherland–Hodgman clip of the polygon to {p : (p − x)·n ≥ 0}, writing
/// vertices relative to x.
fn clip_to_horizon(vertices: &[DVec3], x: DVec3, n: DVec3, out: &mut Vec<DVec3>) {
    let k = vertices.len();
    let scale = vertices
        .iter()
        .map(|&p| (p - x).length())
        .fold(0.0, f64::max);
    let eps = HORIZON_EPS * scale;
    for i in 0..k {
        let p = vertices[i] - x;
        let q = vertices[(i + 1) % k] - x;
        let hp = p.dot(n);
        let hq = q.dot(n);
        if hp >= -eps {
            out.push(p);
        }
        if (hp > eps && hq < -eps) || (hp < -eps && hq > eps) {
            let t = hp / (hp - hq);
            let mut m = p + (q - p) * t;
            m -= n * m.dot(n);
            out.push(m);
        }
    }
}

/// A node-to-node form factor F_rs (from receiver r to source s) with the
/// bounds used by the refinement oracle (paper eq. 2).
///
/// The average is an accurate area average of the exact point-to-polygon
/// factor (see [`node_to_node`]). The bounds are *sampled*, not strict: the
/// minimum and maximum of the point form factor over the centre, corners,
/// edge midpoints, centre–corner midpoints and the quadrature points (the
/// average itself included). Boundary samples are pulled a hair towards the
/// centre so that a point lying in the source's plane (polygons sharing an
/// edge) samples the limit value instead of 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FormFactorEstimate {
    /// Receiver-averaged form factor (adaptive quadrature, see
    /// [`node_to_node`]).
    pub f: f64,
    /// Point form factor at the receiver's centroid.
    pub f_center: f64,
    /// Smallest sampled point form factor.
    pub f_min: f64,
    /// Largest sampled point form factor.
    pub f_max: f64,
}

/// Absolute tolerance on the area-averaged form factor, plus a relative part.
/// 2e-4 relative keeps the furnace row sums within 1e-3; 1e-5 cost 6× the
/// time of a whole global pass for no visible change in the furnace.
const FF_ABS_TOL: f64 = 1e-5;
const FF_REL_TOL: f64 = 2e-4;
/// Deepest midpoint subdivision of a fan triangle (4^depth pieces at most,
/// only next to shared edges and corners). Along a shared edge the number
/// of triangles doubles per level; depth 6 keeps Howell's shared-edge case
/// within 1e-4 at a quarter of the cost of depth 12.
const FF_MAX_DEPTH: u32 = 6;

/// How many times larger than the source a receiver must be before
/// [`node_to_node`] integrates over the source instead.
const SWAP_RATIO: f64 = 4.0;

/// Estimates F_rs from the receiver `receiver` (world vertices, ccw about
/// `receiver_normal`) to the source `source` (world vertices, ccw about
/// `source_normal`), unoccluded. See [`FormFactorEstimate`].
///
/// F_rs = (1/A_r) ∫_r F(x → s) dA(x) with the exact point factor F(x → s)
/// ([`point_polygon`]). The receiver is cut into fan triangles about its
/// centroid; each is integrated with the 3-point interior rule (degree 2,
/// points at barycentric (2/3, 1/6, 1/6)) and compared with the same rule on
/// its four midpoint children; triangles whose two estimates differ by more
/// than their share of the tolerance are subdivided further. The integrand
/// is smooth except where the receiver touches the source's plane (shared
/// edges, corners), where its derivative is logarithmically singular: the
/// subdivision then grades itself towards that edge, and the interior rule
/// never evaluates on it (where the point factor drops to 0).
///
/// The quadrature runs over the smaller of the two nodes and the other
/// direction follows by reciprocity: its tolerance is absolute on the
/// integrated side's factor, and over a large receiver with a small source
/// that factor is tiny, so the tolerance would be loose against it and the
/// depth limit would stop the grading long before it reached a small
/// source's contact line (the gallery's 0.016 m² box faces standing on its
/// 168 m² floor got F = 0.245 instead of 0.471).
pub fn node_to_node(
    receiver: &[DVec3],
    receiver_normal: DVec3,
    source: &[DVec3],
    source_normal: DVec3,
) -> FormFactorEstimate {
    let (ar, as_) = (
        polygon_area(receiver, receiver_normal),
        polygon_area(source, source_normal),
    );
    if as_ * SWAP_RATIO < ar && as_ > 0.0 {
        let sr = estimate(source, source_normal, receiver, receiver_normal, None);
        let f_rs = sr.f * as_ / ar;
        return estimate(
            receiver,
            receiver_normal,
            source,
            source_normal,
            Some(Known {
                average: f_rs,
                interior_bounds: true,
            }),
        );
    }
    estimate(receiver, receiver_normal, source, source_normal, None)
}

/// Both directions of a pair at once: the average is integrated once (over
/// the smaller node when [`node_to_node`] would), the other direction
/// follows by reciprocity (A_r F_rs = A_s F_sr, exact for the averages)
/// with its own sampled bounds. Halves the quadrature of initial linking.
pub fn node_to_node_pair(
    receiver: &[DVec3],
    receiver_normal: DVec3,
    source: &[DVec3],
    source_normal: DVec3,
) -> (FormFactorEstimate, FormFactorEstimate) {
    let (ar, as_) = (
        polygon_area(receiver, receiver_normal),
        polygon_area(source, source_normal),
    );
    if as_ * SWAP_RATIO < ar && as_ > 0.0 {
        // The integration over the source is its own full estimate.
        let sr = estimate(source, source_normal, receiver, receiver_normal, None);
        let rs = estimate(
            receiver,
            receiver_normal,
            source,
            source_normal,
            Some(Known {
                average: sr.f * as_ / ar,
                interior_bounds: true,
            }),
        );
        return (rs, sr);
    }
    let rs = estimate(receiver, receiver_normal, source, source_normal, None);
    let f_sr = if as_ > 0.0 { rs.f * ar / as_ } else { 0.0 };
    let sr = estimate(
        source,
        source_normal,
        receiver,
        receiver_normal,
        Some(Known {
            average: f_sr,
            interior_bounds: false,
        }),
    );
    (rs, sr)
}

fn polygon_area(points: &[DVec3], normal: DVec3) -> f64 {
    (1..points.len().saturating_sub(1))
        .map(|i| tri_area(&[points[0], points[i], points[i + 1]], normal))
        .sum()
}

/// An average found by reciprocity, for which [`estimate`] only samples
/// the bounds.
#[derive(Clone, Copy, Debug)]
struct Known {
    average: f64,
    /// Sample the coarse rule's interior points as well as the boundary:
    /// the refinement oracle and the local pass read the bounds of links
    /// made by [`node_to_node`], and over a large receiver the boundary
    /// samples alone miss the extremes (the Cornell box at medium: 12.3 %
    /// from the path tracer instead of 10.9 %). Initial linking's reverse
    /// direction keeps the cheaper bounds it always had.
    interior_bounds: bool,
}

/// [`node_to_node`], or only its sampled bounds around a known average.
fn estimate(
    receiver: &[DVec3],
    receiver_normal: DVec3,
    source: &[DVec3],
    source_normal: DVec3,
    known: Option<Known>,
) -> FormFactorEstimate {
    let k = receiver.len();
    if k < 3 || source.len() < 3 {
        return FormFactorEstimate {
            f: 0.0,
            f_center: 0.0,
            f_min: 0.0,
            f_max: 0.0,
        };
    }
    let c = centroid3(receiver);
    let ff = |x: DVec3| point_polygon(x, receiver_normal, source, source_normal);
    let fc = ff(c);
    let (mut lo, mut hi) = (fc, fc);
    let pull = |p: DVec3| p + (c - p) * 1e-7;
    for i in 0..k {
        let p = receiver[i];
        let q = receiver[(i + 1) % k];
        for v in [ff(pull(p)), ff(pull(0.5 * (p + q))), ff(0.5 * (c + p))] {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if let Some(Known {
        average: f,
        interior_bounds,
    }) = known
    {
        if interior_bounds {
            for i in 0..k {
                let t = [c, receiver[i], receiver[(i + 1) % k]];
                tri_rule(&t, &ff, &mut lo, &mut hi);
            }
        }
        return FormFactorEstimate {
            f,
            f_center: fc,
            f_min: lo.min(f),
            f_max: hi.max(f),
        };
    }
    let full_area: f64 = (1..k - 1)
        .map(|i| {
            tri_area(
                &[receiver[0], receiver[i], receiver[i + 1]],
                receiver_normal,
            )
        })
        .sum();
    if full_area <= 0.0 {
        return FormFactorEstimate {
            f: fc,
            f_center: fc,
            f_min: lo,
            f_max: hi,
        };
    }
    // Where the source's plane cuts the receiver (one polygon piercing or
    // standing on another) the point factor jumps from its front-side limit
    // to 0 behind the plane; integrating across that line would refine
    // along it forever. Integrate over the front part only: its boundary
    // carries the line like a shared edge, which the grading handles.
    let front = front_part(receiver, source[0], source_normal);
    let part: &[DVec3] = front.as_deref().unwrap_or(receiver);
    if part.len() < 3 {
        return FormFactorEstimate {
            f: 0.0,
            f_center: fc,
            f_min: lo.min(0.0),
            f_max: hi.max(0.0),
        };
    }
    if front.is_some() {
        lo = lo.min(0.0);
    }
    let pc = centroid3(part);
    let mut tris: Vec<([DVec3; 3], f64, f64)> = Vec::with_capacity(part.len());
    let mut coarse_integral = 0.0;
    for i in 0..part.len() {
        let t = [pc, part[i], part[(i + 1) % part.len()]];
        let a = tri_area(&t, receiver_normal);
        if a > 0.0 {
            let m = tri_rule(&t, &ff, &mut lo, &mut hi);
            tris.push((t, a, m));
            coarse_integral += a * m;
        }
    }
    let coarse = coarse_integral / full_area;
    if front.is_none() && well_separated(receiver, c, source) {
        return FormFactorEstimate {
            f: coarse,
            f_center: fc,
            f_min: lo.min(coarse),
            f_max: hi.max(coarse),
        };
    }
    let tol = (FF_ABS_TOL + FF_REL_TOL * coarse.abs()) * full_area;
    let acc = adapt(&tris, tol, &ff, &mut lo, &mut hi);
    let f = acc / full_area;
    FormFactorEstimate {
        f,
        f_center: fc,
        f_min: lo.min(f),
        f_max: hi.max(f),
    }
}

/// The part of a convex polygon on the front side of the plane through
/// `origin` with normal `normal`, when the plane cuts it; `None` when the
/// polygon lies wholly in front (or on the plane), an empty vector when it
/// lies wholly behind.
fn front_part(points: &[DVec3], origin: DVec3, normal: DVec3) -> Option<Vec<DVec3>> {
    let heights: Vec<f64> = points.iter().map(|&p| (p - origin).dot(normal)).collect();
    let scale = points
        .iter()
        .map(|&p| (p - origin).length())
        .fold(0.0, f64::max);
    let eps = 1e-12 * scale;
    if heights.iter().all(|&h| h >= -eps) {
        return None;
    }
    if heights.iter().all(|&h| h <= eps) {
        return Some(Vec::new());
    }
    let k = points.len();
    let mut out = Vec::with_capacity(k + 1);
    for i in 0..k {
        let j = (i + 1) % k;
        let (hp, hq) = (heights[i], heights[j]);
        if hp >= -eps {
            out.push(points[i]);
        }
        if (hp > eps && hq < -eps) || (hp < -eps && hq > eps) {
            let t = hp / (hp - hq);
            out.push(points[i] + (points[j] - points[i]) * t);
        }
    }
    Some(out)
}

/// The gap between two polygons measured against the first one's radius
/// (centroid `c`) above which the point factor to the second is smooth
/// enough over the first for the degree-2 rule alone. Measured on unit
/// squares against the adaptive rule: relative error 3e-4 at a gap of 0.7
/// radii, 7e-5 at 2, 5e-6 at 6 (it falls as (radius / gap)³).
const SEPARATION: f64 = 2.0;

/// True when every point of `source` is at least `SEPARATION` = 2 radii of
/// `receiver` (about its centroid `c`) away from `c`.
pub fn well_separated(receiver: &[DVec3], c: DVec3, source: &[DVec3]) -> bool {
    separated_by(receiver, c, source, SEPARATION)
}

/// True when every point of `source` is at least `factor` radii of
/// `receiver` (about its centroid `c`) away from `c`.
pub fn separated_by(receiver: &[DVec3], c: DVec3, source: &[DVec3], factor: f64) -> bool {
    let r = receiver
        .iter()
        .map(|&p| (p - c).length_squared())
        .fold(0.0, f64::max)
        .sqrt();
    let cs = centroid3(source);
    let rs = source
        .iter()
        .map(|&p| (p - cs).length_squared())
        .fold(0.0, f64::max)
        .sqrt();
    (c - cs).length() - rs >= factor * r
}

/// Mean of `f` over a planar convex polygon (world vertices, ccw about
/// `normal`): the fan about the centroid, each triangle by the 3-point
/// interior rule (degree 2), area-weighted. Never evaluates on the boundary.
pub fn polygon_mean(points: &[DVec3], normal: DVec3, f: impl Fn(DVec3) -> f64) -> f64 {
    let k = points.len();
    if k < 3 {
        return 0.0;
    }
    let c = centroid3(points);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut acc, mut area) = (0.0, 0.0);
    for i in 0..k {
        let t = [c, points[i], points[(i + 1) % k]];
        let a = tri_area(&t, normal);
        if a > 0.0 {
            acc += a * tri_rule(&t, &f, &mut lo, &mut hi);
            area += a;
        }
    }
    if area > 0.0 { acc / area } else { f(c) }
}

fn tri_area(t: &[DVec3; 3], n: DVec3) -> f64 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0]).dot(n)
}

/// Mean of `f` over the triangle by the 3-point interior rule (degree 2).
fn tri_rule(t: &[DVec3; 3], f: &impl Fn(DVec3) -> f64, lo: &mut f64, hi: &mut f64) -> f64 {
    let (a, b) = (2.0 / 3.0, 1.0 / 6.0);
    let mut s = 0.0;
    for i in 0..3 {
        let x = t[i] * a + t[(i + 1) % 3] * b + t[(i + 2) % 3] * b;
        let v = f(x);
        *lo = lo.min(v);
        *hi = hi.max(v);
        s += v;
    }
    s / 3.0
}

/// One triangle of [`adapt`]'s partition with its two estimates: the
/// degree-2 rule on it (`coarse`, a mean) and on its four midpoint children
/// (`kids`, their means); `error` = |fine − coarse| × area, the estimate
/// of the coarse integral's error (the fine one is far better).
struct Piece {
    t: [DVec3; 3],
    area: f64,
    kids: [f64; 4],
    error: f64,
    depth: u32,
}

impl Piece {
    fn children(t: &[DVec3; 3]) -> [[DVec3; 3]; 4] {
        let (m01, m12, m20) = (
            0.5 * (t[0] + t[1]),
            0.5 * (t[1] + t[2]),
            0.5 * (t[2] + t[0]),
        );
        [
            [t[0], m01, m20],
            [m01, t[1], m12],
            [m20, m12, t[2]],
            [m12, m20, m01],
        ]
    }

    fn new(
        t: [DVec3; 3],
        area: f64,
        coarse: f64,
        depth: u32,
        f: &impl Fn(DVec3) -> f64,
        lo: &mut f64,
        hi: &mut f64,
    ) -> Piece {
        let kids = Self::children(&t);
        let kids: [f64; 4] = std::array::from_fn(|i| tri_rule(&kids[i], f, lo, hi));
        let fine = 0.25 * kids.iter().sum::<f64>();
        Piece {
            t,
            area,
            kids,
            error: (fine - coarse).abs() * area,
            depth,
        }
    }

    fn integral(&self) -> f64 {
        0.25 * self.area * self.kids.iter().sum::<f64>()
    }
}

impl PartialEq for Piece {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}
impl Eq for Piece {}
impl PartialOrd for Piece {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Piece {
    /// By error; ties by depth, then vertices, so the order (and the
    /// result) never depends on how the heap happens to be laid out.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.error
            .total_cmp(&other.error)
            .then(other.depth.cmp(&self.depth))
            .then_with(|| {
                let key = |p: &Piece| p.t.map(|v| v.to_array().map(f64::to_bits));
                key(self).cmp(&key(other))
            })
    }
}

/// Integral of `f` over the triangles `tris` (each with its area and coarse
/// mean) to the absolute tolerance `tol`, globally adaptive: the piece with
/// the largest error estimate is split until the estimates sum to `tol`
/// (or every remaining piece is `FF_MAX_DEPTH` deep). Splitting where the
/// error is, instead of giving each piece a share of `tol` by its area,
/// halved the point factors of the gallery's initial linking, where shared
/// edges grade the pieces towards them.
fn adapt(
    tris: &[([DVec3; 3], f64, f64)],
    tol: f64,
    f: &impl Fn(DVec3) -> f64,
    lo: &mut f64,
    hi: &mut f64,
) -> f64 {
    let mut heap = std::collections::BinaryHeap::with_capacity(4 * tris.len());
    let mut done = 0.0;
    let mut error = 0.0;
    for &(t, a, m) in tris {
        let p = Piece::new(t, a, m, 0, f, lo, hi);
        error += p.error;
        heap.push(p);
    }
    while error > tol {
        let Some(p) = heap.pop() else { break };
        error -= p.error;
        if p.depth >= FF_MAX_DEPTH {
            done += p.integral();
            continue;
        }
        let (qa, kids) = (0.25 * p.area, Piece::children(&p.t));
        for (k, m) in kids.into_iter().zip(p.kids) {
            let c = Piece::new(k, qa, m, p.depth + 1, f, lo, hi);
            error += c.error;
            heap.push(c);
        }
    }
    // Summed in heap order, which is fixed by the pieces themselves.
    done + heap
        .into_sorted_vec()
        .iter()
        .map(Piece::integral)
        .sum::<f64>()
}

/// Vertex-weighted area centroid of a planar convex polygon in 3D.
pub fn centroid3(points: &[DVec3]) -> DVec3 {
    let k = points.len();
    if k == 0 {
        return DVec3::ZERO;
    }
    let o = points[0];
    let mut acc = DVec3::ZERO;
    let mut w = 0.0;
    for i in 1..k.saturating_sub(1) {
        let a = (points[i] - o).cross(points[i + 1] - o).length();
        acc += (o + points[i] + points[i + 1]) * (a / 3.0);
        w += a;
    }
    if w > 0.0 {
        acc / w
    } else {
        points.iter().copied().sum::<DVec3>() / k as f64
    }
}

/// How much of a source a receiver sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Visibility {
    /// No candidate occluder in the shaft: V = 1 exactly.
    Full,
    /// Some rays blocked, or candidates whose effect was not resolved: V is
    /// the unblocked fraction of the rays, bounds [0, 1].
    Partial,
    /// Every ray blocked: V = 0 (sampled, not proven).
    Occluded,
}

/// A visibility estimate V_rs with its bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisibilityEstimate {
    /// Classification.
    pub class: Visibility,
    /// Fraction of unblocked rays (1 for full, 0 for occluded).
    pub v: f64,
    /// Lower bound: 1 when fully visible, else 0.
    pub v_min: f64,
    /// Upper bound: 0 when occluded, else 1.
    pub v_max: f64,
    /// Rays cast (0 when the shaft was empty).
    pub rays: u32,
}

impl VisibilityEstimate {
    /// Fully visible: V = 1, bounds [1, 1].
    pub const FULL: VisibilityEstimate = VisibilityEstimate {
        class: Visibility::Full,
        v: 1.0,
        v_min: 1.0,
        v_max: 1.0,
        rays: 0,
    };
}

/// One side of a visibility query: a convex planar node of an input polygon.
#[derive(Clone, Copy, Debug)]
pub struct VisNode<'a> {
    /// The input polygon the node belongs to (ignored by the rays).
    pub polygon: PolygonId,
    /// The node's world-space outline (convex, planar).
    pub outline: &'a [DVec3],
    /// Its front normal.
    pub normal: DVec3,
}

/// Estimates V_rs between two nodes.
///
/// 1. `rays` stratified rays between jittered points of both nodes, seeded
///    by `seed` (derive it from the node ids so results do not depend on
///    threads), tested with [`Tracer::occluded`]. None open: occluded.
/// 2. All open: fully visible only if the shaft proves it.
///    [`Tracer::shaft_any`] looks for a candidate occluder between the two
///    outlines (the two input polygons ignored) that survives an exact plane
///    test: a candidate whose plane has both outlines on one closed side, or
///    that lies behind the plane of one node while the other node is in
///    front of it, can only touch segments lying in a plane, so it does not
///    count. No candidate: fully visible.
pub fn node_visibility(
    scene: &Scene,
    tracer: &Tracer,
    receiver: VisNode<'_>,
    source: VisNode<'_>,
    rays: u32,
    seed: u64,
) -> VisibilityEstimate {
    let ignore = [receiver.polygon, source.polygon];
    let size = tracer.scene_size();
    let eps = 1e-9 * size;
    // The rays come first: in furnished rooms most pairs have some ray
    // blocked, which settles "not fully visible" without building a shaft
    // (gallery: 96 % of the pairs). Only pairs whose rays all pass need the
    // shaft's proof that nothing at all is in the way.
    let n = rays.max(1);
    let sample = ray_visibility(tracer, receiver, source, n, seed);
    if sample.open == n
        && !tracer.shaft_any(receiver.outline, source.outline, &ignore, |c| {
            scene
                .polygons
                .get(c)
                .is_none_or(|poly| !separated(poly, receiver, source, eps))
        })
    {
        return VisibilityEstimate::FULL;
    }
    if sample.open == 0 {
        VisibilityEstimate {
            class: Visibility::Occluded,
            v: 0.0,
            v_min: 0.0,
            v_max: 0.0,
            rays: n,
        }
    } else {
        VisibilityEstimate {
            class: Visibility::Partial,
            v: sample.fraction(n),
            v_min: 0.0,
            v_max: 1.0,
            rays: n,
        }
    }
}

/// What [`ray_visibility`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RaySample {
    /// Unblocked rays.
    pub open: u32,
    /// Weight of the unblocked rays (each an estimate of π F(x → source) at
    /// its receiver point x, see [`ray_visibility`]).
    pub w_open: f64,
    /// Weight of all rays.
    pub w_all: f64,
}

impl RaySample {
    /// The kernel-weighted visible fraction (the plain fraction when every
    /// pair is grazing).
    pub fn fraction(&self, rays: u32) -> f64 {
        if self.w_all > 0.0 {
            self.w_open / self.w_all
        } else {
            f64::from(self.open) / f64::from(rays.max(1))
        }
    }
}

/// Most rays one visibility estimate may cast: a 256 × 256 stratification.
/// The noise at 65,536 rays (at most ±0.002 on V) is far below any tolerance, and
/// the bound keeps the strata count within `u32` (an unbounded count wrapped
/// to 0 strata and divided by zero).
pub const MAX_VISIBILITY_RAYS: u32 = 65_536;

/// `rays` stratified rays between two nodes, ignoring the two nodes' own
/// polygons, each weighted by an estimate of π F(x → source) at its
/// receiver point x.
///
/// V is then the ratio of unblocked to total weight, an estimator of
/// ∫∫K·V / ∫∫K with K = cos θ_r cos θ_s / r²: the plain fraction weights
/// far, grazing pairs like near, facing ones, which on the Cornell box's
/// ceiling biased V low by several per cent. How the source point is drawn
/// depends on how near the nodes are:
/// - far apart (every receiver point at least one source radius from the
///   source's centroid), area-uniformly with weight K·A_s, which varies
///   little;
/// - near, uniformly in the solid angle the source subtends from x
///   ([`solid_angle_point`]) with weight Ω(x) cos θ_r, which is bounded:
///   area sampling's 1/r² weights next to a contact let one close ray
///   outweigh all the others, and the mutually visible close pairs were
///   then usually missed, biasing V low. The rays start on the smaller
///   node (below).
///
/// Measured on the gallery's initial links (16 rays), per-polygon Σ F·V
/// against the traced closure over 159 polygons: area sampling with a
/// fixed stratum pairing, RMS 0.161 and mean −0.047; solid-angle sampling
/// from the smaller node, 0.066 and +0.006; with the random pairing,
/// 0.073 and +0.001 (the fixed pairing's bias is gone; what remains is
/// noise, 0.044 at 256 rays).
pub fn ray_visibility(
    tracer: &Tracer,
    receiver: VisNode<'_>,
    source: VisNode<'_>,
    rays: u32,
    seed: u64,
) -> RaySample {
    let ignore = [receiver.polygon, source.polygon];
    let n = rays.clamp(1, MAX_VISIBILITY_RAYS);
    let mut rng = SplitMix64::new(seed);
    let side = (n as f64).sqrt().ceil().max(1.0) as u32;
    let strata = side * side;
    let near = source.outline.len() >= 3
        && !separated_by(
            source.outline,
            centroid3(source.outline),
            receiver.outline,
            1.0,
        );
    // The kernel is symmetric, so near pairs may start their rays on
    // either node: on the smaller, whose points all see the larger under a
    // similar solid angle (from a floor, a box face standing on it subtends
    // nearly 2π at its foot and nothing far away; from the face, the floor
    // subtends about π everywhere).
    let (mut receiver, mut source) = (receiver, source);
    let (mut receiver_fan, mut source_fan) = (Fan::new(receiver.outline), Fan::new(source.outline));
    if near && receiver.outline.len() >= 3 && source_fan.total < receiver_fan.total {
        std::mem::swap(&mut receiver, &mut source);
        std::mem::swap(&mut receiver_fan, &mut source_fan);
    }
    let source_area = 0.5 * source_fan.total;
    let mut out = RaySample {
        open: 0,
        w_open: 0.0,
        w_all: 0.0,
    };
    // Receiver stratum k pairs with source stratum pairing[k], a random
    // permutation: a fixed pairing (it was 7k + 3) samples only a lattice
    // of the stratum pairs, and between a floor and a lamp with a box in
    // between that lattice saw V = 0.41 at 64 rays and 0.65 at 256, averaged
    // over 50 seeds, where the converged value is 0.56.
    let mut pairing = [0u16; PAIRING_MAX];
    let shuffled = strata as usize <= PAIRING_MAX;
    if shuffled {
        for (i, p) in pairing.iter_mut().enumerate().take(strata as usize) {
            *p = i as u16;
        }
        for i in (1..strata as usize).rev() {
            // Lemire's multiply-shift range reduction: no division.
            let j = (((rng.next_u64() >> 32) * (i as u64 + 1)) >> 32) as usize;
            pairing.swap(i, j);
        }
    }
    for k in 0..n {
        let sr = k % strata;
        let ss = if shuffled {
            u32::from(pairing[sr as usize])
        } else {
            (rng.next_u64() % u64::from(strata)) as u32
        };
        let pr = receiver_fan.sample_uv(stratum_uv(sr, side, &mut rng));
        let (u, v) = stratum_uv(ss, side, &mut rng);
        let by_angle = if near {
            solid_angle_point(pr, source.outline, source.normal, u, v)
        } else {
            None
        };
        let (ps, w) = match by_angle {
            Some((ps, omega)) => {
                let d = (ps - pr).normalize_or_zero();
                (ps, omega * d.dot(receiver.normal).max(0.0))
            }
            None => {
                let ps = source_fan.sample(u, v);
                let d = ps - pr;
                let r2 = d.length_squared();
                let k = if r2 > 0.0 {
                    (d.dot(receiver.normal).max(0.0) * (-d).dot(source.normal).max(0.0)) / (r2 * r2)
                } else {
                    0.0
                };
                (ps, k * source_area)
            }
        };
        out.w_all += w;
        if !tracer.occluded(pr, ps, &ignore) {
            out.open += 1;
            out.w_open += w;
        }
    }
    out
}

/// Most strata [`ray_visibility`] pairs by a random permutation; beyond, each
/// ray draws its source stratum independently.
const PAIRING_MAX: usize = 256;

/// A point of the convex polygon `points` (front normal `normal`) drawn
/// uniformly in the solid angle it subtends from `x`, and that solid angle
/// Ω; (u, v) ∈ [0, 1]² stratify it. The fan triangle is chosen by its share
/// of Ω along u, then Arvo's spherical-triangle warp ("Stratified sampling
/// of spherical triangles", SIGGRAPH 1995) maps (u, v) into it. `None` when
/// `x` is not in front of the polygon, the polygon has more than
/// `FAN_CACHE` vertices or subtends nothing, or the warp loses precision.
pub fn solid_angle_point(
    x: DVec3,
    points: &[DVec3],
    normal: DVec3,
    u: f64,
    v: f64,
) -> Option<(DVec3, f64)> {
    let k = points.len();
    if !(3..=FAN_CACHE).contains(&k) {
        return None;
    }
    let h = (x - points[0]).dot(normal);
    if h.is_nan() || h <= 0.0 {
        return None;
    }
    let mut dirs = [DVec3::ZERO; FAN_CACHE];
    for (d, &p) in dirs.iter_mut().zip(points) {
        *d = (p - x).normalize_or_zero();
    }
    // Van Oosterom and Strackee's formula: no cancellation for small
    // triangles, unlike the angle excess.
    let mut omegas = [0.0; FAN_CACHE];
    let mut total = 0.0;
    for i in 1..k - 1 {
        let (a, b, c) = (dirs[0], dirs[i], dirs[i + 1]);
        let num = a.dot(b.cross(c)).abs();
        let den = 1.0 + a.dot(b) + b.dot(c) + c.dot(a);
        omegas[i] = 2.0 * num.atan2(den);
        total += omegas[i];
    }
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    let mut target = u.clamp(0.0, 1.0) * total;
    let mut t = k - 2;
    for (i, &o) in omegas.iter().enumerate().take(k - 1).skip(1) {
        if target <= o || i == k - 2 {
            t = i;
            break;
        }
        target -= o;
    }
    let omega = omegas[t];
    if omega <= 0.0 {
        return None;
    }
    let area = target.clamp(0.0, omega);
    let (a, b, c) = (dirs[0], dirs[t], dirs[t + 1]);
    // The angle α at a between the arcs to b and c, without trigonometry:
    // (a × b) × (a × c) = (a · (b × c)) a and (a × b)·(a × c) =
    // b·c − (a·b)(a·c) for a unit a.
    let norm = a.cross(b).length() * a.cross(c).length();
    if norm.is_nan() || norm <= 0.0 {
        return None;
    }
    let sin_alpha = a.dot(b.cross(c)).abs() / norm;
    let cos_alpha = (b.dot(c) - a.dot(b) * a.dot(c)) / norm;
    // sin and cos of (area − α).
    let (sin_area, cos_area) = area.sin_cos();
    let s = sin_area * cos_alpha - cos_area * sin_alpha;
    let c_ = cos_area * cos_alpha + sin_area * sin_alpha;
    let uu = c_ - cos_alpha;
    let vv = s + sin_alpha * a.dot(b);
    let q =
        (((vv * c_ - uu * s) * cos_alpha - vv) / ((vv * s + uu * c_) * sin_alpha)).clamp(-1.0, 1.0);
    let c_hat = a * q + (c - a * c.dot(a)).normalize_or_zero() * (1.0 - q * q).max(0.0).sqrt();
    let z = 1.0 - v.clamp(0.0, 1.0) * (1.0 - c_hat.dot(b));
    let dir =
        b * z + (c_hat - b * c_hat.dot(b)).normalize_or_zero() * (1.0 - z * z).max(0.0).sqrt();
    let towards = dir.dot(normal);
    if towards.is_nan() || towards >= 0.0 {
        return None;
    }
    let p = x + dir * (-h / towards);
    p.is_finite().then_some((p, total))
}

/// True when polygon `c` provably cannot block a segment from a point of `r`
/// to a point of `s` (except segments lying in a plane, which the rays never
/// resolve anyway).
fn separated(c: &crate::scene::Polygon, r: VisNode<'_>, s: VisNode<'_>, eps: f64) -> bool {
    let side = |pts: &[DVec3], o: DVec3, n: DVec3| -> (bool, bool) {
        let mut front = true;
        let mut back = true;
        for &p in pts {
            let h = (p - o).dot(n);
            front &= h >= -eps;
            back &= h <= eps;
        }
        (front, back)
    };
    // c's plane separates (weakly) the shaft from nothing: both nodes on one side.
    let (rf, rb) = side(r.outline, c.frame.origin, c.frame.n);
    let (sf, sb) = side(s.outline, c.frame.origin, c.frame.n);
    if (rf && sf) || (rb && sb) {
        return true;
    }
    // c behind one node's plane while the other node is in front of it.
    for (a, b) in [(r, s), (s, r)] {
        let o = a.outline[0];
        let (_, cb) = side(&c.vertices, o, a.normal);
        let (bf, _) = side(b.outline, o, a.normal);
        if cb && bf {
            return true;
        }
    }
    false
}

/// A jittered point of stratum `index` of a `side × side` grid over the
/// unit square.
fn stratum_uv(index: u32, side: u32, rng: &mut SplitMix64) -> (f64, f64) {
    let (i, j) = (index % side, index / side);
    let u = (i as f64 + rng.next_f64()) / side as f64;
    let v = (j as f64 + rng.next_f64()) / side as f64;
    (u, v)
}

/// Maps (u, v) ∈ [0, 1]² to a point of the convex polygon `points`,
/// area-uniformly and continuously in u within each fan triangle, so
/// stratified (u, v) give stratified points.
pub fn sample_convex(points: &[DVec3], u: f64, v: f64) -> DVec3 {
    Fan::new(points).sample(u, v)
}

/// Most vertices whose fan areas [`Fan`] keeps; beyond, it recomputes them
/// per sample.
const FAN_CACHE: usize = 16;

/// A convex polygon's triangle fan from its first vertex with the twice
/// areas of its triangles, computed once for all the samples of a ray
/// batch (recomputing them per ray was a sixth of a global pass's time).
struct Fan<'a> {
    points: &'a [DVec3],
    areas: [f64; FAN_CACHE],
    total: f64,
}

impl<'a> Fan<'a> {
    fn new(points: &'a [DVec3]) -> Fan<'a> {
        let mut fan = Fan {
            points,
            areas: [0.0; FAN_CACHE],
            total: 0.0,
        };
        if points.len() >= 3 {
            let o = points[0];
            for i in 1..points.len() - 1 {
                let a = (points[i] - o).cross(points[i + 1] - o).length();
                if i < FAN_CACHE {
                    fan.areas[i] = a;
                }
                fan.total += a;
            }
        }
        fan
    }

    /// Twice the area of fan triangle (0, i, i + 1).
    fn area(&self, i: usize) -> f64 {
        if i < FAN_CACHE && self.total > 0.0 {
            return self.areas[i];
        }
        let o = self.points[0];
        (self.points[i] - o).cross(self.points[i + 1] - o).length()
    }

    fn sample_uv(&self, (u, v): (f64, f64)) -> DVec3 {
        self.sample(u, v)
    }

    fn sample(&self, u: f64, v: f64) -> DVec3 {
        let points = self.points;
        let k = points.len();
        if k == 0 {
            return DVec3::ZERO;
        }
        if k < 3 || self.total <= 0.0 {
            return points[0];
        }
        let o = points[0];
        let mut target = u.clamp(0.0, 1.0) * self.total;
        let (mut t, mut at) = (k - 3, 0.0);
        for i in 1..k - 1 {
            let a = self.area(i);
            if target <= a || i == k - 2 {
                (t, at) = (i - 1, a);
                break;
            }
            target -= a;
        }
        let uu = if at > 0.0 {
            (target / at).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let su = uu.sqrt();
        let (b, c) = (points[t + 1], points[t + 2]);
        o * (1.0 - su) + b * (su * (1.0 - v)) + c * (su * v)
    }
}

/// SplitMix64: a tiny, well-mixed deterministic generator for ray jitter.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator started from `seed`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// A seed mixing a few ids (node and polygon indices), independent of
/// threads and call order.
pub fn seed_from(ids: &[u64]) -> u64 {
    let mut h = 0x243F_6A88_85A3_08D3u64;
    for &x in ids {
        h = SplitMix64::new(h ^ x.wrapping_mul(0x9E37_79B9_7F4A_7C15)).next_u64();
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Howell's catalog, plane element to a parallel rectangle, the element's
    /// normal through one corner: a × b rectangle at distance c.
    fn howell_parallel(a: f64, b: f64, c: f64) -> f64 {
        let (x, y) = (a / c, b / c);
        let sx = (1.0 + x * x).sqrt();
        let sy = (1.0 + y * y).sqrt();
        (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
    }

    /// Howell's catalog, plane element to a rectangle in a perpendicular
    /// plane: the rectangle has one edge (length a) on the intersection line,
    /// extends b away from it, and the element lies at distance c from that
    /// line, opposite one corner.
    fn howell_perpendicular(a: f64, b: f64, c: f64) -> f64 {
        let (x, y) = (b / a, c / a);
        let r = (x * x + y * y).sqrt();
        ((1.0 / y).atan() - y / r * (1.0 / r).atan()) / (2.0 * PI)
    }

    fn rel_err(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn parallel_rectangle_matches_howell() {
        for &(a, b, c) in &[
            (1.0, 1.0, 1.0),
            (2.0, 0.5, 1.0),
            (0.1, 3.0, 0.7),
            (5.0, 5.0, 0.2),
        ] {
            // Rectangle at height c, facing down, corner above the origin.
            let verts = [
                DVec3::new(0.0, 0.0, c),
                DVec3::new(0.0, b, c),
                DVec3::new(a, b, c),
                DVec3::new(a, 0.0, c),
            ];
            let f = point_polygon(DVec3::ZERO, DVec3::Z, &verts, -DVec3::Z);
            let exact = howell_parallel(a, b, c);
            assert!(rel_err(f, exact) < 1e-9, "{a} {b} {c}: {f} vs {exact}");
        }
    }

    #[test]
    fn perpendicular_rectangle_matches_howell() {
        for &(a, b, c) in &[(1.0, 1.0, 1.0), (2.0, 1.0, 0.5), (0.3, 2.0, 1.5)] {
            // Element at (0, c, 0) on the floor z = 0 with normal +z; the
            // rectangle stands in the plane y = 0: x ∈ [0, a], z ∈ [0, b],
            // facing +y towards the element.
            let verts = [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(0.0, 0.0, b),
                DVec3::new(a, 0.0, b),
                DVec3::new(a, 0.0, 0.0),
            ];
            let normal = DVec3::Y;
            let f = point_polygon(DVec3::new(0.0, c, 0.0), DVec3::Z, &verts, normal);
            let exact = howell_perpendicular(a, b, c);
            assert!(rel_err(f, exact) < 1e-9, "{a} {b} {c}: {f} vs {exact}");
        }
    }

    #[test]
    fn horizon_clipping_halves_a_symmetric_polygon() {
        // A vertical square straddling the horizon of an upward element:
        // only the upper half counts, which equals the perpendicular case.
        let verts = [
            DVec3::new(-1.0, 2.0, -1.0),
            DVec3::new(1.0, 2.0, -1.0),
            DVec3::new(1.0, 2.0, 1.0),
            DVec3::new(-1.0, 2.0, 1.0),
        ];
        let f = point_polygon(DVec3::ZERO, DVec3::Z, &verts, -DVec3::Y);
        let exact = 2.0 * howell_perpendicular(1.0, 1.0, 2.0);
        // (each half: edge 1 on the horizon line, extending 1 up, at distance 2)
        assert!(rel_err(f, exact) < 1e-9, "{f} vs {exact}");
    }

    #[test]
    fn back_facing_polygon_gives_zero() {
        let verts = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        assert_eq!(point_polygon(DVec3::ZERO, DVec3::Z, &verts, DVec3::Z), 0.0);
    }

    #[test]
    fn hemisphere_covering_polygon_gives_one() {
        let h = 1e4;
        let verts = [
            DVec3::new(-h, -h, 1.0),
            DVec3::new(-h, h, 1.0),
            DVec3::new(h, h, 1.0),
            DVec3::new(h, -h, 1.0),
        ];
        let f = point_polygon(DVec3::ZERO, DVec3::Z, &verts, -DVec3::Z);
        assert!((f - 1.0).abs() < 1e-3);
    }

    #[test]
    fn node_to_node_parallel_squares_close_to_howell() {
        // Unit squares at distance 1: F = 0.19982 (Howell C-11).
        let x = 1.0f64;
        let y = 1.0f64;
        let (a, b) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        let exact = (2.0 / (PI * x * y))
            * (((1.0 + x * x) * (1.0 + y * y) / (1.0 + x * x + y * y))
                .sqrt()
                .ln()
                + x * b * (x / b).atan()
                + y * a * (y / a).atan()
                - x * x.atan()
                - y * y.atan());
        let recv = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let src: Vec<DVec3> = recv.iter().rev().map(|p| *p + DVec3::Z).collect();
        let e = node_to_node(&recv, DVec3::Z, &src, -DVec3::Z);
        assert!(e.f_min <= e.f && e.f <= e.f_max);
        assert!(e.f_min < exact && exact < e.f_max);
        // Within the quadrature tolerance (FF_REL_TOL).
        assert!(
            rel_err(e.f, exact) < 1e-4,
            "{} vs {exact}: {:.2e}",
            e.f,
            rel_err(e.f, exact)
        );
    }

    /// Howell C-14: perpendicular rectangles sharing an edge of length l,
    /// from the w × l one to the h × l one.
    fn howell_shared_edge(w: f64, h: f64, l: f64) -> f64 {
        let (ww, hh) = (w / l, h / l);
        let (w2, h2) = (ww * ww, hh * hh);
        let s = (w2 + h2).sqrt();
        let log = 0.25
            * (((1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2)).ln()
                + w2 * (w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2))).ln()
                + h2 * (h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2))).ln());
        (ww * (1.0 / ww).atan() + hh * (1.0 / hh).atan() - s * (1.0 / s).atan() + log) / (PI * ww)
    }

    #[test]
    fn node_to_node_shared_edge_matches_howell() {
        for &(w, h, l) in &[(1.0, 1.0, 1.0), (0.5, 2.0, 1.0), (0.05, 1.0, 1.0)] {
            // Receiver on z = 0 (x ∈ [0, l], y ∈ [0, w]) facing +z; source in
            // y = 0 (x ∈ [0, l], z ∈ [0, h]) facing +y; common edge on x.
            let recv = [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(l, 0.0, 0.0),
                DVec3::new(l, w, 0.0),
                DVec3::new(0.0, w, 0.0),
            ];
            let src = [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(0.0, 0.0, h),
                DVec3::new(l, 0.0, h),
                DVec3::new(l, 0.0, 0.0),
            ];
            let e = node_to_node(&recv, DVec3::Z, &src, DVec3::Y);
            let exact = howell_shared_edge(w, h, l);
            assert!(
                rel_err(e.f, exact) < 1e-4,
                "{w} {h} {l}: {} vs {exact}",
                e.f
            );
            assert!(e.f_min <= e.f && e.f <= e.f_max && e.f_min > 0.0);
        }
    }

    #[test]
    fn node_to_node_wall_standing_on_a_floor_matches_howell() {
        // A wall standing across the middle of a 1 × 2 floor, facing the
        // floor's far half: the floor's front half shares the wall's foot
        // like Howell C-14, the back half sees the wall's back (nothing), so
        // F(floor → wall) is half the shared-edge factor. Exercises the
        // front-part cut and the adaptive grading along the contact line.
        for h in [0.25, 1.0, 3.0] {
            let floor = [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(0.0, 0.0, 2.0),
                DVec3::new(1.0, 0.0, 2.0),
                DVec3::new(1.0, 0.0, 0.0),
            ];
            let wall = [
                DVec3::new(0.0, 0.0, 1.0),
                DVec3::new(1.0, 0.0, 1.0),
                DVec3::new(1.0, h, 1.0),
                DVec3::new(0.0, h, 1.0),
            ];
            let e = node_to_node(&floor, DVec3::Y, &wall, DVec3::Z);
            let exact = 0.5 * howell_shared_edge(1.0, h, 1.0);
            assert!(
                rel_err(e.f, exact) < 2e-4,
                "h {h}: {} vs {exact} ({:.1e})",
                e.f,
                rel_err(e.f, exact)
            );
            assert!(e.f_min == 0.0 && e.f <= e.f_max);
        }
    }

    #[test]
    fn node_to_node_small_face_on_a_large_floor_is_reciprocal() {
        // The gallery's case: a 0.04 × 0.41 box face standing inside a
        // 14 × 12 floor, facing the floor's front part. Both directions must
        // give the same power; quadrature over the floor used to stop at the
        // depth limit far from the contact (F = 0.245 instead of 0.471).
        let floor = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 12.0),
            DVec3::new(14.0, 0.0, 12.0),
            DVec3::new(14.0, 0.0, 0.0),
        ];
        let wall = [
            DVec3::new(7.04, 0.0, 6.0),
            DVec3::new(7.0, 0.0, 6.0),
            DVec3::new(7.0, 0.41, 6.0),
            DVec3::new(7.04, 0.41, 6.0),
        ];
        // Reference: the exact point factor on a 200 × 200 midpoint grid of
        // the wall (its integrand is bounded, so the rule converges).
        let k = 200;
        let mut sum = 0.0;
        for i in 0..k {
            for j in 0..k {
                let x = DVec3::new(
                    7.0 + 0.04 * (i as f64 + 0.5) / k as f64,
                    0.41 * (j as f64 + 0.5) / k as f64,
                    6.0,
                );
                sum += point_polygon(x, -DVec3::Z, &floor, DVec3::Y);
            }
        }
        let exact = sum / (k * k) as f64;
        assert!(exact > 0.45 && exact < 0.5, "reference {exact}");
        let (a_wall, a_floor) = (0.04 * 0.41, 14.0 * 12.0);
        let up = node_to_node(&wall, -DVec3::Z, &floor, DVec3::Y).f;
        let down = node_to_node(&floor, DVec3::Y, &wall, -DVec3::Z).f * a_floor / a_wall;
        for (what, f) in [("wall -> floor", up), ("floor -> wall", down)] {
            assert!(
                rel_err(f, exact) < 1e-3,
                "{what}: {f} vs {exact} ({:.1e})",
                rel_err(f, exact)
            );
        }
    }

    #[test]
    fn solid_angle_sampling_integrates_the_point_factor() {
        // E[Ω cos θ] over directions uniform in the solid angle is
        // π F(x → polygon): checks the warp's density against Lambert's
        // exact formula, for a far square, a near one and a pentagon next
        // to a contact. Every sample must land inside the polygon.
        let square = |o: DVec3| {
            [
                o,
                o + DVec3::new(1.0, 0.0, 0.0),
                o + DVec3::new(1.0, 1.0, 0.0),
                o + DVec3::new(0.0, 1.0, 0.0),
            ]
        };
        let pentagon = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(2.5, 1.0, 0.0),
            DVec3::new(1.0, 2.0, 0.0),
            DVec3::new(-0.5, 1.0, 0.0),
        ];
        let cases: [(DVec3, DVec3, &[DVec3]); 3] = [
            (DVec3::new(0.3, 0.2, 5.0), -DVec3::Z, &square(DVec3::ZERO)),
            (DVec3::new(0.5, 0.5, 0.2), -DVec3::Z, &square(DVec3::ZERO)),
            (
                DVec3::new(1.0, -0.3, 0.05),
                DVec3::new(0.0, 0.6, -0.8),
                &pentagon,
            ),
        ];
        for (x, n, poly) in cases {
            let side = 64;
            let mut sum = 0.0;
            for i in 0..side {
                for j in 0..side {
                    let (u, v) = (
                        (i as f64 + 0.5) / side as f64,
                        (j as f64 + 0.5) / side as f64,
                    );
                    let (p, omega) = solid_angle_point(x, poly, DVec3::Z, u, v).expect("a sample");
                    assert!(p.z.abs() < 1e-9 && inside_convex(poly, p), "{p} outside");
                    sum += omega * (p - x).normalize().dot(n).max(0.0);
                }
            }
            let mean = sum / (side * side) as f64;
            let exact = PI * point_polygon(x, n, poly, DVec3::Z);
            assert!(rel_err(mean, exact) < 2e-3, "{x}: {mean} vs {exact}");
        }
        // Behind the polygon: nothing to sample.
        assert!(
            solid_angle_point(
                DVec3::new(0.5, 0.5, -1.0),
                &square(DVec3::ZERO),
                DVec3::Z,
                0.5,
                0.5
            )
            .is_none()
        );
    }

    /// True when `p` is inside the convex polygon in the plane z = 0 (ccw
    /// about +z), within 1e-9.
    fn inside_convex(poly: &[DVec3], p: DVec3) -> bool {
        (0..poly.len()).all(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            (b - a).cross(p - a).z >= -1e-9
        })
    }

    #[test]
    fn sample_convex_stays_inside() {
        let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
        for i in 0..10 {
            for j in 0..10 {
                let p = sample_convex(&tri, i as f64 / 9.0, j as f64 / 9.0);
                assert!(p.x >= -1e-15 && p.y >= -1e-15 && p.x + p.y <= 1.0 + 1e-15);
            }
        }
    }
}
