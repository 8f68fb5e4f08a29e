//! The facet-normal sampler `SlopeDistribution::sample_slope` draws slope magnitudes from
//! the slope density `P` (points uniform on the mean plane): a χ² test of 10⁶ samples
//! against the radial law `2πζ P(ζ)`, in 64 equiprobable bins, for both families.

use polscat::slope::{SlopeDistribution, SlopeFamily};
use rand::{Rng, SeedableRng};

const SAMPLES: usize = 1_000_000;
const BINS: usize = 64;

/// The χ² value exceeded with probability 1e-6 for `k` degrees of freedom
/// (Wilson–Hilferty approximation, z = 4.753).
fn chi2_critical(k: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + 4.753 * a.sqrt()).powi(3)
}

/// Bin edges with equal probability under `d`, by bisection of its radial CDF.
fn equiprobable_edges(d: &SlopeDistribution) -> Vec<f64> {
    (1..BINS)
        .map(|i| {
            let target = i as f64 / BINS as f64;
            let (mut lo, mut hi) = (0.0, 100.0 * d.rms());
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if d.radial_cdf(mid) < target {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        })
        .collect()
}

/// χ² of `SAMPLES` draws from `sampler` against the equiprobable bins of `reference`.
fn chi2(sampler: &SlopeDistribution, reference: &SlopeDistribution, seed: u64) -> f64 {
    let edges = equiprobable_edges(reference);
    let mut counts = [0u64; BINS];
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    for _ in 0..SAMPLES {
        let z = sampler.sample_slope([rng.gen::<f64>(), rng.gen::<f64>()]);
        assert!(z.is_finite() && z >= 0.0, "sample {z}");
        counts[edges.partition_point(|&e| e < z)] += 1;
    }
    let expected = SAMPLES as f64 / BINS as f64;
    counts
        .iter()
        .map(|&c| (c as f64 - expected).powi(2) / expected)
        .sum()
}

#[test]
fn sampled_slopes_follow_the_slope_density() {
    let critical = chi2_critical((BINS - 1) as f64);
    for (k, family) in [SlopeFamily::Gaussian, SlopeFamily::Exponential]
        .into_iter()
        .enumerate()
    {
        for (j, rms) in [0.05, 2.0].into_iter().enumerate() {
            let d = SlopeDistribution::new(family, rms).unwrap();
            let x = chi2(&d, &d, 11 + 2 * k as u64 + j as u64);
            assert!(
                x < critical,
                "{family} rms {rms}: χ² = {x} ≥ {critical} (63 dof)"
            );
        }
    }
}

#[test]
fn the_chi_square_test_detects_a_one_percent_error_in_the_width() {
    // The test has power: a sampler 1% too wide, or of the other family with the same
    // rms, is rejected.
    let critical = chi2_critical((BINS - 1) as f64);
    for family in [SlopeFamily::Gaussian, SlopeFamily::Exponential] {
        let d = SlopeDistribution::new(family, 0.3).unwrap();
        let wide = SlopeDistribution::new(family, 0.303).unwrap();
        let x = chi2(&wide, &d, 5);
        assert!(x > 1.5 * critical, "{family}: χ² = {x} only");
    }
    let g = SlopeDistribution::new(SlopeFamily::Gaussian, 0.3).unwrap();
    let e = SlopeDistribution::new(SlopeFamily::Exponential, 0.3).unwrap();
    assert!(chi2(&e, &g, 6) > 100.0 * critical);
}

#[test]
fn sampled_slopes_have_the_stated_mean_square_slope() {
    for family in [SlopeFamily::Gaussian, SlopeFamily::Exponential] {
        let d = SlopeDistribution::new(family, 0.7).unwrap();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..SAMPLES {
            let z2 = d.sample_slope([rng.gen(), rng.gen()]).powi(2);
            s1 += z2;
            s2 += z2 * z2;
        }
        let mean = s1 / SAMPLES as f64;
        let se = ((s2 / SAMPLES as f64 - mean * mean) / SAMPLES as f64).sqrt();
        assert!(
            (mean - 0.49).abs() < 5.0 * se,
            "{family}: ⟨ζ²⟩ = {mean} ± {se}"
        );
    }
}

#[test]
fn extreme_uniforms_give_finite_slopes() {
    for family in [SlopeFamily::Gaussian, SlopeFamily::Exponential] {
        let d = SlopeDistribution::new(family, 1e-4).unwrap();
        for u in [
            [0.0, 0.0],
            [1.0 - f64::EPSILON / 2.0, 1.0 - f64::EPSILON / 2.0],
            [0.5, 0.0],
        ] {
            let z = d.sample_slope(u);
            assert!(z.is_finite() && z >= 0.0, "{family} {u:?}: {z}");
        }
    }
}
