//! The scene: convex, planar, one-sided polygons with RGB materials.
//!
//! Every way of building a scene (script builders, OBJ import, tests) goes
//! through [`Scene::add_polygon`], which validates and, where needed, splits
//! the input, so the solver only ever sees convex planar polygons.
//!
//! Conventions: the front of a polygon is the side of its counter-clockwise
//! normal (right-hand rule). The builders treat +y as up (as OBJ files and
//! the Cornell box data do). Polygon ids are dense indices in insertion
//! order; a face split into k convex pieces takes k consecutive ids, its
//! first piece keeping the first. The OBJ importer ([`obj`]) numbers
//! differently, so that face i of a file is polygon i: split faces keep
//! their id for the first piece and their other pieces are appended after
//! all faces; degenerate faces are skipped with a warning and ids count the
//! kept faces.

mod builders;
pub mod library;
pub mod obj;
mod spectrum;

use crate::control::{Cancelled, Control};
use crate::geom::{Aabb, ConvexPolygon2, DVec2, DVec3, Frame, convex_decompose, newell_normal};
pub use spectrum::Spectrum;

/// Index of a polygon in its scene (insertion order, from 0).
pub type PolygonId = usize;

/// A diffuse material: reflectance ρ in [0,1) and emission as exitance E ≥ 0
/// (W/m²), per RGB channel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Material {
    /// Diffuse reflectance per channel, in [0, 1).
    pub reflectance: Spectrum,
    /// Emitted exitance per channel, ≥ 0.
    pub emission: Spectrum,
}

impl Material {
    /// A non-emitting diffuse reflector.
    pub fn diffuse(reflectance: Spectrum) -> Material {
        Material {
            reflectance,
            emission: Spectrum::ZERO,
        }
    }

    /// A black emitter.
    pub fn emitter(emission: Spectrum) -> Material {
        Material {
            reflectance: Spectrum::ZERO,
            emission,
        }
    }

    /// The grey given to faces whose material is missing.
    pub const DEFAULT_GREY: Material = Material {
        reflectance: Spectrum([0.5, 0.5, 0.5]),
        emission: Spectrum::ZERO,
    };

    /// Checks the physical ranges.
    pub fn validate(&self) -> Result<(), SceneError> {
        for (c, &r) in self.reflectance.0.iter().enumerate() {
            if !(0.0..1.0).contains(&r) {
                return Err(SceneError::Reflectance {
                    channel: c,
                    value: r,
                });
            }
        }
        for (c, &e) in self.emission.0.iter().enumerate() {
            if !(e >= 0.0 && e.is_finite()) {
                return Err(SceneError::Emission {
                    channel: c,
                    value: e,
                });
            }
        }
        Ok(())
    }

    /// True when any channel emits.
    pub fn is_emitter(&self) -> bool {
        self.emission.max_channel() > 0.0
    }
}

/// A convex planar one-sided polygon of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    /// World-space vertices, counter-clockwise seen from the front.
    pub vertices: Vec<DVec3>,
    /// Local frame: origin at the first vertex, `n` the front normal.
    pub frame: Frame,
    /// The vertices in frame coordinates (counter-clockwise, convex).
    pub outline: ConvexPolygon2,
    /// Area in m².
    pub area: f64,
    /// Area centroid.
    pub centroid: DVec3,
    /// Material.
    pub material: Material,
}

impl Polygon {
    /// Front normal (unit).
    #[inline]
    pub fn normal(&self) -> DVec3 {
        self.frame.n
    }

    /// Bounding box of the vertices.
    pub fn bounds(&self) -> Aabb {
        Aabb::of_points(self.vertices.iter().copied())
    }

    /// Length of the bounding-box diagonal.
    pub fn size(&self) -> f64 {
        self.bounds().diagonal()
    }

    /// Builds a polygon from vertices already known to be convex, planar and
    /// counter-clockwise about `normal`.
    fn from_convex(vertices: Vec<DVec3>, material: Material) -> Polygon {
        let normal = newell_normal(&vertices).normalize();
        let hint = vertices[1] - vertices[0];
        let frame = Frame::new(vertices[0], normal, hint);
        let outline = ConvexPolygon2::new(vertices.iter().map(|&p| frame.to_local(p)).collect());
        let area = outline.area();
        let centroid = frame.to_world(outline.centroid());
        Polygon {
            vertices,
            frame,
            outline,
            area,
            centroid,
            material,
        }
    }
}

/// Something survivable that happened while building a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Where: a face, a file line, a polygon id.
    pub location: String,
    /// What happened and what was done about it.
    pub message: String,
}

impl std::fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.location, self.message)
    }
}

