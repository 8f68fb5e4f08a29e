//! Volume scattering beneath a smooth interface: single scattering (THEORY.md Sec. 4) and
//! totally diffuse scattering (Sec. 5).

use super::coated::{coated_surface, require_critical_angle};
use super::{Component, Mechanism};
use crate::config::spec::range::UNIT;
use crate::config::spec::shared::{ALBEDO, FILMS, G, N, PHASE, WEIGHT};
use crate::config::{ComponentSpec, Default, Dispersion, ParamError, ParamKind, ParamSpec, Params};
use crate::geometry::{Geometry, Mode};
use crate::phase::{PhaseFunction, PhaseKind, RAYLEIGH_NORM};
use crate::polar::{
    internal_diffuse_reflectance, mueller_of_real_jones, Film, Interface, Mueller, RealInterface,
    RealJones, SpBasis, Vec3,
};
use std::f64::consts::PI;

/// Refraction of an external direction at polar angle `θ` into the binder through the smooth
/// surface, and its transmission amplitudes from air at that angle.
#[derive(Clone, Copy, Debug)]
struct Refracted {
    /// `sin θ` outside (NaN when built by [`Refracted::from_cos`]).
    sin_out: f64,
    /// `cos θ` outside.
    cos_out: f64,
    /// `cos θ'` inside, `sqrt(1 − sin²θ/n²)`.
    cos_in: f64,
    t_s: f64,
    t_p: f64,
}

impl Refracted {
    /// `None` when no real refracted ray exists (only possible for `n < 1`).
    #[inline]
    fn new(theta: f64, surface: &RealInterface) -> Option<Self> {
        let (sin, cos) = theta.sin_cos();
        if sin > surface.n() {
            return None;
        }
        let (t_s, t_p, cos_in) = surface.transmission(cos);
        Some(Refracted {
            sin_out: sin,
            cos_out: cos,
            cos_in,
            t_s,
            t_p,
        })
    }

    /// As [`Refracted::new`] from `cos θ` alone (the sine is not needed by the
    /// depolarizing models, and one cosine is cheaper than a sine and a cosine).
    #[inline]
    fn from_cos(cos: f64, surface: &RealInterface) -> Option<Self> {
        let n = surface.n();
        if n < 1.0 && 1.0 - cos * cos > n * n {
            return None;
        }
        let (t_s, t_p, cos_in) = surface.transmission(cos);
        Some(Refracted {
            sin_out: f64::NAN,
            cos_out: cos,
            cos_in,
            t_s,
            t_p,
        })
    }

    /// First row of `M(diag(t_s, t_p))`: `(½(t_s²+t_p²), ½(t_s²−t_p²))`; for a diagonal
    /// real Jones matrix it is also the first column.
    #[inline]
    fn intensity_pair(&self) -> (f64, f64) {
        let (a, b) = (self.t_s * self.t_s, self.t_p * self.t_p);
        (0.5 * (a + b), 0.5 * (a - b))
    }
}

/// A Mueller matrix whose only non-zero elements are the top-left 2×2 block
/// `scale · (a_s, b_s)ᵀ (a_i, b_i)`: what a depolarizing interior leaves between two
/// diagonal Fresnel transmissions.
#[inline]
fn depolarized_block(scale: f64, out: (f64, f64), inc: (f64, f64)) -> Mueller {
    let mut m = Mueller::zeros();
    m[(0, 0)] = scale * out.0 * inc.0;
    m[(0, 1)] = scale * out.0 * inc.1;
    m[(1, 0)] = scale * out.1 * inc.0;
    m[(1, 1)] = scale * out.1 * inc.1;
    m
}

/// Single scattering by pigment beneath a smooth binder surface (THEORY.md Sec. 4),
/// SCATMECH's `First_Diffuse_BRDF_Model`:
/// `F = ω c_i' c_s' / (cos θi cos θs (c_i' + c_s')) · M(T(θs)) R_out P R_in M(T(θi))`.
#[derive(Clone, Debug, PartialEq)]
pub struct SingleScatter {
    /// The smooth binder surface, of real index.
    surface: RealInterface,
    /// The surface coated with films, whose complex amplitudes replace the bare ones.
    coated: Option<Interface>,
    phase: PhaseFunction,
    albedo: f64,
}

