//! What a dispersive binder costs: a closed-form in-plane scan through the evaluation plan
//! of a model file whose binder index is a number against the same scan with a Cauchy
//! index (the model is built at the scan's wavelength once, as the plan does, and its
//! constants reused for every geometry), and the same scan with the rows spread over three
//! wavelengths (three models). Each iteration builds the plan from the model file's source
//! and evaluates every row; reported per geometry (wall time).
//!
//! `cargo bench -p polscat --bench wavelength`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use polscat::config::ModelSource;
use polscat::data::GeometryRow;
use polscat::eval::{EvalPlan, EvalRequest, Geometries, Output, Value};

/// The red paint of the examples (facet + single scattering + diffuse bulk) with binder
/// index `n` as written.
fn paint(n: &str) -> String {
    format!(
        "wavelength = 0.55\n\
         [[component]]\ntype = \"facet\"\nn = {n}\nslopes = {{ distribution = \"gaussian\", rms = 0.3 }}\n\
         [[component]]\ntype = \"single-scatter\"\nn = {n}\ng = 0.3\nweight = 0.2\n\
         [[component]]\ntype = \"diffuse\"\nn = {n}\nreflectance = 0.4\n"
    )
}

/// The scan θs = −85° … 85° at θi = 30°, 1701 rows, with a wavelength per row if given.
fn scan(wavelengths: &[f64]) -> Vec<GeometryRow> {
    (0..1701)
        .map(|k| {
            let row = GeometryRow::from_degrees(30.0, -85.0 + 0.1 * k as f64, 0.0).unwrap();
            match wavelengths {
                [] => row,
                w => row.with_wavelength(Some(w[k % w.len()])),
            }
        })
        .collect()
}

fn run(source: &ModelSource, rows: &[GeometryRow]) -> f64 {
    let request = EvalRequest::new(Geometries::Rows(rows.to_vec()), Output::Mueller);
    let plan = EvalPlan::from_source(source, request).unwrap();
    let evaluation = plan.run(&|_| {}).unwrap();
    (0..evaluation.len())
        .map(|k| match evaluation.row(k).unwrap().value {
            Value::Mueller(e) => e.value[(0, 0)],
            _ => unreachable!("a Mueller plan"),
        })
        .sum()
}

fn bench_scans(c: &mut Criterion) {
    let number = ModelSource::parse(&paint("1.5"), "number.toml").unwrap();
    let cauchy =
        ModelSource::parse(&paint("{ cauchy = [1.49, 0.004, 1e-5] }"), "cauchy.toml").unwrap();
    let one = scan(&[]);
    let three = scan(&[0.45, 0.55, 0.65]);
    let mut group = c.benchmark_group("wavelength");
    group.throughput(Throughput::Elements(one.len() as u64));
    group.bench_function("scan-number-n", |b| {
        b.iter(|| run(black_box(&number), &one))
    });
    group.bench_function("scan-cauchy-n", |b| {
        b.iter(|| run(black_box(&cauchy), &one))
    });
    group.bench_function("scan-cauchy-n-three-wavelengths", |b| {
        b.iter(|| run(black_box(&cauchy), &three))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .measurement_time(std::time::Duration::from_secs(3))
        .warm_up_time(std::time::Duration::from_millis(500));
    targets = bench_scans
}
criterion_main!(benches);
