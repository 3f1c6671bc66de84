//! Line plots of sweeps (error against element count, paper Fig. 3) to PNG
//! with plotters, drawn into memory with the bundled DejaVu Sans font (no
//! system font libraries) and written atomically.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;

use super::io::{atomic_write, extension};

/// DejaVu Sans (Bitstream Vera / DejaVu licence, see
/// `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The family name the bundled font is registered under.
pub(crate) const FONT_FAMILY: &str = "sans-serif";

/// Registers the bundled font with plotters once; false if it failed.
pub(crate) fn ensure_font() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_ok())
}

/// Largest plot side accepted.
pub const MAX_PLOT_SIDE: u32 = 8192;

/// A line plot: one x vector shared by every series.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSpec {
    /// Abscissae.
    pub x: Vec<f64>,
    /// Named series, each as long as `x`.
    pub series: Vec<(String, Vec<f64>)>,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Title above the plot.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Default for PlotSpec {
    fn default() -> PlotSpec {
        PlotSpec {
            x: Vec::new(),
            series: Vec::new(),
            log_x: false,
            log_y: false,
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            width: 800,
            height: 600,
        }
    }
}

/// Why a plot could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The path does not end in `.png`.
    #[error("plots are written as PNG; {path:?} has extension {ext:?}, expected \"png\"")]
    Extension {
        /// The path.
        path: String,
        /// Its extension.
        ext: String,
    },
    /// A series is not as long as `x`.
    #[error("series {name:?} has {got} values but x has {expected}; expected equal lengths")]
    Length {
        /// The series.
        name: String,
        /// Its length.
        got: usize,
        /// Length of x.
        expected: usize,
    },
    /// Nothing drawable (no series, or no finite point, or none positive on a
    /// log axis).
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// Values an axis cannot span (beyond ±1e300; on a log axis, outside
    /// 1e-300..1e300 or over more than 300 decades).
    #[error("cannot plot the {axis} axis: {message}")]
    Range {
        /// "x" or "y".
        axis: String,
        /// The values and what the axis takes.
        message: String,
    },
    /// Size out of range.
    #[error("plot size {width}×{height}; expected 64..={MAX_PLOT_SIDE} on each side")]
    Size {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// The plotting library failed (for example, the font did not load).
    #[error("drawing the plot failed: {0}")]
    Draw(String),
    /// Encoding or writing the PNG failed.
    #[error("writing {path:?} failed: {message}")]
    Write {
        /// The path.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// A small qualitative palette (Tableau 10), cycled.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

type Points = Vec<(String, Vec<(f64, f64)>)>;

/// Largest magnitude a plotted value may have (and, on a log axis, the
/// largest ratio of two): the axis range and its padding must stay finite,
/// or plotters' tick search never ends (a log axis over 1e-300..1e300
/// looped for usize::MAX steps).
const MAX_PLOT_MAGNITUDE: f64 = 1e300;

/// The padded axis range of `values` (finite, positive on log axes).
fn range(
    values: impl Iterator<Item = f64>,
    log: bool,
    axis: &str,
) -> Result<(f64, f64), PlotError> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let out_of_range = |what: String| PlotError::Range {
        axis: axis.to_string(),
        message: what,
    };
    if log {
        // plotters counts a log axis's decades as ln(end / start): over more
        // than 308 decades that ratio is infinite and its tick loop runs
        // for usize::MAX steps.
        if lo < 1.0 / MAX_PLOT_MAGNITUDE || hi > MAX_PLOT_MAGNITUDE || hi / lo > MAX_PLOT_MAGNITUDE
        {
            return Err(out_of_range(format!(
                "values {lo:e}..{hi:e}; a log axis takes 1e-300..1e300 and at most 300 decades"
            )));
        }
        if hi <= lo * 1.000_001 {
            return Ok((lo / 2.0, hi * 2.0));
        }
        return Ok((lo / 1.1, hi * 1.1));
    }
    let magnitude = lo.abs().max(hi.abs());
    if magnitude > MAX_PLOT_MAGNITUDE {
        return Err(out_of_range(format!(
            "values {lo:e}..{hi:e}; a linear axis takes magnitudes up to 1e300"
        )));
    }
    // A span of a few ulps of the values is rounding, not data: draw it as
    // the flat line it is rather than ticks at the 16th digit.
    let pad = if hi - lo > 1e-12 * magnitude {
        0.05 * (hi - lo)
    } else {
        0.5 * magnitude.max(1.0)
    };
    Ok((lo - pad, hi + pad))
}

macro_rules! draw_chart {
    ($root:expr, $spec:expr, $points:expr, $xr:expr, $yr:expr) => {{
        let mut chart = ChartBuilder::on($root)
            .caption(&$spec.title, (FONT_FAMILY, 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d($xr, $yr)
            .map_err(|e| PlotError::Draw(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc($spec.x_label.as_str())
            .y_desc($spec.y_label.as_str())
            .label_style((FONT_FAMILY, 14))
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| tick_label(*v))
            .draw()
            .map_err(|e| PlotError::Draw(e.to_string()))?;
        for (i, (name, pts)) in $points.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))
                .map_err(|e| PlotError::Draw(e.to_string()))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| PlotError::Draw(e.to_string()))?;
        }
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| PlotError::Draw(e.to_string()))?;
    }};
}

