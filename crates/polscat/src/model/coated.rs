//! The closed-form models in complex amplitudes, for any [`Interface`]: facet
//! transmission (THEORY.md Sec. 8), single scattering (Sec. 4) and totally diffuse
//! scattering (Sec. 5); facet reflection takes complex amplitudes in its own closed form
//! ([`Facet::reflection`](crate::model::Facet::reflection)). The models use these paths for a binder coated with thin films
//! (Sec. 14: the film follows each facet; the diffuse bulk's internal reflectance `R` is
//! the coated surface's), whose amplitudes are complex even for lossless films; a bare
//! non-absorbing binder takes the models' real fast paths instead.

use crate::config::ParamError;
use crate::geometry::Geometry;
use crate::model::facet::facet_jones;
use crate::phase::{PhaseFunction, PhaseKind, RAYLEIGH_NORM};
use crate::polar::film::LagrangeTable;
use crate::polar::{
    mueller_of_jones, Coating, Complex, Film, Fresnel, Interface, Jones, Mueller, Side, SpBasis,
    Vec3,
};
use crate::slope::SlopeDistribution;
use std::sync::Arc;

/// The binder of real index `n` coated with `films` (listed as grown on it) at vacuum
/// wavelength `wavelength` (µm), or `None` without films.
///
/// # Errors
/// [`ParamError`] naming `films` for a non-physical film or wavelength.
pub(crate) fn coated_surface(
    n: f64,
    films: &[Film],
    wavelength: f64,
) -> Result<Option<Interface>, ParamError> {
    if films.is_empty() {
        return Ok(None);
    }
    let coating =
        Coating::new(Complex::new(n, 0.0), films, wavelength).map_err(|e| ParamError {
            key: "films".into(),
            message: e.to_string(),
        })?;
    Ok(Some(Interface::coated(coating)))
}

/// Refuses a binder index `n` not above 1 beneath films, for a model that needs the coated
/// surface's internal diffuse reflectance (integrated up to the critical angle).
///
/// # Errors
/// [`ParamError`] naming `n`.
pub(crate) fn require_critical_angle(n: f64) -> Result<(), ParamError> {
    if n <= 1.0 {
        return Err(ParamError {
            key: "n".into(),
            message: format!(
                "value {n} must exceed 1 beneath films (the internal reflectance of a coated binder is integrated up to its critical angle)"
            ),
        });
    }
    Ok(())
}

/// The incident and scattered (reflected, upward) rays of a geometry with their bases.
struct Rays {
    sin_i: f64,
    cos_i: f64,
    sin_s: f64,
    cos_s: f64,
    sin_p: f64,
    cos_p: f64,
}

impl Rays {
    fn of(g: &Geometry) -> Self {
        let (sin_i, cos_i) = g.theta_i.sin_cos();
        let (sin_s, cos_s) = g.theta_s.sin_cos();
        let (sin_p, cos_p) = g.phi_s.sin_cos();
        Rays {
            sin_i,
            cos_i,
            sin_s,
            cos_s,
            sin_p,
            cos_p,
        }
    }

    fn k_i(&self) -> Vec3 {
        Vec3::new(self.sin_i, 0.0, -self.cos_i)
    }

    /// The scattered direction, upward (`sign = 1`) or downward (`−1`).
    fn k_s(&self, sign: f64) -> Vec3 {
        Vec3::new(
            self.sin_s * self.cos_p,
            self.sin_s * self.sin_p,
            sign * self.cos_s,
        )
    }
}

