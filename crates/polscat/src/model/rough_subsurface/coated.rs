//! The crossings and pairs of a rough surface coated with thin films (THEORY.md Secs. 9
//! and 14), in complex arithmetic: the film follows each facet, and its transmission
//! amplitudes are complex even for lossless films (a phase difference between s and p),
//! so each crossing is a complex Jones matrix and a pair fills all sixteen Mueller
//! elements, the retardance elements included.

use super::crossing::Crossed;
use super::RoughSubsurface;
use crate::model::facet::facet_jones;
use crate::phase::{PhaseFunction, PhaseKind, RAYLEIGH_NORM};
use crate::polar::Vec3;
use crate::polar::{mueller_of_jones, Complex, Interface, Jones, RealInterface, SpBasis};
use crate::slope::normal_of_tilt;

/// All sixteen Mueller elements of a pair, row by row.
pub(super) type FullBlock = [f64; 16];

/// The elements of a [`FullBlock`] that couple `(I, Q)` with `(U, V)`: those the mirror
/// image `y → −y` of a pair reverses (`m02 m03 m12 m13 m20 m21 m30 m31`).
pub(super) const MIRROR_ODD: [usize; 8] = [2, 3, 6, 7, 8, 9, 12, 13];

/// One crossing of the coated rough interface by a ray, with its power-normalized complex
/// Jones matrix.
#[derive(Clone, Copy, Debug)]
pub(super) struct CoatedCrossing {
    /// The internal direction (downward for the incident side, upward for the exit side).
    pub(super) k: Vec3,
    /// Its s/p basis.
    pub(super) basis: SpBasis,
    /// The Jones matrix between the global s/p bases of the external and internal rays (in
    /// the direction light travels), scaled so that `M(J)` is the Mueller transmittance.
    pub(super) jones: Jones,
    /// `|k·ẑ|`, the depth cosine `c₁` or `c₂`.
    pub(super) cos_z: f64,
    /// The importance weight of the facet (1 unless drawn by the weighted smooth map).
    pub(super) weight: f64,
    /// The first row (incident side) or column (exit side) of `M(J)`: how a depolarizing
    /// interior couples to the crossing.
    pub(super) intensity: [f64; 4],
}

impl Crossed for CoatedCrossing {
    #[inline]
    fn weight(&self) -> f64 {
        self.weight
    }
}

impl CoatedCrossing {
    /// `M(J)` of the crossing's Jones matrix.
    fn from_jones(
        k: Vec3,
        basis: SpBasis,
        jones: Jones,
        cos_z: f64,
        weight: f64,
        row: bool,
    ) -> Self {
        let m = mueller_of_jones(&jones);
        let intensity = if row {
            [m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(0, 3)]]
        } else {
            [m[(0, 0)], m[(1, 0)], m[(2, 0)], m[(3, 0)]]
        };
        CoatedCrossing {
            k,
            basis,
            jones,
            cos_z,
            weight,
            intensity,
        }
    }

    /// The crossing into the binder (real index of `refraction`) coated as `coated` of the
    /// incident ray `k_i` (s/p basis `b_i`) through the facet of slope `tilt` seen by it,
    /// with the facet's importance `weight` (THEORY.md Sec. 9, steps 1–2); `None` when the
    /// refracted ray points up.
    #[inline]
    pub(super) fn entering(
        refraction: &RealInterface,
        coated: &Interface,
        tilt: [f64; 2],
        weight: f64,
        k_i: &Vec3,
        b_i: &SpBasis,
    ) -> Option<Self> {
        if weight == 0.0 {
            return None;
        }
        let normal = normal_of_tilt(tilt);
        let cos_i = (-k_i.dot(&normal)).clamp(0.0, 1.0);
        // The films do not change the direction in the binder (Snell's invariant).
        let (k_t, cos_t) = refraction.refract(k_i, &normal, cos_i);
        if k_t.z >= 0.0 {
            return None;
        }
        let (a_s, a_p) = coated.power_transmission(cos_i, cos_t);
        let b_t = SpBasis::of(&k_t);
        let jones = facet_jones(k_i, b_i, &k_t, &b_t, &normal, a_s, a_p);
        Some(Self::from_jones(k_t, b_t, jones, -k_t.z, weight, true))
    }

    /// The crossing out of the coated binder towards `k_s` (s/p basis `b_s`) through the
    /// facet of slope `tilt` seen by it: the internal direction the facet refracts into
    /// `k_s`, and the transmittance binder → air (THEORY.md Sec. 9, step 3); `None` when
    /// that internal direction points down.
    #[inline]
    pub(super) fn leaving(
        refraction: &RealInterface,
        coated: &Interface,
        tilt: [f64; 2],
        weight: f64,
        k_s: &Vec3,
        b_s: &SpBasis,
    ) -> Option<Self> {
        if weight == 0.0 {
            return None;
        }
        let normal = normal_of_tilt(tilt);
        let cos_a = k_s.dot(&normal).clamp(0.0, 1.0);
        let (back, cos_b) = refraction.refract(&-k_s, &normal, cos_a);
        if back.z >= 0.0 {
            return None;
        }
        // Binder → air: the same amplitudes as the way in (reciprocity).
        let (a_s, a_p) = coated.power_transmission(cos_a, cos_b);
        let k_in = -back;
        let b_in = SpBasis::of(&k_in);
        let jones = facet_jones(&k_in, &b_in, k_s, b_s, &normal, a_s, a_p);
        Some(Self::from_jones(k_in, b_in, jones, k_in.z, weight, false))
    }
}

impl RoughSubsurface {
    /// The contribution of one pair through the coated surface,
    /// `T₂ [ω P/(c₁+c₂) + ρ D/(π(1−ρR))] T₁ / n²` (THEORY.md Sec. 9, steps 4–5, with the
    /// coated `T` and `R` of Sec. 14), row by row.
    #[inline]
    pub(super) fn coated_pair(&self, inc: &CoatedCrossing, out: &CoatedCrossing) -> FullBlock {
        let depth = 1.0 / (inc.cos_z + out.cos_z);
        let (k1, k2) = (&inc.k, &out.k);
        let cos_theta = k1.dot(k2).clamp(-1.0, 1.0);
        let mut block = [0.0; 16];
        let depolarized = match self.phase.kind {
            PhaseKind::RayleighHg | PhaseKind::Rayleigh => {
                let (rayleigh, _) = PhaseFunction::rayleigh_jones(k1, &inc.basis, k2, &out.basis);
                let middle = rayleigh.map(|x| Complex::new(x, 0.0));
                let j = out.jones * middle * inc.jones;
                let scale = if self.phase.kind == PhaseKind::Rayleigh {
                    self.single_factor * RAYLEIGH_NORM * depth
                } else {
                    let p_hg = self.phase.hg.eval(cos_theta);
                    self.single_factor * p_hg * 2.0 / (1.0 + cos_theta * cos_theta) * depth
                };
                let m = mueller_of_jones(&j);
                for r in 0..4 {
                    for c in 0..4 {
                        block[4 * r + c] = scale * m[(r, c)];
                    }
                }
                self.diffuse_factor
            }
            PhaseKind::Hg => {
                let p_hg = self.phase.hg.eval(cos_theta);
                self.diffuse_factor + self.single_factor * p_hg * depth
            }
        };
        if depolarized != 0.0 {
            let (c, r) = (&out.intensity, &inc.intensity);
            for a in 0..4 {
                for b in 0..4 {
                    block[4 * a + b] += depolarized * c[a] * r[b];
                }
            }
        }
        block
    }
}
