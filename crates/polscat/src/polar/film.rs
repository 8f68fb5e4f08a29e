//! Amplitude coefficients of an interface coated with a stack of thin films
//! (THEORY.md Sec. 14), by characteristic matrices.
//!
//! Light in an incident medium of real index `n₀` meets, at angle `θ₀`, a stack of films
//! (complex index `n_j + i k_j`, thickness `d_j`, counted from the incident side) on a
//! substrate of index `n_s`. With the conserved `σ = n₀ sin θ₀` and
//! `cos θ_j = sqrt(1 − (σ/n_j)²)` (principal root),
//!
//! ```text
//! δ_j = 2π n_j d_j cos θ_j / λ,   η_j = n_j cos θ_j (s)  or  n_j / cos θ_j (p)
//! (B, C)ᵀ = Π_j [[cos δ_j, −i sin δ_j / η_j], [−i η_j sin δ_j, cos δ_j]] · (1, η_s)ᵀ
//! r = (η₀ B − C)/(η₀ B + C),   t = 2 η₀ / (η₀ B + C)
//! ```
//!
//! and, in THEORY.md Sec. 1's sign convention, `r_s = r`, `t_s = t`, `r_p = −r`,
//! `t_p = t cos θ₀ / cos θ_s`. With no films these are Sec. 1's Fresnel coefficients
//! ([`fresnel_coefficients`](super::fresnel_coefficients)).
//!
//! For p the admittances `n/cos θ` are singular at grazing incidence or exit; the code
//! multiplies `(B, C)` by `cos θ_s` and `η₀` by `cos θ₀` (which leaves `r` unchanged and
//! turns `t cos θ₀/cos θ_s` into `2 n₀ cos θ₀ / (n₀ B' + cos θ₀ C')`), and writes the film
//! element `η_j sin δ_j = n_j (2π n_j d_j/λ) sin δ_j/δ_j`, so every coefficient stays
//! finite up to and through the critical angle of the substrate or of a film.
//!
//! Films are listed as grown on the binder (the first touches the binder, the last faces
//! the air), as `films = [...]` lists them: light from the air meets them in reverse order
//! ([`Coating::from_air`]), light from the binder in the listed order
//! ([`Coating::from_binder`]).

use std::f64::consts::PI;
use std::sync::Arc;

use super::fresnel::{gauss_legendre_panels, principal_sqrt};
use super::{Complex, Fresnel};

/// One thin film: complex refractive index `n + ik` and thickness in µm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Film {
    /// Complex refractive index `n + ik` (`k ≥ 0` absorbs).
    pub n: Complex,
    /// Physical thickness, µm.
    pub thickness: f64,
}

/// The error of building a [`Coating`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoatingError {
    /// The wavelength is not positive and finite.
    #[error("wavelength must be positive and finite, got {0} µm")]
    Wavelength(f64),
    /// The binder index has a non-positive or non-finite real part, or a negative or
    /// non-finite imaginary part.
    #[error("binder index must have a positive real part and k ≥ 0, got {0}")]
    Binder(Complex),
    /// A film's index has a non-positive real part or a negative imaginary part.
    #[error("film {index}: index must have a positive real part and k ≥ 0, got {n}")]
    FilmIndex {
        /// Position of the film in the list (0 touches the binder).
        index: usize,
        /// The rejected index.
        n: Complex,
    },
    /// A film's thickness is negative or not finite.
    #[error("film {index}: thickness must be ≥ 0 and finite, got {thickness} µm")]
    FilmThickness {
        /// Position of the film in the list (0 touches the binder).
        index: usize,
        /// The rejected thickness.
        thickness: f64,
    },
}

/// A film prepared for one wavelength: its index, `n²`, and the phase thickness
/// `β = 2π n d / λ` (so that `δ = β cos θ`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Layer {
    n: Complex,
    n2: Complex,
    beta: Complex,
}

/// A binder/air interface coated with thin films, at one vacuum wavelength; immutable once
/// built. Everything that does not depend on the angle is computed once, so a scan reuses
/// it: the layers' constants, and the coefficients from the air tabulated against `cos ι`
/// ([`Coating::from_air`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Coating {
    binder: Complex,
    wavelength: f64,
    /// As grown on the binder: `layers[0]` touches the binder.
    layers: Vec<Layer>,
    /// The coefficients from the air against `cos ι`, when films make them costly and they
    /// interpolate to [`TABLE_TOLERANCE`].
    table: Option<Arc<AmplitudeTable>>,
}

