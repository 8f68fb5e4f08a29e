//! Facet scattering by the rough exposed surface: reflection (THEORY.md Sec. 7) and
//! transmission (Sec. 8).

use super::{Component, Mechanism};
use crate::config::spec::shared::{FILMS, K, N, SLOPES, WEIGHT};
use crate::config::{ComponentSpec, Default, ParamError, ParamKind, ParamSpec, Params};
use crate::elementary::{sin_cos, sin_cos_pair};
use crate::geometry::{Geometry, Mode};
use crate::polar::{
    mueller_of_jones, mueller_of_real_jones, Complex, Interface, Jones, Mueller, RealInterface,
    RealJones, Side, SpBasis, Vec3,
};
use crate::polar::{Coating, Film};
use crate::slope::{Shadowing, SlopeDistribution};

/// Facet-model scattering of a rough interface between air and a medium of index
/// `n + ik`, optionally coated with thin films and, in reflection, shadowed (THEORY.md
/// Sec. 14). Reflection: SCATMECH's `Facet_BRDF_Model` type 0;
/// transmission (real `n` only): type 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Facet {
    /// The surface each facet is a piece of.
    interface: Interface,
    slopes: SlopeDistribution,
    /// The shadowing function of reflection (THEORY.md Sec. 14).
    shadowing: Shadowing,
}

/// The geometry of the one facet that reflects `k_i` into `k_s`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ReflectingFacet {
    /// Unit facet normal, `unit(k_s − k_i)`.
    pub normal: Vec3,
    /// `cos θn`, the tilt cosine of the facet.
    pub cos_theta_n: f64,
    /// `cos ι = −k_i·n̂`, the local angle of incidence.
    pub cos_iota: f64,
    /// `tan² θn`, the squared slope magnitude, from the unnormalized bisector (free of
    /// cancellation near `θn = 0`).
    pub tan2: f64,
}

impl ReflectingFacet {
    /// The bisecting facet of a reflection geometry, or `None` when it would face down
    /// (only for `k_s = k_i`, which cannot occur for an upward `k_s`).
    #[inline]
    pub fn of(k_i: &Vec3, k_s: &Vec3) -> Option<Self> {
        let h = k_s - k_i;
        let len2 = h.norm_squared();
        if len2 == 0.0 || h.z <= 0.0 {
            return None;
        }
        let len = len2.sqrt();
        let normal = h * (1.0 / len);
        Some(ReflectingFacet {
            normal,
            cos_theta_n: normal.z,
            // For unit k_i and its mirror image k_s, |k_s − k_i| = 2 cos ι: no dot
            // product, and no cancellation at grazing local incidence.
            cos_iota: (0.5 * len).min(1.0),
            tan2: (h.x * h.x + h.y * h.y) / (h.z * h.z),
        })
    }
}

/// The local s direction of a facet, `unit(k × n̂)`; when `k ∥ n̂` (retro-reflection or
/// normal incidence on the facet) any direction ⊥ k serves, and the ray's own ŝ is taken.
#[inline]
pub(crate) fn local_s(k: &Vec3, normal: &Vec3, fallback: &Vec3) -> Vec3 {
    let c = k.cross(normal);
    let len = c.norm();
    if len > 1e-12 {
        c * (1.0 / len)
    } else {
        *fallback
    }
}

