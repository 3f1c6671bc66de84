//! Convex polygons in a plane's 2D frame: the regions of BSP nodes, clipped
//! receivers and split faces.

use glam::DVec2;
use std::collections::HashMap;

/// Orientation of `c` relative to the directed line `a → b`: positive when
/// counter-clockwise, negative when clockwise, zero when collinear. Exact
/// (adaptive-precision predicate), so topology decisions never contradict.
#[inline]
pub fn orient2d(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    robust::orient2d(
        robust::Coord { x: a.x, y: a.y },
        robust::Coord { x: b.x, y: b.y },
        robust::Coord { x: c.x, y: c.y },
    )
}

/// An oriented line `n · p = c` with unit normal `n`. Points with positive
/// [`Line2::signed_distance`] lie on its left (the side `n` points to).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line2 {
    /// Unit normal, pointing to the left of the direction `a → b`.
    pub n: DVec2,
    /// Offset: `n · p` for any point of the line.
    pub c: f64,
}

impl Line2 {
    /// The line through `a` and `b`, or `None` when they coincide.
    pub fn through(a: DVec2, b: DVec2) -> Option<Line2> {
        let d = b - a;
        let len = d.length();
        if len <= 0.0 || !len.is_finite() {
            return None;
        }
        let n = DVec2::new(-d.y, d.x) / len;
        Some(Line2 { n, c: n.dot(a) })
    }

    /// Signed distance of `p` (positive on the left).
    #[inline]
    pub fn signed_distance(&self, p: DVec2) -> f64 {
        self.n.dot(p) - self.c
    }
}

/// A convex polygon with counter-clockwise vertices in a 2D frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexPolygon2 {
    /// Vertices, counter-clockwise, no repeated closing vertex.
    pub points: Vec<DVec2>,
}

impl ConvexPolygon2 {
    /// Wraps counter-clockwise convex vertices (not checked; see
    /// [`ConvexPolygon2::is_convex`]).
    pub fn new(points: Vec<DVec2>) -> ConvexPolygon2 {
        ConvexPolygon2 { points }
    }

    /// Signed area (positive for counter-clockwise).
    pub fn area(&self) -> f64 {
        signed_area(&self.points)
    }

    /// Area centroid (vertex mean for degenerate polygons).
    pub fn centroid(&self) -> DVec2 {
        let p = &self.points;
        if p.is_empty() {
            return DVec2::ZERO;
        }
        let o = p[0];
        let mut acc = DVec2::ZERO;
        let mut a2 = 0.0;
        for i in 1..p.len().saturating_sub(1) {
            let w = (p[i] - o).perp_dot(p[i + 1] - o);
            acc += (o + p[i] + p[i + 1]) * w;
            a2 += w;
        }
        if a2.abs() <= f64::MIN_POSITIVE {
            return p.iter().copied().sum::<DVec2>() / p.len() as f64;
        }
        acc / (3.0 * a2)
    }

    /// Bounding box `(min, max)`.
    pub fn bounds(&self) -> (DVec2, DVec2) {
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for &q in &self.points {
            lo = lo.min(q);
            hi = hi.max(q);
        }
        (lo, hi)
    }

    /// Length of the bounding-box diagonal: the polygon's size for relative
    /// tolerances.
    pub fn size(&self) -> f64 {
        let (lo, hi) = self.bounds();
        (hi - lo).length()
    }

    /// True when `p` is inside or within `eps` of the boundary.
    pub fn contains(&self, p: DVec2, eps: f64) -> bool {
        let k = self.points.len();
        if k < 3 {
            return false;
        }
        for i in 0..k {
            let a = self.points[i];
            let b = self.points[(i + 1) % k];
            let e = b - a;
            let len = e.length();
            if len == 0.0 {
                continue;
            }
            if e.perp_dot(p - a) / len < -eps {
                return false;
            }
        }
        true
    }

    /// True when every turn is counter-clockwise or straight (exact test).
    pub fn is_convex(&self) -> bool {
        let k = self.points.len();
        if k < 3 {
            return false;
        }
        (0..k).all(|i| {
            orient2d(
                self.points[i],
                self.points[(i + 1) % k],
                self.points[(i + 2) % k],
            ) >= 0.0
        })
    }

