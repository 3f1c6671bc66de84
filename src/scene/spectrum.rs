//! RGB spectra: reflectance, exitance and radiosity all live in three
//! channels, linear, in the user's units (W/m² by convention).

use std::ops::{Add, AddAssign, Div, Index, Mul, Sub};

/// A linear RGB triple.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spectrum(pub [f64; 3]);

impl Spectrum {
    /// All channels zero.
    pub const ZERO: Spectrum = Spectrum([0.0; 3]);
    /// All channels one.
    pub const ONE: Spectrum = Spectrum([1.0; 3]);

    /// The same value in every channel.
    pub const fn splat(v: f64) -> Spectrum {
        Spectrum([v; 3])
    }

    /// From three channels.
    pub const fn new(r: f64, g: f64, b: f64) -> Spectrum {
        Spectrum([r, g, b])
    }

    /// Largest channel.
    pub fn max_channel(&self) -> f64 {
        self.0[0].max(self.0[1]).max(self.0[2])
    }

    /// Smallest channel.
    pub fn min_channel(&self) -> f64 {
        self.0[0].min(self.0[1]).min(self.0[2])
    }

    /// Mean of the channels (used where a scalar magnitude is needed).
    pub fn mean(&self) -> f64 {
        (self.0[0] + self.0[1] + self.0[2]) / 3.0
    }

    /// Rec. 709 luminance.
    pub fn luminance(&self) -> f64 {
        0.2126 * self.0[0] + 0.7152 * self.0[1] + 0.0722 * self.0[2]
    }

    /// True when every channel is zero.
    pub fn is_black(&self) -> bool {
        self.0 == [0.0; 3]
    }

    /// True when every channel is finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|c| c.is_finite())
    }

    /// Channel-wise product.
    pub fn hadamard(self, o: Spectrum) -> Spectrum {
        Spectrum([self.0[0] * o.0[0], self.0[1] * o.0[1], self.0[2] * o.0[2]])
    }

    /// Channel-wise maximum.
    pub fn max(self, o: Spectrum) -> Spectrum {
        Spectrum([
            self.0[0].max(o.0[0]),
            self.0[1].max(o.0[1]),
            self.0[2].max(o.0[2]),
        ])
    }

    /// Channel-wise minimum.
    pub fn min(self, o: Spectrum) -> Spectrum {
        Spectrum([
            self.0[0].min(o.0[0]),
            self.0[1].min(o.0[1]),
            self.0[2].min(o.0[2]),
        ])
    }

    /// Channel-wise absolute value.
    pub fn abs(self) -> Spectrum {
        Spectrum(self.0.map(f64::abs))
    }
}

impl Add for Spectrum {
    type Output = Spectrum;
    fn add(self, o: Spectrum) -> Spectrum {
        Spectrum([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}

impl AddAssign for Spectrum {
    fn add_assign(&mut self, o: Spectrum) {
        *self = *self + o;
    }
}

impl Sub for Spectrum {
    type Output = Spectrum;
    fn sub(self, o: Spectrum) -> Spectrum {
        Spectrum([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}

impl Mul<f64> for Spectrum {
    type Output = Spectrum;
    fn mul(self, k: f64) -> Spectrum {
        Spectrum(self.0.map(|c| c * k))
    }
}

impl Mul<Spectrum> for Spectrum {
    type Output = Spectrum;
    fn mul(self, o: Spectrum) -> Spectrum {
        self.hadamard(o)
    }
}

impl Div<f64> for Spectrum {
    type Output = Spectrum;
    fn div(self, k: f64) -> Spectrum {
        Spectrum(self.0.map(|c| c / k))
    }
}

impl Index<usize> for Spectrum {
    type Output = f64;
    fn index(&self, i: usize) -> &f64 {
        &self.0[i]
    }
}

impl std::iter::Sum for Spectrum {
    fn sum<I: Iterator<Item = Spectrum>>(iter: I) -> Spectrum {
        iter.fold(Spectrum::ZERO, |a, b| a + b)
    }
}
