//! The 2D BSP tree of one input polygon (paper §5, Figure 2): an arena of
//! convex nodes in the polygon's frame, split along discontinuity lines or,
//! without them, into two halves of equal area.

use super::link::{Link, NodeIndex};
use crate::disc::Segment;
use crate::geom::{ConvexPolygon2, DVec2, DVec3, Frame, Line2};
use crate::scene::{PolygonId, Spectrum};

/// How nodes are split.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Subdivision {
    /// Along discontinuity segments first (D0 before D1/D2, most balanced
    /// first), then equal-area splits (the paper's method).
    #[default]
    Discontinuity,
    /// Equal-area splits only, segments ignored (plain HR, for comparison).
    Regular,
}

/// A node of a polygon's BSP tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// Region in the polygon's frame (convex, counter-clockwise).
    pub region: ConvexPolygon2,
    /// Area of the region.
    pub area: f64,
    /// Depth (root 0).
    pub depth: u32,
    /// Parent node (`None` at the root).
    pub parent: Option<NodeIndex>,
    /// Children `[left, right]` of [`Node::cut`], or `None` for a leaf.
    pub children: Option<[NodeIndex; 2]>,
    /// The line the node was split along: `children[0]` holds the points of
    /// positive signed distance (its left), `children[1]` the others.
    pub cut: Option<Line2>,
    /// The discontinuity segments crossing this node's region, clipped to it
    /// (only kept while they may still drive a split).
    pub segments: Vec<Segment>,
    /// The links this node gathers over (it is their receiver).
    pub links: Vec<Link>,
    /// Total radiosity: for a leaf E + ρ·(what it gathers over the links on
    /// its path from the root, see the `solve` module), for an interior node
    /// the area average of its children.
    pub radiosity: Spectrum,
    /// Smallest leaf radiosity under this node.
    pub b_min: Spectrum,
    /// Largest leaf radiosity under this node.
    pub b_max: Spectrum,
    /// Set once a split was attempted and failed (too thin to cut).
    pub unsplittable: bool,
    /// Area of the region not covered by a polygon lying face to face on
    /// this one (a box's bottom on the floor; see [`Tree::split_around`]):
    /// `area` for most nodes, 0 for a covered leaf. Light reaches and
    /// leaves only this part.
    pub exposed_area: f64,
}

impl Node {
    fn new(region: ConvexPolygon2, depth: u32, parent: Option<NodeIndex>) -> Node {
        let area = region.area();
        Node {
            region,
            area,
            depth,
            parent,
            children: None,
            cut: None,
            segments: Vec::new(),
            links: Vec::new(),
            radiosity: Spectrum::ZERO,
            b_min: Spectrum::ZERO,
            b_max: Spectrum::ZERO,
            unsplittable: false,
            exposed_area: area,
        }
    }

    /// True when the node has no children.
    pub fn is_leaf(&self) -> bool {
        self.children.is_none()
    }

    /// True when a polygon lying face to face on this one covers the whole
    /// node: it neither gathers nor sends light.
    pub fn is_covered(&self) -> bool {
        self.exposed_area <= 0.0
    }

    /// The fraction of the node's area not covered: what a fully visible
    /// link to it as a source sees of it (a link's V counts the covered
    /// part as blocked only when rays estimated it).
    pub fn exposed_fraction(&self) -> f64 {
        if self.area > 0.0 {
            (self.exposed_area / self.area).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// A visibility `v` averaged over the whole node, over its exposed part
    /// instead: the covered part sees nothing, so v × area / exposed area
    /// (at most 1); `v` itself for a node with nothing or everything
    /// covered.
    pub fn exposed_visibility(&self, v: f64) -> f64 {
        if self.exposed_area > 0.0 && self.exposed_area < self.area {
            (v * self.area / self.exposed_area).min(1.0)
        } else {
            v
        }
    }
}

/// The BSP tree of one input polygon.
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    /// The polygon.
    pub polygon: PolygonId,
    /// The polygon's frame (node regions are in its coordinates).
    pub frame: Frame,
    /// Relative geometric epsilon for splits (1e-9 × polygon size).
    pub eps: f64,
    /// Node arena; index 0 is the root (the whole polygon). Nodes are only
    /// ever appended.
    pub nodes: Vec<Node>,
    /// Polygons lying face to face on this one that the tree is not split
    /// around ([`Tree::cover_by_area`]), in its frame, counter-clockwise:
    /// every node split from now on leaves the part they cover out of its
    /// exposed area.
    pub covers: Vec<ConvexPolygon2>,
}

impl Tree {
    /// A single-node tree over `outline`, holding the `segments` that cross
    /// it (clipped to it).
    pub fn new(
        polygon: PolygonId,
        frame: Frame,
        outline: ConvexPolygon2,
        segments: &[Segment],
    ) -> Tree {
        let eps = 1e-9 * outline.size().max(f64::MIN_POSITIVE);
        let mut root = Node::new(outline, 0, None);
        root.segments = clip_segments(&root.region, segments.iter().copied(), None, eps);
        Tree {
            polygon,
            frame,
            eps,
            nodes: vec![root],
            covers: Vec::new(),
        }
    }