    /// The part on the left of `line` (signed distance ≥ −eps), or `None`
    /// when less than a sliver remains. Vertices within `eps` of the line are
    /// snapped onto it so the two halves of a split share their cut exactly.
    pub fn clip(&self, line: &Line2, eps: f64) -> Option<ConvexPolygon2> {
        let (left, _) = self.split(line, eps);
        left
    }

    /// Splits along `line` into (left, right). A side is `None` when it
    /// would be empty or thinner than `eps`.
    pub fn split(
        &self,
        line: &Line2,
        eps: f64,
    ) -> (Option<ConvexPolygon2>, Option<ConvexPolygon2>) {
        let k = self.points.len();
        let d: Vec<f64> = self
            .points
            .iter()
            .map(|&p| {
                let s = line.signed_distance(p);
                if s.abs() <= eps { 0.0 } else { s }
            })
            .collect();
        let has_left = d.iter().any(|&s| s > 0.0);
        let has_right = d.iter().any(|&s| s < 0.0);
        if !has_right {
            return (has_left.then(|| self.clone()), None);
        }
        if !has_left {
            return (None, Some(self.clone()));
        }
        let mut left = Vec::with_capacity(k + 2);
        let mut right = Vec::with_capacity(k + 2);
        for i in 0..k {
            let j = (i + 1) % k;
            let (p, q) = (self.points[i], self.points[j]);
            let (sp, sq) = (d[i], d[j]);
            if sp >= 0.0 {
                left.push(p);
            }
            if sp <= 0.0 {
                right.push(p);
            }
            if (sp > 0.0 && sq < 0.0) || (sp < 0.0 && sq > 0.0) {
                let t = sp / (sp - sq);
                let x = p + (q - p) * t;
                // Project onto the line so both halves agree on the cut.
                let x = x - line.n * line.signed_distance(x);
                left.push(x);
                right.push(x);
            }
        }
        let keep = |pts: Vec<DVec2>| {
            let pts = dedup_ring(pts, eps);
            let poly = ConvexPolygon2::new(pts);
            (poly.points.len() >= 3 && poly.area() > eps * poly.size()).then_some(poly)
        };
        (keep(left), keep(right))
    }

    /// The part of this polygon inside `other` (convex, counter-clockwise):
    /// clipped to the left of each of its edges, with [`Self::split`]'s
    /// `eps`. `None` when they do not overlap by more than a sliver.
    pub fn intersection(&self, other: &ConvexPolygon2, eps: f64) -> Option<ConvexPolygon2> {
        let k = other.points.len();
        if k < 3 {
            return None;
        }
        let mut part = self.clone();
        for i in 0..k {
            let Some(line) = Line2::through(other.points[i], other.points[(i + 1) % k]) else {
                continue;
            };
            part = part.clip(&line, eps)?;
        }
        Some(part)
    }

    /// True when the interiors of this polygon and `other` (both convex,
    /// either orientation) overlap by more than `eps` across: false when an
    /// edge line of either has the other within `eps` on its outer side.
    /// Cheaper than [`Self::intersection`] (no clipping, no allocation), for
    /// searches that test many pairs to keep a few.
    pub fn interiors_overlap(&self, other: &ConvexPolygon2, eps: f64) -> bool {
        fn separates(a: &[DVec2], b: &[DVec2], eps: f64) -> bool {
            // Inside is on the left of a counter-clockwise ring's edges.
            let side = signed_area(a).signum();
            let k = a.len();
            (0..k).any(|i| {
                Line2::through(a[i], a[(i + 1) % k])
                    .is_some_and(|line| b.iter().all(|&p| side * line.signed_distance(p) <= eps))
            })
        }
        self.points.len() >= 3
            && other.points.len() >= 3
            && !separates(&self.points, &other.points, eps)
            && !separates(&other.points, &self.points, eps)
    }

