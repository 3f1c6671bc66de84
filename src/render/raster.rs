//! The ray-cast renderer: one closest-hit ray per sample, a deterministic
//! stratified pattern inside each pixel, rows in parallel, and the displayed
//! radiance B/π of the front face hit (back faces and misses are black).

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::camera::Camera;
use super::image::{Image, ImageKind};
use super::{RenderError, RenderOptions};
use crate::control::{Cancelled, Control};
use crate::geom::{DVec2, DVec3};
use crate::scene::{PolygonId, Scene, Spectrum};
use crate::trace::Tracer;

/// `n` sample offsets in the unit pixel square: x at the centres of n
/// columns, y at the centres of n rows permuted by the rank of the base-2
/// radical inverse. Every row and every column of the n × n grid holds
/// exactly one sample (stratified on both axes; for powers of two this is the
/// Hammersley set), and n = 1 gives the pixel centre. The same pattern is used
/// in every pixel, which keeps images exactly reproducible.
pub fn sample_pattern(n: u32) -> Vec<DVec2> {
    let n = n.max(1);
    let mut order: Vec<u32> = (0..n).collect();
    order.sort_by_key(|&k| k.reverse_bits());
    let mut rank = vec![0u32; n as usize];
    for (r, &k) in order.iter().enumerate() {
        rank[k as usize] = r as u32;
    }
    let nf = f64::from(n);
    (0..n)
        .map(|k| {
            DVec2::new(
                (f64::from(k) + 0.5) / nf,
                (f64::from(rank[k as usize]) + 0.5) / nf,
            )
        })
        .collect()
}

/// Checks the size against the budget and the sample count.
pub(crate) fn check_budget(
    width: u32,
    height: u32,
    options: &RenderOptions,
) -> Result<(), RenderError> {
    let pixels = u64::from(width) * u64::from(height);
    if width == 0 || height == 0 || pixels > options.max_image_pixels {
        return Err(RenderError::Budget {
            width,
            height,
            max: options.max_image_pixels,
        });
    }
    if options.samples_per_pixel == 0 || options.samples_per_pixel > super::MAX_SAMPLES_PER_PIXEL {
        return Err(RenderError::Samples(options.samples_per_pixel));
    }
    Ok(())
}

/// Runs `pixel(x, y)` over every pixel, rows in parallel (collected in row
/// order, so the result does not depend on the thread count), checking for
/// cancellation and reporting progress per row.
pub(crate) fn for_each_pixel<F>(
    width: u32,
    height: u32,
    stage: &str,
    control: &Control,
    pixel: F,
) -> Result<Vec<[f32; 3]>, RenderError>
where
    F: Fn(u32, u32) -> [f32; 3] + Sync,
{
    let done = AtomicU64::new(0);
    let total = u64::from(height);
    control.progress(stage, 0, Some(total));
    let rows: Result<Vec<Vec<[f32; 3]>>, Cancelled> = (0..height)
        .into_par_iter()
        .map(|y| {
            control.check()?;
            let row = (0..width).map(|x| pixel(x, y)).collect();
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            control.progress(stage, d, Some(total));
            Ok(row)
        })
        .collect();
    Ok(rows?.into_iter().flatten().collect())
}

/// Averages samples in a fixed order.
#[inline]
pub(crate) fn average(sum: Spectrum, n: usize) -> [f32; 3] {
    sum.0.map(|c| (c / n as f64) as f32)
}

/// Renders the radiance B/π seen by `camera`, with `radiosity(polygon,
/// point)` giving B at a world point of a polygon (the global or local
/// solution, or any closure). Each pixel averages
/// `options.samples_per_pixel` rays through [`sample_pattern`]; a ray that
/// hits the back of a polygon or nothing contributes black.
///
/// Deterministic: the same inputs give bit-identical images for any number
/// of threads.
pub fn render<F>(
    tracer: &Tracer,
    scene: &Scene,
    camera: &Camera,
    options: &RenderOptions,
    radiosity: F,
    control: &Control,
) -> Result<Image, RenderError>
where
    F: Fn(PolygonId, DVec3) -> Spectrum + Sync,
{
    let basis = camera.basis()?;
    check_budget(camera.width, camera.height, options)?;
    if tracer.len() != scene.polygon_count() {
        return Err(RenderError::TracerMismatch {
            tracer: tracer.len(),
            scene: scene.polygon_count(),
        });
    }
    let pattern = sample_pattern(options.samples_per_pixel);
    let inv_pi = std::f64::consts::FRAC_1_PI;
    let pixels = for_each_pixel(camera.width, camera.height, "render", control, |x, y| {
        let mut sum = Spectrum::ZERO;
        for s in &pattern {
            let (o, d) = basis.ray(f64::from(x) + s.x, f64::from(y) + s.y);
            if let Some(hit) = tracer.closest_hit(o, d, f64::INFINITY, &[]) {
                let p = &scene.polygons[hit.polygon];
                if d.dot(p.normal()) < 0.0 {
                    sum += radiosity(hit.polygon, hit.point) * inv_pi;
                }
            }
        }
        average(sum, pattern.len())
    })?;
    Ok(Image::from_pixels(
        camera.width,
        camera.height,
        pixels,
        ImageKind::Radiance,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_is_stratified_on_both_axes() {
        for n in [1u32, 2, 4, 7, 16] {
            let p = sample_pattern(n);
            let mut xs: Vec<usize> = p.iter().map(|s| (s.x * f64::from(n)) as usize).collect();
            let mut ys: Vec<usize> = p.iter().map(|s| (s.y * f64::from(n)) as usize).collect();
            xs.sort_unstable();
            ys.sort_unstable();
            let want: Vec<usize> = (0..n as usize).collect();
            assert_eq!(xs, want);
            assert_eq!(ys, want, "n = {n}");
        }
        assert_eq!(sample_pattern(1), vec![DVec2::new(0.5, 0.5)]);
    }
}