    /// The node's outline in world coordinates.
    pub fn world_outline(&self, node: NodeIndex) -> Vec<DVec3> {
        self.nodes[node as usize]
            .region
            .points
            .iter()
            .map(|&p| self.frame.to_world(p))
            .collect()
    }

    /// Every node's outline in world coordinates, indexed by node.
    pub fn world_outlines(&self) -> Vec<Vec<DVec3>> {
        (0..self.nodes.len())
            .map(|i| self.world_outline(i as NodeIndex))
            .collect()
    }

    /// Whether `node` is `ancestor` or lies below it.
    pub fn is_under(&self, node: NodeIndex, ancestor: NodeIndex) -> bool {
        let mut n = Some(node);
        while let Some(i) = n {
            if i == ancestor {
                return true;
            }
            n = self.nodes[i as usize].parent;
        }
        false
    }

    /// Whether `Subdivide` may split this leaf (area at least `min_area`).
    pub fn can_split(&self, node: NodeIndex, min_area: f64) -> bool {
        let n = &self.nodes[node as usize];
        n.children.is_some() || (!n.unsplittable && n.area >= min_area)
    }

    /// The paper's `Subdivide` (Figure 2). Returns true when the node has
    /// children afterwards (already had them, or was split now); false when
    /// it is below `min_area` or cannot be cut.
    ///
    /// With segments (and `mode` [`Subdivision::Discontinuity`]): among the
    /// segments of the lowest order present (D0 before D1 before D2) the one
    /// whose line splits the area most evenly is used; the remaining segments
    /// go to the children, clipped, pieces lying on the cut dropped.
    /// Without: the longest edge's midpoint is joined to the boundary point
    /// that halves the area.
    pub fn subdivide(&mut self, node: NodeIndex, min_area: f64, mode: Subdivision) -> bool {
        let i = node as usize;
        if self.nodes[i].children.is_some() {
            return true;
        }
        if self.nodes[i].unsplittable || self.nodes[i].area < min_area {
            return false;
        }
        let eps = self.eps;
        let region = self.nodes[i].region.clone();
        let segments = std::mem::take(&mut self.nodes[i].segments);
        let mut cut: Option<(Line2, ConvexPolygon2, ConvexPolygon2)> = None;
        if mode == Subdivision::Discontinuity && !segments.is_empty() {
            cut = best_segment_split(&region, &segments, eps);
        }
        if cut.is_none() {
            cut = equal_split(&region, eps);
        }
        let Some((line, left, right)) = cut else {
            self.nodes[i].segments = segments;
            self.nodes[i].unsplittable = true;
            return false;
        };
        let segments = if mode == Subdivision::Discontinuity {
            segments
        } else {
            Vec::new()
        };
        self.attach_children(node, line, left, right, &segments);
        true
    }

