//! Shared helpers of the benchmarks: the paper's scenes and their tracers.

use penumbra::scene::{Scene, library};
use penumbra::trace::Tracer;

/// The gallery scene (about 1,700 polygons, two sources) and its tracer.
pub fn gallery() -> (Scene, Tracer) {
    let scene = match library::gallery() {
        Ok(s) => s,
        Err(e) => panic!("the gallery scene failed to build: {e}"),
    };
    let tracer = Tracer::new(&scene);
    (scene, tracer)
}
