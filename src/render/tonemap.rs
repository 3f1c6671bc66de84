//! Tone mapping and display encoding: exposure (in stops), automatic exposure
//! from the log-average luminance, the Linear / Reinhard / Filmic curves and
//! the sRGB transfer function.

/// Luminance the automatic exposure maps the log-average luminance to: the
/// photographic "mid-grey" key, so a first render is neither black nor white.
pub const MID_GREY: f64 = 0.18;

/// The curve that maps exposed linear values to display values in [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Tonemap {
    /// Clip to [0, 1]: exposed values are shown as they are (what a physical
    /// comparison wants).
    #[default]
    Linear,
    /// Reinhard's x / (1 + x) per channel: never clips, compresses highlights.
    Reinhard,
    /// A filmic S-curve (Narkowicz's fit of the ACES reference curve) per
    /// channel: gentle toe and shoulder.
    Filmic,
}

impl Tonemap {
    /// Every name [`Tonemap::parse`] accepts.
    pub const NAMES: [&'static str; 3] = ["linear", "reinhard", "filmic"];

    /// Parses "linear", "reinhard" or "filmic" (case-insensitive).
    pub fn parse(s: &str) -> Option<Tonemap> {
        match s.to_ascii_lowercase().as_str() {
            "linear" => Some(Tonemap::Linear),
            "reinhard" => Some(Tonemap::Reinhard),
            "filmic" => Some(Tonemap::Filmic),
            _ => None,
        }
    }

    /// The display value in [0, 1] of an exposed linear value (negative and
    /// NaN inputs show black).
    #[inline]
    pub fn apply(self, x: f64) -> f64 {
        let x = if x > 0.0 { x } else { 0.0 };
        let y = match self {
            Tonemap::Linear => x,
            Tonemap::Reinhard => x / (1.0 + x),
            Tonemap::Filmic => {
                let (a, b, c, d, e) = (2.51, 0.03, 2.43, 0.59, 0.14);
                (x * (a * x + b)) / (x * (c * x + d) + e)
            }
        };
        y.clamp(0.0, 1.0)
    }
}

/// Exposure in stops as a multiplier: `2^stops`.
#[inline]
pub fn stops_to_scale(stops: f64) -> f64 {
    stops.exp2()
}

/// sRGB encoding of a linear display value in [0, 1] (IEC 61966-2-1).
#[inline]
pub fn srgb_encode(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Inverse of [`srgb_encode`].
#[inline]
pub fn srgb_decode(y: f64) -> f64 {
    let y = y.clamp(0.0, 1.0);
    if y <= 0.040_45 {
        y / 12.92
    } else {
        ((y + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear display value to an 8-bit sRGB code (rounded).
#[inline]
pub fn srgb8(x: f64) -> u8 {
    (srgb_encode(x) * 255.0).round() as u8
}

/// Rec. 709 luminance of a linear RGB pixel.
#[inline]
pub fn luminance(p: [f32; 3]) -> f64 {
    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
}

/// The multiplier that maps the log-average luminance of the lit pixels
/// (luminance > 0; black background and back faces do not count) to
/// [`MID_GREY`]. 1 for an image with no lit pixel. Summed serially in pixel
/// order, so it is the same for any thread count.
pub fn auto_exposure(pixels: &[[f32; 3]]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for &p in pixels {
        let l = luminance(p);
        if l > 0.0 && l.is_finite() {
            sum += l.ln();
            n += 1;
        }
    }
    if n == 0 {
        return 1.0;
    }
    let avg = (sum / n as f64).exp();
    let s = MID_GREY / avg;
    if s.is_finite() && s > 0.0 { s } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip_of_every_code() {
        for c in 0..=255u8 {
            let lin = srgb_decode(f64::from(c) / 255.0);
            assert_eq!(srgb8(lin), c);
        }
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        // Mid-grey 0.18 encodes to the well-known code 118.
        assert_eq!(srgb8(0.18), 118);
    }

    #[test]
    fn curves_are_monotone_and_bounded() {
        for t in [Tonemap::Linear, Tonemap::Reinhard, Tonemap::Filmic] {
            let mut prev = 0.0;
            for i in 0..1000 {
                let y = t.apply(f64::from(i) * 0.01);
                assert!((0.0..=1.0).contains(&y));
                assert!(y >= prev - 1e-12, "{t:?} at {i}");
                prev = y;
            }
            assert_eq!(t.apply(f64::NAN), 0.0);
        }
        assert_eq!(Tonemap::Reinhard.apply(1.0), 0.5);
    }

    #[test]
    fn auto_exposure_maps_log_average_to_mid_grey() {
        let px = [[2.0f32; 3], [8.0; 3], [0.0; 3]];
        // Log-average of 2 and 8 is 4; the black pixel is ignored.
        assert!((auto_exposure(&px) - MID_GREY / 4.0).abs() < 1e-12);
        assert_eq!(auto_exposure(&[[0.0; 3]]), 1.0);
    }
}