/// Why a polygon or scene was rejected.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SceneError {
    /// Fewer than three distinct vertices.
    #[error("a polygon needs at least 3 distinct vertices, got {0}")]
    TooFewVertices(usize),
    /// More vertices than the limit.
    #[error("a polygon may have at most {limit} vertices, got {count}")]
    TooManyVertices {
        /// Vertices given.
        count: usize,
        /// The limit.
        limit: usize,
    },
    /// A non-convex face with more vertices than
    /// [`MAX_NONCONVEX_FACE_VERTICES`].
    #[error(
        "a non-convex polygon may have at most {limit} vertices (splitting it into convex \
         pieces takes time quadratic in them), got {count}; split it into smaller faces"
    )]
    TooManyNonConvexVertices {
        /// Vertices given (after removing repeated and straight ones).
        count: usize,
        /// The limit.
        limit: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("vertex {index} has a non-finite coordinate {value:?}")]
    NonFinite {
        /// Vertex index within the face.
        index: usize,
        /// The offending point.
        value: [f64; 3],
    },
    /// A coordinate beyond ±[`MAX_COORDINATE`].
    #[error(
        "vertex {index} at {value:?} lies beyond ±{limit:e}; expected coordinates of magnitude up to {limit:e} (rescale the model)",
        limit = MAX_COORDINATE
    )]
    OutOfRange {
        /// Vertex index within the face.
        index: usize,
        /// The offending point.
        value: [f64; 3],
    },
    /// Zero area or all vertices collinear.
    #[error("the polygon is degenerate (zero area or collinear vertices)")]
    Degenerate,
    /// The outline crosses itself.
    #[error("the polygon's outline intersects itself")]
    SelfIntersecting,
    /// Reflectance outside [0, 1).
    #[error("reflectance channel {channel} is {value}; expected a value in [0, 1)")]
    Reflectance {
        /// 0, 1, 2 for r, g, b.
        channel: usize,
        /// The value given.
        value: f64,
    },
    /// Negative or non-finite emission.
    #[error("emission channel {channel} is {value}; expected a finite value ≥ 0")]
    Emission {
        /// 0, 1, 2 for r, g, b.
        channel: usize,
        /// The value given.
        value: f64,
    },
    /// The scene holds more polygons than allowed.
    #[error("the scene may hold at most {0} polygons")]
    TooManyPolygons(usize),
    /// The coincident-overlap search ([`Scene::coincident_overlaps`]) ran
    /// over its budget: many polygons lie on one another in one plane.
    #[error(
        "more than {limit} {what} among coincident polygons in one plane \
         (polygons {a} and {b} among them); a model of surfaces has few: \
         remove the duplicated faces, or split a fan of thousands of thin \
         triangles around one vertex"
    )]
    TooManyCoincident {
        /// What ran over: "overlapping pairs", "pair tests" or "vertex
        /// pairs".
        what: &'static str,
        /// The budget.
        limit: usize,
        /// One polygon of the plane.
        a: PolygonId,
        /// Another.
        b: PolygonId,
    },
}

/// Most vertices accepted in one input face.
pub const MAX_FACE_VERTICES: usize = 100_000;
/// Largest coordinate magnitude accepted (any unit; 1e30 m is a thousand
/// times the observable universe). Beyond it a scene's diagonal, areas and
/// squared distances could overflow f64: vertices at 1e300 gave a scene
/// size of infinity and every size-relative tolerance with it.
pub const MAX_COORDINATE: f64 = 1e30;
/// Most vertices of one non-convex face: its simplicity test and its
/// split into convex pieces take O(n²) time, 3.9 s for a 20,000-vertex
/// star (2 cores) and an extrapolated 1.5 minutes at [`MAX_FACE_VERTICES`],
/// with no way to cancel.
pub const MAX_NONCONVEX_FACE_VERTICES: usize = 20_000;
/// Most polygons in one scene (a budget against runaway scripts).
pub const MAX_POLYGONS: usize = 4_000_000;

/// Relative planarity tolerance: a vertex farther than this times the face
/// size from the best-fit plane makes the face non-planar.
pub const PLANARITY_TOLERANCE: f64 = 1e-6;

/// A polygonal scene.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Polygons, indexed by [`PolygonId`].
    pub polygons: Vec<Polygon>,
    /// Warnings raised while building (splits, defaults).
    pub diagnostics: Vec<Diagnostic>,
    /// Coincident pairs `(below, above)` that [`Scene::stack_coincident`]
    /// has put one on the other, in the order found.
    pub stacked: Vec<(PolygonId, PolygonId)>,
    /// Set by [`Scene::mark_edited`]: the scene may hold new coincident
    /// pairs to stack before it is solved.
    stack_pending: bool,
    /// The outcome of the last search [`Scene::stack_coincident`] made, and
    /// the fingerprint ([`Scene::geometry_print`]) of the geometry it
    /// searched: loading, stacking, a stage's warning and `stats` would
    /// otherwise each search a 20,000-triangle fan again (5 s a time).
    coincident_memo: Option<(u64, CoincidentFound)>,
}

/// What a coincident search gives ([`Scene::coincident_overlaps`]).
pub type CoincidentFound = Result<Vec<(PolygonId, PolygonId)>, SceneError>;

/// How far (times the scene size) [`Scene::stack_coincident`] lifts a
/// polygon off the one it covers: a thousand times the tracer's ray
/// epsilon, so every shadow ray from beneath meets it, and far below what
/// a picture or a measurement can show (10 µm in a 10 m room).
pub const STACK_LIFT: f64 = 1e-6;

/// Pairs of coincident polygons whose bounds overlap that one
/// [`Scene::coincident_overlaps`] search may clip: this many per polygon of
/// the scene, plus [`COINCIDENT_PAIRS_BASE`]. A triangulated floor clips a
/// few per triangle and a rug or poster one; 50,000 copies of one face are
/// 1.25e9 pairs, which filled 20 GB before this bound.
pub const COINCIDENT_PAIRS_PER_POLYGON: usize = 16;
/// See [`COINCIDENT_PAIRS_PER_POLYGON`].
pub const COINCIDENT_PAIRS_BASE: usize = 100_000;
/// Pair tests (bounds compared) one search may make: this many per polygon,
/// plus [`COINCIDENT_TESTS_BASE`]. A grid keeps a tiled floor near a few
/// tests per tile, so only polygons piled on one another use this up.
pub const COINCIDENT_TESTS_PER_POLYGON: usize = 64;
/// See [`COINCIDENT_TESTS_PER_POLYGON`].
pub const COINCIDENT_TESTS_BASE: usize = 200_000_000;
/// Vertex pairs (one polygon's edge against another's vertex, in the
/// separating-axis test and in clipping) one search may visit: this many
/// per polygon, plus [`COINCIDENT_VERTEX_PAIRS_BASE`]. A pair of quads
/// costs 32, so only piles of polygons of many vertices use this up
/// (180 copies of a 1,000-vertex disc would take 3.2·10¹⁰, about 16 s).
pub const COINCIDENT_VERTEX_PAIRS_PER_POLYGON: usize = 1024;
/// See [`COINCIDENT_VERTEX_PAIRS_PER_POLYGON`]: about 2 s.
pub const COINCIDENT_VERTEX_PAIRS_BASE: usize = 4_000_000_000;
/// Vertex pairs ([`COINCIDENT_VERTEX_PAIRS_BASE`]) between two checks of
/// the control in a coincident search, a few milliseconds.
const CANCEL_CHECK_VERTEX_PAIRS: usize = 1 << 22;

