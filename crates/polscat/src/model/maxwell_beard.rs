//! The Maxwell–Beard model (Maxwell, Beard et al., ERIM, 1973), in the polarimetric form
//! of THEORY.md Sec. 10.

use super::facet::{Facet, ReflectingFacet};
use super::{Component, Mechanism};
use crate::config::spec::range::{MULTIPLIER, SHADOW_ANGLE, UNIT};
use crate::config::spec::shared::{K, N, SLOPES, WEIGHT};
use crate::config::{ComponentSpec, Default, ParamError, ParamKind, ParamSpec, Params};
use crate::geometry::{Geometry, Mode};
use crate::polar::Mueller;
use std::f64::consts::PI;

/// `F = S(θn, β) F_facet + (ρ_D/π) D + 2ρ_V/(cos θi + cos θs) D`, with the shadowing and
/// obscuration factor `S = (1 + (θn/Ω) e^{−2β/τ}) / (1 + θn/Ω)` (SCATMECH's
/// `Shadowed_Facet_BRDF_Model` with `Maxwell_Beard_Shadow_Function`, plus the two
/// depolarizing terms).
#[derive(Clone, Debug, PartialEq)]
pub struct MaxwellBeard {
    facet: Facet,
    omega: f64,
    tau: f64,
    rho_d: f64,
    rho_v: f64,
}

impl Mechanism for MaxwellBeard {
    const SPEC: ComponentSpec = ComponentSpec {
        type_name: "maxwell-beard",
        doc: "Maxwell-Beard engineering model: shadowed facet + Lambertian + volumetric terms (THEORY Sec. 10)",
        modes: &[Mode::Reflection],
        params: &[
            N.with_doc("refractive index of the surface"),
            K,
            SLOPES,
            ParamSpec::new("omega", "shadowing parameter Omega", "rad", ParamKind::Number(SHADOW_ANGLE), Default::Number(0.7)),
            ParamSpec::new("tau", "obscuration parameter tau", "rad", ParamKind::Number(SHADOW_ANGLE), Default::Number(0.25)),
            ParamSpec::new("rho_d", "Lambertian reflectance term", "", ParamKind::Number(UNIT), Default::Number(0.0)),
            ParamSpec::new("rho_v", "volumetric term", "sr^-1", ParamKind::Number(MULTIPLIER), Default::Number(0.0)),
            WEIGHT,
        ],
        build: |p| Ok(Component::MaxwellBeard(MaxwellBeard::from_params(p)?)),
    };

    fn from_params(p: &Params<'_>) -> Result<Self, ParamError> {
        let facet = Facet::new(p.number("n")?, p.number("k")?, p.slopes()?)?;
        MaxwellBeard::new(
            facet,
            p.number("omega")?,
            p.number("tau")?,
            p.number("rho_d")?,
            p.number("rho_v")?,
        )
    }

    #[inline]
    fn evaluate(&self, g: &Geometry, _: Mode) -> Mueller {
        self.mueller(g)
    }
}

impl MaxwellBeard {
    /// From the facet part and the parameters `Ω`, `τ` (radians), `ρ_D ∈ [0, 1]` and
    /// `ρ_V ≥ 0` (sr⁻¹), each in the range of [`MaxwellBeard::SPEC`].
    ///
    /// # Errors
    /// [`ParamError`] naming the parameter that is out of range.
    pub fn new(
        facet: Facet,
        omega: f64,
        tau: f64,
        rho_d: f64,
        rho_v: f64,
    ) -> Result<Self, ParamError> {
        let spec = Self::SPEC;
        Ok(MaxwellBeard {
            facet,
            omega: spec.check("omega", omega)?,
            tau: spec.check("tau", tau)?,
            rho_d: spec.check("rho_d", rho_d)?,
            rho_v: spec.check("rho_v", rho_v)?,
        })
    }

    /// The facet part (THEORY.md Sec. 7), before shadowing.
    pub fn facet(&self) -> &Facet {
        &self.facet
    }

    /// The shadowing/obscuration factor `S(θn, β)`.
    #[inline]
    pub fn shadow(&self, theta_n: f64, beta: f64) -> f64 {
        let x = theta_n / self.omega;
        (1.0 + x * (-2.0 * beta / self.tau).exp()) / (1.0 + x)
    }

    /// The BRDF (sr⁻¹).
    #[inline]
    pub fn mueller(&self, g: &Geometry) -> Mueller {
        let k_i = g.k_incident();
        let k_s = g.k_scattered(Mode::Reflection);
        let mut m = match ReflectingFacet::of(&k_i, &k_s) {
            Some(f) => {
                let s = self.shadow(f.cos_theta_n.clamp(-1.0, 1.0).acos(), f.cos_iota.acos());
                self.facet.reflection(g) * s
            }
            None => Mueller::zeros(),
        };
        m[(0, 0)] += self.rho_d / PI + 2.0 * self.rho_v / (g.theta_i.cos() + g.theta_s.cos());
        m
    }
}
