//! The discontinuity mesh of one polygon (paper §6): a constrained Delaunay
//! triangulation (spade) of the outline, labelled constraint segments and
//! extra points, refined for quality, with per-edge classes, adjacency and
//! grid point location.
//!
//! spade panics on crossing constraints and, rarely, on near-coincident ones,
//! so the segments are first turned into a clean planar arrangement here:
//! clipped to the outline, near-collinear overlaps merged (the lowest class
//! wins), split at every crossing and every vertex lying on them, and all
//! vertices snapped together within a tolerance relative to the polygon's
//! size. What spade then sees crosses nowhere except by rounding, which
//! `add_constraint_and_split` resolves; a panic there is caught, the
//! triangulation rebuilt without the offending piece and the loss counted.

use crate::disc::{Order, Segment};
use crate::geom::{ConvexPolygon2, DVec2, orient2d};
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};
use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// What a mesh edge lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum EdgeClass {
    /// The polygon's outline.
    Boundary,
    /// A value discontinuity: elements on either side keep their own values.
    D0,
    /// A first-derivative discontinuity.
    D1,
    /// A second-derivative discontinuity.
    D2,
    /// An ordinary interior edge.
    #[default]
    None,
}

impl EdgeClass {
    /// The class of a discontinuity of the given order.
    pub fn from_order(order: Order) -> EdgeClass {
        match order {
            Order::D0 => EdgeClass::D0,
            Order::D1 => EdgeClass::D1,
            Order::D2 => EdgeClass::D2,
        }
    }

    /// True for edges that come from a constraint (anything but `None`).
    pub fn is_constrained(self) -> bool {
        self != EdgeClass::None
    }
}

/// One labelled constraint segment in the polygon's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshConstraint {
    /// First end.
    pub a: DVec2,
    /// Second end.
    pub b: DVec2,
    /// Class given to the mesh edges along it. Where constraints overlap the
    /// smallest class wins (boundary, then D0, D1, D2).
    pub class: EdgeClass,
}

impl MeshConstraint {
    /// The constraint of a discontinuity segment.
    pub fn from_segment(s: &Segment) -> MeshConstraint {
        MeshConstraint {
            a: s.a,
            b: s.b,
            class: EdgeClass::from_order(s.order),
        }
    }
}

/// Options of [`build_mesh`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// Minimum angle (degrees) quality refinement aims for; 0 disables
    /// refinement. Above ~30° spade may not terminate within the budget.
    pub min_angle_deg: f64,
    /// Budget: refinement stops once the triangulation would exceed about
    /// this many triangles.
    pub max_triangles: usize,
    /// Largest triangle area as a fraction of the polygon's area (1 = no
    /// limit).
    pub max_area_fraction: f64,
    /// Vertices and segments closer than this fraction of the polygon's size
    /// (bounding-box diagonal) are merged.
    pub snap_tolerance: f64,
}

impl Default for MeshOptions {
    fn default() -> MeshOptions {
        MeshOptions {
            min_angle_deg: 20.0,
            max_triangles: 4096,
            max_area_fraction: 1.0,
            snap_tolerance: 1e-9,
        }
    }
}

/// What happened while meshing (survivable trouble is counted, not fatal).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshStats {
    /// Constraint segments given.
    pub input_segments: usize,
    /// Segments dropped: outside the outline, shorter than the tolerance, or
    /// not finite.
    pub discarded_segments: usize,
    /// Constraint pieces inserted into the triangulation (after merging and
    /// splitting, boundary included).
    pub pieces: usize,
    /// Pieces spade could not insert even with splitting (a caught panic);
    /// the mesh was rebuilt without them.
    pub lost_pieces: usize,
    /// False when refinement ran out of its vertex budget or failed.
    pub refinement_complete: bool,
}

/// Errors of [`build_mesh`].
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum MeshError {
    /// The outline is not a proper polygon.
    #[error("polygon outline must have at least 3 finite vertices and positive area, got {0}")]
    BadOutline(String),
    /// spade refused the vertices (non-finite or too large coordinates).
    #[error("triangulation failed: {0}")]
    Triangulation(String),
    /// The constraints cross or touch one another more than [`MAX_CUTS`]
    /// times: each crossing is a mesh vertex, held before triangulation.
    #[error(
        "the constraint segments cross or meet more than {0} times; use fewer discontinuities \
         (\"d0\" or \"none\") or fewer primary sources"
    )]
    TooManyCrossings(usize),
}

