//! What the binder surface does to light: the reflection and transmission amplitudes of
//! the interface between air and the binder, from either side, at a local angle.
//!
//! [`Interface`] is the one description every model uses: the facet model reflects and
//! transmits by it on each facet, the subsurface models cross it on the way in and out,
//! and the internal reflectance of the diffuse bulk integrates its binder-side
//! reflectance. [`Interface::amplitudes`] gives the complex amplitudes in general (an
//! absorbing binder, total internal reflection); [`RealInterface`] the real amplitudes of
//! a non-absorbing bare interface below the critical angle, in the forms the hot paths
//! evaluate fastest.
//!
//! A coated interface (THEORY.md Sec. 14: a stack of thin films on the binder, at a
//! wavelength) is a second variant of [`Interface`]: its amplitudes are complex, differ
//! between the two sides, and need the wavelength, which the variant holds with its films.

use super::fresnel::fresnel_coefficients;
use super::{Coating, Complex, Fresnel, Vec3};
use std::sync::Arc;

/// The side of the interface light arrives from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// From the air above, into the binder.
    Air,
    /// From inside the binder, towards the air.
    Binder,
}

/// The interface between air (index 1) and the binder.
#[derive(Clone, Debug, PartialEq)]
pub enum Interface {
    /// A bare, planar boundary with a binder of complex index `n + ik` (THEORY.md Sec. 1):
    /// Fresnel's amplitudes.
    Bare {
        /// Real part of the binder index.
        n: f64,
        /// Extinction coefficient of the binder (`≥ 0`).
        k: f64,
    },
    /// The binder coated with thin films at one wavelength (THEORY.md Sec. 14): the
    /// characteristic-matrix amplitudes of [`Coating`], films met in reverse order from
    /// the air and in their listed order from the binder.
    Coated(Arc<Coating>),
}

impl Interface {
    /// A bare interface with a binder of index `n + ik`.
    pub const fn bare(n: f64, k: f64) -> Self {
        Interface::Bare { n, k }
    }

    /// The complex index of the binder beneath the interface.
    #[inline]
    pub fn index(&self) -> Complex {
        match self {
            Interface::Bare { n, k } => Complex::new(*n, *k),
            Interface::Coated(c) => c.binder(),
        }
    }

    /// The binder of a coating with its films: [`Interface::Bare`] when there are none.
    pub fn coated(coating: Coating) -> Self {
        if coating.is_bare() {
            let n = coating.binder();
            Interface::bare(n.re, n.im)
        } else {
            Interface::Coated(Arc::new(coating))
        }
    }

    /// The hemispherically weighted internal reflectance of the flat interface for light
    /// inside a real binder of index above 1 (THEORY.md Secs. 5 and 14).
    pub fn internal_diffuse_reflectance(&self) -> f64 {
        match self {
            Interface::Bare { n, .. } => super::internal_diffuse_reflectance(*n),
            Interface::Coated(c) => c.internal_diffuse_reflectance(),
        }
    }

    /// The amplitude coefficients for light arriving from `side` at the local angle `ι`
    /// from the facet normal, given `cos ι ∈ [0, 1]` in the medium of arrival: complex
    /// in general (absorbing binder; beyond the critical angle of light from the binder,
    /// total reflection with `|r| = 1` and a retardance between s and p).
    // Always inlined, as `fresnel_coefficients`: callers that need only the reflection
    // (or only the transmission) amplitudes skip the divisions of the others.
    #[inline(always)]
    pub fn amplitudes(&self, side: Side, cos_iota: f64) -> Fresnel {
        match (self, side) {
            (&Interface::Bare { n, k }, Side::Air) => {
                fresnel_coefficients(cos_iota, Complex::new(n, k))
            }
            // Seen from the binder, air has the relative index 1/(n + ik).
            (&Interface::Bare { n, k }, Side::Binder) => {
                let rel = if k == 0.0 {
                    Complex::new(1.0 / n, 0.0)
                } else {
                    Complex::new(n, k).inv()
                };
                fresnel_coefficients(cos_iota, rel)
            }
            (Interface::Coated(c), Side::Air) => c.from_air(cos_iota),
            (Interface::Coated(c), Side::Binder) => c.from_binder(cos_iota),
        }
    }

