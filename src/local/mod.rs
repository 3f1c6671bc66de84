//! Local pass (paper §6): per polygon a constrained Delaunay triangulation of
//! the boundary, the chosen discontinuity segments and the corners of the
//! hierarchy's leaves ([`mesh`]); quadratic (P2 Lagrange) elements over it
//! that are continuous everywhere except across D0 edges ([`element`]); and
//! the exact point-to-visible-source form factor of shading method C
//! ([`visible`]).
//!
//! Shade itself (the walk root → leaf over the global solution's links,
//! methods A–D) plugs into [`element::QuadraticField::build`] as the
//! callback `Fn(DVec2, SideHint) -> Spectrum`.

pub mod adapt;
pub mod element;
pub mod mesh;
pub mod pass;
pub mod shade;
pub mod visible;

pub use adapt::{AdaptOptions, Adapted, refine_adaptive};
pub use element::{QuadraticField, SideHint};
pub use mesh::{
    EdgeClass, MeshConstraint, MeshError, MeshOptions, MeshStats, PolygonMesh, build_mesh,
};
pub use pass::{
    LocalError, LocalOptions, LocalSolution, LocalStats, LocalTriangle, MeshDiscontinuities,
    PolygonSolution, SolveError, SolveOptions, local_pass, solve,
};
pub use shade::{Method, Shader};
pub use visible::{VisibleFormFactor, visible_form_factor};