/// Most crossings and T-junctions among one polygon's constraints (about
/// 100 MB with the vertex pool): 12,000 D2 lines under a plant can cross
/// 7e7 times, some 20 GB before spade's share.
pub const MAX_CUTS: usize = 1 << 22;

/// An immutable triangle mesh of one polygon in its 2D frame.
///
/// Triangles are counter-clockwise; edge `i` of triangle `t` runs from
/// `triangles[t][i]` to `triangles[t][(i + 1) % 3]`, and `edge_class[t][i]`,
/// `neighbors[t][i]` describe it.
#[derive(Clone, Debug)]
pub struct PolygonMesh {
    /// Vertex positions.
    pub vertices: Vec<DVec2>,
    /// Vertex indices, counter-clockwise.
    pub triangles: Vec<[u32; 3]>,
    /// Class of each triangle edge.
    pub edge_class: Vec<[EdgeClass; 3]>,
    /// The triangle across each edge (`None` on the outline).
    pub neighbors: Vec<[Option<u32>; 3]>,
    /// The outline meshed.
    pub outline: ConvexPolygon2,
    /// Counters.
    pub stats: MeshStats,
    grid: LocateGrid,
}

/// Uniform grid of triangle buckets for point location.
#[derive(Clone, Debug, Default)]
struct LocateGrid {
    origin: DVec2,
    inv_cell: DVec2,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
    /// Per triangle, what [`PolygonMesh::barycentric`] computes with the
    /// division done once: `[b, (c − b)⊥ / d, c, (a − c)⊥ / d]` so that
    /// λ₁ = k₁ · (p − b) and λ₂ = k₂ · (p − c). One cache line per
    /// triangle instead of an index triple and three vertex loads, and no
    /// division per candidate: the render's lookups spend their time here.
    bary: Vec<[DVec2; 4]>,
}