    /// Makes `left` and `right`, the two sides of leaf `node` cut along
    /// `line`, its children, with `segments` clipped to each.
    fn attach_children(
        &mut self,
        node: NodeIndex,
        line: Line2,
        left: ConvexPolygon2,
        right: ConvexPolygon2,
        segments: &[Segment],
    ) {
        let i = node as usize;
        let eps = self.eps;
        let left_segs = clip_segments(&left, segments.iter().copied(), Some(&line), eps);
        let right_segs = clip_segments(&right, segments.iter().copied(), Some(&line), eps);
        let depth = self.nodes[i].depth + 1;
        let base = self.nodes.len() as NodeIndex;
        let mut l = Node::new(left, depth, Some(node));
        l.segments = left_segs;
        let mut r = Node::new(right, depth, Some(node));
        r.segments = right_segs;
        // Children start from the parent's radiosity so the oracle has
        // bounds before the next solve; the parts of a covered leaf are
        // covered.
        let parent = &self.nodes[i];
        let covered = parent.is_covered();
        let partly = parent.exposed_area < parent.area;
        for c in [&mut l, &mut r] {
            c.radiosity = parent.radiosity;
            c.b_min = parent.radiosity;
            c.b_max = parent.radiosity;
            if covered {
                c.exposed_area = 0.0;
            } else if partly {
                c.exposed_area = self.exposed_part(&c.region, c.area);
            }
        }
        self.nodes.push(l);
        self.nodes.push(r);
        self.nodes[i].children = Some([base, base + 1]);
        self.nodes[i].cut = Some(line);
    }

    /// Splits the leaves of the tree along the edge lines of `contact` (a
    /// convex polygon in the tree's frame, counter-clockwise: a polygon
    /// lying face to face on this one) until each lies inside it or outside
    /// it, and marks the leaves inside as covered. Returns the number of
    /// splits.
    ///
    /// Nothing reaches or leaves the covered part (every ray from it meets
    /// the contact at once), so a leaf straddling its outline would average
    /// its gathered light over an area that cannot send it on: a floor left
    /// as one leaf under a pyramid's base lost 15 % of its light that way
    /// (soak seed 69, 4.9 % of the emitted power in all).
    pub fn split_around(&mut self, contact: &ConvexPolygon2) -> usize {
        let eps = self.eps;
        let k = contact.points.len();
        let lines: Vec<Line2> = (0..k)
            .filter_map(|e| Line2::through(contact.points[e], contact.points[(e + 1) % k]))
            .collect();
        if lines.len() < 3 {
            return 0;
        }
        let mut splits = 0;
        let mut stack: Vec<NodeIndex> = self.leaves().collect();
        stack.reverse();
        while let Some(node) = stack.pop() {
            let n = &self.nodes[node as usize];
            if n.is_covered() {
                continue;
            }
            let mut straddles = None;
            let mut outside = false;
            for line in &lines {
                let (lo, hi) = n.region.points.iter().fold(
                    (f64::INFINITY, f64::NEG_INFINITY),
                    |(lo, hi), &p| {
                        let d = line.signed_distance(p);
                        (lo.min(d), hi.max(d))
                    },
                );
                if hi <= eps {
                    outside = true;
                    break;
                }
                if lo < -eps && straddles.is_none() {
                    straddles = Some(*line);
                }
            }
            if outside {
                continue;
            }
            let Some(line) = straddles else {
                // Inside every edge line: covered.
                self.nodes[node as usize].exposed_area = 0.0;
                continue;
            };
            let (Some(left), Some(right)) = n.region.split(&line, eps) else {
                continue;
            };
            let segments = std::mem::take(&mut self.nodes[node as usize].segments);
            self.attach_children(node, line, left, right, &segments);
            splits += 1;
            if let Some([l, r]) = self.nodes[node as usize].children {
                stack.push(r);
                stack.push(l);
            }
        }
        self.update_exposed_areas();
        splits
    }

    /// Accounts for `contacts` (convex polygons in the tree's frame,
    /// counter-clockwise, lying face to face on this one) by area alone,
    /// without splitting around them: each leaf's exposed area, and that of
    /// every node split from it later, leaves out the part they cover.
    ///
    /// A leaf straddling a contact then gathers over, and sends from, its
    /// exposed part only ([`Node::exposed_visibility`]); with its whole
    /// area it spread its light over a part that cannot send it on (soak:
    /// up to 0.61 % of the emitted power lost under contacts below
    /// [`super::CONTACT_SPLIT_AREA`], the ones not split around).
    pub fn cover_by_area(&mut self, contacts: Vec<ConvexPolygon2>) {
        if contacts.is_empty() {
            return;
        }
        self.covers.extend(contacts);
        let leaves: Vec<NodeIndex> = self.leaves().collect();
        for leaf in leaves {
            let n = &self.nodes[leaf as usize];
            if !n.is_covered() {
                let exposed = self.exposed_part(&n.region, n.area);
                self.nodes[leaf as usize].exposed_area = exposed;
            }
        }
        self.update_exposed_areas();
    }

