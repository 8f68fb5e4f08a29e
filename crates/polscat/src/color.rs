//! The colour of scattered light: CIE 1931 XYZ tristimulus values under illuminant D65,
//! and sRGB (IEC 61966-2-1).
//!
//! For a spectral BRDF `f(λ)` (sr⁻¹) at one geometry, the *radiance factor*
//! `β(λ) = π f(λ)` is the scattered radiance relative to that of a perfect white diffuser
//! (a Lambertian reflector of reflectance 1, `f = 1/π`) under the same light. Its
//! tristimulus values are
//!
//! ```text
//! X = k Σ_λ S(λ) β(λ) x̄(λ),  Y = k Σ_λ S(λ) β(λ) ȳ(λ),  Z = k Σ_λ S(λ) β(λ) z̄(λ),
//! k = 100 / Σ_λ S(λ) ȳ(λ)
//! ```
//!
//! over 380–780 nm in steps of 5 nm (or 10 nm), with `S` the relative spectral power of
//! D65 and `x̄, ȳ, z̄` the CIE 1931 2° colour-matching functions (the CIE's tables, in
//! `data/cie1931_d65_5nm.csv`). So the perfect white diffuser has `Y = 100` at every
//! geometry and D65's white point, `(X, Y, Z) = (95.043, 100, 108.880)` for these sums
//! (the rounded values usually quoted, `(95.047, 100, 108.883)`, come from wider or finer
//! sums). A glossy paint near its specular direction has `Y ≫ 100`.
//!
//! sRGB: linear `(R, G, B) = M (X, Y, Z)/100` with IEC 61966-2-1's matrix
//! `M = [[3.2406, −1.5372, −0.4986], [−0.9689, 1.8758, 0.0415], [0.0557, −0.2040, 1.0570]]`,
//! then each component encoded as `12.92 c` for `c ≤ 0.0031308` and
//! `1.055 c^{1/2.4} − 0.055` above, after clipping `c` to `[0, 1]` (values outside are out
//! of the sRGB gamut or brighter than its white; the linear values are kept unclipped).
//!
//! CIE 1976 L*a*b* relative to a white `(Xn, Yn, Zn)` (here the perfect white diffuser of
//! the same sums, so a grey has `a* = b* = 0` exactly):
//! `L* = 116 f(Y/Yn) − 16`, `a* = 500 (f(X/Xn) − f(Y/Yn))`, `b* = 200 (f(Y/Yn) − f(Z/Zn))`,
//! `f(t) = t^{1/3}` for `t > (6/29)³`, `t/(3 (6/29)²) + 4/29` below. Light brighter than
//! the white (a highlight) has `L* > 100`.
//!
//! [`SpectralModel`] evaluates a model file at every wavelength of the grid and gives the
//! colour of its scattered light at each geometry.

mod spectral;

pub use spectral::{Color, ColorRow, SpectralModel, COLOR_COLUMNS};

use std::sync::OnceLock;

/// The CIE table: wavelength (nm), `x̄`, `ȳ`, `z̄`, D65.
const CIE_TABLE: &str = include_str!("../data/cie1931_d65_5nm.csv");

/// The spacing of the wavelengths of a colour computation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Step {
    /// 5 nm, 81 wavelengths from 380 to 780 nm (the CIE's recommended interval).
    #[default]
    Nm5,
    /// 10 nm, 41 wavelengths (for smooth spectra; the white point moves by 0.03 %).
    Nm10,
}

impl Step {
    /// The step in nm.
    pub fn nm(&self) -> u32 {
        match self {
            Step::Nm5 => 5,
            Step::Nm10 => 10,
        }
    }

    /// The step of a number of nanometres (5 or 10).
    pub fn from_nm(nm: u32) -> Option<Self> {
        match nm {
            5 => Some(Step::Nm5),
            10 => Some(Step::Nm10),
            _ => None,
        }
    }
}

/// The weights of a colour computation under D65 for the CIE 1931 observer:
/// `k S(λ) (x̄, ȳ, z̄)(λ)` at each wavelength, normalized so that a radiance factor of 1
/// at every wavelength gives `Y = 100` (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ColorWeights {
    /// Vacuum wavelengths, µm.
    wavelengths: Vec<f64>,
    /// `k S (x̄, ȳ, z̄)` at each wavelength.
    weights: Vec<[f64; 3]>,
}