impl PolygonMesh {
    /// The corners of triangle `t`.
    #[inline]
    pub fn triangle_points(&self, t: usize) -> [DVec2; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.vertices[a as usize],
            self.vertices[b as usize],
            self.vertices[c as usize],
        ]
    }

    /// Area of triangle `t`.
    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = self.triangle_points(t);
        0.5 * (b - a).perp_dot(c - a)
    }

    /// Smallest interior angle of triangle `t`, in degrees.
    pub fn min_angle_deg(&self, t: usize) -> f64 {
        let p = self.triangle_points(t);
        (0..3)
            .map(|i| {
                let u = p[(i + 1) % 3] - p[i];
                let v = p[(i + 2) % 3] - p[i];
                u.perp_dot(v).abs().atan2(u.dot(v)).to_degrees()
            })
            .fold(180.0, f64::min)
    }

    /// Total area of the triangles.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| self.triangle_area(t))
            .sum()
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True when there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The triangle holding `p` and the barycentric coordinates of `p` in it
    /// (weights of its three corners, in order). Points on an edge or vertex
    /// go to one of the triangles sharing it; points outside the mesh by more
    /// than a rounding margin give `None`. Constant time (grid of buckets).
    pub fn locate(&self, p: DVec2) -> Option<(usize, [f64; 3])> {
        if !p.is_finite() || self.triangles.is_empty() {
            return None;
        }
        let g = &self.grid;
        let q = (p - g.origin) * g.inv_cell;
        let cx = q.x.floor();
        let cy = q.y.floor();
        let margin = 1e-9;
        if cx < -1.0 || cy < -1.0 || cx > g.nx as f64 || cy > g.ny as f64 {
            return None;
        }
        let cx = (cx.max(0.0) as usize).min(g.nx - 1);
        let cy = (cy.max(0.0) as usize).min(g.ny - 1);
        let cell = cy * g.nx + cx;
        let mut best: Option<(usize, [f64; 3], f64)> = None;
        for &t in &g.items[g.start[cell] as usize..g.start[cell + 1] as usize] {
            let t = t as usize;
            let [pb, k1, pc, k2] = g.bary[t];
            let l1 = k1.dot(p - pb);
            let l2 = k2.dot(p - pc);
            let b = [l1, l2, 1.0 - l1 - l2];
            let m = b[0].min(b[1]).min(b[2]);
            if m >= 0.0 {
                return Some((t, b));
            }
            if best.is_none_or(|(_, _, bm)| m > bm) {
                best = Some((t, b, m));
            }
        }
        // Rounding on an edge: accept the nearly containing triangle, with
        // its coordinates clamped to the triangle.
        match best {
            Some((t, b, m)) if m > -margin => {
                let c = [b[0].max(0.0), b[1].max(0.0), b[2].max(0.0)];
                let s = c[0] + c[1] + c[2];
                Some((t, [c[0] / s, c[1] / s, c[2] / s]))
            }
            _ => None,
        }
    }

    /// Barycentric coordinates of `p` relative to triangle `t`.
    #[inline]
    pub fn barycentric(&self, t: usize, p: DVec2) -> [f64; 3] {
        let [a, b, c] = self.triangle_points(t);
        let d = (b - a).perp_dot(c - a);
        let l1 = (c - b).perp_dot(p - b) / d;
        let l2 = (a - c).perp_dot(p - c) / d;
        [l1, l2, 1.0 - l1 - l2]
    }

    fn build_grid(&mut self) {
        let n = self.triangles.len().max(1);
        let (lo, hi) = bounds(&self.vertices);
        let ext = (hi - lo).max(DVec2::splat(1e-300));
        // About two triangles per cell on average, with square-ish cells.
        let cells = (n as f64 / 2.0).max(1.0);
        let aspect = ext.x / ext.y;
        let nx = ((cells * aspect).sqrt().ceil() as usize).clamp(1, 2048);
        let ny = ((cells / aspect).sqrt().ceil() as usize).clamp(1, 2048);
        let cell = DVec2::new(ext.x / nx as f64, ext.y / ny as f64);
        let inv_cell = DVec2::ONE / cell;
        let mut counts = vec![0u32; nx * ny + 1];
        let range = |t: usize, pts: &[DVec2], tri: &[[u32; 3]]| {
            let ps = tri[t].map(|i| pts[i as usize]);
            let (a, b) = bounds(&ps);
            let pad = cell * 1e-9;
            let x0 = (((a.x - pad.x - lo.x) * inv_cell.x).floor().max(0.0) as usize).min(nx - 1);
            let x1 = (((b.x + pad.x - lo.x) * inv_cell.x).floor().max(0.0) as usize).min(nx - 1);
            let y0 = (((a.y - pad.y - lo.y) * inv_cell.y).floor().max(0.0) as usize).min(ny - 1);
            let y1 = (((b.y + pad.y - lo.y) * inv_cell.y).floor().max(0.0) as usize).min(ny - 1);
            (x0, x1, y0, y1)
        };
        for t in 0..self.triangles.len() {
            let (x0, x1, y0, y1) = range(t, &self.vertices, &self.triangles);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    counts[y * nx + x + 1] += 1;
                }
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[nx * ny] as usize];
        for t in 0..self.triangles.len() {
            let (x0, x1, y0, y1) = range(t, &self.vertices, &self.triangles);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    items[fill[c] as usize] = t as u32;
                    fill[c] += 1;
                }
            }
        }
        // (c − b).perp_dot(p − b) = (c − b)⊥' · (p − b) with
        // u⊥' = (−u.y, u.x).
        let bary = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                let inv = 1.0 / (b - a).perp_dot(c - a);
                let cb = c - b;
                let ac = a - c;
                [
                    b,
                    DVec2::new(-cb.y, cb.x) * inv,
                    c,
                    DVec2::new(-ac.y, ac.x) * inv,
                ]
            })
            .collect();
        self.grid = LocateGrid {
            origin: lo,
            inv_cell,
            nx,
            ny,
            start: counts,
            items,
            bary,
        };
    }
}

