//! One crossing of the rough surface by a ray, and the contribution of a pair of crossings
//! (THEORY.md Sec. 9, steps 1–5), in real arithmetic: below the critical angle every
//! transmission amplitude is real, so each crossing is a real Jones matrix and a pair
//! fills only the ten Mueller elements of a [`Block`].

use super::RoughSubsurface;
use crate::model::facet::facet_projections;
use crate::phase::{PhaseFunction, PhaseKind, RAYLEIGH_NORM};
use crate::polar::{RealInterface, RealJones, SpBasis, Vec3};
use crate::slope::normal_of_tilt;

/// `x y`, element by element (the products the pair contribution is formed of).
#[inline]
fn mul(x: &RealJones, y: &RealJones) -> RealJones {
    RealJones::new(
        x[(0, 0)] * y[(0, 0)] + x[(0, 1)] * y[(1, 0)],
        x[(0, 0)] * y[(0, 1)] + x[(0, 1)] * y[(1, 1)],
        x[(1, 0)] * y[(0, 0)] + x[(1, 1)] * y[(1, 0)],
        x[(1, 0)] * y[(0, 1)] + x[(1, 1)] * y[(1, 1)],
    )
}

/// The ten elements a real Jones matrix (or a depolarizing block) can make non-zero, in the
/// order `m00 m01 m02 m10 m11 m12 m20 m21 m22 m33`.
pub(super) type Block = [f64; 10];

/// Where each [`Block`] entry sits in the Mueller matrix.
pub(super) const BLOCK_INDEX: [(usize, usize); 10] = [
    (0, 0),
    (0, 1),
    (0, 2),
    (1, 0),
    (1, 1),
    (1, 2),
    (2, 0),
    (2, 1),
    (2, 2),
    (3, 3),
];

/// `M(J)` of a real Jones matrix (THEORY.md Sec. 1), restricted to the elements that can be
/// non-zero, scaled by `scale`.
#[inline]
pub(super) fn block_of_real_jones(j: &RealJones, scale: f64) -> Block {
    let (a, b, c, d) = (j[(0, 0)], j[(0, 1)], j[(1, 0)], j[(1, 1)]);
    let h = 0.5 * scale;
    let (aa, bb, cc, dd) = (a * a, b * b, c * c, d * d);
    [
        h * (aa + bb + cc + dd),
        h * (aa - bb + cc - dd),
        scale * (a * b + c * d),
        h * (aa + bb - cc - dd),
        h * (aa - bb - cc + dd),
        scale * (a * b - c * d),
        scale * (a * c + b * d),
        scale * (a * c - b * d),
        scale * (a * d + b * c),
        scale * (a * d - b * c),
    ]
}

/// A crossing of the surface as the pairs see it: a value that can be copied into the exit
/// slot of a replicate, with the importance weight of its facet.
pub(super) trait Crossed: Copy {
    /// The importance weight of the facet (1 unless drawn by the weighted smooth map).
    fn weight(&self) -> f64;
}

impl Crossed for Crossing {
    #[inline]
    fn weight(&self) -> f64 {
        self.weight
    }
}

/// One crossing of the rough interface by a ray, with its power-normalized Jones matrix.
#[derive(Clone, Copy, Debug)]
pub(super) struct Crossing {
    /// The internal direction (downward for the incident side, upward for the exit side).
    pub(super) k: Vec3,
    /// Its s/p basis.
    pub(super) basis: SpBasis,
    /// The Jones matrix between the global s/p bases of the external and internal rays (in
    /// the direction light travels), scaled so that `M(J)` is the Mueller transmittance.
    pub(super) jones: RealJones,
    /// `|k·ẑ|`, the depth cosine `c₁` or `c₂`.
    pub(super) cos_z: f64,
    /// The importance weight of the facet (1 unless drawn by the weighted smooth map).
    pub(super) weight: f64,
    /// The first row (incident side) or column (exit side) of `M(J)`, entries 0–2 (the
    /// fourth is zero): how a depolarizing interior couples to the crossing.
    pub(super) intensity: [f64; 3],
}

