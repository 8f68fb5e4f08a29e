//! The Maxwell–Beard model (Maxwell, Beard et al., ERIM, 1973), in the polarimetric form
//! of THEORY.md Sec. 10.

use super::facet::{Facet, ReflectingFacet};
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

impl MaxwellBeard {
    /// From the facet part and the parameters `Ω`, `τ` (radians, positive), `ρ_D ≥ 0` and
    /// `ρ_V ≥ 0` (sr⁻¹).
    pub fn new(facet: Facet, omega: f64, tau: f64, rho_d: f64, rho_v: f64) -> Self {
        MaxwellBeard {
            facet,
            omega,
            tau,
            rho_d,
            rho_v,
        }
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
