//! The fitting benchmark: a 4-parameter fit of the closed-form red-paint combination
//! (facet + single-scatter + diffuse; free slopes.rms, component[1].weight,
//! component[2].reflectance and g) to a synthetic 171-point scan of brdf, eta and dop,
//! from a distant start; and the same with a Monte Carlo `rough-subsurface` component at
//! 2000 samples per geometry beneath the facet surface (free: the tied slopes.rms, its g and
//! reflectance, the facet weight).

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

const MC_TRUTH: &str = r#"
[[component]]
type = "facet"
n = 1.5
slopes = { distribution = "gaussian", rms = 0.2 }

[[component]]
type = "rough-subsurface"
n = 1.5
slopes = { distribution = "gaussian", rms = 0.2 }
g = 0.3
albedo = 1.0
reflectance = 0.3
samples = 20000
seed = 99
"#;

fn bench_fit_monte_carlo(c: &mut Criterion) {
    let Ok(model) = polscat::parse_model(MC_TRUTH, "mc-truth.toml") else {
        eprintln!("fit_monte_carlo: skipped, this build has no rough-subsurface component");
        return;
    };
    let data = synthetic::scan_data(
        &model,
        60.0,
        &synthetic::scan(-85.0, 85.0, 1.0),
        synthetic::NOISE,
        &mut rand_pcg::Pcg64::seed_from_u64(5),
    );
    let start = MC_TRUTH
        .replace("samples = 20000", "samples = 2000")
        .replace("seed = 99", "seed = 1")
        .replace("rms = 0.2", "rms = 0.3")
        .replace("g = 0.3", "g = 0.0")
        .replace("reflectance = 0.3", "reflectance = 0.1");
    let free: Vec<FreeSpec> = [
        "slopes.rms",
        "component[1].g",
        "component[1].reflectance",
        "component[0].weight",
    ]
    .iter()
    .map(|p| p.parse().unwrap())
    .collect();
    let solver = LevenbergMarquardt::new();
    let mut group = c.benchmark_group("fit_monte_carlo");
    group.sample_size(10);
    group.bench_function("fit_4_parameters_171_points_2000_samples", |b| {
        b.iter(|| {
            let problem = ScanFit::new(&start, "mc-start.toml", &data, &free).unwrap();
            fit(&problem, &solver, |_| {}).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, bench_fit, bench_fit_monte_carlo);
criterion_main!(benches);
