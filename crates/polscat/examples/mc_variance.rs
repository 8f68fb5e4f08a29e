//! Measures the variance reduction of the quasi-random samplings of the `rough-subsurface`
//! model against independent pairs, on the CARC parameters (`θi = 60°`, `θs` from −80° to
//! 80° in the plane and 30°, 60° at `φs` = 90°, 135°), for both phase functions: for each
//! number of pairs, the empirical variance of every non-zero Mueller element over
//! independent seeds, and how well the reported standard errors match it; then, for the
//! Sobol sampling at fewer pairs, the variance of 5000 independent pairs over its own
//! (≥ 1: as precise as 5000 independent pairs).
//!
//!     cargo run --release -p polscat --example mc_variance [SEEDS]

use polscat::config::parse_model;
use polscat::model::Sampling;
use polscat::{Component, Geometry};

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(100);
    let elements = [
        (0, 0),
        (0, 1),
        (1, 0),
        (1, 1),
        (2, 2),
        (3, 3),
        (0, 2),
        (2, 1),
    ];
    let mut geometries: Vec<(f64, f64)> = (-80..=80).step_by(20).map(|t| (t as f64, 0.0)).collect();
    for ps in [90.0, 135.0] {
        for ts in [30.0, 60.0] {
            geometries.push((ts, ps));
        }
    }
    println!("phase,pairs,theta_s,phi_s,element,var_independent,var_kronecker,var_sobol,ratio_kronecker,ratio_sobol,se_over_sd_sobol");
    for phase in ["rayleigh-hg", "hg"] {
        let model = parse_model(
            &format!(
                r#"
            [[component]]
            type = "rough-subsurface"
            n = 1.5
            slopes = {{ distribution = "exponential", rms = 2.0 }}
            g = 0.3
            phase = "{phase}"
            reflectance = 0.05
            "#
            ),
            "carc",
        )
        .unwrap();
        let Component::RoughSubsurface(base) = &model.components()[0].component else {
            unreachable!()
        };
        for samples in [500, 5000] {
            let mut log_ratio = [0.0; 2];
            let mut count = 0;
            let mut coverage = (0.0, 0);
            for &(ts, ps) in &geometries {
                let g = Geometry::from_degrees(60.0, ts, ps).unwrap();
                let run = |sampling: Sampling| {
                    let m = base.with_samples(samples).with_sampling(sampling);
                    (0..seeds)
                        .map(|s| m.with_seed(1000 + s).estimate(&g))
                        .collect::<Vec<_>>()
                };
                let runs = [
                    run(Sampling::Independent),
                    run(Sampling::Kronecker),
                    run(Sampling::Sobol),
                ];
                for &(r, c) in &elements {
                    let var = |v: &[polscat::Estimate]| {
                        let mean = v.iter().map(|e| e.value[(r, c)]).sum::<f64>() / v.len() as f64;
                        v.iter()
                            .map(|e| (e.value[(r, c)] - mean).powi(2))
                            .sum::<f64>()
                            / (v.len() - 1) as f64
                    };
                    let v: Vec<f64> = runs.iter().map(|x| var(x)).collect();
                    if v[0] == 0.0 {
                        continue;
                    }
                    let se2 = runs[2]
                        .iter()
                        .map(|e| e.stderr[(r, c)].powi(2))
                        .sum::<f64>()
                        / runs[2].len() as f64;
                    let ratio = [v[0] / v[1], v[0] / v[2]];
                    println!(
                        "{phase},{samples},{ts},{ps},m{r}{c},{:.4e},{:.4e},{:.4e},{:.3},{:.3},{:.3}",
                        v[0],
                        v[1],
                        v[2],
                        ratio[0],
                        ratio[1],
                        (se2 / v[2]).sqrt()
                    );
                    log_ratio[0] += ratio[0].ln();
                    log_ratio[1] += ratio[1].ln();
                    count += 1;
                    coverage.0 += (se2 / v[2]).sqrt();
                    coverage.1 += 1;
                }
            }
            eprintln!(
                "{phase} {samples} pairs: {count} (geometry, element) cases, geometric-mean variance ratio independent/kronecker = {:.2}, independent/sobol = {:.2}, mean se/sd (sobol) = {:.3}",
                (log_ratio[0] / count as f64).exp(),
                (log_ratio[1] / count as f64).exp(),
                coverage.0 / coverage.1 as f64
            );
        }
        let var = |v: &[polscat::Estimate], r: usize, c: usize| {
            let mean = v.iter().map(|e| e.value[(r, c)]).sum::<f64>() / v.len() as f64;
            v.iter()
                .map(|e| (e.value[(r, c)] - mean).powi(2))
                .sum::<f64>()
                / (v.len() - 1) as f64
        };
        let reference: Vec<Vec<polscat::Estimate>> = geometries
            .iter()
            .map(|&(ts, ps)| {
                let g = Geometry::from_degrees(60.0, ts, ps).unwrap();
                let m = base.with_samples(5000).with_sampling(Sampling::Independent);
                (0..seeds)
                    .map(|s| m.with_seed(1000 + s).estimate(&g))
                    .collect()
            })
            .collect();
        for samples in [500, 700, 1000, 1500] {
            let (mut log_ratio, mut worst, mut count) = (0.0, f64::INFINITY, 0);
            for (&(ts, ps), refs) in geometries.iter().zip(&reference) {
                let g = Geometry::from_degrees(60.0, ts, ps).unwrap();
                let m = base.with_samples(samples).with_sampling(Sampling::Sobol);
                let runs: Vec<_> = (0..seeds)
                    .map(|s| m.with_seed(5000 + s).estimate(&g))
                    .collect();
                for &(r, c) in &elements {
                    let v0 = var(refs, r, c);
                    if v0 == 0.0 {
                        continue;
                    }
                    let ratio = v0 / var(&runs, r, c);
                    log_ratio += ratio.ln();
                    worst = worst.min(ratio);
                    count += 1;
                }
            }
            eprintln!(
                "{phase}: sobol {samples} pairs: var(5000 independent)/var(sobol) geometric mean {:.2}, lowest {:.2}",
                (log_ratio / count as f64).exp(),
                worst
            );
        }
    }
}