/// Most rounds of [`Scene::stack_coincident`] (a stack of this many
/// coincident polygons; deeper ones keep z-fighting).
const MAX_STACK_ROUNDS: usize = 16;

impl Scene {
    /// An empty scene.
    pub fn new() -> Scene {
        Scene::default()
    }

    /// Number of polygons.
    pub fn polygon_count(&self) -> usize {
        self.polygons.len()
    }

    /// Ids of the polygons that emit.
    pub fn emitters(&self) -> Vec<PolygonId> {
        (0..self.polygons.len())
            .filter(|&i| self.polygons[i].material.is_emitter())
            .collect()
    }

    /// Bounding box of all polygons.
    pub fn bounds(&self) -> Aabb {
        self.polygons
            .iter()
            .fold(Aabb::EMPTY, |b, p| b.union(&p.bounds()))
    }

    /// The scene's size: its bounding-box diagonal (1 for an empty scene), the
    /// scale for relative geometric tolerances.
    pub fn size(&self) -> f64 {
        let d = self.bounds().diagonal();
        if d > 0.0 { d } else { 1.0 }
    }

    /// The largest exitance channel of any emitter (1 when nothing emits): the
    /// scale for relative radiometric tolerances.
    pub fn brightest_exitance(&self) -> f64 {
        let m = self
            .polygons
            .iter()
            .map(|p| p.material.emission.max_channel())
            .fold(0.0, f64::max);
        if m > 0.0 { m } else { 1.0 }
    }

    /// The emitted power Σ E·A of the largest channel per polygon (0 when
    /// nothing emits): what the shares of power a link carries are
    /// measured against.
    pub fn emitted_power(&self) -> f64 {
        self.polygons
            .iter()
            .map(|p| p.material.emission.max_channel() * p.area)
            .sum()
    }

    /// Pairs (i < j) of polygons in one plane, facing the same way, whose
    /// interiors overlap by more than 1e-6 of the smaller one's area
    /// (z-fighting). Each receives the light that falls on the overlap, so
    /// the solution counts it twice there (a soak scene with such a quad on
    /// its floor was 27 % off in energy) until [`Scene::stack_coincident`]
    /// puts one on the other, as the script layer does before it solves;
    /// the OBJ importer notes them.
    ///
    /// Planes are bucketed by quantised normal (1e-6) and offset (1e-9 of
    /// the scene size); a pair straddling a bucket boundary is missed, which
    /// costs only the warning. Within a plane a grid of about one cell per
    /// polygon finds the pairs whose bounds overlap, so a tiled floor costs
    /// a few tests per tile; polygons piled on one another cost a test per
    /// pair, and past the budgets of [`COINCIDENT_PAIRS_PER_POLYGON`],
    /// [`COINCIDENT_TESTS_PER_POLYGON`] and
    /// [`COINCIDENT_VERTEX_PAIRS_PER_POLYGON`] the search fails with
    /// [`SceneError::TooManyCoincident`].
    ///
    /// The outcome of the last search [`Scene::stack_coincident`] made is
    /// kept; a call on the same geometry returns it without searching.
    pub fn coincident_overlaps(&self) -> CoincidentFound {
        match self.coincident_overlaps_with(&Control::none()) {
            Ok(found) => found,
            Err(Cancelled) => unreachable!("a control that is never cancelled"),
        }
    }

    /// [`Scene::coincident_overlaps`], checking `control` every
    /// [`CANCEL_CHECK_TESTS`] pair tests and every few million vertex
    /// pairs of separating-axis tests and clips: a search that runs to a
    /// budget takes 2–5 s (2·10⁸ pair tests of a fan's triangles, or
    /// 4·10⁹ vertex pairs of piled 1,000-vertex discs).
    pub fn coincident_overlaps_with(
        &self,
        control: &Control,
    ) -> Result<CoincidentFound, Cancelled> {
        if let Some((print, found)) = &self.coincident_memo
            && *print == self.geometry_print()
        {
            return Ok(found.clone());
        }
        self.search_coincident(control)
    }

    /// A 64-bit hash of every polygon's vertices, frame, outline and area:
    /// what the coincident search reads. Polygons are public fields, so a
    /// kept search result is checked against it rather than against an
    /// edit flag that a direct change would not set.
    fn geometry_print(&self) -> u64 {
        use std::hash::Hasher;
        let mut h = std::hash::DefaultHasher::new();
        h.write_usize(self.polygons.len());
        for p in &self.polygons {
            h.write_usize(p.vertices.len());
            let f = &p.frame;
            for v in p.vertices.iter().chain([&f.origin, &f.u, &f.v, &f.n]) {
                for x in v.to_array() {
                    h.write_u64(x.to_bits());
                }
            }
            h.write_usize(p.outline.points.len());
            for q in &p.outline.points {
                h.write_u64(q.x.to_bits());
                h.write_u64(q.y.to_bits());
            }
            h.write_u64(p.area.to_bits());
        }
        h.finish()
    }