/// The geometric parts of the facet Jones matrix between the global s/p bases of the
/// incoming ray `k₁` and the outgoing ray `k₂`: the real matrices `A`, `B` with
/// `J = a_s A + a_p B`, from `E' = a_s (E·ŝ_l) ŝ_l + a_p (E·p̂_l,1) p̂_l,2`,
/// `ŝ_l = unit(k₁ × n̂)`, `p̂_l,j = k_j × ŝ_l` (THEORY.md Secs. 7–8).
#[inline]
pub(crate) fn facet_projections(
    k1: &Vec3,
    b1: &SpBasis,
    k2: &Vec3,
    b2: &SpBasis,
    normal: &Vec3,
) -> (RealJones, RealJones) {
    let s_l = local_s(k1, normal, &b1.s);
    let p_l1 = k1.cross(&s_l);
    let p_l2 = k2.cross(&s_l);
    let (s1, p1) = (s_l.dot(&b1.s), s_l.dot(&b1.p));
    let (q1, q2) = (p_l1.dot(&b1.s), p_l1.dot(&b1.p));
    let (os, op) = (b2.s.dot(&s_l), b2.p.dot(&s_l));
    let (ps, pp) = (b2.s.dot(&p_l2), b2.p.dot(&p_l2));
    (
        RealJones::new(os * s1, os * p1, op * s1, op * p1),
        RealJones::new(ps * q1, ps * q2, pp * q1, pp * q2),
    )
}

/// The Jones matrix of a facet between the global s/p bases of the incoming ray `k₁` and
/// the outgoing ray `k₂`, with local amplitudes `a_s`, `a_p` ([`facet_projections`]).
#[inline]
pub(crate) fn facet_jones(
    k1: &Vec3,
    b1: &SpBasis,
    k2: &Vec3,
    b2: &SpBasis,
    normal: &Vec3,
    a_s: Complex,
    a_p: Complex,
) -> Jones {
    let (a, b) = facet_projections(k1, b1, k2, b2, normal);
    Jones::from_fn(|r, c| a_s * a[(r, c)] + a_p * b[(r, c)])
}

/// The Stokes rotations between the global s/p bases of `k_i = (sin θi, 0, −cos θi)` and
/// the reflected `k₂ = (sin θ₂ cos φ, sin θ₂ sin φ, cos θ₂)` and the local basis
/// `ŝ_l ∥ k_i × k₂` of the facet that joins them (THEORY.md Sec. 7), as
/// `[cos 2χ_i, sin 2χ_i, cos 2χ₂, sin 2χ₂]`; `None` where they are undefined (see below).
///
/// The local basis is a rotation of each global one about its ray: `ŝ_l = cos χ ŝ +
/// sin χ p̂`. With `c = k_i × k₂`, `c·ŝ_i = cos θi sin θ₂ cos φ + sin θi cos θ₂`,
/// `c·p̂_i = −sin θ₂ sin φ`, `c·ŝ₂ = cos θi sin θ₂ + sin θi cos θ₂ cos φ`,
/// `c·p̂₂ = −sin θi sin φ` (from `ŝ = (sin φ, −cos φ, 0)`, `p̂ = (z cos φ, z sin φ,
/// −sin θ)`); the double angles follow without normalizing `c`: `cos 2χ = (x² − y²)/(x² +
/// y²)`, `sin 2χ = 2xy/(x² + y²)`, unchanged when `x` and `y` are scaled alike. The
/// scattered ray's rotation enters as its inverse, `R₂ = [[cos χ₂, −sin χ₂], [sin χ₂,
/// cos χ₂]]`, hence the sign of its `sin 2χ`.
///
/// On the backward side (`cos φ < 0`) the two `x` cancel near retro-reflection, where
/// `c → 0` and `M` depends on the small difference of the two rotations. There they are
/// written as `±d + (·)(1 + cos φ)` with the one rounded `d = sin(θi − θ₂)` shared, and
/// `1 + cos φ = sin²φ/(1 − cos φ)`, all scaled by `1 − cos φ`.
///
/// `None` when the second ray is at the pole (`sin θ₂ ≤ 1e-12`, where
/// [`SpBasis::of_angles`] defers to the `k ∥ ẑ` convention) or the rays are parallel,
/// `|k_i × n̂| ≤ 1e-12` as in [`local_s`] (`|k_i × n̂|² = |c|²/|h|²`, `len2 = |h|²`).
#[inline]
pub(crate) fn local_rotations(
    (sin_i, cos_i): (f64, f64),
    (sin_2, cos_2): (f64, f64),
    (sin_p, cos_p): (f64, f64),
    len2: f64,
) -> Option<[f64; 4]> {
    let (x_i, y_i, x_2, y_2, w) = if cos_p >= 0.0 {
        (
            cos_i * sin_2 * cos_p + sin_i * cos_2,
            -sin_2 * sin_p,
            cos_i * sin_2 + sin_i * cos_2 * cos_p,
            -sin_i * sin_p,
            1.0,
        )
    } else {
        let w = 1.0 - cos_p;
        let d = (sin_i * cos_2 - cos_i * sin_2) * w;
        let e = sin_p * sin_p;
        (
            d + cos_i * sin_2 * e,
            -sin_2 * sin_p * w,
            sin_i * cos_2 * e - d,
            -sin_i * sin_p * w,
            w,
        )
    };
    let (l_i, l_2) = (x_i * x_i + y_i * y_i, x_2 * x_2 + y_2 * y_2);
    if !(sin_2 > 1e-12 && l_i > 1e-24 * len2 * (w * w) && l_2 > 0.0) {
        return None;
    }
    // One division for both normalizations.
    let inv = 1.0 / (l_i * l_2);
    let (inv_i, inv_2) = (inv * l_2, inv * l_i);
    Some([
        (x_i * x_i - y_i * y_i) * inv_i,
        2.0 * x_i * y_i * inv_i,
        (x_2 * x_2 - y_2 * y_2) * inv_2,
        -2.0 * x_2 * y_2 * inv_2,
    ])
}