impl Crossing {
    /// The crossing into the binder of the incident ray `k_i` (s/p basis `b_i`) through
    /// the facet of slope `tilt` seen by it, with the facet's importance `weight`
    /// (THEORY.md Sec. 9, steps 1–2); `None` when the refracted ray points up.
    #[inline]
    pub(super) fn entering(
        surface: &RealInterface,
        tilt: [f64; 2],
        weight: f64,
        k_i: &Vec3,
        b_i: &SpBasis,
    ) -> Option<Crossing> {
        if weight == 0.0 {
            return None;
        }
        let normal = normal_of_tilt(tilt);
        let cos_i = (-k_i.dot(&normal)).clamp(0.0, 1.0);
        let (k_t, cos_t) = surface.refract(k_i, &normal, cos_i);
        if k_t.z >= 0.0 {
            return None;
        }
        let b_t = SpBasis::of(&k_t);
        let (a_s, a_p) = surface.power_transmission(cos_i, cos_t);
        let jones = crossing_jones(k_i, b_i, &k_t, &b_t, &normal, a_s, a_p);
        // First row of M(J): ½(a²+b²+c²+d²), ½(a²−b²+c²−d²), ab+cd.
        let (a, b, c, d) = (jones[(0, 0)], jones[(0, 1)], jones[(1, 0)], jones[(1, 1)]);
        let intensity = [
            0.5 * (a * a + b * b + c * c + d * d),
            0.5 * (a * a - b * b + c * c - d * d),
            a * b + c * d,
        ];
        Some(Crossing {
            k: k_t,
            basis: b_t,
            jones,
            cos_z: -k_t.z,
            weight,
            intensity,
        })
    }

    /// The crossing out of the binder towards the scattered direction `k_s` (s/p basis
    /// `b_s`) through the facet of slope `tilt` seen by it: the internal direction the
    /// facet refracts into `k_s`, and the transmittance binder → air (THEORY.md Sec. 9,
    /// step 3); `None` when that internal direction points down.
    #[inline]
    pub(super) fn leaving(
        surface: &RealInterface,
        tilt: [f64; 2],
        weight: f64,
        k_s: &Vec3,
        b_s: &SpBasis,
    ) -> Option<Crossing> {
        if weight == 0.0 {
            return None;
        }
        let normal = normal_of_tilt(tilt);
        let cos_a = k_s.dot(&normal).clamp(0.0, 1.0);
        // The reverse ray −k_s refracts into the binder along −k_s'.
        let (back, cos_b) = surface.refract(&-k_s, &normal, cos_a);
        if back.z >= 0.0 {
            return None;
        }
        let k_in = -back;
        let b_in = SpBasis::of(&k_in);
        // Binder → air: the same power-normalized amplitudes as the way in (THEORY.md
        // Sec. 9, step 3).
        let (a_s, a_p) = surface.power_transmission(cos_a, cos_b);
        let jones = crossing_jones(&k_in, &b_in, k_s, b_s, &normal, a_s, a_p);
        // First column of M(J): ½(a²+b²+c²+d²), ½(a²+b²−c²−d²), ac+bd.
        let (a, b, c, d) = (jones[(0, 0)], jones[(0, 1)], jones[(1, 0)], jones[(1, 1)]);
        let intensity = [
            0.5 * (a * a + b * b + c * c + d * d),
            0.5 * (a * a + b * b - c * c - d * d),
            a * c + b * d,
        ];
        Some(Crossing {
            k: k_in,
            basis: b_in,
            jones,
            cos_z: k_in.z,
            weight,
            intensity,
        })
    }
}

/// The power-normalized Jones matrix `a_s A + a_p B` of a crossing from the facet's
/// projections `(A, B)` ([`facet_projections`]) and real amplitudes.
#[inline]
pub(in crate::model) fn crossing_jones(
    k1: &Vec3,
    b1: &SpBasis,
    k2: &Vec3,
    b2: &SpBasis,
    normal: &Vec3,
    a_s: f64,
    a_p: f64,
) -> RealJones {
    let (a, b) = facet_projections(k1, b1, k2, b2, normal);
    RealJones::new(
        a_s * a[(0, 0)] + a_p * b[(0, 0)],
        a_s * a[(0, 1)] + a_p * b[(0, 1)],
        a_s * a[(1, 0)] + a_p * b[(1, 0)],
        a_s * a[(1, 1)] + a_p * b[(1, 1)],
    )
}

