//! Stokes vectors, incident polarization states and the measured polarization parameters.

use std::fmt;
use std::str::FromStr;

/// A Stokes vector `(I, Q, U, V)` (THEORY.md Sec. 1).
pub type Stokes = nalgebra::Vector4<f64>;

/// An incident polarization state, as named on the command line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Polarization {
    /// s-polarized, `(1, 1, 0, 0)`.
    S,
    /// p-polarized, `(1, −1, 0, 0)`.
    P,
    /// Linear at +45° from s towards p, `(1, 0, 1, 0)` — the paper's goniometer.
    Plus45,
    /// Linear at −45°, `(1, 0, −1, 0)`.
    Minus45,
    /// Right circular, `(1, 0, 0, 1)`.
    Right,
    /// Left circular, `(1, 0, 0, −1)`.
    Left,
    /// Unpolarized, `(1, 0, 0, 0)`.
    Unpolarized,
    /// Any Stokes vector `(I, Q, U, V)` with `I > 0` and `Q² + U² + V² ≤ I²`.
    Custom([f64; 4]),
}

impl Polarization {
    /// The Stokes vector of this state, with `I = 1` for the named states.
    pub fn stokes(&self) -> Stokes {
        let v = match *self {
            Polarization::S => [1.0, 1.0, 0.0, 0.0],
            Polarization::P => [1.0, -1.0, 0.0, 0.0],
            Polarization::Plus45 => [1.0, 0.0, 1.0, 0.0],
            Polarization::Minus45 => [1.0, 0.0, -1.0, 0.0],
            Polarization::Right => [1.0, 0.0, 0.0, 1.0],
            Polarization::Left => [1.0, 0.0, 0.0, -1.0],
            Polarization::Unpolarized => [1.0, 0.0, 0.0, 0.0],
            Polarization::Custom(v) => v,
        };
        Stokes::from(v)
    }
}

/// The error of parsing a polarization name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unknown polarization '{0}': expected one of s, p, 45, -45, R, L, unpolarized, or a Stokes vector I,Q,U,V with I > 0 and Q²+U²+V² ≤ I²")]
pub struct PolarizationParseError(pub String);

impl FromStr for Polarization {
    type Err = PolarizationParseError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let t = text.trim();
        Ok(match t {
            "s" | "S" => Polarization::S,
            "p" | "P" => Polarization::P,
            "45" | "+45" => Polarization::Plus45,
            "-45" => Polarization::Minus45,
            "R" | "r" | "rcp" => Polarization::Right,
            "L" | "l" | "lcp" => Polarization::Left,
            "unpolarized" | "u" | "unpol" => Polarization::Unpolarized,
            _ => {
                let parts: Vec<&str> = t.split(',').collect();
                if parts.len() != 4 {
                    return Err(PolarizationParseError(text.to_string()));
                }
                let mut v = [0.0; 4];
                for (slot, p) in v.iter_mut().zip(parts) {
                    *slot = p
                        .trim()
                        .parse::<f64>()
                        .map_err(|_| PolarizationParseError(text.to_string()))?;
                }
                let pol2 = v[1] * v[1] + v[2] * v[2] + v[3] * v[3];
                if !v.iter().all(|x| x.is_finite())
                    || v[0] <= 0.0
                    || pol2 > v[0] * v[0] * (1.0 + 1e-12)
                {
                    return Err(PolarizationParseError(text.to_string()));
                }
                Polarization::Custom(v)
            }
        })
    }
}

impl fmt::Display for Polarization {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Polarization::S => write!(f, "s"),
            Polarization::P => write!(f, "p"),
            Polarization::Plus45 => write!(f, "45"),
            Polarization::Minus45 => write!(f, "-45"),
            Polarization::Right => write!(f, "R"),
            Polarization::Left => write!(f, "L"),
            Polarization::Unpolarized => write!(f, "unpolarized"),
            Polarization::Custom(v) => write!(f, "{},{},{},{}", v[0], v[1], v[2], v[3]),
        }
    }
}

/// What a goniometer reports of a scattered Stokes vector (THEORY.md Sec. 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolarizationParameters {
    /// The BRDF for this incident light with no analyzer, `I` (sr⁻¹).
    pub brdf: f64,
    /// Principal angle of polarization `η = ½ atan2(U, Q)` in degrees, from s towards p.
    pub eta: f64,
    /// Degree of polarization `sqrt(Q² + U² + V²)/I`.
    pub dop: f64,
    /// Degree of circular polarization `V/I`.
    pub docp: f64,
}