/// `M(R₂) · D · M(R_i)` for the Mueller matrix `D` of `diag(r_s, r_p)`,
/// `D = [[a, b, 0, 0], [b, a, 0, 0], [0, 0, Re z, Im z], [0, 0, −Im z, Re z]]` with
/// `a = ½(|r_s|² + |r_p|²)`, `b = ½(|r_s|² − |r_p|²)`, `z = r_s r_p*`, and the Stokes
/// rotations `M(R) = [[1, 0, 0, 0], [0, C, S, 0], [0, −S, C, 0], [0, 0, 0, 1]]` of
/// [`local_rotations`].
#[inline]
pub(crate) fn rotated_diagonal(a: f64, b: f64, z: Complex, rot: &[f64; 4]) -> Mueller {
    let [ci, si, c2, s2] = *rot;
    let (zr, zi) = (z.re, z.im);
    // Rows 1 and 2 of D M(R_i), before the outgoing rotation mixes them.
    let (r1_1, r1_2) = (a * ci, a * si);
    let (r2_1, r2_2) = (-zr * si, zr * ci);
    Mueller::new(
        a,
        b * ci,
        b * si,
        0.0,
        c2 * b,
        c2 * r1_1 + s2 * r2_1,
        c2 * r1_2 + s2 * r2_2,
        s2 * zi,
        -s2 * b,
        c2 * r2_1 - s2 * r1_1,
        c2 * r2_2 - s2 * r1_2,
        c2 * zi,
        0.0,
        zi * si,
        -zi * ci,
        zr,
    )
}

impl Mechanism for Facet {
    const SPEC: ComponentSpec = ComponentSpec {
        type_name: "facet",
        doc: "facet reflection (THEORY Sec. 7) or transmission BTDF (Sec. 8) by the rough exposed surface, optionally coated with films and, in reflection, shadowed (Sec. 14)",
        modes: &[Mode::Reflection, Mode::Transmission],
        params: &[
            N.with_doc("refractive index of the binder"),
            K.with_doc("extinction coefficient (reflection only; must be 0 in transmission)"),
            SLOPES,
            FILMS,
            ParamSpec::new("shadowing", "shadowing function of facet reflection (THEORY Sec. 14): \"none\", \"smith\" (uncorrelated; Gaussian or exponential slopes) or \"torrance-sparrow\" (V-grooves, Cook-Torrance form); reflection only", "", ParamKind::Choice(&["none", "smith", "torrance-sparrow"]), Default::Name("none")),
            WEIGHT,
        ],
        build: |p| Ok(Component::Facet(Facet::from_params(p)?)),
    };

