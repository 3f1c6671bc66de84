//! What users look at (DESIGN §7): a pinhole camera and a ray-cast renderer
//! generic over a radiosity callback, tone mapping and PNG/EXR files,
//! overlays of mesh edges and discontinuities (paper Fig. 8) and of flat
//! global-pass leaves (Fig. 6), images of one polygon in its own plane,
//! false-colour difference images, PLY/glTF mesh export and PNG plots.
//!
//! Nothing here knows which solution supplies the radiosity: every renderer
//! takes a `Fn(PolygonId, DVec3) -> Spectrum + Sync` closure. Every file is
//! written atomically (temporary file in the same folder, then rename).

mod camera;
mod diff;
mod image;
mod io;
mod mesh_export;
mod overlay;
mod plane;
mod plot;
mod raster;
mod tonemap;

pub use camera::{Camera, CameraError, MAX_CAMERA_SIDE};
pub use diff::{
    DiffOptions, DiffStats, LEGEND_HEIGHT, difference_image, false_colour, polygon_difference_image,
};
pub use image::{IMAGE_EXTENSIONS, Image, ImageComparison, ImageError, ImageKind, SaveOptions};
pub(crate) use io::atomic_write;
pub use mesh_export::{
    DisplayMesh, MAX_MESH_ELEMENTS, MESH_EXTENSIONS, MeshError, MeshSaveOptions, save_mesh,
    save_mesh_with,
};
pub use overlay::{
    EdgeClass, OverlaySegment, draw_overlay, leaf_outline_segments, polygon_edge_segments,
    segments_from_discontinuities,
};
pub use plane::{PlaneOptions, PlaneSegment, PlaneView, plane_segments, polygon_image};
pub use plot::{MAX_PLOT_SIDE, PlotError, PlotSpec, plot, plot_rgb};
pub use raster::{render, sample_pattern};
pub use tonemap::{
    MID_GREY, Tonemap, auto_exposure, srgb_decode, srgb_encode, srgb8, stops_to_scale,
};

use crate::control::Cancelled;

/// Most samples per pixel accepted.
pub const MAX_SAMPLES_PER_PIXEL: u32 = 4096;

/// Default pixel budget: 4096 × 4096.
pub const DEFAULT_MAX_IMAGE_PIXELS: u64 = 4096 * 4096;

/// Options of the renderers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Rays per pixel, 1..=[`MAX_SAMPLES_PER_PIXEL`], on a deterministic
    /// stratified pattern ([`sample_pattern`]).
    pub samples_per_pixel: u32,
    /// The largest width × height accepted (a budget against runaway
    /// scripts).
    pub max_image_pixels: u64,
}

impl Default for RenderOptions {
    fn default() -> RenderOptions {
        RenderOptions {
            samples_per_pixel: 4,
            max_image_pixels: DEFAULT_MAX_IMAGE_PIXELS,
        }
    }
}

/// Why an image could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// The camera is invalid.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The image is empty or larger than the pixel budget.
    #[error(
        "a {width}×{height} image is outside the budget; expected at least 1 and at most {max} pixels"
    )]
    Budget {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
        /// `max_image_pixels`.
        max: u64,
    },
    /// Samples per pixel out of range.
    #[error("samples_per_pixel is {0}; expected 1..={MAX_SAMPLES_PER_PIXEL}")]
    Samples(u32),
    /// The tracer was built over a different scene.
    #[error(
        "the tracer indexes {tracer} polygons but the scene has {scene}; build it from this scene"
    )]
    TracerMismatch {
        /// Polygons in the tracer.
        tracer: usize,
        /// Polygons in the scene.
        scene: usize,
    },
    /// A polygon id outside the scene.
    #[error("polygon {id} does not exist; expected an id below {count}")]
    UnknownPolygon {
        /// The id given.
        id: usize,
        /// Polygons in the scene.
        count: usize,
    },
    /// Two images to compare differ in size.
    #[error(transparent)]
    Image(#[from] ImageError),
    /// Cancelled by the user.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}
