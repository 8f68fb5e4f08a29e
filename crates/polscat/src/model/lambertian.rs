//! The ideal depolarizing Lambertian reflector.

use super::{Component, Mechanism};
use crate::config::spec::{range::UNIT, shared::WEIGHT};
use crate::config::{ComponentSpec, Default, Dispersion, ParamError, ParamKind, ParamSpec, Params};
use crate::geometry::{Geometry, Mode};
use crate::polar::Mueller;
use std::f64::consts::PI;

/// An ideal depolarizing Lambertian reflector: `F = ρ/π · D`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lambertian {
    reflectance: f64,
}

impl Mechanism for Lambertian {
    const SPEC: ComponentSpec = ComponentSpec {
        type_name: "lambertian",
        doc: "ideal depolarizing Lambertian reflector, F = rho/pi",
        modes: &[Mode::Reflection],
        params: &[
            ParamSpec::new(
                "reflectance",
                "directional-hemispherical reflectance rho",
                "",
                ParamKind::Number(UNIT),
                Default::Required,
            )
            .dispersive(Dispersion::Scalar),
            WEIGHT,
        ],
        build: |p| Ok(Component::Lambertian(Lambertian::from_params(p)?)),
    };

    fn from_params(p: &Params<'_>) -> Result<Self, ParamError> {
        Lambertian::new(p.number("reflectance")?)
    }

    #[inline]
    fn evaluate(&self, _: &Geometry, _: Mode) -> Mueller {
        self.mueller()
    }
}

impl Lambertian {
    /// Reflectance `ρ ∈ [0, 1]`.
    ///
    /// # Errors
    /// [`ParamError`] for `ρ` outside `[0, 1]`.
    pub fn new(reflectance: f64) -> Result<Self, ParamError> {
        Ok(Lambertian {
            reflectance: Self::SPEC.check("reflectance", reflectance)?,
        })
    }

    /// The BRDF (sr⁻¹).
    pub fn mueller(&self) -> Mueller {
        let mut m = Mueller::zeros();
        m[(0, 0)] = self.reflectance / PI;
        m
    }
}
