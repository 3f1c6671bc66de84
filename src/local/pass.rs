//! The local pass driver (paper §6): per polygon a CDT of its outline, the
//! chosen discontinuity segments and the corners of the global leaves; P2
//! node values from [`Shader::shade`]; optional adaptive refinement.

use super::adapt::{AdaptError, AdaptOptions, refine_adaptive};
use super::element::QuadraticField;
use super::mesh::{EdgeClass, MeshConstraint, MeshError, MeshOptions, PolygonMesh, build_mesh};
use super::shade::{Method, Shader};
use crate::control::{Cancelled, Control};
use crate::disc::{DiscontinuitySet, Order};
use crate::geom::{DVec2, DVec3};
use crate::global::{GlobalError, GlobalOptions, GlobalSolution, global_pass};
use crate::scene::{PolygonId, Scene, Spectrum};
use crate::trace::Tracer;
use rayon::prelude::*;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Which discontinuity segments become mesh constraints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MeshDiscontinuities {
    /// None: the mesh follows only the outline and the global leaves.
    None,
    /// D0 only (the value jumps there).
    D0,
    /// Every order.
    #[default]
    All,
}

/// Options of [`local_pass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalOptions {
    /// Shading method.
    pub method: Method,
    /// Which segments constrain the mesh.
    pub discontinuities: MeshDiscontinuities,
    /// Mesh options (its `max_triangles` is per polygon).
    pub mesh: MeshOptions,
    /// Adaptive refinement: the largest accepted difference between the
    /// interpolant and a fresh Shade call at an element's centroid, relative
    /// to the value there (values below [`ADAPTIVE_FLOOR`] of the brightest
    /// reflected radiosity count as that much); `None` keeps the initial
    /// mesh, as the paper's experiments do.
    pub adaptive_tolerance: Option<f64>,
    /// Most adaptive rounds.
    pub max_rounds: usize,
    /// Most elements in all polygons' meshes together: past it the pass
    /// stops with [`LocalError::TooManyElements`] rather than run out of
    /// memory (a 4-million-polygon scene at 4,096 triangles each would
    /// want terabytes).
    pub max_elements: usize,
}

impl Default for LocalOptions {
    fn default() -> LocalOptions {
        LocalOptions {
            method: Method::D,
            discontinuities: MeshDiscontinuities::All,
            mesh: MeshOptions::default(),
            adaptive_tolerance: Some(ADAPTIVE_TOLERANCE),
            max_rounds: 2,
            max_elements: DEFAULT_MAX_ELEMENTS,
        }
    }
}

/// Default [`LocalOptions::max_elements`]: 8 million, about 1.3 GB of
/// meshes and quadratic fields. The gallery at low accuracy has 330,221
/// elements, which took 53 MB of peak memory beyond its global pass
/// (160 bytes each).
pub const DEFAULT_MAX_ELEMENTS: usize = 8_000_000;

/// Default [`LocalOptions::adaptive_tolerance`], with two rounds by
/// default ([`LocalOptions::max_rounds`]).
///
/// On the gallery at medium, method D (2 cores, loaded): no refinement
/// 257k elements, 41 s; 5 % in two rounds 318k, 71 s; 2 % in four rounds
/// 1.02M, 319 s (ray noise in the partial links' part shares keeps
/// triggering it); 10 % in two rounds 287k, 41 s but less margin on
/// coarse surfaces.
///
/// The initial mesh holds only the outline, the discontinuities and the
/// global leaves' corners, and the global pass leaves a surface lit only
/// indirectly as one or two leaves (its link errors are measured against
/// the brightest *source*): the ceiling of a room lit from below was two
/// triangles, 14 % below what its leaves send at a probe point.
pub const ADAPTIVE_TOLERANCE: f64 = 0.05;

/// Fraction of the brightest reflected radiosity below which adaptive
/// refinement measures differences absolutely (see
/// [`LocalOptions::adaptive_tolerance`]).
pub const ADAPTIVE_FLOOR: f64 = 0.01;

