//! Adaptive refinement of the local-pass mesh: where the quadratic
//! interpolant disagrees with a fresh shading call at a triangle's centroid
//! by more than a tolerance, the centroid becomes a mesh vertex, and the
//! mesh and its node values are recomputed.
//!
//! Re-meshing from scratch (rather than splitting in place) keeps the mesh a
//! constrained Delaunay triangulation with all its constraints and quality
//! guarantees; the cost is recomputing node values, which the callers'
//! shading dominates anyway.

use super::element::{QuadraticField, SideHint};
use super::mesh::{MeshConstraint, MeshError, MeshOptions, PolygonMesh, build_mesh};
use crate::control::{Cancelled, Control};
use crate::geom::{ConvexPolygon2, DVec2};
use crate::scene::Spectrum;
use rayon::prelude::*;

/// Options of [`refine_adaptive`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptOptions {
    /// Largest accepted |interpolant − shade| at a centroid, per channel, in
    /// the callback's units (e.g. a fraction of the brightest exitance).
    pub tolerance: f64,
    /// Refinement rounds at most.
    pub max_rounds: usize,
    /// The mesh options of every round (its triangle budget caps the
    /// total).
    pub mesh: MeshOptions,
}

/// The outcome of [`refine_adaptive`].
#[derive(Clone, Debug)]
pub struct Adapted {
    /// The final mesh.
    pub mesh: PolygonMesh,
    /// The interpolant on it.
    pub field: QuadraticField,
    /// Rounds run (1 = the initial mesh only).
    pub rounds: usize,
    /// Triangles still above tolerance in the last check.
    pub remaining: usize,
    /// Shading calls made (nodes and centroid checks).
    pub shading_calls: usize,
}

/// Meshes the polygon, evaluates `shade` at the P2 nodes, and refines where
/// the interpolant misses the centroid value by more than the tolerance,
/// until no triangle does, the round limit or the triangle budget is
/// reached, or `control` cancels.
pub fn refine_adaptive<F>(
    outline: &ConvexPolygon2,
    constraints: &[MeshConstraint],
    points: &[DVec2],
    options: &AdaptOptions,
    control: &Control,
    shade: F,
) -> Result<Adapted, AdaptError>
where
    F: Fn(DVec2, SideHint) -> Spectrum + Sync,
{
    let mut extra: Vec<DVec2> = points.to_vec();
    let mut calls = 0;
    let mut round = 0;
    loop {
        round += 1;
        let mesh = build_mesh(outline, constraints, &extra, &options.mesh)?;
        let field = QuadraticField::build(&mesh, &shade);
        calls += field.values.len();
        let bad: Vec<DVec2> = (0..mesh.len())
            .into_par_iter()
            .filter_map(|t| {
                let p = mesh.triangle_points(t);
                let c = (p[0] + p[1] + p[2]) / 3.0;
                let hint = SideHint {
                    triangle: t as u32,
                    interior: c,
                    on_d0: false,
                };
                let exact = shade(c, hint);
                let interp = field.eval(t, [1.0 / 3.0; 3]);
                ((exact - interp).abs().max_channel() > options.tolerance).then_some(c)
            })
            .collect();
        calls += mesh.len();
        // No progress report here: this runs per polygon inside the local
        // pass, which reports polygons done; a nested stage would make the
        // two bars (and the stage timings) interleave.
        let full = mesh.len() >= options.mesh.max_triangles;
        if bad.is_empty() || round >= options.max_rounds || full {
            return Ok(Adapted {
                remaining: bad.len(),
                mesh,
                field,
                rounds: round,
                shading_calls: calls,
            });
        }
        control.check()?;
        extra.extend(bad);
    }
}

/// Errors of [`refine_adaptive`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AdaptError {
    /// Meshing failed.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The run was cancelled.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}
