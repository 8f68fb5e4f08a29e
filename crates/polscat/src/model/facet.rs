//! Facet scattering by the rough exposed surface: reflection (THEORY.md Sec. 7) and
//! transmission (Sec. 8).

use crate::geometry::{Geometry, Mode};
use crate::polar::fresnel::{reflection_real, transmission_real};
use crate::polar::{
    fresnel_coefficients, mueller_of_jones, mueller_of_real_jones, Complex, Jones, Mueller,
    RealJones, SpBasis, Vec3,
};
use crate::slope::SlopeDistribution;

/// Facet-model scattering of a rough interface between air and a medium of index
/// `n + ik`, with no shadowing. Reflection: SCATMECH's `Facet_BRDF_Model` type 0;
/// transmission (real `n` only): type 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Facet {
    n: Complex,
    slopes: SlopeDistribution,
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

impl Facet {
    /// A facet model of index `n + ik` and the given slopes. Validation of the ranges is
    /// done by the model-file reader; here `n` must have a positive real part and `k ≥ 0`.
    pub fn new(n: f64, k: f64, slopes: SlopeDistribution) -> Self {
        Facet {
            n: Complex::new(n, k),
            slopes,
        }
    }

    /// The complex index.
    pub fn index(&self) -> Complex {
        self.n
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
    #[inline]
    pub fn reflection(&self, g: &Geometry) -> Mueller {
        // The directions of Geometry::k_incident and k_scattered, keeping the sines and
        // cosines for the bases.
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
        let m = if self.n.im == 0.0 && self.n.re >= 1.0 {
            // No absorption and no total reflection: a real Jones matrix.
            let (r_s, r_p) = reflection_real(facet.cos_iota, self.n.re);
            let (a, b) = facet_projections(&k_i, &b_i, &k_s, &b_s, &normal);
            mueller_of_real_jones(&(a * r_s + b * r_p))
        } else {
            let fr = fresnel_coefficients(facet.cos_iota, self.n);
            mueller_of_jones(&facet_jones(
                &k_i, &b_i, &k_s, &b_s, &normal, fr.r_s, fr.r_p,
            ))
        };
        let c2 = normal.z * normal.z;
        let scale = self.slopes.density_of_tan2(facet.tan2) / (4.0 * c2 * c2 * cos_i * cos_s);
        m * scale
    }

    /// `F = P(ζ) n³ cos²ι_t / (cos⁴θn cos θi cos θt (n cos ι_t − cos ι_i)²) · M(J)`
    /// (THEORY.md Sec. 8); zero where no facet refracts `k_i` into `k_t`.
    #[inline]
    pub fn transmission(&self, g: &Geometry) -> Mueller {
        let n = self.n.re;
        let (sin_i, cos_i) = g.theta_i.sin_cos();
        let (sin_s, cos_s) = g.theta_s.sin_cos();
        let (sin_p, cos_p) = g.phi_s.sin_cos();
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
        let (t_s, t_p, _) = transmission_real(cos_ii.min(1.0), n);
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