    /// The transmission amplitudes `(a_s, a_p)` of a crossing between air (local cosine
    /// `cos ι`) and a real binder (local cosine `cos ι_t`): the amplitudes from the air
    /// scaled by `sqrt(n cos ι_t / cos ι)`, so that the Mueller matrix of the crossing is its
    /// power transmittance (THEORY.md Sec. 1, "Energy"); 0 at grazing incidence
    /// (`cos ι = 0`), which transmits nothing. The interface is reciprocal, bare or coated,
    /// so the binder-side amplitudes scaled by `sqrt(cos ι / (n cos ι_t))` are the same
    /// complex numbers: they serve the way out of the binder too (THEORY.md Sec. 9 step 3).
    /// For a bare binder they are [`RealInterface::power_transmission`].
    #[inline]
    pub fn power_transmission(&self, cos_air: f64, cos_binder: f64) -> (Complex, Complex) {
        if cos_air <= 0.0 {
            return (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
        }
        let f = self.amplitudes(Side::Air, cos_air);
        let scale = (self.index().re * cos_binder / cos_air).sqrt();
        (f.t_s * scale, f.t_p * scale)
    }

    /// The power transmittances `(T_s, T_p)` of light inside a real binder of index `n`
    /// meeting the interface at local cosine `cos ι` (in the binder) and leaving into the
    /// air: `|a_s|²`, `|a_p|²` of [`Interface::power_transmission`]; 0 beyond the critical
    /// angle (`n sin ι ≥ 1`). For an absorbing coating they are less than `1 − |r|²`.
    #[inline]
    pub fn internal_transmittance(&self, cos_binder: f64) -> (f64, f64) {
        let n = self.index().re;
        let sin2_air = n * n * (1.0 - cos_binder * cos_binder).max(0.0);
        if sin2_air >= 1.0 {
            return (0.0, 0.0);
        }
        let (a_s, a_p) = self.power_transmission((1.0 - sin2_air).sqrt(), cos_binder);
        (a_s.norm_sqr(), a_p.norm_sqr())
    }

    /// The interface as a non-absorbing bare one with real amplitudes, when it is one
    /// (`k = 0`).
    #[inline]
    pub fn as_real(&self) -> Option<RealInterface> {
        match *self {
            Interface::Bare { n, k } => (k == 0.0).then_some(RealInterface { n }),
            Interface::Coated(_) => None,
        }
    }
}

/// A bare interface with a non-absorbing binder of real index `n`: [`Interface::Bare`]
/// with `k = 0`, whose amplitudes are real wherever light is refracted. Its methods are
/// the same Fresnel amplitudes as [`Interface::amplitudes`], in real arithmetic and in the
/// forms the models' hot paths need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RealInterface {
    n: f64,
}

impl RealInterface {
    /// The interface with a binder of real index `n > 0`.
    pub const fn new(n: f64) -> Self {
        RealInterface { n }
    }

    /// The binder index.
    #[inline]
    pub fn n(&self) -> f64 {
        self.n
    }

    /// The interface as an [`Interface`].
    pub fn interface(&self) -> Interface {
        Interface::bare(self.n, 0.0)
    }

    /// `(r_s, r_p)` for light from the air at `cos ι`, for `n ≥ 1` (no total reflection).
    #[inline]
    pub fn reflection(&self, cos_iota: f64) -> (f64, f64) {
        let n = self.n;
        let sin2 = (1.0 - cos_iota * cos_iota).max(0.0);
        let cos_t = (1.0 - sin2 / (n * n)).max(0.0).sqrt();
        let n_ct = n * cos_t;
        let n_ci = n * cos_iota;
        let r_s = (cos_iota - n_ct) / (cos_iota + n_ct);
        let r_p = (n_ci - cos_t) / (n_ci + cos_t);
        (r_s, r_p)
    }

    /// [`RealInterface::reflection`] from `cos²ι`, for `n ≥ 1`, written to keep full
    /// relative precision for `n` near 1.
    ///
    /// `r_s = (cos ι − w)/(cos ι + w)`, `r_p = (n² cos ι − w)/(n² cos ι + w)` with
    /// `w = n cos ι_t = sqrt(n² − 1 + cos²ι)`; both square roots start from `cos²ι`. The
    /// numerators, rationalized, carry the factor `n² − 1 = (n − 1)(n + 1)`:
    /// `cos ι − w = −(n² − 1)/(cos ι + w)`,
    /// `n² cos ι − w = (n² − 1)((n² + 1) cos²ι − 1)/(n² cos ι + w)`; the two quotients
    /// share one division.
    #[inline]
    pub fn reflection_of_cos2(&self, cos2_iota: f64) -> (f64, f64) {
        let n = self.n;
        let (n2, m) = (n * n, (n - 1.0) * (n + 1.0));
        let ci = cos2_iota.sqrt();
        let w = (m + cos2_iota).sqrt();
        let (ds, dp) = (ci + w, n2 * ci + w);
        let (ds2, dp2) = (ds * ds, dp * dp);
        let inv_d = m / (ds2 * dp2);
        let r_s = -dp2 * inv_d;
        let r_p = ((n2 + 1.0) * cos2_iota - 1.0) * ds2 * inv_d;
        (r_s, r_p)
    }