/// Errors of the local pass.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LocalError {
    /// The user cancelled.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
    /// A polygon could not be meshed.
    #[error("polygon {polygon}: {source}")]
    Mesh {
        /// The polygon.
        polygon: PolygonId,
        /// Why.
        source: MeshError,
    },
    /// The global solution or discontinuities were made for another scene.
    #[error("{what} covers {got} polygons but the scene has {expected}")]
    Mismatch {
        /// "global solution" or "discontinuity set".
        what: &'static str,
        /// Polygons in the scene.
        expected: usize,
        /// Polygons covered.
        got: usize,
    },
    /// The meshes need more elements than [`LocalOptions::max_elements`].
    #[error(
        "the local pass needs more than {limit} elements; raise max_elements, or lower \
         max_triangles, the global pass's accuracy or the discontinuity orders"
    )]
    TooManyElements {
        /// The budget.
        limit: usize,
    },
    /// An option is out of range.
    #[error("option `{name}`: {message}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// What was expected and given.
        message: String,
    },
}

/// Counters and timings (paper Tables 1–3). Seconds are summed over
/// polygons (CPU time of the parallel workers, not wall time), except
/// `seconds_total`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocalStats {
    /// Triangles (quadratic elements) over all polygons.
    pub elements: usize,
    /// P2 nodes over all polygons.
    pub nodes: usize,
    /// Shade calls (nodes and adaptive checks).
    pub shading_calls: usize,
    /// Point form factors recomputed.
    pub form_factors: usize,
    /// Visibility terms recomputed exactly.
    pub visibility_terms: usize,
    /// Constraint pieces the mesher could not insert.
    pub lost_pieces: usize,
    /// Meshing time.
    pub seconds_triangulation: f64,
    /// Shading time (including adaptive re-meshing).
    pub seconds_shading: f64,
    /// Wall time of the pass.
    pub seconds_total: f64,
}

/// One polygon's result.
#[derive(Clone, Debug)]
pub struct PolygonSolution {
    /// The mesh (polygon frame).
    pub mesh: PolygonMesh,
    /// The quadratic interpolant on it.
    pub field: QuadraticField,
}

/// One quadratic element for export.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalTriangle {
    /// Corners in the polygon's frame.
    pub local: [DVec2; 3],
    /// Corners in world space.
    pub world: [DVec3; 3],
    /// Corner values, then edge midpoints (edges 0→1, 1→2, 2→0).
    pub values: [Spectrum; 6],
    /// Edge classes (edge i from corner i to i+1).
    pub edges: [EdgeClass; 3],
}

/// The local pass's result.
#[derive(Clone, Debug)]
pub struct LocalSolution {
    /// The method used.
    pub method: Method,
    /// Per polygon (index = [`PolygonId`]).
    pub polygons: Vec<PolygonSolution>,
    /// Frames per polygon (to map world points).
    pub frames: Vec<crate::geom::Frame>,
    /// Statistics.
    pub stats: LocalStats,
}