fn bounds(points: &[DVec2]) -> (DVec2, DVec2) {
    points.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// A constraint piece between two pooled vertices.
#[derive(Clone, Copy, Debug)]
struct Piece {
    a: usize,
    b: usize,
    class: EdgeClass,
}

/// Meshes one convex polygon: the CDT of its `outline`, the `constraints`
/// (clipped to the outline first; crossing, overlapping and near-coincident
/// ones are fine) and the extra `points` (e.g. the corners of the
/// hierarchy's leaves; those outside the outline are ignored), refined to
/// `options.min_angle_deg` within the triangle budget. Only triangles inside
/// the outline are kept.
pub fn build_mesh(
    outline: &ConvexPolygon2,
    constraints: &[MeshConstraint],
    points: &[DVec2],
    options: &MeshOptions,
) -> Result<PolygonMesh, MeshError> {
    let poly_area = outline.area();
    if outline.points.len() < 3
        || !outline.points.iter().all(|p| p.is_finite())
        || poly_area.is_nan()
        || poly_area <= 0.0
    {
        return Err(MeshError::BadOutline(format!(
            "{} vertices, area {poly_area}",
            outline.points.len()
        )));
    }
    let size = outline.size();
    let tol = options.snap_tolerance.max(1e-14) * size;
    let mut stats = MeshStats {
        input_segments: constraints.len(),
        ..Default::default()
    };

    // 1. Segments: the outline, then the clipped constraints.
    let mut segs: Vec<(DVec2, DVec2, EdgeClass)> = Vec::new();
    let k = outline.points.len();
    for i in 0..k {
        segs.push((
            outline.points[i],
            outline.points[(i + 1) % k],
            EdgeClass::Boundary,
        ));
    }
    for c in constraints {
        let class = if c.class == EdgeClass::None {
            EdgeClass::D2
        } else {
            c.class
        };
        if !(c.a.is_finite() && c.b.is_finite()) || (c.b - c.a).length() <= tol {
            stats.discarded_segments += 1;
            continue;
        }
        match outline.clip_segment(c.a, c.b, tol) {
            Some((t0, t1)) => {
                let a = snap_to_outline(outline, c.a + (c.b - c.a) * t0, tol);
                let b = snap_to_outline(outline, c.a + (c.b - c.a) * t1, tol);
                if (b - a).length() > tol {
                    segs.push((a, b, class));
                } else {
                    stats.discarded_segments += 1;
                }
            }
            None => stats.discarded_segments += 1,
        }
    }
    let extra: Vec<DVec2> = points
        .iter()
        .copied()
        .filter(|p| p.is_finite() && outline.contains(*p, tol))
        .map(|p| snap_to_outline(outline, p, tol))
        .collect();

    // 2. Merge near-collinear overlapping segments.
    let segs = merge_collinear(segs, tol);

    // 3. Split at crossings and at vertices lying on segments; pool vertices.
    let (pool, pieces) = arrange(&segs, &extra, tol)?;
    stats.pieces = pieces.len();

    // 4. Triangulate, rebuilding without any piece that makes spade panic.
    let mut skip = vec![false; pieces.len()];
    let mut cdt = loop {
        match triangulate(&pool, &pieces, &skip)? {
            Ok(cdt) => break cdt,
            Err(bad) => {
                skip[bad] = true;
                stats.lost_pieces += 1;
            }
        }
    };

    // 5. Quality refinement within the budget.
    stats.refinement_complete = true;
    if options.min_angle_deg > 0.0 {
        let budget = (options.max_triangles / 2).saturating_sub(cdt.num_vertices());
        let mut params = RefinementParameters::<f64>::new()
            .with_angle_limit(AngleLimit::from_deg(options.min_angle_deg.min(34.0)))
            .with_max_additional_vertices(budget)
            .with_min_required_area(poly_area * 1e-12);
        if options.max_area_fraction < 1.0 && options.max_area_fraction > 0.0 {
            params = params.with_max_allowed_area(poly_area * options.max_area_fraction);
        }
        let backup = cdt.clone();
        match catch_unwind(AssertUnwindSafe(|| cdt.refine(params))) {
            Ok(r) => stats.refinement_complete = r.refinement_complete,
            Err(_) => {
                cdt = backup;
                stats.refinement_complete = false;
            }
        }
    }

    // 6. Extract the triangles inside the outline.
    let mut index: HashMap<usize, u32> = HashMap::new();
    let mut vertices: Vec<DVec2> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut constrained: Vec<[bool; 3]> = Vec::new();
    for face in cdt.inner_faces() {
        let vs = face.vertices();
        let pos = vs.map(|v| {
            let p = v.position();
            DVec2::new(p.x, p.y)
        });
        let c = (pos[0] + pos[1] + pos[2]) / 3.0;
        let a2 = (pos[1] - pos[0]).perp_dot(pos[2] - pos[0]);
        // Slivers between the outline and a vertex a rounding error outside
        // it are not part of the polygon.
        if a2.is_nan() || a2 <= 0.0 || !outline.contains(c, 0.0) {
            continue;
        }
        let edges = face.adjacent_edges();
        let mut tri = [0u32; 3];
        for (i, v) in vs.iter().enumerate() {
            let h = v.fix().index();
            tri[i] = *index.entry(h).or_insert_with(|| {
                vertices.push(pos[i]);
                (vertices.len() - 1) as u32
            });
        }
        // adjacent_edges()[i] runs from vertices()[i] to vertices()[i+1].
        let mut cons = [false; 3];
        for (i, e) in edges.iter().enumerate() {
            debug_assert_eq!(e.from().fix(), vs[i].fix());
            cons[i] = e.is_constraint_edge();
        }
        triangles.push(tri);
        constrained.push(cons);
    }

    // 7. Adjacency and edge classes.
    let mut edge_map: HashMap<(u32, u32), (u32, u8)> = HashMap::with_capacity(triangles.len() * 3);
    let mut neighbors = vec![[None; 3]; triangles.len()];
    for (t, tri) in triangles.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = (tri[i], tri[(i + 1) % 3]);
            if let Some(&(u, j)) = edge_map.get(&(b, a)) {
                neighbors[t][i] = Some(u);
                neighbors[u as usize][j as usize] = Some(t as u32);
            } else {
                edge_map.insert((a, b), (t as u32, i as u8));
            }
        }
    }
    let classifier = Classifier::new(&pool, &pieces, &skip, tol);
    let mut edge_class = vec![[EdgeClass::None; 3]; triangles.len()];
    for t in 0..triangles.len() {
        for i in 0..3 {
            let (a, b) = (triangles[t][i], triangles[t][(i + 1) % 3]);
            let pa = vertices[a as usize];
            let pb = vertices[b as usize];
            edge_class[t][i] = if neighbors[t][i].is_none() {
                EdgeClass::Boundary
            } else if constrained[t][i] {
                classifier.class(pa, pb)
            } else {
                EdgeClass::None
            };
        }
    }

    let mut mesh = PolygonMesh {
        vertices,
        triangles,
        edge_class,
        neighbors,
        outline: outline.clone(),
        stats,
        grid: LocateGrid::default(),
    };
    mesh.build_grid();
    Ok(mesh)
}