    /// Clips the segment `a → b` to the polygon; returns the parameter range
    /// `(t0, t1)` inside, or `None` when the segment misses it.
    pub fn clip_segment(&self, a: DVec2, b: DVec2, eps: f64) -> Option<(f64, f64)> {
        let mut t0: f64 = 0.0;
        let mut t1: f64 = 1.0;
        let k = self.points.len();
        let d = b - a;
        for i in 0..k {
            let p = self.points[i];
            let q = self.points[(i + 1) % k];
            let Some(line) = Line2::through(p, q) else {
                continue;
            };
            // Inside is the left side of each ccw edge.
            let sa = line.signed_distance(a) + eps;
            let sd = line.n.dot(d);
            if sd.abs() < 1e-300 {
                if sa < 0.0 {
                    return None;
                }
                continue;
            }
            let t = -sa / sd;
            if sd > 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

/// Signed area of a closed ring (positive for counter-clockwise).
pub fn signed_area(points: &[DVec2]) -> f64 {
    let k = points.len();
    let mut a = 0.0;
    for i in 0..k {
        a += points[i].perp_dot(points[(i + 1) % k]);
    }
    0.5 * a
}

/// Removes consecutive vertices closer than `eps` (including the closing pair).
fn dedup_ring(pts: Vec<DVec2>, eps: f64) -> Vec<DVec2> {
    let mut out: Vec<DVec2> = Vec::with_capacity(pts.len());
    for p in pts {
        if out.last().is_none_or(|q| (*q - p).length() > eps) {
            out.push(p);
        }
    }
    while out.len() > 1 && (out[0] - out[out.len() - 1]).length() <= eps {
        out.pop();
    }
    out
}

/// Splits a simple polygon (counter-clockwise ring, possibly non-convex) into
/// convex pieces, each a list of indices into `points` in counter-clockwise
/// order: ear clipping, then Hertel–Mehlhorn merging of triangles across
/// diagonals whose removal keeps both ends convex (at most 4× the optimum).
/// Returns `None` when no ear can be found (self-intersecting input).
pub fn convex_decompose(points: &[DVec2]) -> Option<Vec<Vec<usize>>> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let whole = ConvexPolygon2::new(points.to_vec());
    if whole.is_convex() {
        return Some(vec![(0..n).collect()]);
    }
    // Ear clipping.
    let mut ring: Vec<usize> = (0..n).collect();
    let mut tris: Vec<[usize; 3]> = Vec::with_capacity(n - 2);
    let mut guard = 0usize;
    // The search resumes where the last ear was cut: the vertices before it
    // were no ears then and, but for its neighbour, are none now. Restarting
    // at 0 scanned them again for every ear, O(n³) on faces whose ears all
    // lie late in the ring.
    let mut start = 0usize;
    while ring.len() > 3 {
        let m = ring.len();
        let mut found = false;
        for i in (start.min(m - 1)..m).chain(0..start.min(m - 1)) {
            let (ia, ib, ic) = (ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]);
            let (a, b, c) = (points[ia], points[ib], points[ic]);
            if orient2d(a, b, c) <= 0.0 {
                continue;
            }
            let blocked = ring.iter().any(|&j| {
                if j == ia || j == ib || j == ic {
                    return false;
                }
                let p = points[j];
                orient2d(a, b, p) >= 0.0 && orient2d(b, c, p) >= 0.0 && orient2d(c, a, p) >= 0.0
            });
            if blocked {
                continue;
            }
            tris.push([ia, ib, ic]);
            ring.remove(i);
            start = i.saturating_sub(1);
            found = true;
            break;
        }
        if !found {
            // Collinear runs leave no strictly convex ear: drop a straight vertex.
            let straight = (0..m).find(|&i| {
                let (a, b, c) = (ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]);
                orient2d(points[a], points[b], points[c]) == 0.0
            });
            match straight {
                Some(i) => {
                    ring.remove(i);
                }
                None => return None,
            }
        }
        guard += 1;
        if guard > 4 * n {
            return None;
        }
    }
    if orient2d(points[ring[0]], points[ring[1]], points[ring[2]]) > 0.0 {
        tris.push([ring[0], ring[1], ring[2]]);
    }
    // Hertel–Mehlhorn: one pass over the diagonals, removing each one whose
    // removal keeps the merged piece convex. An edge → piece map finds the
    // two sides of a diagonal directly; a restart-from-scratch pairwise
    // search took minutes on a 5,000-vertex face.
    let mut pieces: Vec<Option<Vec<usize>>> = tris.iter().map(|t| Some(t.to_vec())).collect();
    let mut owner: HashMap<(usize, usize), usize> = HashMap::with_capacity(3 * tris.len());
    for (k, t) in tris.iter().enumerate() {
        for e in 0..3 {
            owner.insert((t[e], t[(e + 1) % 3]), k);
        }
    }
    let diagonals: Vec<(usize, usize)> = tris
        .iter()
        .flat_map(|t| (0..3).map(move |e| (t[e], t[(e + 1) % 3])))
        .filter(|&(u, v)| u < v && owner.contains_key(&(v, u)))
        .collect();
    for (u, v) in diagonals {
        let (Some(&i), Some(&j)) = (owner.get(&(u, v)), owner.get(&(v, u))) else {
            continue;
        };
        if i == j {
            continue;
        }
        let (Some(a), Some(b)) = (&pieces[i], &pieces[j]) else {
            continue;
        };
        if let Some(m) = merge_across(a, b, u, v, points) {
            let k = m.len();
            for e in 0..k {
                owner.insert((m[e], m[(e + 1) % k]), i);
            }
            owner.remove(&(u, v));
            owner.remove(&(v, u));
            pieces[i] = Some(m);
            pieces[j] = None;
        }
    }
    Some(pieces.into_iter().flatten().collect())
}