    /// [`Scene::coincident_overlaps_with`] without the kept result.
    fn search_coincident(&self, control: &Control) -> Result<CoincidentFound, Cancelled> {
        let size = self.size();
        let key = |i: PolygonId| {
            let p = &self.polygons[i];
            let n = p.normal();
            let q = |x: f64, step: f64| (x / step).round() as i64;
            (
                q(n.x, 1e-6),
                q(n.y, 1e-6),
                q(n.z, 1e-6),
                q(n.dot(p.vertices[0]), 1e-9 * size),
            )
        };
        let keys: Vec<_> = (0..self.polygons.len()).map(key).collect();
        let boxes: Vec<Aabb> = self.polygons.iter().map(Polygon::bounds).collect();
        let mut order: Vec<PolygonId> = (0..self.polygons.len()).collect();
        order.sort_by(|&a, &b| keys[a].cmp(&keys[b]).then(a.cmp(&b)));
        let mut search = PairSearch {
            scene: self,
            boxes: &boxes,
            eps: 1e-9 * size,
            axes: (0, 1),
            tests: 0,
            clipped: 0,
            max_tests: COINCIDENT_TESTS_BASE
                .saturating_add(COINCIDENT_TESTS_PER_POLYGON.saturating_mul(self.polygons.len())),
            max_clipped: COINCIDENT_PAIRS_BASE
                .saturating_add(COINCIDENT_PAIRS_PER_POLYGON.saturating_mul(self.polygons.len())),
            vertex_pairs: 0,
            next_check: CANCEL_CHECK_VERTEX_PAIRS,
            max_vertex_pairs: COINCIDENT_VERTEX_PAIRS_BASE.saturating_add(
                COINCIDENT_VERTEX_PAIRS_PER_POLYGON.saturating_mul(self.polygons.len()),
            ),
            pairs: Vec::new(),
            flat: vec![ConvexPolygon2::new(Vec::new()); self.polygons.len()],
            control,
        };
        match search.run(&order, &keys) {
            Ok(()) => {
                let mut out = search.pairs;
                out.sort_unstable();
                Ok(Ok(out))
            }
            Err(SearchStop::Over(e)) => Ok(Err(e)),
            Err(SearchStop::Cancelled) => Err(Cancelled),
        }
    }

    /// Puts the later polygon of every coincident overlapping pair
    /// ([`Scene::coincident_overlaps`]) on top of the earlier one, as a
    /// rug lies on a floor or a poster on a wall: it is moved
    /// [`STACK_LIFT`] of the scene size along its normal (again for each
    /// polygon below it in a stack), so the earlier polygon is dark where
    /// it is covered and the light on the overlap is counted once. Returns
    /// how many pairs were stacked; they are added to [`Scene::stacked`].
    /// A search over its budget ([`SceneError::TooManyCoincident`]) stops
    /// the stacking with a note in [`Scene::diagnostics`] (once per
    /// geometry: stacking again what was not changed since uses the kept
    /// outcome and adds no second note): the scene stays usable, its
    /// remaining pairs z-fighting.
    ///
    /// Order is the user's way to say which is on top. A covered emitter
    /// keeps emitting; its light beneath the cover reaches only the
    /// cover's back. A lifted face of a closed object leaves its
    /// neighbours by the lift, and its edges then cast discontinuities of
    /// their own next to the neighbours' (the exhibit room's pyramid base,
    /// which lies in the plane of a box's bottom: 235 → 246 segments and
    /// 2,315 → 2,926 leaves at high); a lone cover (a rug, a poster) has
    /// no neighbours to leave.
    pub fn stack_coincident(&mut self) -> usize {
        match self.stack_coincident_with(&Control::none()) {
            Ok(count) => count,
            Err(Cancelled) => unreachable!("a control that is never cancelled"),
        }
    }

    /// [`Scene::stack_coincident`], checking `control` as
    /// [`Scene::coincident_overlaps_with`] does. Cancelled, it leaves the
    /// rounds already stacked in place and the scene still pending
    /// ([`Scene::stack_pending`]); the next call stacks what is left (with
    /// a lift taken from the lifted scene's size, which differs by about
    /// 1e-6, and a fresh count of rounds).
    pub fn stack_coincident_with(&mut self, control: &Control) -> Result<usize, Cancelled> {
        self.stack_pending = false;
        let lift = STACK_LIFT * self.size();
        let mut count = 0;
        // A pair lifted together (both over a third) meets again one lift
        // up; it is stacked again but recorded once.
        let mut seen: std::collections::HashSet<(PolygonId, PolygonId)> =
            self.stacked.iter().copied().collect();
        for _ in 0..MAX_STACK_ROUNDS {
            let print = self.geometry_print();
            // A search already made of this geometry gave its note then.
            let (known, found) = match &self.coincident_memo {
                Some((p, found)) if *p == print => (true, found.clone()),
                _ => match self.search_coincident(control) {
                    Ok(found) => (false, found),
                    Err(Cancelled) => {
                        self.stack_pending = true;
                        return Err(Cancelled);
                    }
                },
            };
            let pairs = match found {
                Ok(pairs) if pairs.is_empty() => {
                    self.coincident_memo = Some((print, Ok(pairs)));
                    break;
                }
                Ok(pairs) => pairs,
                Err(e) => {
                    if !known {
                        self.diagnostics.push(Diagnostic {
                            location: "coincident polygons".into(),
                            message: format!("not stacked: {e}"),
                        });
                    }
                    self.coincident_memo = Some((print, Err(e)));
                    break;
                }
            };
            let mut above: Vec<PolygonId> = pairs.iter().map(|&(_, b)| b).collect();
            above.sort_unstable();
            above.dedup();
            for &b in &above {
                let p = &mut self.polygons[b];
                let d = p.frame.n * lift;
                for v in &mut p.vertices {
                    *v += d;
                }
                p.frame.origin += d;
                p.centroid += d;
            }
            for pair in pairs {
                if seen.insert(pair) {
                    self.stacked.push(pair);
                    count += 1;
                }
            }
        }
        Ok(count)
    }