    /// The area of `region` (of area `area`) outside [`Tree::covers`]: 0
    /// when the rest is a sliver, `area` when the covered part is one.
    /// Covers overlapping each other (two boxes standing in each other)
    /// are counted once where two overlap (inclusion–exclusion to the
    /// second order).
    fn exposed_part(&self, region: &ConvexPolygon2, area: f64) -> f64 {
        let (lo, hi) = region.bounds();
        let parts: Vec<ConvexPolygon2> = self
            .covers
            .iter()
            .filter(|c| {
                let (clo, chi) = c.bounds();
                clo.x <= hi.x && clo.y <= hi.y && lo.x <= chi.x && lo.y <= chi.y
            })
            .filter_map(|c| region.intersection(c, self.eps))
            .collect();
        let mut covered: f64 = parts.iter().map(ConvexPolygon2::area).sum();
        for (i, j) in overlapping_pairs(&parts, self.eps) {
            covered -= parts[i]
                .intersection(&parts[j], self.eps)
                .map_or(0.0, |x| x.area());
        }
        let tiny = 1e-9 * area;
        if covered <= tiny {
            area
        } else if area - covered <= tiny {
            0.0
        } else {
            area - covered
        }
    }

    /// Sets every interior node's exposed area to the sum of its children's
    /// (children come after their parents in the arena).
    fn update_exposed_areas(&mut self) {
        for i in (0..self.nodes.len()).rev() {
            if let Some([l, r]) = self.nodes[i].children {
                self.nodes[i].exposed_area =
                    self.nodes[l as usize].exposed_area + self.nodes[r as usize].exposed_area;
            }
        }
    }

    /// The leaf holding the local point `p` (ties on a cut go left).
    pub fn locate(&self, p: DVec2) -> NodeIndex {
        let mut i: NodeIndex = 0;
        while let (Some([l, r]), Some(cut)) =
            (self.nodes[i as usize].children, self.nodes[i as usize].cut)
        {
            i = if cut.signed_distance(p) >= 0.0 { l } else { r };
        }
        i
    }

    /// The nodes from the root to the leaf holding `p` (ties on a cut go
    /// left), root first.
    pub fn path(&self, p: DVec2) -> Vec<NodeIndex> {
        let mut out = vec![0];
        let mut i: NodeIndex = 0;
        while let (Some([l, r]), Some(cut)) =
            (self.nodes[i as usize].children, self.nodes[i as usize].cut)
        {
            i = if cut.signed_distance(p) >= 0.0 { l } else { r };
            out.push(i);
        }
        out
    }

    /// Indices of the leaves, in arena order.
    pub fn leaves(&self) -> impl Iterator<Item = NodeIndex> + '_ {
        self.nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| n.is_leaf())
            .map(|(i, _)| i as NodeIndex)
    }
}

/// The best split along a segment line, or `None` when no segment's line
/// cuts the region into two proper parts.
fn best_segment_split(
    region: &ConvexPolygon2,
    segments: &[Segment],
    eps: f64,
) -> Option<(Line2, ConvexPolygon2, ConvexPolygon2)> {
    let mut orders: Vec<_> = segments.iter().map(|s| s.order).collect();
    orders.sort();
    orders.dedup();
    let total = region.area();
    for order in orders {
        let mut best: Option<(f64, Line2, ConvexPolygon2, ConvexPolygon2)> = None;
        for s in segments.iter().filter(|s| s.order == order) {
            let Some(line) = Line2::through(s.a, s.b) else {
                continue;
            };
            let (Some(l), Some(r)) = region.split(&line, eps) else {
                continue;
            };
            let balance = l.area().min(r.area()) / total;
            if best.as_ref().is_none_or(|b| balance > b.0) {
                best = Some((balance, line, l, r));
            }
        }
        if let Some((_, line, l, r)) = best {
            return Some((line, l, r));
        }
    }
    None
}