/// Facet transmission (BTDF) of the coated surface into a real binder:
/// `F = P(ζ) n³ cos²ι_t / (cos⁴θn cos θi cos θt (n cos ι_t − cos ι_i)²) · M(J)` with `J`
/// from the coated `t_s(ι_i)`, `t_p(ι_i)` (THEORY.md Secs. 8 and 14).
pub fn facet_transmission(
    surface: &Interface,
    slopes: &SlopeDistribution,
    g: &Geometry,
) -> Mueller {
    let n = surface.index().re;
    let rays = Rays::of(g);
    let (k_i, k_t) = (rays.k_i(), rays.k_s(-1.0));
    let mut h = k_i - k_t * n;
    if h.z < 0.0 {
        h = -h;
    }
    let len2 = h.norm_squared();
    if len2 == 0.0 {
        return Mueller::zeros();
    }
    let normal = h * (1.0 / len2.sqrt());
    let cos_ii = -k_i.dot(&normal);
    let cos_it = -k_t.dot(&normal);
    if cos_ii <= 0.0 || cos_it <= 0.0 || normal.z <= 0.0 {
        return Mueller::zeros();
    }
    let fr = surface.amplitudes(Side::Air, cos_ii.min(1.0));
    let b_i = SpBasis::of_angles(rays.sin_i, 0.0, 1.0, &k_i);
    let b_t = SpBasis::of_angles(rays.sin_s, rays.sin_p, rays.cos_p, &k_t);
    let j = facet_jones(&k_i, &b_i, &k_t, &b_t, &normal, fr.t_s, fr.t_p);
    let cn = normal.z;
    let tan2 = (h.x * h.x + h.y * h.y) / (h.z * h.z);
    let d = n * cos_it - cos_ii;
    let scale = slopes.density_of_tan2(tan2) * n * n * n * cos_it * cos_it
        / (cn * cn * cn * cn * rays.cos_i * rays.cos_s * d * d);
    mueller_of_jones(&j) * scale
}

/// Refraction into the real binder of a coated surface at external angle `θ`: the internal
/// cosine and the coated transmission amplitudes from the air.
fn refracted(surface: &Interface, cos_out: f64) -> Option<(f64, Fresnel)> {
    let fr = surface.amplitudes(Side::Air, cos_out);
    // Below the critical angle of a binder with n < 1 the refracted ray is evanescent.
    (fr.cos_iota_t.im == 0.0).then_some((fr.cos_iota_t.re, fr))
}

/// `(½(|t_s|² + |t_p|²), ½(|t_s|² − |t_p|²))`, the first row of `M(diag(t_s, t_p))`.
fn intensity_pair(f: &Fresnel) -> (f64, f64) {
    let (a, b) = (f.t_s.norm_sqr(), f.t_p.norm_sqr());
    (0.5 * (a + b), 0.5 * (a - b))
}

/// A Mueller matrix whose only non-zero elements are `scale · (a_s, b_s)ᵀ (a_i, b_i)`.
fn depolarized_block(scale: f64, out: (f64, f64), inc: (f64, f64)) -> Mueller {
    let mut m = Mueller::zeros();
    m[(0, 0)] = scale * out.0 * inc.0;
    m[(0, 1)] = scale * out.0 * inc.1;
    m[(1, 0)] = scale * out.1 * inc.0;
    m[(1, 1)] = scale * out.1 * inc.1;
    m
}

/// Single scattering beneath the coated smooth surface (THEORY.md Secs. 4 and 14):
/// `F = ω c_i' c_s' / (cos θi cos θs (c_i' + c_s')) · M(T(θs)) R_out P R_in M(T(θi))` with
/// `T = diag(t_s, t_p)` the coated coefficients from the air at the external angles.
pub fn single_scatter(
    surface: &Interface,
    phase: &PhaseFunction,
    albedo: f64,
    g: &Geometry,
) -> Mueller {
    let n = surface.index().re;
    let rays = Rays::of(g);
    let (Some((ci, inc)), Some((cs, out))) = (
        refracted(surface, rays.cos_i),
        refracted(surface, rays.cos_s),
    ) else {
        return Mueller::zeros();
    };
    if ci + cs == 0.0 {
        return Mueller::zeros();
    }
    let scale = albedo * ci * cs / (rays.cos_i * rays.cos_s * (ci + cs));
    let k_in = Vec3::new(rays.sin_i / n, 0.0, -ci);
    let k_out = Vec3::new(rays.sin_s * rays.cos_p / n, rays.sin_s * rays.sin_p / n, cs);
    match phase.kind {
        PhaseKind::Hg => {
            let p = phase.hg.eval(k_in.dot(&k_out).clamp(-1.0, 1.0));
            depolarized_block(scale * p, intensity_pair(&out), intensity_pair(&inc))
        }
        PhaseKind::RayleighHg | PhaseKind::Rayleigh => {
            let (b_in, b_out) = (SpBasis::of(&k_in), SpBasis::of(&k_out));
            let (inner, c) = PhaseFunction::rayleigh_jones(&k_in, &b_in, &k_out, &b_out);
            let (t_out, t_in) = ([out.t_s, out.t_p], [inc.t_s, inc.t_p]);
            let j = Jones::from_fn(|r, col| t_out[r] * inner[(r, col)] * t_in[col]);
            // The factor of M(J) in the phase matrix (THEORY.md Sec. 3).
            let p = if phase.kind == PhaseKind::Rayleigh {
                RAYLEIGH_NORM
            } else {
                phase.hg.eval(c) * 2.0 / (1.0 + c * c)
            };
            mueller_of_jones(&j) * (scale * p)
        }
    }
}