/// Runs the local pass over every polygon (parallel over polygons; the
/// result does not depend on the thread count).
pub fn local_pass(
    scene: &Scene,
    tracer: &Tracer,
    global: &GlobalSolution,
    discontinuities: Option<&DiscontinuitySet>,
    options: &LocalOptions,
    control: &Control,
) -> Result<LocalSolution, LocalError> {
    let start = Instant::now();
    let n = scene.polygons.len();
    if global.hierarchy.trees.len() != n {
        return Err(LocalError::Mismatch {
            what: "global solution",
            expected: n,
            got: global.hierarchy.trees.len(),
        });
    }
    if let Some(t) = options.adaptive_tolerance
        && !(t > 0.0 && t.is_finite())
    {
        return Err(LocalError::InvalidOption {
            name: "adaptive_tolerance",
            message: format!("expected a finite value > 0, got {t}"),
        });
    }
    let shader = Shader::new(scene, tracer, global, options.method);
    let adapt = options.adaptive_tolerance.map(|tolerance| AdaptOptions {
        tolerance,
        floor: ADAPTIVE_FLOOR * reflected_scale(global),
        max_rounds: options.max_rounds.max(1),
        mesh: options.mesh,
    });
    let done = std::sync::atomic::AtomicUsize::new(0);
    // Counts only grow, so once the running sum is past the budget the
    // final one is too, whatever order the threads finish in: whether the
    // pass stops does not depend on the thread count (which error wins
    // when several polygons fail may).
    let elements = std::sync::atomic::AtomicUsize::new(0);
    control.progress("local pass", 0, Some(n as u64));
    // Asked before a mesh is shaded, the expensive part: a budget exceeded
    // by the meshes alone stops the pass before shading them (a 19-polygon
    // scene with max_elements 50 took 1.8 s to fail, after shading every
    // first mesh). Each polygon counts the largest mesh it built, which
    // only grows, so a refusal here means the final sum would exceed too.
    let admit = |k: usize| elements.load(Ordering::Relaxed) + k <= options.max_elements;
    let results: Vec<(PolygonSolution, f64, f64, usize)> = (0..n)
        .into_par_iter()
        .map(|id| {
            control.check()?;
            let r = mesh_polygon(
                scene,
                global,
                discontinuities,
                options,
                adapt.as_ref(),
                &shader,
                id,
                control,
                &admit,
            )?;
            let k = r.3;
            if elements.fetch_add(k, Ordering::Relaxed) + k > options.max_elements {
                return Err(LocalError::TooManyElements {
                    limit: options.max_elements,
                });
            }
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            control.progress("local pass", d as u64, Some(n as u64));
            Ok(r)
        })
        .collect::<Result<_, LocalError>>()?;
    let mut stats = LocalStats::default();
    let mut polygons = Vec::with_capacity(n);
    for (p, tm, ts, _) in results {
        stats.elements += p.mesh.len();
        stats.nodes += p.field.values.len();
        stats.lost_pieces += p.mesh.stats.lost_pieces;
        stats.seconds_triangulation += tm;
        stats.seconds_shading += ts;
        polygons.push(p);
    }
    stats.shading_calls = shader.counters.calls.load(Ordering::Relaxed);
    stats.form_factors = shader.counters.form_factors.load(Ordering::Relaxed);
    stats.visibility_terms = shader.counters.visibility.load(Ordering::Relaxed);
    stats.seconds_total = start.elapsed().as_secs_f64();
    Ok(LocalSolution {
        method: options.method,
        polygons,
        frames: scene.polygons.iter().map(|p| p.frame).collect(),
        stats,
    })
}

/// The largest reflected radiosity (B − E, largest channel) of any global
/// leaf, or a millionth of the brightest emission when nothing reflects.
fn reflected_scale(global: &GlobalSolution) -> f64 {
    let reflected = global.hierarchy.brightest_reflected(&global.emission);
    let emitted = global
        .emission
        .iter()
        .map(|e| e.max_channel())
        .fold(0.0, f64::max);
    if reflected > 0.0 {
        reflected
    } else {
        1e-6 * emitted
    }
}

