//! Facet scattering by the rough exposed surface: reflection (THEORY.md Sec. 7) and
//! transmission (Sec. 8).

use crate::geometry::{Geometry, Mode};
use crate::polar::{
    fresnel_coefficients, mueller_of_jones, Complex, Jones, Mueller, SpBasis, Vec3,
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
}

impl ReflectingFacet {
    /// The bisecting facet of a reflection geometry, or `None` when it would face down
    /// (only for `k_s = k_i`, which cannot occur for an upward `k_s`).
    #[inline]
    pub fn of(k_i: &Vec3, k_s: &Vec3) -> Option<Self> {
        let h = k_s - k_i;
        let len = h.norm();
        if len == 0.0 {
            return None;
        }
        let normal = h / len;
        if normal.z <= 0.0 {
            return None;
        }
        Some(ReflectingFacet {
            normal,
            cos_theta_n: normal.z,
            cos_iota: (-k_i.dot(&normal)).clamp(0.0, 1.0),
        })
    }

    /// `tan θn`, the slope magnitude of the facet.
    #[inline]
    pub fn slope(&self) -> f64 {
        let c = self.cos_theta_n;
        (1.0 - c * c).max(0.0).sqrt() / c
    }
}

/// The local s direction of a facet, `unit(k × n̂)`; when `k ∥ n̂` (retro-reflection or
/// normal incidence on the facet) any direction ⊥ k serves, and the ray's own ŝ is taken.
#[inline]
pub(crate) fn local_s(k: &Vec3, normal: &Vec3, fallback: &Vec3) -> Vec3 {
    let c = k.cross(normal);
    let len = c.norm();
    if len > 1e-12 {
        c / len
    } else {
        *fallback
    }
}

/// The Jones matrix of a facet between the global s/p bases of the incoming ray `k₁` and
/// the outgoing ray `k₂`: `E' = a_s (E·ŝ_l) ŝ_l + a_p (E·p̂_l,1) p̂_l,2` with
/// `ŝ_l = unit(k₁ × n̂)`, `p̂_l,j = k_j × ŝ_l` (THEORY.md Secs. 7–8).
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
    let s_l = local_s(k1, normal, &b1.s);
    let p_l1 = k1.cross(&s_l);
    let p_l2 = k2.cross(&s_l);
    let (s1, p1) = (s_l.dot(&b1.s), s_l.dot(&b1.p));
    let (q1, q2) = (p_l1.dot(&b1.s), p_l1.dot(&b1.p));
    let (os, op) = (b2.s.dot(&s_l), b2.p.dot(&s_l));
    let (ps, pp) = (b2.s.dot(&p_l2), b2.p.dot(&p_l2));
    Jones::new(
        a_s * (os * s1) + a_p * (ps * q1),
        a_s * (os * p1) + a_p * (ps * q2),
        a_s * (op * s1) + a_p * (pp * q1),
        a_s * (op * p1) + a_p * (pp * q2),
    )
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
        let k_i = g.k_incident();
        let k_s = g.k_scattered(Mode::Reflection);
        let Some(facet) = ReflectingFacet::of(&k_i, &k_s) else {
            return Mueller::zeros();
        };
        let fr = fresnel_coefficients(facet.cos_iota, self.n);
        let (b_i, b_s) = (SpBasis::of(&k_i), SpBasis::of(&k_s));
        let j = facet_jones(&k_i, &b_i, &k_s, &b_s, &facet.normal, fr.r_s, fr.r_p);
        let c2 = facet.cos_theta_n * facet.cos_theta_n;
        let scale = self.slopes.density(facet.slope()) / (4.0 * c2 * c2 * g.theta_i.cos() * k_s.z);
        mueller_of_jones(&j) * scale
    }

    /// `F = P(ζ) n³ cos²ι_t / (cos⁴θn cos θi cos θt (n cos ι_t − cos ι_i)²) · M(J)`
    /// (THEORY.md Sec. 8); zero where no facet refracts `k_i` into `k_t`.
    #[inline]
    pub fn transmission(&self, g: &Geometry) -> Mueller {
        let n = self.n.re;
        let k_i = g.k_incident();
        let k_t = g.k_scattered(Mode::Transmission);
        let mut h = k_i - k_t * n;
        if h.z < 0.0 {
            h = -h;
        }
        let len = h.norm();
        if len == 0.0 {
            return Mueller::zeros();
        }
        let normal = h / len;
        let cos_ii = -k_i.dot(&normal);
        let cos_it = -k_t.dot(&normal);
        if cos_ii <= 0.0 || cos_it <= 0.0 || normal.z <= 0.0 {
            return Mueller::zeros();
        }
        let fr = fresnel_coefficients(cos_ii.min(1.0), self.n);
        let (b_i, b_t) = (SpBasis::of(&k_i), SpBasis::of(&k_t));
        let j = facet_jones(&k_i, &b_i, &k_t, &b_t, &normal, fr.t_s, fr.t_p);
        let cn = normal.z;
        let slope = (1.0 - cn * cn).max(0.0).sqrt() / cn;
        let d = n * cos_it - cos_ii;
        let scale = self.slopes.density(slope) * n * n * n * cos_it * cos_it
            / (cn * cn * cn * cn * g.theta_i.cos() * (-k_t.z) * d * d);
        mueller_of_jones(&j) * scale
    }
}