    /// `(t_s, t_p, cos ι_t)` for light from the air at `cos ι`, below the critical angle
    /// (always, for `n ≥ 1`).
    #[inline]
    pub fn transmission(&self, cos_iota: f64) -> (f64, f64, f64) {
        let n = self.n;
        // cos²ι_t = 1 − sin²ι/n² = (n² − 1 + cos²ι)/n², in the form that keeps its
        // precision at grazing incidence (for n = 1 the first form rounds cos ι = 1e-14 to
        // cos ι_t = 0).
        let cos_t = ((n * n - 1.0) + cos_iota * cos_iota).max(0.0).sqrt() / n;
        let t_s = 2.0 * cos_iota / (cos_iota + n * cos_t);
        let t_p = 2.0 * cos_iota / (n * cos_iota + cos_t);
        (t_s, t_p, cos_t)
    }

    /// The transmission amplitudes scaled by `sqrt(n cos ι_t / cos ι)`, so that the Mueller
    /// matrix of a crossing is its power transmittance (THEORY.md Sec. 1, "Energy"), given
    /// the cosines on the air side (`cos ι`) and the binder side (`cos ι_t`). They are the
    /// same in both directions (reciprocity), so they serve the way out of the binder too.
    /// Written without the division, so that grazing facets (`cos ι → 0`) transmit nothing
    /// instead of `0/0`.
    #[inline]
    pub fn power_transmission(&self, cos_air: f64, cos_binder: f64) -> (f64, f64) {
        let n = self.n;
        let num = 2.0 * (n * cos_binder * cos_air).sqrt();
        (
            num / (cos_air + n * cos_binder),
            num / (n * cos_air + cos_binder),
        )
    }

