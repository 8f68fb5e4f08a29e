//! Identities of the Fresnel coefficients for every index and angle: energy conservation
//! (R + T = 1), the Stokes relations between the two sides of an interface, Brewster's
//! angle, normal incidence, total internal reflection, and `|r| ≤ 1` for absorbing media.
//! (The n = 1.5 special cases — 4% at normal incidence, Brewster, R + T = 1 — are tested next
//! to the code.)

use polscat::polar::{fresnel_coefficients, Complex};
use proptest::prelude::*;

fn real(n: f64) -> Complex {
    Complex::new(n, 0.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn reflectance_plus_transmittance_is_one(n in 0.1..10.0f64, x in 0.0..=1.0f64) {
        // cos ι in the range where a refracted wave exists.
        let c_min = if n < 1.0 { (1.0 - n * n).sqrt() } else { 0.0 };
        let c = c_min + (1.0 - c_min) * x;
        prop_assume!(c > 0.0);
        let f = fresnel_coefficients(c, real(n));
        let factor = n * f.cos_iota_t.re / c;
        let es = f.r_s.norm_sqr() + factor * f.t_s.norm_sqr() - 1.0;
        let ep = f.r_p.norm_sqr() + factor * f.t_p.norm_sqr() - 1.0;
        prop_assert!(es.abs() < 1e-13 && ep.abs() < 1e-13, "n {} cos {}: {:e} {:e}", n, c, es, ep);
    }

    #[test]
    fn stokes_relations_hold_across_the_interface(n in 0.1..10.0f64, x in 0.0..1.0f64) {
        // From medium 1 at ι into n; back from n at ι_t into relative index 1/n:
        // r' = −r and t t' = 1 − r² for both polarizations.
        let c_min = if n < 1.0 { (1.0 - n * n).sqrt() } else { 0.0 };
        let c = c_min + (1.0 - c_min) * x;
        prop_assume!(c > 0.05);
        let f = fresnel_coefficients(c, real(n));
        let b = fresnel_coefficients(f.cos_iota_t.re, real(1.0 / n));
        // Near grazing incidence the way back starts next to its critical angle, where
        // the rounding of cos ι_t is amplified by about (n / cos ι)².
        let tol = 1e-14 * (1.0 + (n / c).powi(2));
        prop_assert!((b.cos_iota_t.re - c).abs() < tol);
        prop_assert!((b.r_s + f.r_s).norm() < tol && (b.r_p + f.r_p).norm() < tol);
        prop_assert!((f.t_s * b.t_s - (1.0 - f.r_s * f.r_s)).norm() < tol);
        prop_assert!((f.t_p * b.t_p - (1.0 - f.r_p * f.r_p)).norm() < tol);
    }

    #[test]
    fn p_reflection_vanishes_at_brewster_angle_for_every_index(n in 0.1..10.0f64) {
        let f = fresnel_coefficients(n.atan().cos(), real(n));
        // For n < 1, sin² ι = 1 − cos² ι ≈ n²/(1+n²) and cos² ι_t = 1 − sin² ι/n² both
        // cancel: the rounding of cos ι grows by about (1 + 1/n²)².
        let tol = 1e-15 * (1.0 + 1.0 / (n * n)).powi(2);
        prop_assert!(f.r_p.norm() < tol, "n {}: r_p = {}", n, f.r_p);
    }

    #[test]
    fn normal_incidence_reflects_the_same_for_s_and_p(n in 0.05..10.0f64, k in 0.0..10.0f64) {
        let idx = Complex::new(n, k);
        let f = fresnel_coefficients(1.0, idx);
        let r = (1.0 - idx) / (1.0 + idx);
        prop_assert!((f.r_s - r).norm() < 1e-14 && (f.r_p + r).norm() < 1e-14);
    }

    #[test]
    fn internal_reflection_is_total_beyond_the_critical_angle(n in 0.05..0.999f64, x in 0.0..=1.0f64) {
        let c = (1.0 - n * n).sqrt() * x; // sin ι ≥ n
        let f = fresnel_coefficients(c, real(n));
        prop_assert!((f.r_s.norm() - 1.0).abs() < 1e-13 && (f.r_p.norm() - 1.0).abs() < 1e-13);
    }

    #[test]
    fn absorbing_media_reflect_at_most_everything(n in 0.01..10.0f64, k in 0.0..20.0f64, c in 0.0..=1.0f64) {
        let f = fresnel_coefficients(c, Complex::new(n, k));
        prop_assert!(f.r_s.norm() <= 1.0 + 1e-14 && f.r_p.norm() <= 1.0 + 1e-14);
        prop_assert!(f.r_s.is_finite() && f.r_p.is_finite() && f.t_s.is_finite() && f.t_p.is_finite());
    }
}

#[test]
fn grazing_incidence_reflects_everything() {
    // With r_p = (n cos ι − cos ι_t)/(n cos ι + cos ι_t), both amplitudes go to −1.
    for n in [0.3, 1.5, 4.0] {
        let f = fresnel_coefficients(0.0, real(n));
        assert!(
            (f.r_s + 1.0).norm() < 1e-15 && (f.r_p + 1.0).norm() < 1e-15,
            "n = {n}"
        );
    }
}
