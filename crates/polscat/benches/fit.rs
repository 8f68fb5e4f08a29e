//! The fitting benchmark: a 4-parameter fit of the closed-form red-paint combination
//! (facet + single-scatter + diffuse; free slopes.rms, component[1].weight,
//! component[2].reflectance and g) to a synthetic 171-point scan of brdf, eta and dop,
//! from a distant start.

#[path = "../tests/support/synthetic.rs"]
mod synthetic;

use criterion::{criterion_group, criterion_main, Criterion};
use polscat::fit::{fit, FreeSpec, LevenbergMarquardt, ScanFit};
use rand::SeedableRng;

const TRUTH: &str = r#"
[[component]]
type = "facet"
n = 1.5
slopes = { distribution = "gaussian", rms = 0.05 }

[[component]]
type = "single-scatter"
n = 1.5
g = 0.5
weight = 0.2

[[component]]
type = "diffuse"
n = 1.5
reflectance = 0.05
"#;

fn bench_fit(c: &mut Criterion) {
    let model = polscat::parse_model(TRUTH, "truth.toml").unwrap();
    let data = synthetic::scan_data(
        &model,
        60.0,
        &synthetic::scan(-85.0, 85.0, 1.0),
        synthetic::NOISE,
        &mut rand_pcg::Pcg64::seed_from_u64(2026),
    );
    let start = TRUTH
        .replace("rms = 0.05", "rms = 0.2")
        .replace("g = 0.5", "g = 0.0")
        .replace("weight = 0.2", "weight = 0.05")
        .replace("reflectance = 0.05", "reflectance = 0.2");
    let free: Vec<FreeSpec> = [
        "slopes.rms",
        "component[1].weight",
        "component[2].reflectance",
        "g",
    ]
    .iter()
    .map(|p| p.parse().unwrap())
    .collect();
    let solver = LevenbergMarquardt::new();
    let problem = ScanFit::new(&start, "start.toml", &data, &free).unwrap();
    let report = fit(&problem, &solver, |_| {}).unwrap();
    eprintln!(
        "fit: {} iterations, {} evaluations, χ²/dof = {:.4}",
        report.iterations, report.evaluations, report.reduced_chi2
    );
    c.bench_function("fit_4_parameters_171_points_brdf_eta_dop", |b| {
        b.iter(|| {
            let problem = ScanFit::new(&start, "start.toml", &data, &free).unwrap();
            fit(&problem, &solver, |_| {}).unwrap()
        })
    });
}

criterion_group!(benches, bench_fit);
criterion_main!(benches);