/// CIE 1931 XYZ tristimulus values (module docs: `Y = 100` for the perfect white diffuser).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Xyz {
    /// X.
    pub x: f64,
    /// Y, the luminance factor in percent.
    pub y: f64,
    /// Z.
    pub z: f64,
}

/// A colour in sRGB (IEC 61966-2-1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Srgb {
    /// Linear `(R, G, B)`, unclipped (1 = the white of `Y = 100`).
    pub linear: [f64; 3],
    /// Gamma-encoded `(R, G, B)` in `[0, 1]`, from the linear values clipped to `[0, 1]`.
    pub encoded: [f64; 3],
}

/// A colour in CIE 1976 L*a*b* (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lab {
    /// Lightness L* (100 for the white).
    pub l: f64,
    /// a*, green (−) to red (+).
    pub a: f64,
    /// b*, blue (−) to yellow (+).
    pub b: f64,
}

impl Srgb {
    /// The encoded colour in 8 bits per component, `round(255 c)`.
    pub fn bytes(&self) -> [u8; 3] {
        self.encoded
            .map(|c| (255.0 * c).round().clamp(0.0, 255.0) as u8)
    }
}

/// The rows of the CIE table: `(λ in nm, x̄, ȳ, z̄, D65)`.
fn cie_rows() -> &'static [[f64; 5]] {
    static ROWS: OnceLock<Vec<[f64; 5]>> = OnceLock::new();
    ROWS.get_or_init(|| {
        CIE_TABLE
            .lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|line| {
                let mut row = [0.0; 5];
                for (cell, field) in row.iter_mut().zip(line.split(',')) {
                    *cell = field.trim().parse().expect("the CIE table holds numbers");
                }
                row
            })
            .collect()
    })
}

impl ColorWeights {
    /// The weights for D65 and the CIE 1931 2° observer at the given step.
    ///
    /// # Examples
    /// ```
    /// use polscat::color::{ColorWeights, Step};
    /// let w = ColorWeights::d65(Step::Nm5);
    /// // A perfect white diffuser: radiance factor 1 everywhere.
    /// let white = w.xyz_of_radiance_factor(&vec![1.0; w.wavelengths().len()]);
    /// assert!((white.y - 100.0).abs() < 1e-12);
    /// ```
    pub fn d65(step: Step) -> Self {
        let every = (step.nm() / 5) as usize;
        let rows: Vec<&[f64; 5]> = cie_rows().iter().step_by(every).collect();
        let k = 100.0 / rows.iter().map(|r| r[4] * r[2]).sum::<f64>();
        ColorWeights {
            wavelengths: rows.iter().map(|r| r[0] * 1e-3).collect(),
            weights: rows
                .iter()
                .map(|r| [k * r[4] * r[1], k * r[4] * r[2], k * r[4] * r[3]])
                .collect(),
        }
    }

    /// The vacuum wavelengths (µm) at which a spectrum is needed, increasing.
    pub fn wavelengths(&self) -> &[f64] {
        &self.wavelengths
    }

    /// XYZ of a radiance factor `β(λ)` given at [`ColorWeights::wavelengths`].
    ///
    /// # Panics
    /// If `beta` has another length than the wavelengths.
    pub fn xyz_of_radiance_factor(&self, beta: &[f64]) -> Xyz {
        assert_eq!(beta.len(), self.weights.len(), "one value per wavelength");
        let mut xyz = [0.0; 3];
        for (w, b) in self.weights.iter().zip(beta) {
            for (acc, wc) in xyz.iter_mut().zip(w) {
                *acc += wc * b;
            }
        }
        Xyz {
            x: xyz[0],
            y: xyz[1],
            z: xyz[2],
        }
    }

    /// XYZ of the perfect white diffuser (radiance factor 1 at every wavelength), the white
    /// of [`Xyz::lab`] for these weights: `Y = 100`.
    pub fn white(&self) -> Xyz {
        self.xyz_of_radiance_factor(&vec![1.0; self.weights.len()])
    }