    fn from_params(p: &Params<'_>) -> Result<Self, ParamError> {
        let (n, k) = (p.number("n")?, p.number("k")?);
        if p.mode() == Mode::Transmission && k != 0.0 {
            return Err(p.error("k", format!("value {k} is not allowed in transmission: the transmitting binder must be non-absorbing (k = 0)")));
        }
        let shadowing = p.shadowing()?;
        if p.mode() == Mode::Transmission && shadowing != Shadowing::None {
            return Err(p.error(
                "shadowing",
                format!(
                    "\"{shadowing}\" shadows facet reflection only; use \"none\" in transmission"
                ),
            ));
        }
        Ok(Facet::new(n, k, p.slopes()?)?
            .with_films(&p.films()?, p.wavelength())?
            .with_shadowing(shadowing))
    }

    #[inline]
    fn evaluate(&self, g: &Geometry, mode: Mode) -> Mueller {
        self.mueller(g, mode)
    }
}

impl Facet {
    /// A facet model of index `n + ik` (`n` and `k` in the ranges of [`Facet::SPEC`]) and
    /// the given slopes. Transmission uses the real part only.
    ///
    /// # Errors
    /// [`ParamError`] naming `n` or `k` when it is out of range.
    pub fn new(n: f64, k: f64, slopes: SlopeDistribution) -> Result<Self, ParamError> {
        Ok(Facet {
            interface: Interface::bare(Self::SPEC.check("n", n)?, Self::SPEC.check("k", k)?),
            slopes,
            shadowing: Shadowing::None,
        })
    }

    /// The same facets coated with `films` (listed as grown on the binder) at vacuum
    /// wavelength `wavelength` (µm): each facet carries the stack (THEORY.md Sec. 14).
    ///
    /// # Errors
    /// [`ParamError`] naming `films` for a non-physical film or wavelength.
    pub fn with_films(self, films: &[Film], wavelength: f64) -> Result<Self, ParamError> {
        let coating =
            Coating::new(self.interface.index(), films, wavelength).map_err(|e| ParamError {
                key: "films".into(),
                message: e.to_string(),
            })?;
        Ok(Facet {
            interface: Interface::coated(coating),
            ..self
        })
    }

    /// The same facets with the shadowing function `shadowing` in reflection.
    pub fn with_shadowing(self, shadowing: Shadowing) -> Self {
        Facet { shadowing, ..self }
    }

    /// The shadowing function of reflection.
    pub fn shadowing(&self) -> Shadowing {
        self.shadowing
    }

    /// The complex index.
    pub fn index(&self) -> Complex {
        self.interface.index()
    }

    /// The interface each facet reflects and transmits by.
    pub fn interface(&self) -> &Interface {
        &self.interface
    }

    /// The interface light is transmitted through: the binder non-absorbing, with the real
    /// part of its index (the model-file reader requires `k = 0` in transmission).
    /// `None` for a coated binder, whose amplitudes are complex.
    #[inline]
    fn transmitting(&self) -> Option<RealInterface> {
        match self.interface {
            Interface::Bare { n, .. } => Some(RealInterface::new(n)),
            Interface::Coated(_) => None,
        }
    }

    /// The slope distribution.
    pub fn slopes(&self) -> &SlopeDistribution {
        &self.slopes
    }

    /// The Mueller-matrix BRDF or BTDF (sr⁻¹).
    #[inline]
    pub fn mueller(&self, g: &Geometry, mode: Mode) -> Mueller {
        match mode {
            Mode::Reflection => self.reflection(g),
            Mode::Transmission => self.transmission(g),
        }
    }