impl RoughSubsurface {
    /// The contribution of one pair, `T₂ [ω P/(c₁+c₂) + ρ D/(π(1−ρR))] T₁ / n²`
    /// (THEORY.md Sec. 9, steps 4–5), as the ten elements that can be non-zero.
    #[inline]
    pub(super) fn pair(&self, inc: &Crossing, out: &Crossing) -> Block {
        let depth = 1.0 / (inc.cos_z + out.cos_z);
        let (k1, k2) = (&inc.k, &out.k);
        let cos_theta = k1.dot(k2).clamp(-1.0, 1.0);
        let mut block;
        let depolarized;
        match self.phase.kind {
            PhaseKind::RayleighHg | PhaseKind::Rayleigh => {
                let (rayleigh, _) = PhaseFunction::rayleigh_jones(k1, &inc.basis, k2, &out.basis);
                let j = mul(&out.jones, &mul(&rayleigh, &inc.jones));
                // ω/n² times the factor of M(J) in the phase matrix (THEORY.md Sec. 3).
                let scale = if self.phase.kind == PhaseKind::Rayleigh {
                    self.single_factor * RAYLEIGH_NORM * depth
                } else {
                    let p_hg = self.phase.hg.eval(cos_theta);
                    self.single_factor * p_hg * 2.0 / (1.0 + cos_theta * cos_theta) * depth
                };
                block = block_of_real_jones(&j, scale);
                depolarized = self.diffuse_factor;
            }
            PhaseKind::Hg => {
                let p_hg = self.phase.hg.eval(cos_theta);
                block = [0.0; 10];
                depolarized = self.diffuse_factor + self.single_factor * p_hg * depth;
            }
        }
        if depolarized != 0.0 {
            let (c, r) = (&out.intensity, &inc.intensity);
            for a in 0..3 {
                for b in 0..3 {
                    block[3 * a + b] += depolarized * c[a] * r[b];
                }
            }
        }
        block
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Geometry, Mode};
    use crate::model::{RoughSubsurfaceParams, Sampling};
    use crate::phase::{HenyeyGreenstein, PhaseFunction};
    use crate::polar::{internal_diffuse_reflectance, mueller_of_jones, Complex, Jones, Mueller};
    use crate::slope::{SlopeDistribution, SlopeFamily, VisibleSlopes};
    use rand::Rng;
    use std::f64::consts::PI;

    fn carc() -> RoughSubsurface {
        RoughSubsurface::new(RoughSubsurfaceParams {
            n: 1.5,
            slopes: SlopeDistribution::new(SlopeFamily::Exponential, 2.0).unwrap(),
            phase: PhaseFunction {
                hg: HenyeyGreenstein::new(0.3).unwrap(),
                kind: PhaseKind::RayleighHg,
            },
            albedo: 1.0,
            reflectance: 0.05,
            samples: 2000,
            seed: 1,
            sampling: Sampling::Sobol,
        })
        .unwrap()
    }

    fn complex(j: &RealJones) -> Jones {
        j.map(|x| Complex::new(x, 0.0))
    }

    #[test]
    fn real_jones_block_equals_the_general_mueller_map() {
        let j = RealJones::new(0.3, -0.7, 0.45, 0.9);
        let full = mueller_of_jones(&complex(&j));
        let block = block_of_real_jones(&j, 1.0);
        let mut m = Mueller::zeros();
        for (k, &(r, c)) in BLOCK_INDEX.iter().enumerate() {
            m[(r, c)] = block[k];
        }
        assert!((m - full).abs().max() < 1e-15, "{m}\n{full}");
    }

    #[test]
    fn pair_contribution_equals_the_product_of_mueller_matrices() {
        // T₂ V T₁ / (n² c₂) written with the general Mueller algebra of the phase function.
        let model = carc();
        let side = model.incident_side(1.0);
        let g = Geometry {
            theta_i: 1.0,
            theta_s: 0.4,
            phi_s: 2.0,
        };
        let k_s = g.k_scattered(Mode::Reflection);
        let b_s = SpBasis::of(&k_s);
        let visible = VisibleSlopes::exiting(model.slopes, &k_s);
        let mut rng = crate::sampling::stream(&[9]);
        let mut checked = 0;
        let crate::model::rough_subsurface::Crossings::Bare(crossings) = &side.crossings else {
            unreachable!()
        };
        for inc in crossings.iter().flatten().take(50) {
            let tilt = visible.sample(|| rng.gen::<f64>());
            let Some(out) = Crossing::leaving(&model.surface, tilt, 1.0, &k_s, &b_s) else {
                continue;
            };
            let t1 = mueller_of_jones(&complex(&inc.jones));
            let t2 = mueller_of_jones(&complex(&out.jones));
            let p = model.phase.mueller(&inc.k, &inc.basis, &out.k, &out.basis);
            let (c1, c2) = (inc.cos_z, out.cos_z);
            let mut d = Mueller::zeros();
            d[(0, 0)] = 1.0;
            let v = p * (model.albedo * c2 / (c1 + c2))
                + d * (model.reflectance / PI * c2
                    / (1.0 - model.reflectance * internal_diffuse_reflectance(1.5)));
            let expect = t2 * v * t1 / (1.5 * 1.5 * c2);
            let block = model.pair(inc, &out);
            let mut got = Mueller::zeros();
            for (k, &(r, c)) in BLOCK_INDEX.iter().enumerate() {
                got[(r, c)] = block[k];
            }
            assert!(
                (got - expect).abs().max() < 1e-13 * expect.abs().max(),
                "{got}\n{expect}"
            );
            checked += 1;
        }
        assert!(checked > 20);
    }
}