    /// XYZ of a BRDF `f(λ)` (sr⁻¹) given at [`ColorWeights::wavelengths`]: the radiance
    /// factor `π f`.
    ///
    /// # Panics
    /// If `brdf` has another length than the wavelengths.
    pub fn xyz_of_brdf(&self, brdf: &[f64]) -> Xyz {
        let beta: Vec<f64> = brdf.iter().map(|f| std::f64::consts::PI * f).collect();
        self.xyz_of_radiance_factor(&beta)
    }
}

impl Xyz {
    /// The chromaticity `(x, y) = (X, Y)/(X + Y + Z)`.
    pub fn chromaticity(&self) -> (f64, f64) {
        let sum = self.x + self.y + self.z;
        (self.x / sum, self.y / sum)
    }

    /// CIE 1976 L*a*b* relative to the white `white` (module docs).
    pub fn lab(&self, white: &Xyz) -> Lab {
        fn f(t: f64) -> f64 {
            const D: f64 = 6.0 / 29.0;
            if t > D * D * D {
                t.cbrt()
            } else {
                t / (3.0 * D * D) + 4.0 / 29.0
            }
        }
        let (fx, fy, fz) = (
            f(self.x / white.x),
            f(self.y / white.y),
            f(self.z / white.z),
        );
        Lab {
            l: 116.0 * fy - 16.0,
            a: 500.0 * (fx - fy),
            b: 200.0 * (fy - fz),
        }
    }