    /// `F = P(ζ) / (4 cos⁴θn cos θi cos θs) · M(J)` (THEORY.md Sec. 7).
    ///
    /// `J = R_s diag(r_s, r_p) R_i`, with `R_i`, `R_s` the rotations from the global s/p
    /// bases of the two rays to the local basis of the facet; so
    /// `M(J) = M(R_s) M(diag(r_s, r_p)) M(R_i)` is formed in closed form
    /// (`local_rotations`, `rotated_diagonal`), with no vectors, cross products or
    /// square roots for the bases.
    #[inline]
    pub fn reflection(&self, g: &Geometry) -> Mueller {
        let ((sin_i, cos_i), (sin_s, cos_s)) = sin_cos_pair(g.theta_i, g.theta_s);
        let (sin_p, cos_p) = sin_cos(g.phi_s);
        // h = k_s − k_i, the unnormalized facet normal.
        let (hx, hy, hz) = (sin_s * cos_p - sin_i, sin_s * sin_p, cos_s + cos_i);
        let len2 = hx * hx + hy * hy + hz * hz;
        let rot = match local_rotations((sin_i, cos_i), (sin_s, cos_s), (sin_p, cos_p), len2) {
            Some(rot) if hz > 0.0 => rot,
            _ => return self.reflection_by_projections(g),
        };
        // 1/h_z² and 1/(4 cos θi cos θs) from one division.
        let inv = 1.0 / (hz * hz * (4.0 * cos_i * cos_s));
        let inv_hz2 = inv * (4.0 * cos_i * cos_s);
        let tan2 = (hx * hx + hy * hy) * inv_hz2;
        let density = self.slopes.density_of_tan2(tan2);
        // |k_s − k_i| = 2 cos ι for unit k_i and its mirror image k_s.
        let cos2_iota = (0.25 * len2).min(1.0);
        let (rs2, rp2, z) = match self.interface.as_real() {
            // No absorption and no total reflection: real amplitudes.
            Some(bare) if bare.n() >= 1.0 => {
                let (r_s, r_p) = bare.reflection_of_cos2(cos2_iota);
                (r_s * r_s, r_p * r_p, Complex::new(r_s * r_p, 0.0))
            }
            _ => {
                let fr = self.interface.amplitudes(Side::Air, cos2_iota.sqrt());
                (fr.r_s.norm_sqr(), fr.r_p.norm_sqr(), fr.r_s * fr.r_p.conj())
            }
        };
        let shadow =
            self.shadowing
                .reflection(&self.slopes, (sin_i, cos_i), (sin_s, cos_s), (sin_p, cos_p));
        // G P/(4 cos⁴θn cos θi cos θs) with 1/cos⁴θn = (|h|²/h_z²)².
        let scale = density * (len2 * len2) * (inv_hz2 * inv) * shadow;
        let half = 0.5 * scale;
        rotated_diagonal(half * (rs2 + rp2), half * (rs2 - rp2), z * scale, &rot)
    }

    /// [`Facet::reflection`] built from the local basis vectors ([`facet_projections`]),
    /// for the geometries where the closed form's rotations are undefined: the scattered
    /// ray at the pole (its basis follows the `k ∥ ẑ` convention) or retro-reflection
    /// (`k_s = −k_i`, where any local basis serves).
    #[cold]
    fn reflection_by_projections(&self, g: &Geometry) -> Mueller {
        let (sin_i, cos_i) = g.theta_i.sin_cos();
        let (sin_s, cos_s) = g.theta_s.sin_cos();
        let (sin_p, cos_p) = g.phi_s.sin_cos();
        let k_i = Vec3::new(sin_i, 0.0, -cos_i);
        let k_s = Vec3::new(sin_s * cos_p, sin_s * sin_p, cos_s);
        let Some(facet) = ReflectingFacet::of(&k_i, &k_s) else {
            return Mueller::zeros();
        };
        let normal = facet.normal;
        let b_i = SpBasis::of_angles(sin_i, 0.0, 1.0, &k_i);
        let b_s = SpBasis::of_angles(sin_s, sin_p, cos_p, &k_s);
        let m = match self.interface.as_real() {
            Some(bare) if bare.n() >= 1.0 => {
                let (r_s, r_p) = bare.reflection(facet.cos_iota);
                let (a, b) = facet_projections(&k_i, &b_i, &k_s, &b_s, &normal);
                mueller_of_real_jones(&(a * r_s + b * r_p))
            }
            _ => {
                let fr = self.interface.amplitudes(Side::Air, facet.cos_iota);
                mueller_of_jones(&facet_jones(
                    &k_i, &b_i, &k_s, &b_s, &normal, fr.r_s, fr.r_p,
                ))
            }
        };
        let c2 = normal.z * normal.z;
        let shadow =
            self.shadowing
                .reflection(&self.slopes, (sin_i, cos_i), (sin_s, cos_s), (sin_p, cos_p));
        let scale = self.slopes.density_of_tan2(facet.tan2) / (4.0 * c2 * c2 * cos_i * cos_s);
        m * scale * shadow
    }

