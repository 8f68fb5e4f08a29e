//! Measures the variance reduction of the randomized quasi-Monte Carlo first proposals of
//! the `rough-subsurface` model against independent pairs, on the CARC parameters
//! (`θi = 60°`, in-plane `θs` from −80° to 80°): for each number of pairs, the empirical
//! variance of every non-zero Mueller element over independent seeds, and how well the
//! reported standard errors match it.
//!
//!     cargo run --release -p polscat --example mc_variance [SEEDS]

use polscat::config::parse_model;
use polscat::{Component, Geometry};

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(100);
    let model = parse_model(
        r#"
        [[component]]
        type = "rough-subsurface"
        n = 1.5
        slopes = { distribution = "exponential", rms = 2.0 }
        g = 0.3
        reflectance = 0.05
        "#,
        "carc",
    )
    .unwrap();
    let Component::RoughSubsurface(base) = &model.components()[0].component else {
        unreachable!()
    };
    let elements = [(0, 0), (0, 1), (1, 0), (1, 1), (2, 2), (3, 3)];
    println!("pairs,theta_s,element,var_independent,var_qmc,variance_ratio,se_over_sd_qmc");
    for samples in [500, 5000] {
        let mut log_ratio = 0.0;
        let mut count = 0;
        for ts in (-80..=80).step_by(20) {
            let g = Geometry::from_degrees(60.0, ts as f64, 0.0).unwrap();
            let run = |qmc: bool| {
                let m = base.with_samples(samples).with_qmc(qmc);
                (0..seeds)
                    .map(|s| m.with_seed(1000 + s).estimate(&g))
                    .collect::<Vec<_>>()
            };
            let (plain, qmc) = (run(false), run(true));
            for &(r, c) in &elements {
                let var = |v: &[polscat::Estimate]| {
                    let mean = v.iter().map(|e| e.value[(r, c)]).sum::<f64>() / v.len() as f64;
                    v.iter()
                        .map(|e| (e.value[(r, c)] - mean).powi(2))
                        .sum::<f64>()
                        / (v.len() - 1) as f64
                };
                let (vp, vq) = (var(&plain), var(&qmc));
                let se2 =
                    qmc.iter().map(|e| e.stderr[(r, c)].powi(2)).sum::<f64>() / qmc.len() as f64;
                println!(
                    "{samples},{ts},m{r}{c},{vp:.4e},{vq:.4e},{:.3},{:.3}",
                    vp / vq,
                    (se2 / vq).sqrt()
                );
                log_ratio += (vp / vq).ln();
                count += 1;
            }
        }
        eprintln!(
            "{samples} pairs: geometric-mean variance ratio independent/qmc = {:.2}",
            (log_ratio / count as f64).exp()
        );
    }
}
