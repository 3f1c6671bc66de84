//! Adaptive refinement of the local-pass mesh: where the quadratic
//! interpolant disagrees with a fresh shading call at a triangle's centroid
//! by more than a tolerance, the centroid becomes a mesh vertex, and the
//! mesh and its node values are recomputed.
//!
//! Re-meshing from scratch (rather than splitting in place) keeps the mesh a
//! constrained Delaunay triangulation with all its constraints and quality
//! guarantees. Node values are memoised by position (and side, on D0
//! edges), so a round shades only the nodes it adds: the vertices every
//! round keeps, and the centroids checked in the round before, cost
//! nothing again.
//!
//! The tolerance is relative to the value at the centroid, because that is
//! what a viewer sees (a 2 % step reads alike on a bright floor and on a
//! dim ceiling), with an absolute floor so that regions next to black are
//! not refined for differences nobody can see.

use super::element::{QuadraticField, SideHint};
use super::mesh::{MeshConstraint, MeshError, MeshOptions, PolygonMesh, build_mesh};
use crate::control::{Cancelled, Control};
use crate::geom::{ConvexPolygon2, DVec2};
use crate::scene::Spectrum;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Mutex;

/// Options of [`refine_adaptive`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptOptions {
    /// Largest accepted |interpolant − shade| at a centroid (largest over
    /// channels) as a fraction of the larger of the shaded value (largest
    /// channel) and `floor`.
    pub tolerance: f64,
    /// Values below this (the callback's units) count as this much when the
    /// relative tolerance is applied.
    pub floor: f64,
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
    /// Elements of the largest mesh any round built.
    pub peak_elements: usize,
}

/// Meshes the polygon, evaluates `shade` at the P2 nodes, and refines where
/// the interpolant misses the centroid value by more than the tolerance,
/// until no triangle does, the round limit or the triangle budget is
/// reached, or `control` cancels.
///
/// `admit` is asked, before each round shades, whether a mesh of that many
/// elements (the largest built so far) fits the caller's budget; shading
/// is the expensive part, so a budget exceeded stops before it.
pub fn refine_adaptive<F, A>(
    outline: &ConvexPolygon2,
    constraints: &[MeshConstraint],
    points: &[DVec2],
    options: &AdaptOptions,
    control: &Control,
    admit: A,
    shade: F,
) -> Result<Adapted, AdaptError>
where
    F: Fn(DVec2, SideHint) -> Spectrum + Sync,
    A: Fn(usize) -> bool,
{
    let mut extra: Vec<DVec2> = points.to_vec();
    let memo = Memo::default();
    let shade = |p: DVec2, h: SideHint| memo.get(p, h, &shade);
    let mut round = 0;
    let mut peak = 0;
    loop {
        round += 1;
        let mesh = build_mesh(outline, constraints, &extra, &options.mesh)?;
        peak = peak.max(mesh.len());
        if !admit(peak) {
            return Err(AdaptError::Budget { elements: peak });
        }
        let field = QuadraticField::build(&mesh, shade);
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
                let scale = exact.max_channel().max(options.floor);
                ((exact - interp).abs().max_channel() > options.tolerance * scale).then_some(c)
            })
            .collect();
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
                shading_calls: memo.len(),
                peak_elements: peak,
            });
        }
        control.check()?;
        extra.extend(bad);
    }
}

/// Shading values by where (and, on a D0 edge, from which side) they were
/// taken. The callback is a pure function of its arguments, so a value
/// found here is the one a fresh call would give, whatever the thread
/// that stored it.
#[derive(Default)]
struct Memo {
    values: Mutex<HashMap<[u64; 4], Spectrum>>,
}

impl Memo {
    fn get<F>(&self, p: DVec2, h: SideHint, shade: &F) -> Spectrum
    where
        F: Fn(DVec2, SideHint) -> Spectrum,
    {
        // Off D0 edges the value does not depend on the side, so the
        // triangle and interior point the hint names (which change when
        // the mesh does) stay out of the key.
        let side = if h.on_d0 { h.interior } else { DVec2::NAN };
        let key = [p.x, p.y, side.x, side.y].map(f64::to_bits);
        if let Some(&v) = self.lock().get(&key) {
            return v;
        }
        let v = shade(p, h);
        self.lock().insert(key, v);
        v
    }

    fn len(&self) -> usize {
        self.lock().len()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<[u64; 4], Spectrum>> {
        // A panic while holding the lock leaves the map as it was before
        // the insert: still valid.
        self.values
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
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
    /// `admit` refused a mesh of this many elements.
    #[error("a mesh of {elements} elements does not fit the element budget")]
    Budget {
        /// Elements of the mesh refused.
        elements: usize,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn square() -> ConvexPolygon2 {
        ConvexPolygon2::new(vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ])
    }

    fn options() -> AdaptOptions {
        AdaptOptions {
            tolerance: 1e-3,
            floor: 1e-6,
            max_rounds: 4,
            mesh: MeshOptions::default(),
        }
    }

    #[test]
    fn a_refused_budget_stops_before_any_shading() {
        let calls = AtomicUsize::new(0);
        // A steep field, so every round finds triangles to refine.
        let shade = |p: DVec2, _: SideHint| {
            calls.fetch_add(1, Ordering::Relaxed);
            Spectrum::splat((10.0 * p.x).exp())
        };
        let all = refine_adaptive(
            &square(),
            &[],
            &[],
            &options(),
            &Control::none(),
            |_| true,
            shade,
        )
        .unwrap();
        assert!(all.rounds > 1 && all.peak_elements >= all.mesh.len());
        let shaded = calls.swap(0, Ordering::Relaxed);
        assert!(shaded > 0);

        let first = build_mesh(&square(), &[], &[], &options().mesh)
            .unwrap()
            .len();
        let refused = refine_adaptive(
            &square(),
            &[],
            &[],
            &options(),
            &Control::none(),
            |k| k < first,
            shade,
        );
        assert!(matches!(refused, Err(AdaptError::Budget { elements }) if elements == first));
        assert_eq!(calls.load(Ordering::Relaxed), 0);

        // Refused in a later round: only the rounds before it shaded.
        let later = refine_adaptive(
            &square(),
            &[],
            &[],
            &options(),
            &Control::none(),
            |k| k <= first,
            shade,
        );
        assert!(matches!(later, Err(AdaptError::Budget { elements }) if elements > first));
        let before = calls.load(Ordering::Relaxed);
        assert!(before > 0 && before < shaded, "{before} of {shaded}");
    }
}