impl Mechanism for SingleScatter {
    const SPEC: ComponentSpec = ComponentSpec {
        type_name: "single-scatter",
        doc: "single volume scattering by pigment beneath a smooth surface (THEORY Sec. 4)",
        modes: &[Mode::Reflection],
        params: &[N, G, PHASE, ALBEDO, FILMS, WEIGHT],
        build: |p| Ok(Component::SingleScatter(SingleScatter::from_params(p)?)),
    };

    fn from_params(p: &Params<'_>) -> Result<Self, ParamError> {
        SingleScatter::new(p.number("n")?, p.phase()?, p.number("albedo")?)?
            .with_films(&p.films()?, p.wavelength())
    }

    #[inline]
    fn evaluate(&self, g: &Geometry, _: Mode) -> Mueller {
        self.mueller(g)
    }
}

impl SingleScatter {
    /// Binder index `n` (real), phase function, single-scattering albedo `ω ∈ [0, 1]`.
    ///
    /// # Errors
    /// [`ParamError`] naming `n` or `albedo` when it is out of range.
    pub fn new(n: f64, phase: PhaseFunction, albedo: f64) -> Result<Self, ParamError> {
        Ok(SingleScatter {
            surface: RealInterface::new(Self::SPEC.check("n", n)?),
            coated: None,
            phase,
            albedo: Self::SPEC.check("albedo", albedo)?,
        })
    }

    /// The same model beneath the surface coated with `films` (listed as grown on the
    /// binder) at vacuum wavelength `wavelength` (µm), THEORY.md Sec. 14.
    ///
    /// # Errors
    /// [`ParamError`] naming `films` for a non-physical film or wavelength.
    pub fn with_films(self, films: &[Film], wavelength: f64) -> Result<Self, ParamError> {
        Ok(SingleScatter {
            coated: coated_surface(self.surface.n(), films, wavelength)?,
            ..self
        })
    }

    /// The BRDF (sr⁻¹); zero where a direction cannot enter the binder.
    #[inline]
    pub fn mueller(&self, g: &Geometry) -> Mueller {
        if let Some(coated) = &self.coated {
            return super::coated::single_scatter(coated, &self.phase, self.albedo, g);
        }
        let n = self.surface.n();
        let (Some(inc), Some(out)) = (
            Refracted::new(g.theta_i, &self.surface),
            Refracted::new(g.theta_s, &self.surface),
        ) else {
            return Mueller::zeros();
        };
        if inc.cos_in + out.cos_in == 0.0 {
            // Both rays refracted exactly along the surface (the critical angle of n < 1):
            // c_i' c_s'/(c_i' + c_s') → 0.
            return Mueller::zeros();
        }
        let scale = self.albedo * inc.cos_in * out.cos_in
            / (inc.cos_out * out.cos_out * (inc.cos_in + out.cos_in));
        let (sin_i, sin_s) = (inc.sin_out, out.sin_out);
        let k_in = Vec3::new(sin_i / n, 0.0, -inc.cos_in);
        let (sp, cp) = g.phi_s.sin_cos();
        let k_out = Vec3::new(sin_s * cp / n, sin_s * sp / n, out.cos_in);
        match self.phase.kind {
            PhaseKind::Hg => {
                let p = self.phase.hg.eval(k_in.dot(&k_out).clamp(-1.0, 1.0));
                depolarized_block(scale * p, out.intensity_pair(), inc.intensity_pair())
            }
            PhaseKind::RayleighHg | PhaseKind::Rayleigh => {
                let (b_in, b_out) = (SpBasis::of(&k_in), SpBasis::of(&k_out));
                let (inner, c) = PhaseFunction::rayleigh_jones(&k_in, &b_in, &k_out, &b_out);
                // diag(t_s, t_p)(θs) · inner · diag(t_s, t_p)(θi)
                let j = RealJones::new(
                    out.t_s * inner[(0, 0)] * inc.t_s,
                    out.t_s * inner[(0, 1)] * inc.t_p,
                    out.t_p * inner[(1, 0)] * inc.t_s,
                    out.t_p * inner[(1, 1)] * inc.t_p,
                );
                // The factor of M(J) in the phase matrix (THEORY.md Sec. 3).
                let p = if self.phase.kind == PhaseKind::Rayleigh {
                    RAYLEIGH_NORM
                } else {
                    self.phase.hg.eval(c) * 2.0 / (1.0 + c * c)
                };
                mueller_of_real_jones(&j) * (scale * p)
            }
        }
    }
}