/// Inserts the pooled vertices and the pieces. `Ok(Err(i))` names a piece
/// whose insertion panicked inside spade.
#[allow(clippy::type_complexity)]
fn triangulate(
    pool: &[DVec2],
    pieces: &[Piece],
    skip: &[bool],
) -> Result<Result<ConstrainedDelaunayTriangulation<Point2<f64>>, usize>, MeshError> {
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
    let mut handles = Vec::with_capacity(pool.len());
    for p in pool {
        let h = cdt
            .insert(Point2::new(p.x, p.y))
            .map_err(|e| MeshError::Triangulation(format!("{e:?} at ({}, {})", p.x, p.y)))?;
        handles.push(h);
    }
    for (i, piece) in pieces.iter().enumerate() {
        if skip[i] {
            continue;
        }
        let (ha, hb) = (handles[piece.a], handles[piece.b]);
        if ha == hb || cdt.exists_constraint(ha, hb) {
            continue;
        }
        if !cdt.try_add_constraint(ha, hb).is_empty() {
            continue;
        }
        // A rounding-level crossing: let spade split, guarded.
        let ok = catch_unwind(AssertUnwindSafe(|| {
            cdt.add_constraint_and_split(ha, hb, |p| p);
        }));
        if ok.is_err() {
            return Ok(Err(i));
        }
    }
    Ok(Ok(cdt))
}

/// Finds the class of a constrained mesh edge: the smallest class among the
/// pieces it lies on (within tolerance), by a bucket grid over the pieces.
struct Classifier<'a> {
    pool: &'a [DVec2],
    pieces: Vec<Piece>,
    tol: f64,
}