/// A short axis label: at most 4 decimals without trailing zeros, or an
/// exponent outside [1e-3, 1e5) (log axes otherwise print float noise such
/// as "0.6000000000000001").
fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Draws `spec` into an RGB8 buffer of `width × height × 3` bytes.
pub fn plot_rgb(spec: &PlotSpec) -> Result<Vec<u8>, PlotError> {
    let (w, h) = (spec.width, spec.height);
    if !(64..=MAX_PLOT_SIDE).contains(&w) || !(64..=MAX_PLOT_SIDE).contains(&h) {
        return Err(PlotError::Size {
            width: w,
            height: h,
        });
    }
    if spec.series.is_empty() {
        return Err(PlotError::Empty("no series given".into()));
    }
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let mut points: Points = Vec::new();
    for (name, ys) in &spec.series {
        if ys.len() != spec.x.len() {
            return Err(PlotError::Length {
                name: name.clone(),
                got: ys.len(),
                expected: spec.x.len(),
            });
        }
        let pts = spec
            .x
            .iter()
            .zip(ys)
            .filter(|&(&x, &y)| ok(x, spec.log_x) && ok(y, spec.log_y))
            .map(|(&x, &y)| (x, y))
            .collect();
        points.push((name.clone(), pts));
    }
    if points.iter().all(|(_, p)| p.is_empty()) {
        return Err(PlotError::Empty(
            "no finite point (positive on log axes) in any series".into(),
        ));
    }
    if !ensure_font() {
        return Err(PlotError::Draw("the bundled font failed to load".into()));
    }
    let all = || points.iter().flat_map(|(_, p)| p.iter());
    let (x0, x1) = range(all().map(|p| p.0), spec.log_x, "x")?;
    let (y0, y1) = range(all().map(|p| p.1), spec.log_y, "y")?;
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| PlotError::Draw(e.to_string()))?;
        match (spec.log_x, spec.log_y) {
            (false, false) => draw_chart!(&root, spec, points, x0..x1, y0..y1),
            (true, false) => draw_chart!(&root, spec, points, (x0..x1).log_scale(), y0..y1),
            (false, true) => draw_chart!(&root, spec, points, x0..x1, (y0..y1).log_scale()),
            (true, true) => draw_chart!(
                &root,
                spec,
                points,
                (x0..x1).log_scale(),
                (y0..y1).log_scale()
            ),
        }
        root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
    }
    Ok(buf)
}

/// Draws `spec` and writes it as a PNG at `path`, atomically. Points that
/// are not finite (or not positive on a log axis) are skipped.
pub fn plot(spec: &PlotSpec, path: impl AsRef<Path>) -> Result<(), PlotError> {
    use image::ImageEncoder;
    let path = path.as_ref();
    let shown = path.display().to_string();
    let ext = extension(path);
    if ext != "png" {
        return Err(PlotError::Extension { path: shown, ext });
    }
    let rgb = plot_rgb(spec)?;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            &rgb,
            spec.width,
            spec.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| PlotError::Write {
            path: shown.clone(),
            message: e.to_string(),
        })?;
    atomic_write(path, &out).map_err(|e| PlotError::Write {
        path: shown,
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tick_tests {
    use super::tick_label;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.6000000000000001), "0.6");
        assert_eq!(tick_label(20.0), "20");
        assert_eq!(tick_label(0.0125), "0.0125");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(2.5e-5), "2.5e-5");
        assert_eq!(tick_label(3.0e6), "3.0e6");
    }
}