/// Totally diffuse scattering beneath the smooth surface (THEORY.md Secs. 5 and 14):
/// `F = prefactor · c_i' c_s'/(cos θi cos θs) · M(T(θs)) D M(T(θi))` with the transmission
/// amplitudes of `surface` from the air; `prefactor = ρ/(π(1 − ρR))` with the internal
/// reflectance `R` of the same surface ([`Interface::internal_diffuse_reflectance`]).
pub fn diffuse(surface: &Interface, prefactor: f64, g: &Geometry) -> Mueller {
    let (cos_i, cos_s) = (g.theta_i.cos(), g.theta_s.cos());
    let (Some((ci, inc)), Some((cs, out))) = (refracted(surface, cos_i), refracted(surface, cos_s))
    else {
        return Mueller::zeros();
    };
    let scale = prefactor * ci * cs / (cos_i * cos_s);
    depolarized_block(scale, intensity_pair(&out), intensity_pair(&inc))
}

/// The crossings of the surface by light entering and leaving a totally diffuse bulk,
/// tabulated against `cos θ` for a coated surface: `A(c) = (c'/c) ½(|t_s|² + |t_p|²)` and
/// `B(c) = (c'/c) ½(|t_s|² − |t_p|²)`, `c'` the internal cosine, so that
/// `F = prefactor · (A, B)(θs)ᵀ (A, B)(θi)` in the top-left block (THEORY.md Sec. 5). The
/// table (within 1e-12 of the amplitudes' values) makes a coated diffuse bulk about as fast
/// as a bare one; without it ([`LagrangeTable::build`] gives up on very thick stacks) the
/// amplitudes are evaluated at each angle.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffuseCrossings {
    surface: Interface,
    table: Option<Arc<LagrangeTable<2>>>,
}

impl DiffuseCrossings {
    /// The crossings of `surface` (a real binder of index above 1, bare or coated).
    pub fn new(surface: Interface) -> Self {
        let table = LagrangeTable::build(|c| weighted_pair(&surface, c), 1e-12).map(Arc::new);
        DiffuseCrossings { surface, table }
    }

    /// The surface crossed.
    pub fn surface(&self) -> &Interface {
        &self.surface
    }

    /// The BRDF (sr⁻¹) of the bulk beneath the surface, `prefactor = ρ/(π(1 − ρR))`.
    #[inline]
    pub fn mueller(&self, prefactor: f64, g: &Geometry) -> Mueller {
        let Some(table) = &self.table else {
            return diffuse(&self.surface, prefactor, g);
        };
        let ([a_i, b_i], [a_s, b_s]) = (table.eval(g.theta_i.cos()), table.eval(g.theta_s.cos()));
        depolarized_block(prefactor, (a_s, b_s), (a_i, b_i))
    }
}

/// `(A, B)(c)` of [`DiffuseCrossings`], 0 at grazing incidence (`c = 0`, where `|t|² ∝ c²`).
fn weighted_pair(surface: &Interface, c: f64) -> [f64; 2] {
    match refracted(surface, c) {
        Some((cos_in, f)) if c > 0.0 => {
            let (a, b) = intensity_pair(&f);
            let w = cos_in / c;
            [w * a, w * b]
        }
        _ => [0.0, 0.0],
    }
}