    /// Refracts the unit direction `k` arriving from the air at a facet of unit normal
    /// `normal`, with `cos ι = −k·n̂ > 0`, into the binder (vector Snell law, `n ≥ 1`):
    /// the refracted direction and `cos ι_t`.
    #[inline]
    pub fn refract(&self, k: &Vec3, normal: &Vec3, cos_iota: f64) -> (Vec3, f64) {
        let inv_n = 1.0 / self.n;
        let sin2_t = (1.0 - cos_iota * cos_iota).max(0.0) * (inv_n * inv_n);
        let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
        (k * inv_n + normal * (cos_iota * inv_n - cos_t), cos_t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_amplitudes_are_the_complex_ones_of_a_non_absorbing_binder() {
        for n in [1.0, 1.000_001, 1.33, 1.5, 2.4] {
            let real = RealInterface::new(n);
            let general = real.interface();
            assert_eq!(general.as_real(), Some(real));
            for c in [0.0, 1e-6, 0.2, 0.5, 0.9, 1.0] {
                if n == 1.0 && c < 1e-3 {
                    // Grazing on an index-matched surface the complex form computes
                    // cos ι_t = sqrt(1 − sin²ι) with cancellation (and 0/0 at cos ι = 0),
                    // which the real forms avoid.
                    continue;
                }
                let f = general.amplitudes(Side::Air, c);
                let (r_s, r_p) = real.reflection(c);
                let (q_s, q_p) = real.reflection_of_cos2(c * c);
                let (t_s, t_p, cos_t) = real.transmission(c);
                for (x, z) in [(r_s, f.r_s), (r_p, f.r_p), (q_s, f.r_s), (q_p, f.r_p)] {
                    assert!((x - z.re).abs() < 1e-9 && z.im == 0.0, "n = {n}, cos = {c}");
                }
                for (x, z) in [(t_s, f.t_s), (t_p, f.t_p), (cos_t, f.cos_iota_t)] {
                    assert!((x - z.re).abs() < 1e-9, "n = {n}, cos = {c}");
                }
                let (a_s, a_p) = real.power_transmission(c, cos_t);
                let scale = (n * cos_t / c).sqrt();
                if c > 0.0 {
                    assert!((a_s - t_s * scale).abs() < 1e-14 && (a_p - t_p * scale).abs() < 1e-14);
                }
            }
        }
    }

    #[test]
    fn light_from_the_binder_is_totally_reflected_past_the_critical_angle() {
        let glass = Interface::bare(1.5, 0.0);
        let past = glass.amplitudes(Side::Binder, f64::to_radians(60.0).cos());
        assert!((past.r_s.norm() - 1.0).abs() < 1e-14 && (past.r_p.norm() - 1.0).abs() < 1e-14);
        // A retardance between s and p: the phases differ.
        assert!((past.r_s * past.r_p.conj()).im.abs() > 0.1);
        let below = glass.amplitudes(Side::Binder, f64::to_radians(30.0).cos());
        assert!(below.r_s.im == 0.0 && below.r_s.norm() < 1.0);
    }

    #[test]
    fn the_refracted_ray_obeys_snell_and_leaves_through_the_same_amplitudes() {
        let glass = RealInterface::new(1.5);
        let normal = Vec3::new(0.3, -0.1, 1.0).normalize();
        let k = Vec3::new(0.6, 0.2, -0.7).normalize();
        let cos_i = -k.dot(&normal);
        let (k_t, cos_t) = glass.refract(&k, &normal, cos_i);
        assert!((k_t.norm() - 1.0).abs() < 1e-15);
        assert!((-k_t.dot(&normal) - cos_t).abs() < 1e-15);
        let sin = |c: f64| (1.0 - c * c).sqrt();
        assert!((sin(cos_i) - 1.5 * sin(cos_t)).abs() < 1e-14);
        // Power transmittance of the way back out equals that of the way in.
        let out = glass.interface().amplitudes(Side::Binder, cos_t);
        let (a_s, _) = glass.power_transmission(cos_i, cos_t);
        let back = out.t_s.norm_sqr() * cos_i / (1.5 * cos_t);
        assert!((a_s * a_s - back).abs() < 1e-14);
    }

    fn coated() -> Interface {
        use crate::polar::{Coating, Film};
        let films = [
            Film {
                n: Complex::new(2.1, 0.02),
                thickness: 0.08,
            },
            Film {
                n: Complex::new(1.38, 0.0),
                thickness: 0.31,
            },
        ];
        Interface::coated(Coating::new(Complex::new(1.5, 0.0), &films, 0.55).unwrap())
    }

    #[test]
    fn a_coated_interface_transmits_the_same_amplitudes_in_both_directions() {
        // Reciprocity: t(air → binder) sqrt(n cos ι_t / cos ι) equals
        // t(binder → air) sqrt(cos ι / (n cos ι_t)), phases included.
        let n = 1.5;
        for surface in [coated(), Interface::bare(n, 0.0)] {
            for cos_air in [1.0, 0.9, 0.6, 0.3, 0.05, 1e-4] {
                let f_in = surface.amplitudes(Side::Air, cos_air);
                let cos_b = f_in.cos_iota_t.re;
                let f_out = surface.amplitudes(Side::Binder, cos_b);
                let (a_s, a_p) = surface.power_transmission(cos_air, cos_b);
                let back = (cos_air / (n * cos_b)).sqrt();
                assert!((a_s - f_out.t_s * back).norm() < 1e-11, "s at {cos_air}");
                assert!((a_p - f_out.t_p * back).norm() < 1e-11, "p at {cos_air}");
                // From the binder side the air cosine is recomputed from cos ι_t, with
                // cancellation at grazing exit.
                let (t_s, t_p) = surface.internal_transmittance(cos_b);
                assert!(
                    (t_s - a_s.norm_sqr()).abs() < 1e-10 && (t_p - a_p.norm_sqr()).abs() < 1e-10
                );
                // Reflected, transmitted and absorbed add up to what arrived; a bare
                // binder and the lossless film absorb nothing, the lossy film something.
                let absorbed_s = 1.0 - f_out.r_s.norm_sqr() - t_s;
                assert!(absorbed_s > -1e-10, "{absorbed_s}");
                if surface.as_real().is_some() {
                    assert!(absorbed_s.abs() < 1e-10, "{absorbed_s}");
                    let real = RealInterface::new(n).power_transmission(cos_air, cos_b);
                    assert!((a_s.re - real.0).abs() < 1e-14 && (a_p.re - real.1).abs() < 1e-14);
                } else if cos_air > 0.01 {
                    assert!(absorbed_s > 1e-4, "{absorbed_s}");
                }
            }
            // Past the critical angle nothing leaves.
            assert_eq!(surface.internal_transmittance(0.5), (0.0, 0.0));
        }
    }

    #[test]
    fn an_absorbing_binder_has_complex_amplitudes_and_no_real_form() {
        let metal = Interface::bare(0.2, 3.5);
        assert_eq!(metal.as_real(), None);
        let f = metal.amplitudes(Side::Air, 0.7);
        assert!(f.r_s.im != 0.0 && f.r_s.norm() < 1.0);
    }
}
