//! The efficiency of the quasi-random sampling of the `rough-subsurface` model against the
//! paper's independent pairs, on the CARC parameters (`θi = 60°`; `θs` = −80° … 80° by 20°
//! in the plane and 30°, 60° at `φs` = 90°, 135°), for both phase functions: for each
//! number of pairs `N`, the variance of every non-zero Mueller element over independent
//! seeds relative to that of 5000 independent pairs (geometric mean over geometries and
//! elements; ≥ 1: at least as precise), the CPU time per geometry relative to theirs
//! (one thread, incident side drawn beforehand as in a scan), and the mean ratio of the
//! reported standard error to the observed scatter.
//!
//!     cargo run --release -p polscat --example mc_efficiency [SEEDS] [N ...]

use polscat::config::parse_model;
use polscat::model::{RoughSubsurface, Sampling};
use polscat::{Component, Estimate, Geometry};
use std::time::Instant;

const ELEMENTS: [(usize, usize); 8] = [
    (0, 0),
    (0, 1),
    (1, 0),
    (1, 1),
    (2, 2),
    (3, 3),
    (0, 2),
    (2, 1),
];

/// Estimates at every geometry over `seeds` seeds, and the CPU time per geometry.
fn run(
    m: &RoughSubsurface,
    geometries: &[Geometry],
    seeds: u64,
    base: u64,
) -> (Vec<Vec<Estimate>>, f64) {
    let mut time = 0.0;
    let out = geometries
        .iter()
        .map(|g| {
            (0..seeds)
                .map(|s| {
                    let m = m.with_seed(base + s);
                    let side = m.incident_side(g.theta_i);
                    let start = Instant::now();
                    let e = m.estimate_with(&side, g);
                    time += start.elapsed().as_secs_f64();
                    e
                })
                .collect()
        })
        .collect();
    (out, time / (geometries.len() as f64 * seeds as f64))
}

fn variance(v: &[Estimate], r: usize, c: usize) -> f64 {
    let mean = v.iter().map(|e| e.value[(r, c)]).sum::<f64>() / v.len() as f64;
    v.iter()
        .map(|e| (e.value[(r, c)] - mean).powi(2))
        .sum::<f64>()
        / (v.len() - 1) as f64
}

fn main() {
    let mut args = std::env::args().skip(1);
    let seeds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(40);
    let mut pairs: Vec<usize> = args.filter_map(|a| a.parse().ok()).collect();
    if pairs.is_empty() {
        pairs = vec![256, 512, 1024, 2048, 5000];
    }
    let mut geometries: Vec<Geometry> = (-80..=80)
        .step_by(20)
        .map(|t| Geometry::from_degrees(60.0, t as f64, 0.0).unwrap())
        .collect();
    for ps in [90.0, 135.0] {
        for ts in [30.0, 60.0] {
            geometries.push(Geometry::from_degrees(60.0, ts, ps).unwrap());
        }
    }
    println!("phase,pairs,variance_ratio,lowest,time_ratio,se_over_sd");
    for phase in ["rayleigh-hg", "hg"] {
        let model = parse_model(
            &format!(
                "[[component]]\ntype = \"rough-subsurface\"\nn = 1.5\n\
                 slopes = {{ distribution = \"exponential\", rms = 2.0 }}\n\
                 g = 0.3\nphase = \"{phase}\"\nreflectance = 0.05\n"
            ),
            "carc",
        )
        .unwrap();
        let Component::RoughSubsurface(base) = &model.components()[0].component else {
            unreachable!()
        };
        let reference = base.with_samples(5000).with_sampling(Sampling::Independent);
        let (refs, ref_time) = run(&reference, &geometries, seeds, 1000);
        for &n in &pairs {
            let m = base.with_samples(n).with_sampling(Sampling::Sobol);
            let (runs, time) = run(&m, &geometries, seeds, 5000);
            let (mut log_ratio, mut lowest, mut count, mut cover) = (0.0, f64::INFINITY, 0, 0.0);
            for (refs, runs) in refs.iter().zip(&runs) {
                for &(r, c) in &ELEMENTS {
                    let v0 = variance(refs, r, c);
                    if v0 == 0.0 {
                        continue;
                    }
                    let v = variance(runs, r, c);
                    let ratio = v0 / v;
                    log_ratio += ratio.ln();
                    lowest = f64::min(lowest, ratio);
                    count += 1;
                    let se2 = runs.iter().map(|e| e.stderr[(r, c)].powi(2)).sum::<f64>()
                        / runs.len() as f64;
                    cover += (se2 / v).sqrt();
                }
            }
            println!(
                "{phase},{n},{:.3},{:.3},{:.4},{:.3}",
                (log_ratio / count as f64).exp(),
                lowest,
                time / ref_time,
                cover / count as f64
            );
        }
    }
}