/// Joins the midpoint of the longest edge to the boundary point that halves
/// the area.
fn equal_split(
    region: &ConvexPolygon2,
    eps: f64,
) -> Option<(Line2, ConvexPolygon2, ConvexPolygon2)> {
    let p = &region.points;
    let k = p.len();
    if k < 3 {
        return None;
    }
    let e = (0..k)
        .max_by(|&a, &b| {
            let la = (p[(a + 1) % k] - p[a]).length_squared();
            let lb = (p[(b + 1) % k] - p[b]).length_squared();
            la.total_cmp(&lb).then(b.cmp(&a))
        })
        .unwrap_or(0);
    let m = 0.5 * (p[e] + p[(e + 1) % k]);
    let half = 0.5 * region.area();
    // Sweep the fan (m, p_j, p_j+1) from the edge's end around the boundary.
    let mut acc = 0.0;
    let mut q = None;
    for step in 1..k {
        let a = p[(e + step) % k];
        let b = p[(e + step + 1) % k];
        let t = 0.5 * (a - m).perp_dot(b - m);
        if acc + t >= half && t > 0.0 {
            let s = ((half - acc) / t).clamp(0.0, 1.0);
            q = Some(a + (b - a) * s);
            break;
        }
        acc += t;
    }
    let q = q?;
    let line = Line2::through(m, q)?;
    let (Some(l), Some(r)) = region.split(&line, eps) else {
        return None;
    };
    Some((line, l, r))
}

/// Clips segments to `region`, dropping pieces shorter than `eps` and, when
/// `cut` is given, pieces lying on it.
fn clip_segments(
    region: &ConvexPolygon2,
    segments: impl Iterator<Item = Segment>,
    cut: Option<&Line2>,
    eps: f64,
) -> Vec<Segment> {
    let mut out = Vec::new();
    for s in segments {
        let Some((t0, t1)) = region.clip_segment(s.a, s.b, -eps) else {
            continue;
        };
        let d = s.b - s.a;
        let (a, b) = (s.a + d * t0, s.a + d * t1);
        if (b - a).length() <= 10.0 * eps {
            continue;
        }
        if let Some(line) = cut {
            let tol = 10.0 * eps;
            if line.signed_distance(a).abs() <= tol && line.signed_distance(b).abs() <= tol {
                continue;
            }
        }
        // A piece lying along the region's boundary cannot split it.
        if on_boundary(region, a, b, 10.0 * eps) {
            continue;
        }
        out.push(Segment { a, b, ..s });
    }
    out
}

fn on_boundary(region: &ConvexPolygon2, a: DVec2, b: DVec2, tol: f64) -> bool {
    let k = region.points.len();
    (0..k).any(|i| {
        let Some(line) = Line2::through(region.points[i], region.points[(i + 1) % k]) else {
            return false;
        };
        line.signed_distance(a).abs() <= tol && line.signed_distance(b).abs() <= tol
    })
}

/// The pairs `(i, j)`, `i < j`, of `parts` whose bounding boxes overlap
/// (within `eps`), ascending: a sweep along x, so covers spread over a
/// floor cost about their count, not its square. Only such pairs can
/// intersect, and taking them in the order a loop over all pairs would
/// leaves the sum they are subtracted from unchanged to the bit.
fn overlapping_pairs(parts: &[ConvexPolygon2], eps: f64) -> Vec<(usize, usize)> {
    let boxes: Vec<(DVec2, DVec2)> = parts.iter().map(ConvexPolygon2::bounds).collect();
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by(|&a, &b| boxes[a].0.x.total_cmp(&boxes[b].0.x).then(a.cmp(&b)));
    let mut pairs = Vec::new();
    for (k, &a) in order.iter().enumerate() {
        let (alo, ahi) = boxes[a];
        for &b in &order[k + 1..] {
            let (blo, bhi) = boxes[b];
            if blo.x > ahi.x + eps {
                break;
            }
            if blo.y <= ahi.y + eps && alo.y <= bhi.y + eps {
                pairs.push((a.min(b), a.max(b)));
            }
        }
    }
    pairs.sort_unstable();
    pairs
}