/// Totally diffuse scattering beneath a smooth binder surface (THEORY.md Sec. 5): a
/// depolarizing Lambertian bulk of reflectance `ρ` with repeated internal reflection,
/// `F = ρ/π · 1/(1 − ρR) · c_i' c_s'/(cos θi cos θs) · M(T(θs)) D M(T(θi))`.
#[derive(Clone, Debug, PartialEq)]
pub struct Diffuse {
    /// The smooth binder surface, of real index.
    surface: RealInterface,
    /// The crossings of the surface coated with films, whose amplitudes and internal
    /// reflectance replace the bare ones.
    coated: Option<super::coated::DiffuseCrossings>,
    reflectance: f64,
    /// `ρ/(π(1 − ρR))`, with `R` integrated once at construction.
    prefactor: f64,
}

impl Mechanism for Diffuse {
    const SPEC: ComponentSpec = ComponentSpec {
        type_name: "diffuse",
        doc: "totally diffuse (Lambertian, depolarizing) bulk beneath a smooth surface, with internal reflection (THEORY Sec. 5)",
        modes: &[Mode::Reflection],
        params: &[
            N,
            ParamSpec::new("reflectance", "reflectance rho of the pigmented bulk", "", ParamKind::Number(UNIT), Default::Required).dispersive(Dispersion::Scalar),
            FILMS,
            WEIGHT,
        ],
        build: |p| Ok(Component::Diffuse(Diffuse::from_params(p)?)),
    };

    fn from_params(p: &Params<'_>) -> Result<Self, ParamError> {
        Diffuse::new(p.number("n")?, p.number("reflectance")?)?
            .with_films(&p.films()?, p.wavelength())
    }

    #[inline]
    fn evaluate(&self, g: &Geometry, _: Mode) -> Mueller {
        self.mueller(g)
    }
}

impl Diffuse {
    /// Binder index `n` (real), bulk reflectance `ρ ∈ [0, 1]`.
    ///
    /// # Errors
    /// [`ParamError`] naming `n` or `reflectance` when it is out of range.
    pub fn new(n: f64, reflectance: f64) -> Result<Self, ParamError> {
        let n = Self::SPEC.check("n", n)?;
        let reflectance = Self::SPEC.check("reflectance", reflectance)?;
        let r = internal_diffuse_reflectance(n);
        Ok(Diffuse {
            surface: RealInterface::new(n),
            coated: None,
            reflectance,
            prefactor: reflectance / (PI * (1.0 - reflectance * r)),
        })
    }

    /// The same bulk beneath the surface coated with `films` (listed as grown on the
    /// binder) at vacuum wavelength `wavelength` (µm), THEORY.md Sec. 14: the coated
    /// transmission amplitudes, and the internal reflectance `R` of the coated surface.
    ///
    /// # Errors
    /// [`ParamError`] naming `films` for a non-physical film or wavelength, or `n` when
    /// the binder index is not above 1 (the coated `R` needs a critical angle).
    pub fn with_films(self, films: &[Film], wavelength: f64) -> Result<Self, ParamError> {
        let Some(coated) = coated_surface(self.surface.n(), films, wavelength)? else {
            return Ok(self);
        };
        require_critical_angle(self.surface.n())?;
        let r = coated.internal_diffuse_reflectance();
        Ok(Diffuse {
            coated: Some(super::coated::DiffuseCrossings::new(coated)),
            prefactor: self.reflectance / (PI * (1.0 - self.reflectance * r)),
            ..self
        })
    }

    /// The bulk reflectance `ρ`.
    pub fn reflectance(&self) -> f64 {
        self.reflectance
    }

    /// The BRDF (sr⁻¹).
    #[inline]
    pub fn mueller(&self, g: &Geometry) -> Mueller {
        if let Some(coated) = &self.coated {
            return coated.mueller(self.prefactor, g);
        }
        let (Some(inc), Some(out)) = (
            Refracted::from_cos(g.theta_i.cos(), &self.surface),
            Refracted::from_cos(g.theta_s.cos(), &self.surface),
        ) else {
            return Mueller::zeros();
        };
        let scale = self.prefactor * inc.cos_in * out.cos_in / (inc.cos_out * out.cos_out);
        depolarized_block(scale, out.intensity_pair(), inc.intensity_pair())
    }
}