    /// Whether [`Scene::stack_coincident`] may have pairs to stack.
    pub fn stack_pending(&self) -> bool {
        self.stack_pending
    }

    /// Marks the scene as edited: the next solve through the script layer
    /// stacks its coincident pairs first.
    pub fn mark_edited(&mut self) {
        self.stack_pending = true;
    }

    /// The area (m²) of the overlap of `a` and `b`, a pair from
    /// [`Scene::coincident_overlaps`] or [`Scene::stacked`]: the part of
    /// `a` that `b` covers. Only meaningful for such a pair (it projects `b`
    /// onto `a`'s plane); 0 for an id out of range.
    pub fn coincident_overlap_area(&self, a: PolygonId, b: PolygonId) -> f64 {
        match (self.polygons.get(a), self.polygons.get(b)) {
            (Some(pa), Some(pb)) => overlap_area(pa, ring_in(pa, pb), 1e-9 * self.size()),
            _ => 0.0,
        }
    }

    /// Appends copies of every polygon of `other` (with its notes and its
    /// stacked pairs, renumbered) and returns their new ids; refused beyond
    /// [`MAX_POLYGONS`], before anything is copied (a script appending a
    /// scene to itself doubles it each time).
    pub fn append(&mut self, other: &Scene) -> Result<std::ops::Range<PolygonId>, SceneError> {
        let first = self.polygons.len();
        if first + other.polygons.len() > MAX_POLYGONS {
            return Err(SceneError::TooManyPolygons(MAX_POLYGONS));
        }
        self.polygons.extend(other.polygons.iter().cloned());
        self.diagnostics.extend(other.diagnostics.iter().cloned());
        // The copies keep their stacking (a stacked snapshot stays stacked).
        self.stacked
            .extend(other.stacked.iter().map(|&(a, b)| (a + first, b + first)));
        Ok(first..self.polygons.len())
    }

    /// Adds a planar face with vertices counter-clockwise about its front.
    ///
    /// Convex planar faces are stored as given (duplicate consecutive
    /// vertices and straight-angle vertices removed). Non-convex faces are
    /// split into convex pieces and non-planar faces into triangles, each with
    /// a warning in [`Scene::diagnostics`]. Returns the ids of the pieces
    /// (consecutive; the first piece keeps the first id).
    pub fn add_polygon(
        &mut self,
        points: &[DVec3],
        material: Material,
    ) -> Result<Vec<PolygonId>, SceneError> {
        let pieces = convex_pieces(points)?;
        material.validate()?;
        if self.polygons.len() + pieces.pieces.len() > MAX_POLYGONS {
            return Err(SceneError::TooManyPolygons(MAX_POLYGONS));
        }
        let first = self.polygons.len();
        if let Some(note) = pieces.note {
            self.diagnostics.push(Diagnostic {
                location: format!("polygon {first}"),
                message: note,
            });
        }
        for verts in pieces.pieces {
            self.polygons.push(Polygon::from_convex(verts, material));
        }
        Ok((first..self.polygons.len()).collect())
    }

    /// Appends already-validated convex pieces (see [`convex_pieces`]),
    /// returning their ids. Used by importers that number pieces themselves.
    pub fn push_pieces(
        &mut self,
        pieces: &ConvexPieces,
        range: std::ops::Range<usize>,
        material: Material,
    ) -> Vec<PolygonId> {
        let first = self.polygons.len();
        for verts in pieces.pieces.get(range).unwrap_or_default() {
            self.polygons
                .push(Polygon::from_convex(verts.clone(), material));
        }
        (first..self.polygons.len()).collect()
    }
}

/// The pair tests of one [`Scene::coincident_overlaps`] search, within
/// its budgets.
struct PairSearch<'a> {
    scene: &'a Scene,
    boxes: &'a [Aabb],
    eps: f64,
    /// The plane's two grid axes.
    axes: (usize, usize),
    tests: usize,
    clipped: usize,
    max_tests: usize,
    max_clipped: usize,
    /// Work done by the separating-axis tests and clips, in vertex pairs:
    /// a test's cost grows with both polygons' vertex counts.
    vertex_pairs: usize,
    /// `vertex_pairs` at which the control is next checked.
    next_check: usize,
    max_vertex_pairs: usize,
    pairs: Vec<(PolygonId, PolygonId)>,
    /// Per polygon of the plane being searched, its outline in the frame of
    /// the plane's first polygon: the separating-axis test's input, made
    /// once per polygon rather than once per pair.
    flat: Vec<ConvexPolygon2>,
    control: &'a Control,
}

/// Pair tests between two checks of the control in a coincident search.
pub const CANCEL_CHECK_TESTS: usize = 1 << 16;

/// Why a [`PairSearch`] stopped early.
enum SearchStop {
    /// Over a budget: the search's answer.
    Over(SceneError),
    /// The user cancelled it.
    Cancelled,
}