/// The mesh constraints of polygon `id` under `mode`.
pub fn constraints_for(
    discontinuities: Option<&DiscontinuitySet>,
    mode: MeshDiscontinuities,
    id: PolygonId,
) -> Vec<MeshConstraint> {
    let Some(d) = discontinuities else {
        return Vec::new();
    };
    d.segments(id)
        .iter()
        .filter(|s| match mode {
            MeshDiscontinuities::None => false,
            MeshDiscontinuities::D0 => s.order == Order::D0,
            MeshDiscontinuities::All => true,
        })
        .map(MeshConstraint::from_segment)
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn mesh_polygon(
    scene: &Scene,
    global: &GlobalSolution,
    discontinuities: Option<&DiscontinuitySet>,
    options: &LocalOptions,
    adapt: Option<&AdaptOptions>,
    shader: &Shader<'_>,
    id: PolygonId,
    control: &Control,
    admit: &(dyn Fn(usize) -> bool + Sync),
) -> Result<(PolygonSolution, f64, f64, usize), LocalError> {
    let outline = &scene.polygons[id].outline;
    let constraints = constraints_for(discontinuities, options.discontinuities, id);
    let tree = &global.hierarchy.trees[id];
    let mut points: Vec<DVec2> = tree
        .leaves()
        .flat_map(|i| tree.nodes[i as usize].region.points.iter().copied())
        .collect();
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup();
    let shade = |p: DVec2, h: super::element::SideHint| {
        shader.shade(id, if h.on_d0 { h.interior } else { p })
    };
    let mesh_err = |source| LocalError::Mesh {
        polygon: id,
        source,
    };
    match adapt {
        None => {
            let t0 = Instant::now();
            let mesh =
                build_mesh(outline, &constraints, &points, &options.mesh).map_err(mesh_err)?;
            let tm = t0.elapsed().as_secs_f64();
            let elements = mesh.len();
            if !admit(elements) {
                return Err(LocalError::TooManyElements {
                    limit: options.max_elements,
                });
            }
            let t1 = Instant::now();
            let field = QuadraticField::build(&mesh, shade);
            Ok((
                PolygonSolution { mesh, field },
                tm,
                t1.elapsed().as_secs_f64(),
                elements,
            ))
        }
        Some(adapt) => {
            let t0 = Instant::now();
            let a = refine_adaptive(outline, &constraints, &points, adapt, control, admit, shade)
                .map_err(|e| match e {
                AdaptError::Mesh(m) => mesh_err(m),
                AdaptError::Cancelled(c) => LocalError::Cancelled(c),
                AdaptError::Budget { .. } => LocalError::TooManyElements {
                    limit: options.max_elements,
                },
            })?;
            Ok((
                PolygonSolution {
                    mesh: a.mesh,
                    field: a.field,
                },
                0.0,
                t0.elapsed().as_secs_f64(),
                a.peak_elements,
            ))
        }
    }
}

impl LocalSolution {
    /// The interpolated radiosity at world point `p` of polygon `id`
    /// (projected onto its plane), clamped at zero; `None` outside the
    /// polygon or for an unknown id.
    ///
    /// P2 shape functions are negative in places, so next to a steep
    /// gradient (a lit floor meeting a shadow) the interpolant of
    /// non-negative values can dip below zero (−9e-5 on a 1,000-vertex
    /// floor); radiosity cannot, and images and CSVs must not show it.
    pub fn radiosity(&self, id: PolygonId, p: DVec3) -> Option<Spectrum> {
        let s = self.polygons.get(id)?;
        let q = self.frames[id].to_local(p);
        s.field.eval_at(&s.mesh, q).map(|b| b.max(Spectrum::ZERO))
    }

    /// The elements of polygon `id` (empty for an unknown id).
    pub fn triangles(&self, id: PolygonId) -> Vec<LocalTriangle> {
        let Some(s) = self.polygons.get(id) else {
            return Vec::new();
        };
        let f = self.frames[id];
        (0..s.mesh.len())
            .map(|t| {
                let local = s.mesh.triangle_points(t);
                LocalTriangle {
                    local,
                    world: local.map(|p| f.to_world(p)),
                    values: s.field.element(t),
                    edges: s.mesh.edge_class[t],
                }
            })
            .collect()
    }

    /// The Shade error bound (eqs. 2–4 for this solution's method) at world
    /// point `p` of polygon `id`, evaluated directly at the point. Needs the
    /// inputs of the pass, which the solution does not keep.
    pub fn radiosity_bound(
        &self,
        scene: &Scene,
        tracer: &Tracer,
        global: &GlobalSolution,
        id: PolygonId,
        p: DVec3,
    ) -> Spectrum {
        let Some(f) = self.frames.get(id) else {
            return Spectrum::ZERO;
        };
        Shader::new(scene, tracer, global, self.method).bound(id, f.to_local(p))
    }

    /// A display mesh: every element split into `subdivisions²` flat
    /// triangles with the interpolant at their corners (linear RGB).
    /// Returns world positions, colours and triangles; vertices are not
    /// shared between elements (so D0 jumps stay sharp).
    pub fn display_mesh(&self, subdivisions: usize) -> DisplayMeshParts {
        match self.display_mesh_with(subdivisions, &Control::none()) {
            Ok(mesh) => mesh,
            Err(Cancelled) => unreachable!("a control that is never cancelled"),
        }
    }

    /// [`LocalSolution::display_mesh`], checking `control` at every polygon
    /// and every 4,096 elements: 16 Mi display triangles take seconds.
    pub fn display_mesh_with(
        &self,
        subdivisions: usize,
        control: &Control,
    ) -> Result<DisplayMeshParts, Cancelled> {
        let k = subdivisions.max(1);
        let mut pos = Vec::new();
        let mut col = Vec::new();
        let mut tris = Vec::new();
        for (id, s) in self.polygons.iter().enumerate() {
            control.check()?;
            let f = self.frames[id];
            for t in 0..s.mesh.len() {
                if t % 4096 == 4095 {
                    control.check()?;
                }
                let p = s.mesh.triangle_points(t);
                let base = pos.len() as u32;
                // Lattice points (i, j) with i + j ≤ k.
                let index = |i: usize, j: usize| base + (i * (2 * k + 3 - i) / 2 + j) as u32;
                for i in 0..=k {
                    for j in 0..=(k - i) {
                        let b1 = i as f64 / k as f64;
                        let b2 = j as f64 / k as f64;
                        let b = [1.0 - b1 - b2, b1, b2];
                        let q = p[0] * b[0] + p[1] * b[1] + p[2] * b[2];
                        pos.push(f.to_world(q));
                        col.push(s.field.eval(t, b).max(Spectrum::ZERO));
                    }
                }
                for i in 0..k {
                    for j in 0..(k - i) {
                        tris.push([index(i, j), index(i + 1, j), index(i, j + 1)]);
                        if j + 1 < k - i {
                            tris.push([index(i + 1, j), index(i + 1, j + 1), index(i, j + 1)]);
                        }
                    }
                }
            }
        }
        Ok((pos, col, tris))
    }
}

/// World positions, colours (linear RGB) and triangles of a display mesh
/// ([`LocalSolution::display_mesh`]).
pub type DisplayMeshParts = (Vec<DVec3>, Vec<Spectrum>, Vec<[u32; 3]>);

/// Options of [`solve`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolveOptions {
    /// Global pass options.
    pub global: GlobalOptions,
    /// Local pass options.
    pub local: LocalOptions,
}

/// Errors of [`solve`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// The global pass failed.
    #[error("global pass: {0}")]
    Global(#[from] GlobalError),
    /// The local pass failed.
    #[error("local pass: {0}")]
    Local(#[from] LocalError),
}

/// Tracer + global pass + local pass in one call, on the discontinuities
/// the caller located (`crate::disc::locate`), or `None` for plain meshing.
pub fn solve(
    scene: &Scene,
    discontinuities: Option<&DiscontinuitySet>,
    options: &SolveOptions,
    control: &Control,
) -> Result<(GlobalSolution, LocalSolution), SolveError> {
    let tracer = Tracer::build(scene, control).map_err(GlobalError::from)?;
    let global = global_pass(scene, &tracer, discontinuities, &options.global, control)?;
    let local = local_pass(
        scene,
        &tracer,
        &global,
        discontinuities,
        &options.local,
        control,
    )?;
    Ok((global, local))
}