/// Merges ring `a` (holding the edge u → v) with ring `b` (holding v → u)
/// across that edge, if the result is convex.
fn merge_across(a: &[usize], b: &[usize], u: usize, v: usize, pts: &[DVec2]) -> Option<Vec<usize>> {
    let (na, nb) = (a.len(), b.len());
    let i = (0..na).find(|&i| a[i] == u && a[(i + 1) % na] == v)?;
    let j = (0..nb).find(|&j| b[j] == v && b[(j + 1) % nb] == u)?;
    // a from v around to u, then b after u up to (not including) v.
    let mut ring = Vec::with_capacity(na + nb - 2);
    for k in 0..na {
        ring.push(a[(i + 1 + k) % na]);
    }
    for k in 2..nb {
        ring.push(b[(j + k) % nb]);
    }
    let poly = ConvexPolygon2::new(ring.iter().map(|&k| pts[k]).collect());
    poly.is_convex().then_some(ring)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> ConvexPolygon2 {
        ConvexPolygon2::new(vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ])
    }

    #[test]
    fn split_conserves_area() {
        let line = Line2::through(DVec2::new(0.2, -1.0), DVec2::new(0.7, 2.0)).unwrap();
        let (l, r) = square().split(&line, 1e-12);
        let (l, r) = (l.unwrap(), r.unwrap());
        assert!((l.area() + r.area() - 1.0).abs() < 1e-14);
        assert!(l.is_convex() && r.is_convex());
    }

    #[test]
    fn intersection_of_overlapping_squares() {
        let moved = ConvexPolygon2::new(
            square()
                .points
                .iter()
                .map(|&p| p + DVec2::new(0.75, 0.5))
                .collect(),
        );
        let both = square().intersection(&moved, 1e-12).unwrap();
        assert!((both.area() - 0.125).abs() < 1e-14, "{}", both.area());
        let far = ConvexPolygon2::new(
            square()
                .points
                .iter()
                .map(|&p| p + DVec2::new(3.0, 0.0))
                .collect(),
        );
        assert!(square().intersection(&far, 1e-12).is_none());
    }

    #[test]
    fn split_missing_line_keeps_whole() {
        let line = Line2::through(DVec2::new(2.0, 0.0), DVec2::new(2.0, 1.0)).unwrap();
        let (l, r) = square().split(&line, 1e-12);
        assert!(l.is_some() && r.is_none());
    }

    #[test]
    fn centroid_of_square() {
        assert!((square().centroid() - DVec2::splat(0.5)).length() < 1e-15);
    }

    #[test]
    fn clip_segment_through_square() {
        let (t0, t1) = square()
            .clip_segment(DVec2::new(-1.0, 0.5), DVec2::new(2.0, 0.5), 0.0)
            .unwrap();
        assert!((t0 - 1.0 / 3.0).abs() < 1e-14 && (t1 - 2.0 / 3.0).abs() < 1e-14);
    }

    #[test]
    fn decompose_l_shape() {
        let l = [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 2.0),
            DVec2::new(0.0, 2.0),
        ];
        let pieces = convex_decompose(&l).unwrap();
        assert!(pieces.len() >= 2 && pieces.len() <= 3);
        let total: f64 = pieces
            .iter()
            .map(|p| ConvexPolygon2::new(p.iter().map(|&i| l[i]).collect()).area())
            .sum();
        assert!((total - 3.0).abs() < 1e-12);
        for p in &pieces {
            assert!(ConvexPolygon2::new(p.iter().map(|&i| l[i]).collect()).is_convex());
        }
    }
}