    /// `F = P(ζ) n³ cos²ι_t / (cos⁴θn cos θi cos θt (n cos ι_t − cos ι_i)²) · M(J)`
    /// (THEORY.md Sec. 8); zero where no facet refracts `k_i` into `k_t`.
    #[inline]
    pub fn transmission(&self, g: &Geometry) -> Mueller {
        let Some(surface) = self.transmitting() else {
            return super::coated::facet_transmission(&self.interface, &self.slopes, g);
        };
        let n = surface.n();
        let ((sin_i, cos_i), (sin_s, cos_s)) = sin_cos_pair(g.theta_i, g.theta_s);
        let (sin_p, cos_p) = sin_cos(g.phi_s);
        let k_i = Vec3::new(sin_i, 0.0, -cos_i);
        let k_t = Vec3::new(sin_s * cos_p, sin_s * sin_p, -cos_s);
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
        // The facet refracts k_i into k_t by construction (sin ι_i ≤ n), so the
        // coefficients are real.
        let (t_s, t_p, _) = surface.transmission(cos_ii.min(1.0));
        let b_i = SpBasis::of_angles(sin_i, 0.0, 1.0, &k_i);
        let b_t = SpBasis::of_angles(sin_s, sin_p, cos_p, &k_t);
        let (a, b) = facet_projections(&k_i, &b_i, &k_t, &b_t, &normal);
        let m = mueller_of_real_jones(&(a * t_s + b * t_p));
        let cn = normal.z;
        let tan2 = (h.x * h.x + h.y * h.y) / (h.z * h.z);
        let d = n * cos_it - cos_ii;
        let scale = self.slopes.density_of_tan2(tan2) * n * n * n * cos_it * cos_it
            / (cn * cn * cn * cn * cos_i * cos_s * d * d);
        m * scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slope::SlopeFamily;

    fn facets() -> Vec<Facet> {
        let gauss = SlopeDistribution::new(SlopeFamily::Gaussian, 0.3).unwrap();
        let expo = SlopeDistribution::new(SlopeFamily::Exponential, 0.2).unwrap();
        vec![
            Facet::new(1.5, 0.0, gauss).unwrap(),
            Facet::new(1.05, 0.0, gauss).unwrap(),
            Facet::new(1.6, 0.4, expo).unwrap(),
            Facet::new(0.7, 0.0, gauss).unwrap(),
            Facet::new(0.2, 3.5, expo).unwrap(),
            Facet::new(1.5, 0.0, gauss)
                .unwrap()
                .with_films(
                    &[Film {
                        n: Complex::new(1.38, 0.0),
                        thickness: 0.1,
                    }],
                    0.633,
                )
                .unwrap(),
            Facet::new(0.2, 3.5, expo)
                .unwrap()
                .with_films(
                    &[Film {
                        n: Complex::new(1.6, 0.1),
                        thickness: 0.2,
                    }],
                    0.633,
                )
                .unwrap()
                .with_shadowing(Shadowing::Smith),
        ]
    }

    /// Largest element difference relative to the largest element of `b`.
    fn relative_difference(a: &Mueller, b: &Mueller) -> f64 {
        (a - b).abs().max() / b.abs().max().max(1e-300)
    }

    #[test]
    fn closed_form_reflection_equals_the_construction_from_basis_vectors() {
        let mut state = 0x5851_f42d_4c95_7f2d_u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let half_pi = std::f64::consts::FRAC_PI_2;
        let mut geometries: Vec<Geometry> = (0..20_000)
            .map(|_| Geometry {
                theta_i: uniform() * 1.55,
                theta_s: uniform() * 1.55,
                phi_s: (uniform() - 0.5) * 4.0 * std::f64::consts::PI,
            })
            .collect();
        // Near retro-reflection (the two rotations nearly cancel), near the specular
        // direction, at normal incidence and at grazing angles.
        for t in [1e-9, 0.2, 0.9, 1.4] {
            for d in [1e-13, 1e-10, 1e-7, 1e-4] {
                for (ts, ps) in [
                    (t, std::f64::consts::PI - d),
                    (t + d, std::f64::consts::PI + d),
                    (t + d, 0.0),
                    (t, d),
                ] {
                    geometries.push(Geometry {
                        theta_i: t,
                        theta_s: ts,
                        phi_s: ps,
                    });
                }
            }
            geometries.push(Geometry {
                theta_i: 0.0,
                theta_s: t,
                phi_s: 2.0,
            });
            geometries.push(Geometry {
                theta_i: t,
                theta_s: half_pi - 1e-9,
                phi_s: 1.0,
            });
        }
        for f in facets() {
            for g in &geometries {
                let (fast, slow) = (f.reflection(g), f.reflection_by_projections(g));
                let e = relative_difference(&fast, &slow);
                assert!(
                    e < 1e-12 || slow.abs().max() < 1e-250,
                    "n = {}, {g:?}: relative difference {e:e}\n{fast}\n{slow}",
                    f.index()
                );
            }
        }
    }

    #[test]
    fn nearly_index_matched_facet_reflection_keeps_full_precision() {
        // n = 1.000001: the Fresnel amplitudes are ~1e-7 and come from n² − 1; the first
        // row evaluated in 40-digit arithmetic from the definitions (the basis-vector
        // construction in double precision is off by 2e-10 here).
        let f = Facet::new(
            1.000001,
            0.0,
            SlopeDistribution::new(SlopeFamily::Gaussian, 0.3).unwrap(),
        )
        .unwrap();
        let g = Geometry {
            theta_i: 0.7531718730710931,
            theta_s: 0.2243389890342347,
            phi_s: 1.0929036541199537,
        };
        let m = f.reflection(&g);
        let exact = [
            9.818_861_737_805_929e-14,
            3.553_546_676_607_057e-14,
            -2.038_136_747_978_98e-14,
        ];
        for (c, e) in exact.iter().enumerate() {
            assert!(
                (m[(0, c)] - e).abs() < 1e-14 * exact[0],
                "m0{c} = {} vs {e}",
                m[(0, c)]
            );
        }
    }

    #[test]
    fn index_matched_facets_reflect_nothing() {
        let f = Facet::new(
            1.0,
            0.0,
            SlopeDistribution::new(SlopeFamily::Gaussian, 0.3).unwrap(),
        )
        .unwrap();
        for (ti, ts, ps) in [(0.3, 0.5, 2.0), (1.5, 1.4, -0.2), (0.0, 0.9, 3.0)] {
            let g = Geometry {
                theta_i: ti,
                theta_s: ts,
                phi_s: ps,
            };
            assert_eq!(f.reflection(&g), Mueller::zeros(), "{g:?}");
        }
    }

    #[test]
    fn degenerate_geometries_fall_back_to_the_basis_vector_construction() {
        let f = &facets()[0];
        // Exact retro-reflection and a scattered ray at the pole.
        for g in [
            Geometry {
                theta_i: 0.4,
                theta_s: 0.4,
                phi_s: std::f64::consts::PI,
            },
            Geometry {
                theta_i: 0.4,
                theta_s: 0.0,
                phi_s: 0.3,
            },
            Geometry {
                theta_i: 0.0,
                theta_s: 0.0,
                phi_s: 0.0,
            },
        ] {
            assert_eq!(f.reflection(&g), f.reflection_by_projections(&g), "{g:?}");
        }
    }
}