impl<'a> Classifier<'a> {
    fn new(pool: &'a [DVec2], pieces: &[Piece], skip: &[bool], tol: f64) -> Classifier<'a> {
        let pieces = pieces
            .iter()
            .zip(skip)
            .filter(|(_, s)| !**s)
            .map(|(p, _)| *p)
            .collect();
        Classifier {
            pool,
            pieces,
            tol: tol * 4.0,
        }
    }

    /// The class of the constrained interior edge a–b: the strongest piece
    /// it lies on. Boundary pieces are skipped: an edge with triangles on
    /// both sides cannot be an outline edge, though a constraint ending on
    /// the outline can leave a tolerance-sized interior edge within `tol`
    /// of it (the saved proptest failure).
    fn class(&self, a: DVec2, b: DVec2) -> EdgeClass {
        let m = 0.5 * (a + b);
        let mut within: Option<EdgeClass> = None;
        let mut nearest: Option<(f64, EdgeClass)> = None;
        for p in self
            .pieces
            .iter()
            .filter(|p| p.class != EdgeClass::Boundary)
        {
            let pa = self.pool[p.a];
            let pb = self.pool[p.b];
            let d = dist_point_segment(a, pa, pb)
                .max(dist_point_segment(b, pa, pb))
                .max(dist_point_segment(m, pa, pb));
            // Parallel too: a rounding-sized edge next to the outline is
            // not an outline edge.
            let e = b - a;
            let f = pb - pa;
            let parallel = e.perp_dot(f).abs() <= 1e-6 * e.length() * f.length();
            if d <= self.tol && parallel {
                within = Some(within.map_or(p.class, |c| c.min(p.class)));
            } else if nearest.is_none_or(|(nd, _)| d < nd) {
                nearest = Some((d, p.class));
            }
        }
        // Rounding may move a split vertex further than the tolerance: then
        // the nearest piece names the class.
        within.or(nearest.map(|n| n.1)).unwrap_or(EdgeClass::D2)
    }
}

/// Moves a point that lies outside the convex outline, or within `tol`
/// inside it, onto the nearest outline vertex or edge.
fn snap_to_outline(outline: &ConvexPolygon2, p: DVec2, tol: f64) -> DVec2 {
    let k = outline.points.len();
    let mut best: Option<(f64, DVec2)> = None;
    for i in 0..k {
        let a = outline.points[i];
        if (p - a).length() <= tol {
            return a;
        }
        let b = outline.points[(i + 1) % k];
        let e = b - a;
        let len2 = e.length_squared();
        if len2 == 0.0 {
            continue;
        }
        // Signed distance inside (the left of a ccw edge).
        let h = e.perp_dot(p - a) / len2.sqrt();
        if h <= tol {
            let t = ((p - a).dot(e) / len2).clamp(0.0, 1.0);
            let q = a + e * t;
            let dq = (p - q).length();
            if best.is_none_or(|(d, _)| dq < d) {
                best = Some((dq, q));
            }
        }
    }
    best.map_or(p, |(_, q)| q)
}

fn dist_point_segment(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let l2 = d.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + d * t)).length()
}