impl PolarizationParameters {
    /// The parameters of a scattered Stokes vector. For `I = 0` the degrees are 0.
    pub fn of(s: &Stokes) -> Self {
        let i = s[0];
        let (dop, docp) = if i != 0.0 {
            (
                (s[1] * s[1] + s[2] * s[2] + s[3] * s[3]).sqrt() / i,
                s[3] / i,
            )
        } else {
            (0.0, 0.0)
        };
        PolarizationParameters {
            brdf: i,
            eta: 0.5 * s[2].atan2(s[1]).to_degrees(),
            dop,
            docp,
        }
    }

    /// First-order (delta-method) standard errors of the parameters, given the covariance
    /// matrix `cov` of the Stokes components (as a Monte Carlo estimate provides):
    /// `var(p) = ∇pᵀ cov ∇p`. Where a parameter is not differentiable (no linear
    /// polarization for `eta`, none at all for `dop`, `I = 0`) this falls back to
    /// [`PolarizationParameters::stderr_of`] with the diagonal.
    pub fn stderr_with_covariance(s: &Stokes, cov: &nalgebra::Matrix4<f64>) -> Self {
        let (i, q, u, v) = (s[0], s[1], s[2], s[3]);
        let diag = cov.diagonal().map(|x| x.max(0.0).sqrt());
        let fallback = Self::stderr_of(s, &diag);
        let spread = |g: Stokes| (g.transpose() * cov * g)[(0, 0)].max(0.0).sqrt();
        let lin2 = q * q + u * u;
        let p = (lin2 + v * v).sqrt();
        let eta = if lin2 > 0.0 {
            spread(Stokes::new(0.0, -0.5 * u / lin2, 0.5 * q / lin2, 0.0)).to_degrees()
        } else {
            fallback.eta
        };
        let (dop, docp) = if i != 0.0 {
            let dop = if p > 0.0 {
                spread(Stokes::new(
                    -p / (i * i),
                    q / (p * i),
                    u / (p * i),
                    v / (p * i),
                ))
            } else {
                fallback.dop
            };
            (dop, spread(Stokes::new(-v / (i * i), 0.0, 0.0, 1.0 / i)))
        } else {
            (fallback.dop, fallback.docp)
        };
        PolarizationParameters {
            brdf: diag[0],
            eta,
            dop,
            docp,
        }
    }

    /// First-order (delta-method) standard errors of the parameters, given the standard
    /// errors of the Stokes components, taken as independent.
    pub fn stderr_of(s: &Stokes, se: &Stokes) -> Self {
        let (i, q, u, v) = (s[0], s[1], s[2], s[3]);
        let p2 = q * q + u * u + v * v;
        let lin2 = q * q + u * u;
        let quad = |terms: &[(f64, f64)]| {
            terms
                .iter()
                .map(|(d, e)| (d * e).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let eta = if lin2 > 0.0 {
            // dη/dQ = −½ U/(Q²+U²), dη/dU = ½ Q/(Q²+U²), in degrees.
            quad(&[(-0.5 * u / lin2, se[1]), (0.5 * q / lin2, se[2])]).to_degrees()
        } else {
            90.0
        };
        let (dop, docp) = if i != 0.0 {
            let p = p2.sqrt();
            let dop = if p > 0.0 {
                quad(&[
                    (-p / (i * i), se[0]),
                    (q / (p * i), se[1]),
                    (u / (p * i), se[2]),
                    (v / (p * i), se[3]),
                ])
            } else {
                quad(&[(1.0 / i, se[1]), (1.0 / i, se[2]), (1.0 / i, se[3])])
            };
            let docp = quad(&[(-v / (i * i), se[0]), (1.0 / i, se[3])]);
            (dop, docp)
        } else {
            (0.0, 0.0)
        };
        PolarizationParameters {
            brdf: se[0],
            eta,
            dop,
            docp,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p_polarized_light_has_eta_of_90_degrees() {
        let p = PolarizationParameters::of(&Polarization::P.stokes());
        assert!((p.eta.abs() - 90.0).abs() < 1e-12);
        assert!((p.dop - 1.0).abs() < 1e-15);
        let s45 = PolarizationParameters::of(&Polarization::Plus45.stokes());
        assert!((s45.eta - 45.0).abs() < 1e-12);
    }

    #[test]
    fn polarization_names_parse() {
        assert_eq!("45".parse::<Polarization>().unwrap(), Polarization::Plus45);
        assert_eq!("R".parse::<Polarization>().unwrap().stokes()[3], 1.0);
        assert!("1,0.5,0.5,0".parse::<Polarization>().is_ok());
        assert!("1,1,1,0".parse::<Polarization>().is_err(), "over-polarized");
        assert!("diagonal".parse::<Polarization>().is_err());
    }
}
