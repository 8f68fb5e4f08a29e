//! The Henyey–Greenstein phase function and both slope distributions are probability
//! densities with the stated moments, for every parameter value, including the very
//! peaked ones (`g → ±1`, tiny rms). The quadratures are Gauss–Legendre on panels graded
//! geometrically towards the peak, so they resolve peaks of any width. (Fixed-parameter
//! checks of the normalization, `⟨cos θ⟩ = g` and `⟨ζ²⟩ = s²` live next to the code.)

mod common;

use common::integrate;
use polscat::phase::HenyeyGreenstein;
use polscat::slope::{SlopeDistribution, SlopeFamily};
use proptest::prelude::*;
use std::f64::consts::PI;

/// `∫ f(μ) dΩ = 2π ∫₋₁¹ f(μ) dμ` with panels in `u = 1 − sign(g) μ` at `2·2⁻ᵏ`, down to 1e-18:
/// HG is peaked at `u = 0` with width `(1 − |g|)²/(2|g|)`.
fn over_sphere(g: f64, f: impl Fn(f64) -> f64) -> f64 {
    let sign = if g < 0.0 { -1.0 } else { 1.0 };
    let mut edges = vec![0.0];
    let mut u = 2.0f64;
    while u > 1e-18 {
        edges.push(u);
        u *= 0.5;
    }
    edges.sort_by(f64::total_cmp);
    let mut total = 0.0;
    for w in edges.windows(2) {
        total += integrate(|u| f(sign * (1.0 - u)), w[0], w[1], 20, 1);
    }
    2.0 * PI * total
}

/// `∫₀^∞ f(ζ) dζ` on 240 panels of width `s/4` (the densities are below 1e-100 beyond 60 s).
fn over_slopes(rms: f64, f: impl Fn(f64) -> f64) -> f64 {
    integrate(f, 0.0, 60.0 * rms, 16, 240)
}

fn check_hg(g: f64) -> Result<(), String> {
    let hg = HenyeyGreenstein::new(g).unwrap();
    let norm = over_sphere(g, |mu| hg.eval(mu));
    let mean = over_sphere(g, |mu| mu * hg.eval(mu));
    let second = over_sphere(g, |mu| mu * mu * hg.eval(mu));
    let want2 = (1.0 + 2.0 * g * g) / 3.0;
    // The quadrature nodes cos θ = ±(1 − u) are rounded to the float grid (spacing ε/2
    // next to ±1), which moves a node by up to ε/w relative to the peak width
    // w = (1 − |g|)²/(2|g|): 5e-13 for |g| = 0.999999, where that (not the function) limits
    // the check to ~1e-7.
    let width = (1.0 - g.abs()).powi(2) / (2.0 * g.abs());
    let tol = 1e-12 + 1e-3 * f64::EPSILON / width;
    if (norm - 1.0).abs() > tol || (mean - g).abs() > tol || (second - want2).abs() > tol {
        return Err(format!("g = {g} (tolerance {tol:e}): ∫p = {norm}, ⟨cos⟩ = {mean}, ⟨cos²⟩ = {second} (want {want2})"));
    }
    Ok(())
}

fn check_slopes(family: SlopeFamily, rms: f64) -> Result<(), String> {
    let d = SlopeDistribution::new(family, rms).unwrap();
    let norm = over_slopes(rms, |z| d.radial_density(z));
    let mean = over_slopes(rms, |z| z * d.radial_density(z));
    let second = over_slopes(rms, |z| z * z * d.radial_density(z));
    // Gaussian: |ζ| is Rayleigh with ⟨ζ⟩ = s√π/2; exponential: Gamma(2, s/√6), ⟨ζ⟩ = 2s/√6.
    let want_mean = match family {
        SlopeFamily::Gaussian => rms * PI.sqrt() / 2.0,
        SlopeFamily::Exponential => 2.0 * rms / 6f64.sqrt(),
    };
    let ok = (norm - 1.0).abs() < 1e-12
        && (mean / want_mean - 1.0).abs() < 1e-12
        && (second / (rms * rms) - 1.0).abs() < 1e-12;
    if !ok {
        return Err(format!(
            "{family} rms {rms}: ∫P = {norm}, ⟨ζ⟩ = {mean} (want {want_mean}), ⟨ζ²⟩ = {second}"
        ));
    }
    // P is per unit d²ζ: the radial density is 2πζ P(ζ), and the CDF is its integral.
    for z in [0.3 * rms, rms, 2.5 * rms] {
        let cdf = integrate(|x| d.radial_density(x), 0.0, z, 16, 8);
        if (cdf - d.radial_cdf(z)).abs() > 1e-13 {
            return Err(format!(
                "{family} rms {rms}: CDF({z}) = {} vs ∫ = {cdf}",
                d.radial_cdf(z)
            ));
        }
        if (d.radial_density(z) - 2.0 * PI * z * d.density(z)).abs() > 1e-12 * d.radial_density(z) {
            return Err(format!("{family}: radial density is not 2πζ P"));
        }
    }
    Ok(())
}

#[test]
fn henyey_greenstein_is_normalized_with_the_stated_moments_up_to_g_near_one() {
    for g in [-0.999999, -0.99, -0.5, 0.0, 1e-9, 0.3, 0.9, 0.999, 0.999999] {
        check_hg(g).unwrap();
    }
}

#[test]
fn slope_densities_have_the_stated_mean_slope_and_mean_square_slope() {
    for family in [SlopeFamily::Gaussian, SlopeFamily::Exponential] {
        for rms in [1e-4, 0.01, 0.3, 1.0, 2.0, 30.0] {
            check_slopes(family, rms).unwrap();
        }
    }
}

proptest! {
    #[test]
    fn henyey_greenstein_moments_hold_for_every_asymmetry(g in -0.999999..0.999999f64) {
        prop_assert!(check_hg(g).is_ok(), "{}", check_hg(g).unwrap_err());
    }

    #[test]
    fn slope_moments_hold_for_every_rms(gauss in any::<bool>(), log_rms in -4.0..1.5f64) {
        let family = if gauss { SlopeFamily::Gaussian } else { SlopeFamily::Exponential };
        let r = check_slopes(family, 10f64.powf(log_rms));
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}