/// Merges groups of near-collinear overlapping segments into disjoint
/// collinear pieces, each labelled with the smallest class covering it;
/// every member's ends stay piece ends (so each input segment remains a
/// union of mesh edges).
fn merge_collinear(
    segs: Vec<(DVec2, DVec2, EdgeClass)>,
    tol: f64,
) -> Vec<(DVec2, DVec2, EdgeClass)> {
    let n = segs.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let near_line = |p: DVec2, a: DVec2, b: DVec2| {
        let d = b - a;
        (d.perp_dot(p - a)).abs() / d.length() <= tol
    };
    for i in 0..n {
        for j in i + 1..n {
            let (a, b, _) = segs[i];
            let (c, d, _) = segs[j];
            // Both ends of the shorter near the line of the longer, and the
            // projections overlapping (touching end to end counts: no gap).
            let (l, s) = if (b - a).length() >= (d - c).length() {
                ((a, b), (c, d))
            } else {
                ((c, d), (a, b))
            };
            if !(near_line(s.0, l.0, l.1) && near_line(s.1, l.0, l.1)) {
                continue;
            }
            let dir = (l.1 - l.0).normalize();
            let len = (l.1 - l.0).length();
            let t0 = (s.0 - l.0).dot(dir);
            let t1 = (s.1 - l.0).dot(dir);
            if t0.max(t1) < -tol || t0.min(t1) > len + tol {
                continue;
            }
            // Only truly overlapping ones need merging; collinear neighbours
            // that merely touch are fine as they are.
            if t0.max(t1) <= tol || t0.min(t1) >= len - tol {
                continue;
            }
            let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
            if ri != rj {
                parent[ri] = rj;
            }
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for i in 0..n {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    let mut roots: Vec<usize> = groups.keys().copied().collect();
    roots.sort_unstable();
    let mut out = Vec::with_capacity(n);
    for r in roots {
        let members = &groups[&r];
        if members.len() == 1 {
            out.push(segs[members[0]]);
            continue;
        }
        // Reference line: the outline edge if there is one (so the merged
        // pieces lie exactly on the outline), else the longest member.
        let &li = members
            .iter()
            .min_by(|&&i, &&j| {
                let li = (segs[i].1 - segs[i].0).length();
                let lj = (segs[j].1 - segs[j].0).length();
                (segs[i].2 != EdgeClass::Boundary)
                    .cmp(&(segs[j].2 != EdgeClass::Boundary))
                    .then(lj.total_cmp(&li))
            })
            .unwrap_or(&members[0]);
        let (o, e, _) = segs[li];
        let dir = (e - o).normalize();
        let mut cuts: Vec<f64> = Vec::new();
        let mut spans: Vec<(f64, f64, EdgeClass)> = Vec::new();
        for &m in members {
            let (a, b, c) = segs[m];
            let (t0, t1) = ((a - o).dot(dir), (b - o).dot(dir));
            let (t0, t1) = (t0.min(t1), t0.max(t1));
            cuts.push(t0);
            cuts.push(t1);
            spans.push((t0, t1, c));
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|a, b| (*a - *b).abs() <= tol);
        let mut prev: Option<(f64, f64, EdgeClass)> = None;
        for w in cuts.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            let class = spans
                .iter()
                .filter(|s| s.0 - tol <= mid && mid <= s.1 + tol)
                .map(|s| s.2)
                .min();
            match (class, prev) {
                (Some(c), p) => {
                    if let Some(p) = p {
                        out.push((o + dir * p.0, o + dir * p.1, p.2));
                    }
                    prev = Some((w[0], w[1], c));
                }
                (None, p) => {
                    if let Some(p) = p {
                        out.push((o + dir * p.0, o + dir * p.1, p.2));
                    }
                    prev = None;
                }
            }
        }
        if let Some(p) = prev {
            out.push((o + dir * p.0, o + dir * p.1, p.2));
        }
    }
    out
}

/// Vertex pool with snapping: points within `tol` of a pooled point reuse it.
struct Pool {
    points: Vec<DVec2>,
    cells: HashMap<(i64, i64), Vec<usize>>,
    inv: f64,
    tol: f64,
}

impl Pool {
    fn new(tol: f64) -> Pool {
        Pool {
            points: Vec::new(),
            cells: HashMap::new(),
            inv: 1.0 / tol,
            tol,
        }
    }

    fn key(&self, p: DVec2) -> (i64, i64) {
        (
            (p.x * self.inv).floor() as i64,
            (p.y * self.inv).floor() as i64,
        )
    }

    /// The cell `key` and its eight neighbours, saturating: a coordinate
    /// far beyond `tol`'s range casts to i64::MAX or MIN, whose neighbour
    /// overflowed (fuzz crash 248e9349: 1e294 with tol 1e-9) or, without
    /// overflow checks, wrapped to the far end of the grid.
    fn neighbourhood((kx, ky): (i64, i64)) -> impl Iterator<Item = (i64, i64)> {
        (-1..=1).flat_map(move |dx| {
            (-1..=1).map(move |dy| (kx.saturating_add(dx), ky.saturating_add(dy)))
        })
    }

    fn add(&mut self, p: DVec2) -> usize {
        let key = self.key(p);
        for cell in Self::neighbourhood(key) {
            if let Some(v) = self.cells.get(&cell) {
                for &i in v {
                    if (self.points[i] - p).length() <= self.tol {
                        return i;
                    }
                }
            }
        }
        self.points.push(p);
        let i = self.points.len() - 1;
        self.cells.entry(key).or_default().push(i);
        i
    }
}

/// Splits the segments at their mutual crossings and at every segment end
/// or extra point within `tol` of their interior; returns the vertex pool
/// and the pieces (deduplicated, smallest class kept).
fn arrange(
    segs: &[(DVec2, DVec2, EdgeClass)],
    extra: &[DVec2],
    tol: f64,
) -> Result<(Vec<DVec2>, Vec<Piece>), MeshError> {
    let n = segs.len();
    let mut cut_count = 0usize;
    // Cut points per segment, as (parameter, point).
    let mut cuts: Vec<Vec<(f64, DVec2)>> = segs.iter().map(|_| Vec::new()).collect();
    let boxes: Vec<(DVec2, DVec2)> = segs
        .iter()
        .map(|&(a, b, _)| (a.min(b) - DVec2::splat(tol), a.max(b) + DVec2::splat(tol)))
        .collect();
    let param = |p: DVec2, a: DVec2, b: DVec2| {
        let d = b - a;
        (p - a).dot(d) / d.length_squared()
    };
    let on_interior = |p: DVec2, i: usize| -> Option<f64> {
        let (a, b, _) = segs[i];
        let (lo, hi) = boxes[i];
        if p.x < lo.x || p.y < lo.y || p.x > hi.x || p.y > hi.y {
            return None;
        }
        if (p - a).length() <= tol || (p - b).length() <= tol {
            return None;
        }
        let t = param(p, a, b);
        if t <= 0.0 || t >= 1.0 {
            return None;
        }
        if dist_point_segment(p, a, b) <= tol {
            Some(t)
        } else {
            None
        }
    };
    for i in 0..n {
        for j in i + 1..n {
            let (bi, bj) = (boxes[i], boxes[j]);
            if bi.1.x < bj.0.x || bj.1.x < bi.0.x || bi.1.y < bj.0.y || bj.1.y < bi.0.y {
                continue;
            }
            let (a, b, _) = segs[i];
            let (c, d, _) = segs[j];
            // Ends of one near the interior of the other (T-junctions).
            for (p, s) in [(c, i), (d, i), (a, j), (b, j)] {
                if let Some(t) = on_interior(p, s) {
                    cuts[s].push((t, p));
                    cut_count += 1;
                }
            }
            // Proper crossings, decided exactly.
            let o1 = orient2d(a, b, c);
            let o2 = orient2d(a, b, d);
            let o3 = orient2d(c, d, a);
            let o4 = orient2d(c, d, b);
            if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
                let r = b - a;
                let s = d - c;
                let t = (c - a).perp_dot(s) / r.perp_dot(s);
                let u = (c - a).perp_dot(r) / r.perp_dot(s);
                let p = a + r * t;
                if t > 0.0 && t < 1.0 && u > 0.0 && u < 1.0 {
                    cuts[i].push((t, p));
                    cuts[j].push((u, p));
                    cut_count += 2;
                }
            }
        }
        for &p in extra {
            if let Some(t) = on_interior(p, i) {
                cuts[i].push((t, p));
                cut_count += 1;
            }
        }
        // Checked per segment: at most a few entries per other segment past
        // the budget.
        if cut_count > MAX_CUTS {
            return Err(MeshError::TooManyCrossings(MAX_CUTS));
        }
    }
    let mut pool = Pool::new(tol);
    // Segment ends first so the outline corners and given ends are kept
    // exactly; then cut points; then the remaining extra points.
    let ends: Vec<(usize, usize)> = segs
        .iter()
        .map(|&(a, b, _)| (pool.add(a), pool.add(b)))
        .collect();
    let mut pieces: HashMap<(usize, usize), EdgeClass> = HashMap::new();
    let mut order: Vec<(usize, usize)> = Vec::new();
    for (i, c) in cuts.iter_mut().enumerate() {
        c.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut ids: Vec<usize> = Vec::with_capacity(c.len() + 2);
        ids.push(ends[i].0);
        for &(_, p) in c.iter() {
            let id = pool.add(p);
            if ids.last() != Some(&id) {
                ids.push(id);
            }
        }
        if ids.last() != Some(&ends[i].1) {
            ids.push(ends[i].1);
        }
        for w in ids.windows(2) {
            let key = (w[0].min(w[1]), w[0].max(w[1]));
            let class = segs[i].2;
            match pieces.get_mut(&key) {
                Some(c) => *c = (*c).min(class),
                None => {
                    pieces.insert(key, class);
                    order.push(key);
                }
            }
        }
    }
    for &p in extra {
        pool.add(p);
    }
    let pieces = order
        .into_iter()
        .map(|k| Piece {
            a: k.0,
            b: k.1,
            class: pieces[&k],
        })
        .collect();
    Ok((pool.points, pieces))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pool_cells_saturate_at_the_ends_of_the_grid() {
        for key in [(i64::MAX, i64::MIN), (i64::MIN, 0), (0, i64::MAX)] {
            for (x, y) in Pool::neighbourhood(key) {
                assert!(
                    x.abs_diff(key.0) <= 1 && y.abs_diff(key.1) <= 1,
                    "{key:?} → {x}, {y}"
                );
            }
        }
        // Points whose cells are at the grid's ends pool without panicking,
        // far points stay apart and near ones merge.
        let mut pool = Pool::new(1e-9);
        let a = pool.add(DVec2::new(1e294, -1e294));
        let b = pool.add(DVec2::new(-1e294, 1e294));
        let c = pool.add(DVec2::new(1e294, -1e294));
        assert_ne!(a, b);
        assert_eq!(a, c);
    }
}