impl PairSearch<'_> {
    /// Tests the pairs of every plane of `order` (polygon ids sorted by
    /// their plane `keys`).
    fn run<K: PartialEq>(&mut self, order: &[PolygonId], keys: &[K]) -> Result<(), SearchStop> {
        for group in order.chunk_by(|&a, &b| keys[a] == keys[b]) {
            if group.len() < 2 {
                continue;
            }
            let n = self.scene.polygons[group[0]].normal().abs();
            // The grid's two axes: the plane's projection with the least
            // foreshortening.
            let axes = if n.x >= n.y && n.x >= n.z {
                (1, 2)
            } else if n.y >= n.z {
                (0, 2)
            } else {
                (0, 1)
            };
            self.axes = axes;
            let frame = &self.scene.polygons[group[0]].frame;
            for &i in group {
                self.flat[i] = ConvexPolygon2::new(
                    self.scene.polygons[i]
                        .vertices
                        .iter()
                        .map(|&v| frame.to_local(v))
                        .collect(),
                );
            }
            let grid = PlaneGrid::new(group, self.boxes, axes);
            for cell in 0..grid.cells() {
                let members = grid.members(cell);
                for (k, &i) in members.iter().enumerate() {
                    for &j in &members[k + 1..] {
                        self.test(i as PolygonId, j as PolygonId, Some((&grid, cell)))?;
                    }
                }
            }
            // Polygons too large for the grid meet every other directly
            // (`large` ascends, as `group` does: a pair of two is met once).
            for &i in &grid.large {
                for &j in group {
                    if j != i && (j > i || grid.large.binary_search(&j).is_err()) {
                        self.test(i, j, None)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Counts `work` vertex pairs: `Err(Some(Cancelled))` when the user
    /// cancelled (checked every [`CANCEL_CHECK_VERTEX_PAIRS`]), `Err(None)`
    /// past the budget.
    fn spend(&mut self, work: usize) -> Result<(), Option<SearchStop>> {
        self.vertex_pairs = self.vertex_pairs.saturating_add(work);
        if self.vertex_pairs >= self.next_check {
            self.next_check = self.vertex_pairs.saturating_add(CANCEL_CHECK_VERTEX_PAIRS);
            if self.control.is_cancelled() {
                return Err(Some(SearchStop::Cancelled));
            }
        }
        if self.vertex_pairs > self.max_vertex_pairs {
            return Err(None);
        }
        Ok(())
    }

    /// Tests polygons `i` and `j` of one plane. A pair found in a grid cell
    /// is tested only in the cell holding the lower corner of the two
    /// boxes' intersection: both boxes cover that cell whenever their
    /// interiors overlap, so each pair is clipped once.
    fn test(
        &mut self,
        i: PolygonId,
        j: PolygonId,
        cell: Option<(&PlaneGrid, usize)>,
    ) -> Result<(), SearchStop> {
        let too_many = |what, limit| {
            SearchStop::Over(SceneError::TooManyCoincident {
                what,
                limit,
                a: i.min(j),
                b: i.max(j),
            })
        };
        self.tests += 1;
        if self.tests.is_multiple_of(CANCEL_CHECK_TESTS) && self.control.is_cancelled() {
            return Err(SearchStop::Cancelled);
        }
        if self.tests > self.max_tests {
            return Err(too_many("pair tests", self.max_tests));
        }
        let (bi, bj) = (&self.boxes[i], &self.boxes[j]);
        // Bounds that only touch in the plane (tiles sharing an edge) have
        // no overlap to clip.
        let apart = |k: usize| bi.max[k].min(bj.max[k]) - bi.min[k].max(bj.min[k]) <= self.eps;
        if !bi.overlaps(bj, self.eps) || apart(self.axes.0) || apart(self.axes.1) {
            return Ok(());
        }
        if let Some((grid, cell)) = cell
            && grid.cell_of(bi.min.max(bj.min)) != cell
        {
            return Ok(());
        }
        // Boxes overlap for most pairs of a fan's triangles, which all
        // hold its centre; their interiors do not.
        let work = 2 * self.flat[i].points.len() * self.flat[j].points.len();
        self.spend(work)
            .map_err(|e| e.unwrap_or_else(|| too_many("vertex pairs", self.max_vertex_pairs)))?;
        if !self.flat[i].interiors_overlap(&self.flat[j], self.eps) {
            return Ok(());
        }
        self.clipped += 1;
        if self.clipped > self.max_clipped {
            return Err(too_many("overlapping pairs", self.max_clipped));
        }
        self.spend(work)
            .map_err(|e| e.unwrap_or_else(|| too_many("vertex pairs", self.max_vertex_pairs)))?;
        let (a, b) = (&self.scene.polygons[i], &self.scene.polygons[j]);
        if overlap_area(a, ring_in(a, b), self.eps) > 1e-6 * a.area.min(b.area) {
            self.pairs.push((i.min(j), i.max(j)));
        }
        Ok(())
    }
}

/// A uniform grid over one plane's polygons (their bounds projected on two
/// world axes), about one cell per polygon and cells no smaller than the
/// median polygon, listing in each cell the polygons whose bounds cover
/// it; the few covering more than [`PlaneGrid::MAX_CELLS_PER_POLYGON`]
/// cells (a floor under its tiles) are kept apart in `large`.
struct PlaneGrid {
    axes: (usize, usize),
    origin: DVec2,
    inv_side: f64,
    dims: (usize, usize),
    /// Cell c's polygons are `items[start[c]..start[c + 1]]`, ascending.
    start: Vec<usize>,
    items: Vec<u32>,
    large: Vec<PolygonId>,
}

impl PlaneGrid {
    const MAX_CELLS_PER_POLYGON: usize = 16;

    fn new(group: &[PolygonId], boxes: &[Aabb], axes: (usize, usize)) -> PlaneGrid {
        let (u, v) = axes;
        let lo = |b: &Aabb| DVec2::new(b.min[u], b.min[v]);
        let hi = |b: &Aabb| DVec2::new(b.max[u], b.max[v]);
        let (mut min, mut max) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        let mut sides: Vec<f64> = Vec::with_capacity(group.len());
        for &i in group {
            min = min.min(lo(&boxes[i]));
            max = max.max(hi(&boxes[i]));
            sides.push((hi(&boxes[i]) - lo(&boxes[i])).max_element());
        }
        sides.sort_by(f64::total_cmp);
        let extent = (max - min).max(DVec2::ZERO);
        let n = group.len() as f64;
        let side = sides[sides.len() / 2]
            .max((extent.x * extent.y / (4.0 * n)).sqrt())
            .max(extent.max_element() / (4.0 * n))
            .max(f64::MIN_POSITIVE);
        let inv_side = 1.0 / side;
        let count = |e: f64| {
            ((e * inv_side) as usize)
                .saturating_add(1)
                .min(4 * group.len() + 1)
        };
        let dims = (count(extent.x), count(extent.y));
        let mut grid = PlaneGrid {
            axes,
            origin: min,
            inv_side,
            dims,
            start: vec![0; dims.0 * dims.1 + 1],
            items: Vec::new(),
            large: Vec::new(),
        };
        // (polygon, lowest cell, highest cell) of the polygons in the grid.
        type Placed = (PolygonId, (usize, usize), (usize, usize));
        let mut placed: Vec<Placed> = Vec::new();
        for &i in group {
            let (a, b) = (grid.coords(boxes[i].min), grid.coords(boxes[i].max));
            if (b.0 - a.0 + 1) * (b.1 - a.1 + 1) > Self::MAX_CELLS_PER_POLYGON {
                grid.large.push(i);
                continue;
            }
            for y in a.1..=b.1 {
                for x in a.0..=b.0 {
                    grid.start[y * dims.0 + x + 1] += 1;
                }
            }
            placed.push((i, a, b));
        }
        for c in 1..grid.start.len() {
            grid.start[c] += grid.start[c - 1];
        }
        let mut fill = grid.start.clone();
        grid.items = vec![0; grid.start[grid.start.len() - 1]];
        for (i, a, b) in placed {
            for y in a.1..=b.1 {
                for x in a.0..=b.0 {
                    let c = y * dims.0 + x;
                    grid.items[fill[c]] = i as u32;
                    fill[c] += 1;
                }
            }
        }
        grid
    }

    fn cells(&self) -> usize {
        self.dims.0 * self.dims.1
    }

    fn members(&self, cell: usize) -> &[u32] {
        &self.items[self.start[cell]..self.start[cell + 1]]
    }

    /// The cell coordinates of world point `p`, clamped to the grid.
    fn coords(&self, p: DVec3) -> (usize, usize) {
        let at =
            |x: f64, o: f64, n: usize| (((x - o) * self.inv_side).max(0.0) as usize).min(n - 1);
        (
            at(p[self.axes.0], self.origin.x, self.dims.0),
            at(p[self.axes.1], self.origin.y, self.dims.1),
        )
    }

    fn cell_of(&self, p: DVec3) -> usize {
        let (x, y) = self.coords(p);
        y * self.dims.0 + x
    }
}

/// `b`'s vertices in `a`'s frame (projected onto its plane).
fn ring_in(a: &Polygon, b: &Polygon) -> ConvexPolygon2 {
    ConvexPolygon2::new(b.vertices.iter().map(|&v| a.frame.to_local(v)).collect())
}

/// The area of `ring` (convex, in `a`'s frame, facing the same way) inside
/// `a`.
fn overlap_area(a: &Polygon, ring: ConvexPolygon2, eps: f64) -> f64 {
    let mut clipped = Some(ring);
    let pts = &a.outline.points;
    for k in 0..pts.len() {
        let (Some(c), Some(line)) = (
            clipped.as_ref(),
            crate::geom::Line2::through(pts[k], pts[(k + 1) % pts.len()]),
        ) else {
            break;
        };
        clipped = c.clip(&line, eps);
    }
    clipped.map_or(0.0, |c| c.area())
}

/// The convex planar pieces of one input face.
#[derive(Clone, Debug)]
pub struct ConvexPieces {
    /// World-space vertex rings, each convex, counter-clockwise about `normal`.
    pub pieces: Vec<Vec<DVec3>>,
    /// The face's best-fit front normal (unit); each piece's own normal may
    /// differ for a non-planar face.
    pub normal: DVec3,
    /// A warning when the face had to be split.
    pub note: Option<String>,
}

/// Validates a face and cuts it into convex planar pieces (see
/// [`Scene::add_polygon`] for the rules).
pub fn convex_pieces(points: &[DVec3]) -> Result<ConvexPieces, SceneError> {
    if points.len() > MAX_FACE_VERTICES {
        return Err(SceneError::TooManyVertices {
            count: points.len(),
            limit: MAX_FACE_VERTICES,
        });
    }
    for (i, p) in points.iter().enumerate() {
        if !p.is_finite() {
            return Err(SceneError::NonFinite {
                index: i,
                value: p.to_array(),
            });
        }
        if p.abs().max_element() > MAX_COORDINATE {
            return Err(SceneError::OutOfRange {
                index: i,
                value: p.to_array(),
            });
        }
    }
    let size = Aabb::of_points(points.iter().copied()).diagonal();
    if points.len() < 3 {
        return Err(SceneError::TooFewVertices(points.len()));
    }
    if size <= 0.0 {
        return Err(SceneError::Degenerate);
    }
    // Remove repeated vertices (closing duplicates too).
    let dup_eps = size * 1e-12;
    let mut ring: Vec<DVec3> = Vec::with_capacity(points.len());
    for &p in points {
        if ring
            .last()
            .is_none_or(|q: &DVec3| (*q - p).length() > dup_eps)
        {
            ring.push(p);
        }
    }
    while ring.len() > 1 && (ring[0] - ring[ring.len() - 1]).length() <= dup_eps {
        ring.pop();
    }
    if ring.len() < 3 {
        return Err(SceneError::TooFewVertices(ring.len()));
    }
    let nn = newell_normal(&ring);
    let area = 0.5 * nn.length();
    // NaN (overflowing coordinates) counts as degenerate too.
    if area.is_nan() || area <= 1e-12 * size * size {
        return Err(SceneError::Degenerate);
    }
    let normal = nn / nn.length();
    let frame = Frame::new(ring[0], normal, ring[1] - ring[0]);
    let planar_tol = PLANARITY_TOLERANCE * size;
    let planar = ring.iter().all(|&p| frame.height(p).abs() <= planar_tol);
    let flat: Vec<DVec2> = ring.iter().map(|&p| frame.to_local(p)).collect();
    // Drop straight-angle vertices so outlines are strictly convex where possible.
    let straight_eps = 1e-12 * size * size;
    let mut keep: Vec<usize> = Vec::with_capacity(ring.len());
    let k = ring.len();
    for i in 0..k {
        let a = flat[(i + k - 1) % k];
        let b = flat[i];
        let c = flat[(i + 1) % k];
        if (b - a).perp_dot(c - b).abs() > straight_eps || (b - a).dot(c - b) < 0.0 {
            keep.push(i);
        }
    }
    if keep.len() < 3 {
        return Err(SceneError::Degenerate);
    }
    let ring: Vec<DVec3> = keep.iter().map(|&i| ring[i]).collect();
    let flat: Vec<DVec2> = keep.iter().map(|&i| flat[i]).collect();
    if flat.len() > MAX_NONCONVEX_FACE_VERTICES && !ConvexPolygon2::new(flat.clone()).is_convex() {
        return Err(SceneError::TooManyNonConvexVertices {
            count: flat.len(),
            limit: MAX_NONCONVEX_FACE_VERTICES,
        });
    }
    if !simple_ring(&flat) {
        return Err(SceneError::SelfIntersecting);
    }
    let mut pieces = convex_decompose(&flat).ok_or(SceneError::SelfIntersecting)?;
    // A ring thin at its scale (one vertex 1e11 away from the others, which
    // the straight-angle pass then nearly empties) can decompose into
    // nothing: degenerate, not a face of no pieces (fuzz crash 0538890a).
    pieces.retain(|idx| idx.len() >= 3);
    if pieces.is_empty() {
        return Err(SceneError::Degenerate);
    }
    if planar {
        if pieces.len() == 1 {
            let mut verts = ring;
            // Project onto the plane so the stored polygon is exactly planar.
            for p in &mut verts {
                *p -= normal * frame.height(*p);
            }
            return Ok(ConvexPieces {
                pieces: vec![verts],
                normal,
                note: None,
            });
        }
        let n = pieces.len();
        let pieces = pieces
            .into_iter()
            .map(|idx| {
                idx.iter()
                    .map(|&i| ring[i] - normal * frame.height(ring[i]))
                    .collect()
            })
            .collect();
        return Ok(ConvexPieces {
            pieces,
            normal,
            note: Some(format!("non-convex face split into {n} convex pieces")),
        });
    }
    // Non-planar: triangulate (every triangle is planar) keeping the
    // orientation of the best-fit plane.
    let mut tris: Vec<Vec<DVec3>> = Vec::new();
    for idx in pieces {
        for j in 1..idx.len() - 1 {
            let t = vec![ring[idx[0]], ring[idx[j]], ring[idx[j + 1]]];
            if 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length() > 1e-12 * size * size {
                tris.push(t);
            }
        }
    }
    if tris.is_empty() {
        return Err(SceneError::Degenerate);
    }
    let n = tris.len();
    Ok(ConvexPieces {
        pieces: tris,
        normal,
        note: Some(format!(
            "non-planar face (beyond {PLANARITY_TOLERANCE:e} of its size) split into {n} triangles"
        )),
    })
}

/// True when no two non-adjacent edges of the ring intersect (O(n²) for
/// small rings; large rings are checked on their bounding boxes first).
fn simple_ring(p: &[DVec2]) -> bool {
    use crate::geom::orient2d;
    let n = p.len();
    if n <= 3 {
        return true;
    }
    if n > 2000 {
        // Convex rings are simple; a cheap exact test covers the common case.
        if ConvexPolygon2::new(p.to_vec()).is_convex() {
            return true;
        }
    }
    let cross = |a: DVec2, b: DVec2, c: DVec2, d: DVec2| {
        let o1 = orient2d(a, b, c);
        let o2 = orient2d(a, b, d);
        let o3 = orient2d(c, d, a);
        let o4 = orient2d(c, d, b);
        o1 * o2 < 0.0 && o3 * o4 < 0.0
    };
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        for j in (i + 2)..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            if cross(a, b, p[j], p[(j + 1) % n]) {
                return false;
            }
        }
    }
    true
}
