//! False-colour difference images: the signed luminance difference of two
//! images (or of two solutions sampled over one polygon) mapped through a
//! blue–white–red scale, with a colour bar and its numeric range below.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::RenderError;
use super::image::{Image, ImageError, ImageKind};
use super::plane::{PlaneOptions, polygon_image};
use super::plot::{FONT_FAMILY, ensure_font};
use super::tonemap::{luminance, srgb_decode};
use crate::control::Control;
use crate::geom::DVec3;
use crate::scene::{PolygonId, Scene, Spectrum};

/// Height in pixels of the legend strip added below a difference image.
pub const LEGEND_HEIGHT: u32 = 34;

/// Options of a difference image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffOptions {
    /// The difference shown fully saturated (in the images' units); `None`
    /// uses the largest absolute difference (1 when the images are equal).
    pub scale: Option<f64>,
    /// Add a colour bar with its range below the image (the result is then
    /// [`LEGEND_HEIGHT`] pixels taller).
    pub legend: bool,
}

impl Default for DiffOptions {
    fn default() -> DiffOptions {
        DiffOptions {
            scale: None,
            legend: true,
        }
    }
}

/// Statistics of the luminance difference a − b over all pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffStats {
    /// Root mean square difference.
    pub rms: f64,
    /// Largest absolute difference.
    pub max: f64,
    /// Mean signed difference.
    pub mean: f64,
    /// The difference shown fully saturated.
    pub scale: f64,
}

/// The colour of a signed difference `t` in [-1, 1] (clamped): blue for
/// negative, white for zero, red for positive; linear display values.
pub fn false_colour(t: f64) -> [f32; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) };
    let k = (1.0 - t.abs()) as f32;
    if t >= 0.0 { [1.0, k, k] } else { [k, k, 1.0] }
}

fn format_value(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else if (1e-2..1e4).contains(&v.abs()) {
        format!("{v:+.3}")
    } else {
        format!("{v:+.2e}")
    }
}

/// Draws the legend strip (colour bar and labels) into display pixels.
fn legend(width: u32, scale: f64) -> Vec<[f32; 3]> {
    let h = LEGEND_HEIGHT;
    let mut buf = vec![255u8; width as usize * h as usize * 3];
    let bar = (4u32, 14u32);
    for y in bar.0..bar.1 {
        for x in 0..width {
            let t = 2.0 * (f64::from(x) + 0.5) / f64::from(width) - 1.0;
            let c = false_colour(t).map(|c| super::tonemap::srgb8(f64::from(c)));
            let i = 3 * (y as usize * width as usize + x as usize);
            buf[i..i + 3].copy_from_slice(&c);
        }
    }
    if width >= 48 && ensure_font() {
        let root = BitMapBackend::with_buffer(&mut buf, (width, h)).into_drawing_area();
        let labels = [
            (format_value(-scale), HPos::Left, 2i32),
            ("0".to_string(), HPos::Center, width as i32 / 2),
            (format_value(scale), HPos::Right, width as i32 - 2),
        ];
        for (text, hpos, x) in labels {
            let style = (FONT_FAMILY, 12)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(hpos, VPos::Top));
            // A label that does not fit is dropped, not an error.
            let _ = root.draw(&Text::new(text, (x, 17), style));
        }
        let _ = root.present();
    }
    buf.chunks_exact(3)
        .map(|c| [0, 1, 2].map(|k| srgb_decode(f64::from(c[k]) / 255.0) as f32))
        .collect()
}

/// The false-colour image of the luminance difference `a − b` of two images
/// of equal size, and its statistics. The result is a display image
/// ([`ImageKind::Display`]), saved without exposure.
pub fn difference_image(
    a: &Image,
    b: &Image,
    options: &DiffOptions,
) -> Result<(Image, DiffStats), RenderError> {
    if (a.width(), a.height()) != (b.width(), b.height()) {
        return Err(ImageError::SizeMismatch {
            a: (a.width(), a.height()),
            b: (b.width(), b.height()),
        }
        .into());
    }
    let d: Vec<f64> = a
        .pixels()
        .iter()
        .zip(b.pixels())
        .map(|(&p, &q)| luminance(p) - luminance(q))
        .collect();
    let n = d.len().max(1) as f64;
    let max = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rms = (d.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
    let mean = d.iter().sum::<f64>() / n;
    let scale = match options.scale {
        Some(s) if s.is_finite() && s > 0.0 => s,
        _ if max > 0.0 && max.is_finite() => max,
        _ => 1.0,
    };
    let mut pixels: Vec<[f32; 3]> = d.iter().map(|v| false_colour(v / scale)).collect();
    let mut height = a.height();
    if options.legend {
        pixels.extend(legend(a.width(), scale));
        height += LEGEND_HEIGHT;
    }
    let image = Image::from_pixels(a.width(), height, pixels, ImageKind::Display)?;
    Ok((
        image,
        DiffStats {
            rms,
            max,
            mean,
            scale,
        },
    ))
}

/// The difference of two solutions (`a − b`, e.g. a sampled solution
/// against a reference) over polygon `id` in its own plane, in displayed
/// radiance B/π, as a false-colour image with statistics.
#[allow(clippy::too_many_arguments)]
pub fn polygon_difference_image<Fa, Fb>(
    scene: &Scene,
    id: PolygonId,
    plane: &PlaneOptions,
    a: Fa,
    b: Fb,
    options: &DiffOptions,
    control: &Control,
) -> Result<(Image, DiffStats), RenderError>
where
    Fa: Fn(PolygonId, DVec3) -> Spectrum + Sync,
    Fb: Fn(PolygonId, DVec3) -> Spectrum + Sync,
{
    let (ia, _) = polygon_image(scene, id, plane, a, &[], control)?;
    let (ib, _) = polygon_image(scene, id, plane, b, &[], control)?;
    difference_image(&ia, &ib, options)
}
