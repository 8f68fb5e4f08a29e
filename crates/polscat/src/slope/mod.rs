//! Slope distributions of an isotropic rough interface (THEORY.md Sec. 6).
//!
//! A surface whose local slope is `ζ = tan θn` (θn the tilt of the local normal) has a
//! slope density `P(ζ)` per unit `dζ_x dζ_y`, normalized to 1 over the slope plane, with
//! mean-square slope `⟨ζ²⟩ = s²` (`s` = `rms`).

mod drawer;
mod shadowing;
mod visible;

pub(crate) use drawer::FacetDrawer;
pub use shadowing::{smith_lambda, smith_shadow, torrance_sparrow, Shadowing};
pub use visible::{normal_of_tilt, Proposal, SmoothVisibleSlopes, VisibleSlopes};

use std::f64::consts::PI;
use std::fmt;

/// The family of an isotropic slope distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlopeFamily {
    /// `P = exp(−ζ²/s²)/(π s²)`.
    Gaussian,
    /// `P = 3/(π s²) · exp(−√6 ζ/s)`.
    Exponential,
}

impl SlopeFamily {
    /// The name used in model files.
    pub fn name(&self) -> &'static str {
        match self {
            SlopeFamily::Gaussian => "gaussian",
            SlopeFamily::Exponential => "exponential",
        }
    }

    /// Parses a model-file name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "gaussian" => Some(SlopeFamily::Gaussian),
            "exponential" => Some(SlopeFamily::Exponential),
            _ => None,
        }
    }
}

impl fmt::Display for SlopeFamily {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An isotropic slope distribution with its rms slope; immutable once built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlopeDistribution {
    family: SlopeFamily,
    rms: f64,
    /// Cached `1/s²`.
    inv_s2: f64,
}

/// The error of building a slope distribution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("rms slope must be positive and finite, got {0}")]
pub struct SlopeError(pub f64);

const SQRT6: f64 = 2.449_489_742_783_178;

impl SlopeDistribution {
    /// A distribution of the given family and rms slope `s = sqrt(⟨ζ²⟩) > 0`.
    ///
    /// # Errors
    /// [`SlopeError`] when `rms` is not positive and finite.
    ///
    /// # Examples
    /// ```
    /// use polscat::slope::{SlopeDistribution, SlopeFamily};
    /// let d = SlopeDistribution::new(SlopeFamily::Gaussian, 0.1).unwrap();
    /// assert!((d.density(0.0) - 1.0 / (std::f64::consts::PI * 0.01)).abs() < 1e-9);
    /// ```
    pub fn new(family: SlopeFamily, rms: f64) -> Result<Self, SlopeError> {
        if !(rms > 0.0 && rms.is_finite()) {
            return Err(SlopeError(rms));
        }
        Ok(SlopeDistribution {
            family,
            rms,
            inv_s2: 1.0 / (rms * rms),
        })
    }

    /// The family.
    pub fn family(&self) -> SlopeFamily {
        self.family
    }

    /// The rms slope `s`.
    pub fn rms(&self) -> f64 {
        self.rms
    }

    /// The slope density `P(ζ)` per unit `d²ζ` at slope magnitude `ζ ≥ 0`.
    #[inline]
    pub fn density(&self, zeta: f64) -> f64 {
        match self.family {
            SlopeFamily::Gaussian => (-zeta * zeta * self.inv_s2).exp() * self.inv_s2 / PI,
            SlopeFamily::Exponential => {
                3.0 * self.inv_s2 / PI * (-SQRT6 * zeta * self.inv_s2.sqrt()).exp()
            }
        }
    }

    /// The slope density `P` per unit `d²ζ` at squared slope magnitude `ζ² = tan² θn`
    /// (the same as [`SlopeDistribution::density`]`(ζ)`; the Gaussian needs no square root).
    #[inline]
    pub fn density_of_tan2(&self, tan2: f64) -> f64 {
        match self.family {
            SlopeFamily::Gaussian => (-tan2 * self.inv_s2).exp() * self.inv_s2 / PI,
            SlopeFamily::Exponential => self.density(tan2.sqrt()),
        }
    }

    /// The density of the slope *magnitude*, `2πζ P(ζ)`, per unit `dζ`.
    pub fn radial_density(&self, zeta: f64) -> f64 {
        2.0 * PI * zeta * self.density(zeta)
    }

    /// The probability that the slope magnitude is below `ζ`.
    pub fn radial_cdf(&self, zeta: f64) -> f64 {
        match self.family {
            SlopeFamily::Gaussian => -(-zeta * zeta * self.inv_s2).exp_m1(),
            SlopeFamily::Exponential => {
                let x = SQRT6 * zeta / self.rms;
                1.0 - (1.0 + x) * (-x).exp()
            }
        }
    }

    /// Samples a slope magnitude from `P` for points uniform on the mean plane, from two
    /// uniforms in `[0, 1)`. Gaussian: `ζ = s sqrt(−ln(1 − u₀))` (the Rayleigh law);
    /// exponential: the radial law is Gamma(2) with scale `s/√6`, sampled as the sum of two
    /// exponentials, `−(s/√6) ln((1 − u₀)(1 − u₁))` (one logarithm).
    #[inline]
    pub fn sample_slope(&self, u: [f64; 2]) -> f64 {
        match self.family {
            SlopeFamily::Gaussian => self.rms * (-(-u[0]).ln_1p()).sqrt(),
            SlopeFamily::Exponential => -(self.rms / SQRT6) * ((1.0 - u[0]) * (1.0 - u[1])).ln(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫₀^∞ f(ζ) dζ by the substitution ζ = t/(1−t) and a fine midpoint rule.
    fn integrate_radial(f: impl Fn(f64) -> f64) -> f64 {
        let m = 200_000;
        let h = 1.0 / m as f64;
        (0..m)
            .map(|i| {
                let t = (i as f64 + 0.5) * h;
                let z = t / (1.0 - t);
                f(z) / (1.0 - t).powi(2) * h
            })
            .sum()
    }

    #[test]
    fn slope_densities_are_normalized_with_the_stated_mean_square_slope() {
        for family in [SlopeFamily::Gaussian, SlopeFamily::Exponential] {
            for rms in [0.05, 0.3, 2.0] {
                let d = SlopeDistribution::new(family, rms).unwrap();
                let norm = integrate_radial(|z| d.radial_density(z));
                let m2 = integrate_radial(|z| z * z * d.radial_density(z));
                assert!((norm - 1.0).abs() < 1e-8, "{family} {rms}: norm {norm}");
                assert!(
                    (m2 / (rms * rms) - 1.0).abs() < 1e-7,
                    "{family} {rms}: <ζ²> {m2}"
                );
            }
        }
    }

    #[test]
    fn radial_cdf_is_the_integral_of_the_radial_density() {
        for family in [SlopeFamily::Gaussian, SlopeFamily::Exponential] {
            let d = SlopeDistribution::new(family, 0.4).unwrap();
            let z1 = 0.5;
            let m = 100_000;
            let h = z1 / m as f64;
            let s: f64 = (0..m)
                .map(|i| d.radial_density((i as f64 + 0.5) * h) * h)
                .sum();
            assert!((s - d.radial_cdf(z1)).abs() < 1e-9);
        }
    }

    #[test]
    fn nonpositive_rms_is_rejected() {
        assert!(SlopeDistribution::new(SlopeFamily::Gaussian, 0.0).is_err());
        assert!(SlopeDistribution::new(SlopeFamily::Exponential, -1.0).is_err());
        assert!(SlopeDistribution::new(SlopeFamily::Exponential, f64::NAN).is_err());
    }
}
