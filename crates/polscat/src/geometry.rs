//! Scattering geometries: incident and scattered directions (THEORY.md Sec. 1).

use crate::polar::Vec3;
use std::fmt;

/// Whether a model scatters back into air (BRDF) or through the interface (BTDF).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    /// Scattered light travels back up into air; `F` is a BRDF.
    Reflection,
    /// Scattered light travels down into the binder; `F` is a BTDF.
    Transmission,
}

impl Mode {
    /// The model-file name.
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Reflection => "reflection",
            Mode::Transmission => "transmission",
        }
    }

    /// Parses a model-file name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "reflection" => Some(Mode::Reflection),
            "transmission" => Some(Mode::Transmission),
            _ => None,
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One measurement geometry: polar angle of incidence `θi`, polar angle `θs` and azimuth
/// `φs` of the scattered (or transmitted) direction, all in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Angle of incidence θi ∈ [0, π/2).
    pub theta_i: f64,
    /// Scattering polar angle θs ∈ [0, π/2].
    pub theta_s: f64,
    /// Scattering azimuth φs; 0 is the specular (forward) side.
    pub phi_s: f64,
}

/// The error of an out-of-domain geometry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// θi outside [0°, 90°).
    #[error("incidence angle {0}° is outside [0°, 90°)")]
    Incidence(f64),
    /// |θs| above 90°.
    #[error("scattering angle {0}° is outside [-90°, 90°]")]
    Scattering(f64),
    /// Not a finite number.
    #[error("angle is not a finite number ({0})")]
    NotFinite(f64),
}

impl Geometry {
    /// A geometry from angles in degrees, validated. A negative `θs` is the signed in-plane
    /// convention: polar angle `|θs|` at azimuth `φs + 180°`.
    ///
    /// # Errors
    /// [`GeometryError`] for non-finite angles, `θi ∉ [0°, 90°)` or `|θs| > 90°`.
    pub fn from_degrees(theta_i: f64, theta_s: f64, phi_s: f64) -> Result<Self, GeometryError> {
        for a in [theta_i, theta_s, phi_s] {
            if !a.is_finite() {
                return Err(GeometryError::NotFinite(a));
            }
        }
        if !(0.0..90.0).contains(&theta_i) {
            return Err(GeometryError::Incidence(theta_i));
        }
        if theta_s.abs() > 90.0 {
            return Err(GeometryError::Scattering(theta_s));
        }
        let (ts, ps) = if theta_s < 0.0 {
            (-theta_s, phi_s + 180.0)
        } else {
            (theta_s, phi_s)
        };
        Ok(Geometry {
            theta_i: theta_i.to_radians(),
            theta_s: ts.to_radians(),
            phi_s: ps.to_radians(),
        })
    }

    /// The same geometry with incident and scattered directions exchanged and the azimuth
    /// reversed, `(θs, θi, −φs)`: the partner of the reciprocity relation.
    pub fn reciprocal(&self) -> Geometry {
        Geometry {
            theta_i: self.theta_s,
            theta_s: self.theta_i,
            phi_s: -self.phi_s,
        }
    }

    /// The incident propagation direction `k_i = (sin θi, 0, −cos θi)`.
    #[inline]
    pub fn k_incident(&self) -> Vec3 {
        let (s, c) = self.theta_i.sin_cos();
        Vec3::new(s, 0.0, -c)
    }

    /// The scattered propagation direction for the mode: upward `(sin θs cos φs,
    /// sin θs sin φs, cos θs)` in reflection, the same with `−cos θs` in transmission.
    #[inline]
    pub fn k_scattered(&self, mode: Mode) -> Vec3 {
        let (s, c) = self.theta_s.sin_cos();
        let (sp, cp) = self.phi_s.sin_cos();
        let z = match mode {
            Mode::Reflection => c,
            Mode::Transmission => -c,
        };
        Vec3::new(s * cp, s * sp, z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_scattering_angle_is_on_the_source_side() {
        let g = Geometry::from_degrees(60.0, -30.0, 0.0).unwrap();
        let k = g.k_scattered(Mode::Reflection);
        assert!(k.x < 0.0 && (k.z - 30f64.to_radians().cos()).abs() < 1e-15);
    }

    #[test]
    fn out_of_domain_angles_are_rejected() {
        assert!(Geometry::from_degrees(90.0, 0.0, 0.0).is_err());
        assert!(Geometry::from_degrees(-1.0, 0.0, 0.0).is_err());
        assert!(Geometry::from_degrees(10.0, 91.0, 0.0).is_err());
        assert!(Geometry::from_degrees(10.0, f64::NAN, 0.0).is_err());
    }
}