/// The largest difference of an amplitude interpolated by [`Coating::from_air`] from its
/// characteristic-matrix value.
pub const TABLE_TOLERANCE: f64 = 1e-12;

impl Coating {
    /// A binder of index `binder` (complex allowed) coated with `films` (listed as grown
    /// on the binder), at vacuum wavelength `wavelength` (µm).
    ///
    /// # Errors
    /// [`CoatingError`] for a non-physical wavelength, index or thickness.
    ///
    /// # Examples
    /// ```
    /// use polscat::polar::{Coating, Complex, Film};
    /// // A quarter-wave MgF2-like layer on glass at 550 nm.
    /// let film = Film { n: Complex::new(1.38, 0.0), thickness: 0.55 / (4.0 * 1.38) };
    /// let c = Coating::new(Complex::new(1.5, 0.0), &[film], 0.55).unwrap();
    /// let r = c.from_air(1.0).r_s.norm_sqr();
    /// let want = ((1.5 - 1.38f64 * 1.38) / (1.5 + 1.38 * 1.38)).powi(2);
    /// assert!((r - want).abs() < 1e-15);
    /// ```
    pub fn new(binder: Complex, films: &[Film], wavelength: f64) -> Result<Self, CoatingError> {
        if !(wavelength > 0.0 && wavelength.is_finite()) {
            return Err(CoatingError::Wavelength(wavelength));
        }
        if !(binder.re > 0.0 && binder.re.is_finite() && binder.im >= 0.0 && binder.im.is_finite())
        {
            return Err(CoatingError::Binder(binder));
        }
        let layers = films
            .iter()
            .enumerate()
            .map(|(index, f)| {
                if !(f.n.re > 0.0 && f.n.re.is_finite() && f.n.im >= 0.0 && f.n.im.is_finite()) {
                    return Err(CoatingError::FilmIndex { index, n: f.n });
                }
                if !(f.thickness >= 0.0 && f.thickness.is_finite()) {
                    return Err(CoatingError::FilmThickness {
                        index,
                        thickness: f.thickness,
                    });
                }
                Ok(Layer {
                    n: f.n,
                    n2: f.n * f.n,
                    beta: 2.0 * PI * f.thickness / wavelength * f.n,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut coating = Coating {
            binder,
            wavelength,
            layers,
            table: None,
        };
        coating.table = AmplitudeTable::build(&coating).map(Arc::new);
        Ok(coating)
    }

    /// The binder index.
    pub fn binder(&self) -> Complex {
        self.binder
    }

    /// The vacuum wavelength, µm.
    pub fn wavelength(&self) -> f64 {
        self.wavelength
    }

    /// Whether there are no films (the coefficients are then Sec. 1's Fresnel ones).
    pub fn is_bare(&self) -> bool {
        self.layers.is_empty()
    }

    /// Whether the binder and every film are lossless (real indices).
    pub fn is_lossless(&self) -> bool {
        self.binder.im == 0.0 && self.layers.iter().all(|l| l.n.im == 0.0)
    }

    /// Coefficients for light in the air (index 1) striking the coated binder at local
    /// angle `ι` (`cos ι ∈ [0, 1]`): the films are met from the last to the first.
    /// `cos_iota_t` is the cosine of the angle in the binder.
    ///
    /// With films, the amplitudes are interpolated in a table against `cos ι` built at
    /// construction (six-point Lagrange interpolation on a uniform grid, as fine as needed for
    /// [`TABLE_TOLERANCE`], checked between every pair of nodes), which costs a fraction
    /// of the characteristic matrices; where the table would need more than 4097 nodes
    /// (stacks tens of wavelengths thick), or the binder is a real index below 1 (whose
    /// critical angle makes the amplitudes non-analytic in `cos ι`), they are computed
    /// directly ([`Coating::from_air_exact`]).
    #[inline]
    pub fn from_air(&self, cos_iota: f64) -> Fresnel {
        match &self.table {
            Some(table) => table.eval(cos_iota, self.binder * self.binder),
            None => self.from_air_exact(cos_iota),
        }
    }

    /// [`Coating::from_air`] by the characteristic matrices, without the table.
    #[inline]
    pub fn from_air_exact(&self, cos_iota: f64) -> Fresnel {
        stack(
            1.0,
            cos_iota,
            self.layers.iter(),
            self.binder,
            self.binder * self.binder,
        )
    }

    /// Coefficients for light in the binder striking the coated surface from below at
    /// local angle `ι` (`cos ι ∈ [0, 1]`): the films are met in the listed order, the exit
    /// medium is the air. Complex beyond the critical angle; `cos_iota_t` is the cosine of
    /// the angle in the air (imaginary, `Im > 0`, for an evanescent wave).
    ///
    /// # Panics
    /// Debug builds assert that the binder is real (light cannot propagate inside an
    /// absorbing incident medium).
    #[inline]
    pub fn from_binder(&self, cos_iota: f64) -> Fresnel {
        debug_assert!(
            self.binder.im == 0.0,
            "internal incidence needs a real binder"
        );
        stack(
            self.binder.re,
            cos_iota,
            self.layers.iter().rev(),
            Complex::new(1.0, 0.0),
            Complex::new(1.0, 0.0),
        )
    }

    /// The hemispherically weighted internal reflectance of the coated surface for light
    /// inside a real binder of index `n > 1`,
    /// `R = ∫₀^{π/2} ½(|r_s(θ')|² + |r_p(θ')|²) 2 cos θ' sin θ' dθ'` with the coefficients
    /// of [`Coating::from_binder`] (THEORY.md Secs. 5 and 14).
    ///
    /// Below the critical angle the integral runs over the air angle `θ_t`
    /// (`sin θ' = sin θ_t/n`, weight `2 sin θ_t cos θ_t/n²`); beyond it over `φ ∈ [0, π/2]`
    /// with `Im cos θ_t = √(n² − 1) sin φ` and `n cos θ' = √(n² − 1) cos φ` (weight
    /// `2 (n² − 1) sin φ cos φ / n²`). Both integrands are analytic on their closed
    /// intervals (the amplitudes depend on the films' cosines only through even functions),
    /// and Gauss–Legendre panels (more
    /// for optically thick stacks, whose reflectance oscillates with angle) integrate them
    /// to rounding. Without films this is
    /// [`internal_diffuse_reflectance`](super::internal_diffuse_reflectance).
    ///
    /// # Panics
    /// If the binder is not real with `n > 1`.
    pub fn internal_diffuse_reflectance(&self) -> f64 {
        let n = self.binder.re;
        assert!(
            self.binder.im == 0.0 && n > 1.0,
            "internal reflectance needs a real binder index above 1"
        );
        let refl = |cos_inside: f64| {
            let f = self.from_binder(cos_inside);
            0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr())
        };
        // Optical path of the stack in wavelengths sets the number of fringes over angle.
        let optical: f64 = self.layers.iter().map(|l| l.beta.norm()).sum::<f64>() / (2.0 * PI);
        let panels = 2 + (4.0 * optical).ceil() as usize;
        let n2 = n * n;
        let below = gauss_legendre_panels(
            |theta_t: f64| {
                let sin_t = theta_t.sin();
                let s_in = sin_t / n;
                let cos_in = (1.0 - s_in * s_in).sqrt();
                refl(cos_in) * 2.0 * sin_t * theta_t.cos() / n2
            },
            0.0,
            std::f64::consts::FRAC_PI_2,
            panels,
        );
        let beyond = if self.is_lossless() {
            // Total reflection: |r_s| = |r_p| = 1 at every angle past the critical one.
            1.0 - 1.0 / n2
        } else {
            // κ = √(n²−1) sin φ and n cos θ' = √(n²−1) cos φ: both analytic in φ.
            let root = (n2 - 1.0).sqrt();
            gauss_legendre_panels(
                |phi: f64| {
                    let (sin_phi, cos_phi) = phi.sin_cos();
                    refl(root * cos_phi / n) * 2.0 * (n2 - 1.0) * sin_phi * cos_phi / n2
                },
                0.0,
                std::f64::consts::FRAC_PI_2,
                panels,
            )
        };
        below + beyond
    }
}

/// `K` smooth functions on `[0, 1]` tabulated at `x = k/M`, `k = 0..=M`, and interpolated
/// by six-point Lagrange polynomials (error `O(M⁻⁶)`); the grid is refined from 256 to
/// 4096 cells until the interpolant is within a tolerance of the functions midway between
/// all nodes, where the interpolation error peaks.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LagrangeTable<const K: usize> {
    cells: usize,
    nodes: Vec<[f64; K]>,
}

impl<const K: usize> LagrangeTable<K> {
    const MIN_CELLS: usize = 256;
    const MAX_CELLS: usize = 4096;

    /// The table of `f`, or `None` when 4096 cells do not bring the interpolant within
    /// `tolerance / 10` of `f` at the cell midpoints.
    pub(crate) fn build(f: impl Fn(f64) -> [f64; K], tolerance: f64) -> Option<Self> {
        let mut cells = Self::MIN_CELLS;
        while cells <= Self::MAX_CELLS {
            let nodes = (0..=cells).map(|k| f(k as f64 / cells as f64)).collect();
            let table = LagrangeTable { cells, nodes };
            let worst = (0..cells)
                .map(|k| {
                    let x = (k as f64 + 0.5) / cells as f64;
                    let (got, want) = (table.eval(x), f(x));
                    got.iter()
                        .zip(&want)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max);
            if worst <= 0.1 * tolerance {
                return Some(table);
            }
            cells *= 2;
        }
        None
    }

    /// The interpolated functions at `x` (clamped to `[0, 1]`).
    #[inline]
    pub(crate) fn eval(&self, x: f64) -> [f64; K] {
        let x = x.clamp(0.0, 1.0) * self.cells as f64;
        // Six nodes around the cell of x, shifted inwards at the ends; Lagrange weights
        // w_k = Π_{j≠k} (s − j)/(k − j).
        let base = (x as usize).saturating_sub(2).min(self.cells - 5);
        let s = x - base as f64;
        let d = [s, s - 1.0, s - 2.0, s - 3.0, s - 4.0, s - 5.0];
        // Products of the d_j before and after each node: 8 multiplications, no division.
        let (l2, l3) = (d[0] * d[1], d[0] * d[1] * d[2]);
        let l4 = l3 * d[3];
        let (r3, r2) = (d[4] * d[5], d[3] * d[4] * d[5]);
        let r1 = d[2] * r2;
        const C: [f64; 6] = [
            -1.0 / 120.0,
            1.0 / 24.0,
            -1.0 / 12.0,
            1.0 / 12.0,
            -1.0 / 24.0,
            1.0 / 120.0,
        ];
        let w = [
            C[0] * d[1] * r1,
            C[1] * d[0] * r1,
            C[2] * l2 * r2,
            C[3] * l3 * r3,
            C[4] * l4 * d[5],
            C[5] * l4 * d[4],
        ];
        let mut v = [0.0; K];
        for (row, wk) in self.nodes[base..base + 6].iter().zip(w) {
            for (acc, y) in v.iter_mut().zip(row) {
                *acc += wk * y;
            }
        }
        v
    }
}

/// The coefficients from the air of a coated binder against `cos ι`: the real and
/// imaginary parts of `r_s, r_p, t_s, t_p`.
#[derive(Clone, Debug, PartialEq)]
struct AmplitudeTable(LagrangeTable<8>);

impl AmplitudeTable {
    /// The table of a coating's coefficients from the air, or `None` when there are no
    /// films, when the binder is real with index below 1, or when 4096 cells do not reach
    /// [`TABLE_TOLERANCE`].
    fn build(coating: &Coating) -> Option<Self> {
        if coating.layers.is_empty() || (coating.binder.im == 0.0 && coating.binder.re < 1.0) {
            return None;
        }
        LagrangeTable::build(
            |c| {
                let f = coating.from_air_exact(c);
                [
                    f.r_s.re, f.r_s.im, f.r_p.re, f.r_p.im, f.t_s.re, f.t_s.im, f.t_p.re, f.t_p.im,
                ]
            },
            TABLE_TOLERANCE,
        )
        .map(AmplitudeTable)
    }

    /// The interpolated coefficients at `cos ι` (clamped to `[0, 1]`); `n2` is the
    /// binder's `n²`, for the exact `cos ι_t`.
    #[inline]
    fn eval(&self, cos_iota: f64, n2: Complex) -> Fresnel {
        let c = cos_iota.clamp(0.0, 1.0);
        let v = self.0.eval(c);
        Fresnel {
            r_s: Complex::new(v[0], v[1]),
            r_p: Complex::new(v[2], v[3]),
            t_s: Complex::new(v[4], v[5]),
            t_p: Complex::new(v[6], v[7]),
            cos_iota_t: cos_in_layer(1.0 - c * c, n2),
        }
    }
}

/// `√(1 − σ²/n²)` by the principal root, with a signed zero imaginary part made `+0` so
/// that past a critical angle the root is `+i√|·|` (a wave evanescent away from the
/// interface).
#[inline]
fn cos_in_layer(sigma2: f64, n2: Complex) -> Complex {
    if n2.im == 0.0 {
        // A real index: real arithmetic, and +i√ past the critical angle.
        let z = 1.0 - sigma2 / n2.re;
        return if z >= 0.0 {
            Complex::new(z.sqrt(), 0.0)
        } else {
            Complex::new(0.0, (-z).sqrt())
        };
    }
    let z = Complex::new(1.0, 0.0) - sigma2 / n2;
    let z = if z.im == 0.0 {
        Complex::new(z.re, 0.0)
    } else {
        z
    };
    principal_sqrt(z)
}

/// `sin z / z`, 1 at 0.
#[inline]
fn sinc(z: Complex, sin_z: Complex) -> Complex {
    if z.norm_sqr() < 1e-16 {
        1.0 - z * z / 6.0
    } else {
        sin_z / z
    }
}

/// The characteristic-matrix coefficients, for real incident index `n0` at `cos θ₀`,
/// films listed from the substrate side (the product `M₁ M₂ … M_N (1, η_s)` is built by
/// applying `M_N`, next to the substrate, first), substrate index `ns` (and `ns²`).
#[inline]
fn stack<'a>(
    n0: f64,
    cos0: f64,
    from_substrate: impl Iterator<Item = &'a Layer>,
    ns: Complex,
    ns2: Complex,
) -> Fresnel {
    let sin2 = (1.0 - cos0 * cos0).max(0.0);
    let sigma2 = n0 * n0 * sin2;
    let cos_s = cos_in_layer(sigma2, ns2);
    let ci = Complex::new(cos0, 0.0);
    let i = Complex::new(0.0, 1.0);
    // M = [[cos δ, b], [c, cos δ]] with b = −i sin δ/η, c = −i η sin δ, applied to the
    // 2-vector from the substrate up.
    let mut s_vec = (Complex::new(1.0, 0.0), ns * cos_s);
    // p: (B', C') = cos θ_s (B, C) = Π M (cos θ_s, n_s).
    let mut p_vec = (cos_s, ns);
    // Opaque films would overflow cos δ and sin δ (|·| ~ e^{Im δ}/2); their matrices are
    // scaled by e^{−Im δ}, which leaves r unchanged, and t is divided by the product of the
    // scales at the end (it underflows to 0 for an opaque stack).
    let mut log_scale = 0.0;
    for l in from_substrate {
        let cos_j = cos_in_layer(sigma2, l.n2);
        let delta = l.beta * cos_j;
        let (sin_d, cos_d) = if delta.im > OPAQUE {
            log_scale += delta.im;
            // e^{iδ − Im δ} = e^{i Re δ − 2 Im δ}, e^{−iδ − Im δ} = e^{−i Re δ}.
            let up = Complex::from_polar((-2.0 * delta.im).exp(), delta.re);
            let down = Complex::from_polar(1.0, -delta.re);
            ((up - down) / (2.0 * i), 0.5 * (up + down))
        } else {
            (delta.sin(), delta.cos())
        };
        // With η = n cos θ (s) or n/cos θ (p), the quotients by cos θ are written with
        // sinc δ = sin δ/δ, finite where a film's cos θ vanishes.
        let beta_sinc = l.beta * sinc(delta, sin_d);
        let b_s = -i * beta_sinc / l.n;
        let c_s = -i * l.n * cos_j * sin_d;
        let b_p = -i * sin_d * cos_j / l.n;
        let c_p = -i * l.n * beta_sinc;
        s_vec = (
            cos_d * s_vec.0 + b_s * s_vec.1,
            c_s * s_vec.0 + cos_d * s_vec.1,
        );
        p_vec = (
            cos_d * p_vec.0 + b_p * p_vec.1,
            c_p * p_vec.0 + cos_d * p_vec.1,
        );
    }
    let eta0_s = n0 * ci;
    let den_s = eta0_s * s_vec.0 + s_vec.1;
    // p, multiplied through by cos θ₀: η₀ cos θ₀ = n₀.
    let (bp, cp) = (n0 * p_vec.0, ci * p_vec.1);
    let den_p = bp + cp;
    let t_scale = if log_scale > 0.0 {
        (-log_scale).exp()
    } else {
        1.0
    };
    Fresnel {
        r_s: (eta0_s * s_vec.0 - s_vec.1) / den_s,
        t_s: 2.0 * eta0_s / den_s * t_scale,
        r_p: -(bp - cp) / den_p,
        t_p: 2.0 * n0 * ci / den_p * t_scale,
        cos_iota_t: cos_s,
    }
}

/// `Im δ` beyond which a film's matrix is computed scaled by `e^{−Im δ}`.
const OPAQUE: f64 = 30.0;

#[cfg(test)]
mod tests;