    /// The sRGB colour (module docs).
    pub fn srgb(&self) -> Srgb {
        let (x, y, z) = (self.x / 100.0, self.y / 100.0, self.z / 100.0);
        let linear = [
            3.2406 * x - 1.5372 * y - 0.4986 * z,
            -0.9689 * x + 1.8758 * y + 0.0415 * z,
            0.0557 * x - 0.2040 * y + 1.0570 * z,
        ];
        Srgb {
            linear,
            encoded: linear.map(srgb_encode),
        }
    }
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear component, clipped to `[0, 1]`
/// first: `12.92 c` for `c ≤ 0.0031308`, `1.055 c^{1/2.4} − 0.055` above.
pub fn srgb_encode(c: f64) -> f64 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: &ColorWeights, beta: f64) -> Xyz {
        w.xyz_of_radiance_factor(&vec![beta; w.wavelengths().len()])
    }

    #[test]
    fn the_cie_table_covers_380_to_780_nm_every_5_nm() {
        let rows = cie_rows();
        assert_eq!(rows.len(), 81);
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r[0], 380.0 + 5.0 * i as f64);
        }
        // D65 is normalized to 100 at 560 nm; ȳ peaks at 1 at 555 nm.
        assert_eq!(rows[36][4], 100.0);
        assert_eq!(rows[35][2], 1.0);
    }

    #[test]
    fn the_perfect_white_diffuser_has_the_white_point_of_d65() {
        let w = ColorWeights::d65(Step::Nm5);
        let white = flat(&w, 1.0);
        assert!((white.y - 100.0).abs() < 1e-12);
        // The usually quoted (95.047, 100, 108.883), to the precision of 5 nm sums over
        // 380–780 nm.
        assert!((white.x - 95.047).abs() < 0.01, "X = {}", white.x);
        assert!((white.z - 108.883).abs() < 0.01, "Z = {}", white.z);
        let (x, y) = white.chromaticity();
        assert!(
            (x - 0.3127).abs() < 1e-4 && (y - 0.3290).abs() < 1e-4,
            "({x}, {y})"
        );
        let rgb = white.srgb();
        for c in rgb.linear {
            assert!((c - 1.0).abs() < 1e-3, "{rgb:?}");
        }
        for c in rgb.encoded {
            assert!((c - 1.0).abs() < 1e-3, "{rgb:?}");
        }
        // The 10 nm sums move the white point by less than 0.03 %.
        let coarse = flat(&ColorWeights::d65(Step::Nm10), 1.0);
        assert!((coarse.y - 100.0).abs() < 1e-12);
        assert!((coarse.x / white.x - 1.0).abs() < 3e-4 && (coarse.z / white.z - 1.0).abs() < 1e-3);
    }

    #[test]
    fn a_grey_has_the_chromaticity_of_the_illuminant_and_its_reflectance_as_luminance() {
        let w = ColorWeights::d65(Step::Nm5);
        let (white, grey) = (flat(&w, 1.0), flat(&w, 0.18));
        assert!((grey.y - 18.0).abs() < 1e-12);
        let ((xw, yw), (xg, yg)) = (white.chromaticity(), grey.chromaticity());
        assert!((xw - xg).abs() < 1e-15 && (yw - yg).abs() < 1e-15);
        // Mid grey: sRGB 0.18 linear encodes to 0.4614.
        for c in grey.srgb().encoded {
            assert!((c - 0.4614).abs() < 1e-3, "{c}");
        }
        // A BRDF of ρ/π is a radiance factor ρ.
        let brdf = w.xyz_of_brdf(&vec![0.18 / std::f64::consts::PI; w.wavelengths().len()]);
        assert!((brdf.y - 18.0).abs() < 1e-12);
    }

    #[test]
    fn the_colour_matching_functions_have_equal_areas() {
        // The CIE 1931 system puts the equal-energy white at x = y = 1/3.
        let rows = cie_rows();
        let sums: Vec<f64> = (1..4).map(|c| rows.iter().map(|r| r[c]).sum()).collect();
        for s in &sums {
            assert!((s / sums[1] - 1.0).abs() < 1e-5, "{sums:?}");
        }
    }

    #[test]
    fn the_srgb_primaries_have_their_standard_chromaticities() {
        // M⁻¹ applied to unit R, G, B: chromaticities (0.64, 0.33), (0.30, 0.60),
        // (0.15, 0.06) of IEC 61966-2-1.
        let m = nalgebra::Matrix3::new(
            3.2406, -1.5372, -0.4986, -0.9689, 1.8758, 0.0415, 0.0557, -0.2040, 1.0570,
        );
        let inv = m.try_inverse().unwrap();
        for (col, (x, y)) in [(0, (0.64, 0.33)), (1, (0.30, 0.60)), (2, (0.15, 0.06))] {
            let c = inv.column(col);
            let xyz = Xyz {
                x: c[0],
                y: c[1],
                z: c[2],
            };
            let (cx, cy) = xyz.chromaticity();
            assert!(
                (cx - x).abs() < 2e-4 && (cy - y).abs() < 2e-4,
                "{col}: ({cx}, {cy})"
            );
        }
    }

    #[test]
    fn the_srgb_transfer_function_is_continuous_and_clips() {
        let t = 0.003_130_8;
        assert!((srgb_encode(t) - srgb_encode(t * (1.0 + 1e-12))).abs() < 1e-6);
        assert_eq!(srgb_encode(-0.2), 0.0);
        assert_eq!(srgb_encode(3.0), srgb_encode(1.0));
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-15);
        assert!((srgb_encode(0.5) - 0.735_356_983).abs() < 1e-8);
    }

    #[test]
    fn lab_of_the_white_is_100_0_0_and_of_a_grey_has_no_chroma() {
        let w = ColorWeights::d65(Step::Nm5);
        let white = w.white();
        let lab = white.lab(&white);
        assert!((lab.l - 100.0).abs() < 1e-12 && lab.a.abs() < 1e-12 && lab.b.abs() < 1e-12);
        // 18 % grey: L* = 116 · 0.18^{1/3} − 16 = 49.496.
        let grey = flat(&w, 0.18).lab(&white);
        assert!((grey.l - 49.496).abs() < 1e-3 && grey.a.abs() < 1e-12 && grey.b.abs() < 1e-12);
        // Below (6/29)³ the linear branch: L* = 903.3 Y/Yn.
        let dark = flat(&w, 0.001).lab(&white);
        assert!((dark.l - 0.9033).abs() < 1e-3, "{dark:?}");
    }

    #[test]
    fn a_red_spectrum_is_red() {
        // Reflecting only above 600 nm.
        let w = ColorWeights::d65(Step::Nm5);
        let beta: Vec<f64> = w
            .wavelengths()
            .iter()
            .map(|&l| if l > 0.6 { 0.8 } else { 0.04 })
            .collect();
        let xyz = w.xyz_of_radiance_factor(&beta);
        let rgb = xyz.srgb().encoded;
        assert!(rgb[0] > 0.7 && rgb[1] < 0.5 && rgb[2] < 0.5, "{rgb:?}");
        let lab = xyz.lab(&w.white());
        assert!(lab.a > 40.0 && lab.b > 20.0, "{lab:?}");
    }
}