/// The specular reflectance `½(|r_s|² + |r_p|²)` of the flat surface from the air.
pub fn specular_reflectance(surface: &Interface, cos_theta: f64) -> f64 {
    let f = surface.amplitudes(Side::Air, cos_theta);
    0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Diffuse, Facet, SingleScatter};
    use crate::phase::HenyeyGreenstein;
    use crate::polar::{Coating, Complex, Film};
    use crate::slope::SlopeFamily;
    use std::f64::consts::PI;

    fn gaussian(rms: f64) -> SlopeDistribution {
        SlopeDistribution::new(SlopeFamily::Gaussian, rms).unwrap()
    }

    fn coated(binder: Complex, films: &[Film], wavelength: f64) -> Interface {
        Interface::coated(Coating::new(binder, films, wavelength).unwrap())
    }

    fn geometries() -> Vec<Geometry> {
        let mut out = Vec::new();
        for ti in [0.0, 20.0, 45.0, 70.0, 85.0] {
            for ts in [0.5, 10.0, 30.0, 60.0, 80.0, 89.0] {
                for ps in [0.0, 30.0, 90.0, 150.0, 180.0, 250.0] {
                    out.push(Geometry::from_degrees(ti, ts, ps).unwrap());
                }
            }
        }
        out
    }

    fn relative(a: &Mueller, b: &Mueller) -> f64 {
        (a - b).abs().max() / b.abs().max().max(1e-300)
    }

    #[test]
    fn the_complex_paths_of_a_bare_interface_are_the_models_real_fast_paths() {
        let slopes = gaussian(0.3);
        let phase = PhaseFunction {
            hg: HenyeyGreenstein::new(0.3).unwrap(),
            kind: PhaseKind::RayleighHg,
        };
        for (n, k) in [(1.5, 0.0), (1.2, 0.0), (1.6, 0.4), (0.2, 3.5)] {
            let bare = Interface::bare(n, k);
            let facet = Facet::new(n, k, slopes).unwrap();
            for g in geometries() {
                if k == 0.0 {
                    let (a, b) = (
                        facet_transmission(&bare, &slopes, &g),
                        facet.transmission(&g),
                    );
                    assert!(
                        relative(&a, &b) < 1e-12 || b.abs().max() < 1e-300,
                        "T n = {n}, {g:?}"
                    );
                    let ss = SingleScatter::new(n, phase, 0.9).unwrap();
                    let (a, b) = (single_scatter(&bare, &phase, 0.9, &g), ss.mueller(&g));
                    assert!(relative(&a, &b) < 1e-12, "ss n = {n}, {g:?}");
                    let r = bare.internal_diffuse_reflectance();
                    let prefactor = 0.8 / (PI * (1.0 - 0.8 * r));
                    let (a, b) = (
                        diffuse(&bare, prefactor, &g),
                        Diffuse::new(n, 0.8).unwrap().mueller(&g),
                    );
                    assert!(relative(&a, &b) < 1e-13, "diffuse n = {n}, {g:?}");
                }
            }
        }
    }

    #[test]
    fn tabulated_diffuse_crossings_equal_the_amplitudes_at_each_angle() {
        let films = [
            Film {
                n: Complex::new(2.1, 0.05),
                thickness: 0.08,
            },
            Film {
                n: Complex::new(1.38, 0.0),
                thickness: 0.5,
            },
        ];
        for surface in [
            Interface::bare(1.5, 0.0),
            coated(Complex::new(1.5, 0.0), &films, 0.55),
        ] {
            let crossings = DiffuseCrossings::new(surface.clone());
            assert!(crossings.table.is_some());
            for g in geometries() {
                let (a, b) = (crossings.mueller(0.3, &g), diffuse(&surface, 0.3, &g));
                assert!((a - b).abs().max() < 1e-12, "{g:?}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn a_lossless_coated_binder_over_a_white_bulk_returns_what_the_coating_does_not_reflect() {
        // ∫ F00 cos θs dΩ = 1 − R_coated(θi) for ρ = 1 (THEORY.md Secs. 5 and 14).
        let films = [
            Film {
                n: Complex::new(2.1, 0.0),
                thickness: 0.08,
            },
            Film {
                n: Complex::new(1.38, 0.0),
                thickness: 0.25,
            },
        ];
        let surface = coated(Complex::new(1.5, 0.0), &films, 0.55);
        let prefactor = 1.0 / (PI * (1.0 - surface.internal_diffuse_reflectance()));
        for ti in [0.0, 30.0, 60.0, 80.0] {
            // F00 does not depend on φs; Gauss–Legendre in θs on 16 panels.
            let f = |ts: f64| {
                let g = Geometry {
                    theta_i: f64::to_radians(ti),
                    theta_s: ts,
                    phi_s: 0.0,
                };
                diffuse(&surface, prefactor, &g)[(0, 0)] * ts.cos() * ts.sin() * 2.0 * PI
            };
            let hemisphere = crate::polar::fresnel::gauss_legendre_panels(f, 0.0, PI / 2.0, 16);
            let r = specular_reflectance(&surface, f64::to_radians(ti).cos());
            assert!(
                (hemisphere + r - 1.0).abs() < 1e-12,
                "θi = {ti}: {hemisphere} + {r}"
            );
        }
    }
}
