//! Cost of the Monte Carlo model of THEORY.md Sec. 9: per incident-side sample, and per
//! facet pair of one scattered direction (exit sample + pair), on the CARC parameters; the
//! exact rejection sampler and the smooth map of the facets seen by one ray.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use polscat::config::parse_model;
use polscat::{Component, Geometry};

const CARC: &str = r#"
[[component]]
type = "rough-subsurface"
n = 1.5
slopes = { distribution = "exponential", rms = 2.0 }
g = 0.3
reflectance = 0.05
samples = 5000
"#;

fn bench(c: &mut Criterion) {
    let model = parse_model(CARC, "carc").unwrap();
    let Component::RoughSubsurface(rs) = &model.components()[0].component else {
        unreachable!()
    };
    let theta_i = 60f64.to_radians();
    let mut group = c.benchmark_group("rough_subsurface");
    group.throughput(Throughput::Elements(rs.samples() as u64));
    group.bench_function("incident_side_5000", |b| {
        b.iter(|| rs.incident_side(black_box(theta_i)))
    });
    let k_s = Geometry::from_degrees(60.0, -30.0, 0.0)
        .unwrap()
        .k_scattered(polscat::Mode::Reflection);
    let visible = polscat::slope::VisibleSlopes::exiting(*rs.slopes(), &k_s);
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = move || {
        // xorshift*: a cheap stand-in stream, so the bench times the sampler itself.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    };
    group.bench_function("visible_normal_samples_5000", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for _ in 0..5000 {
                acc += visible.sample(&mut uniform)[0];
            }
            acc
        })
    });
    let smooth = polscat::slope::SmoothVisibleSlopes::new(visible);
    group.bench_function("smooth_map_samples_5000", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for _ in 0..5000 {
                let (t, w) = smooth.sample([uniform(), uniform()]);
                acc += t[0] * w;
            }
            acc
        })
    });
    group.bench_function("smooth_map_table_one_direction", |b| {
        b.iter(|| polscat::slope::SmoothVisibleSlopes::new(black_box(visible)))
    });
    let side = rs.incident_side(theta_i);
    let g = Geometry::from_degrees(60.0, -30.0, 0.0).unwrap();
    group.bench_function("pairs_5000_one_geometry", |b| {
        b.iter(|| rs.estimate_with(&side, black_box(&g)))
    });
    group.finish();
    let geometries: Vec<Geometry> = (-89..=89)
        .map(|t| Geometry::from_degrees(60.0, t as f64, 0.0).unwrap())
        .collect();
    let mut scan = c.benchmark_group("carc_scan");
    scan.sample_size(10);
    scan.throughput(Throughput::Elements(
        (geometries.len() * rs.samples()) as u64,
    ));
    scan.bench_function("theta_i_60_scan_179_x_5000", |b| {
        b.iter(|| model.estimate_many(black_box(&geometries)))
    });
    scan.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
