//! What one film costs the Monte Carlo components: rough-subsurface (its incident side for
//! one angle of incidence, and the pairs of eight scattered directions) and
//! radiative-transfer (tracing the paths of one angle of incidence, and the next events of
//! eight scattered directions), bare, with one film of the binder's own index
//! (`{ n = 1.5, thickness = 0.1 }`: the coated arithmetic on the bare model's physics, so
//! the paths are the same), and with an antireflecting film (`{ n = 1.38, thickness =
//! 0.1 }`, which also changes how long radiative-transfer's paths are), at the same samples
//! and seed. The stored flights of each radiative-transfer model are printed.
//!
//! Time is the CPU time of the whole process (`CLOCK_PROCESS_CPUTIME_ID`: every thread
//! that traces paths), not wall time, so the figures hold on a machine busy with other
//! work.
//!
//! `cargo bench -p polscat --bench coated_monte_carlo`

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use polscat::{parse_model, Component, Geometry};

/// CPU time consumed by every thread of the process, in nanoseconds.
struct ProcessCpuTime;

fn process_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant of the OS.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_PROCESS_CPUTIME_ID) failed");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

struct Millis;

impl ValueFormatter for Millis {
    fn scale_values(&self, _typical: f64, values: &mut [f64]) -> &'static str {
        values.iter_mut().for_each(|v| *v *= 1e-6);
        "ms CPU"
    }

    fn scale_throughputs(&self, _: f64, _: &Throughput, values: &mut [f64]) -> &'static str {
        self.scale_values(0.0, values)
    }

    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

impl Measurement for ProcessCpuTime {
    type Intermediate = u64;
    type Value = u64;

    fn start(&self) -> u64 {
        process_cpu_ns()
    }
    fn end(&self, i: u64) -> u64 {
        process_cpu_ns() - i
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &Millis
    }
}

const FILM: &str = "films = [{ n = 1.38, thickness = 0.1 }]\n";
const MATCHED_FILM: &str = "films = [{ n = 1.5, thickness = 0.1 }]\n";

/// The CARC paint's volume term (THEORY.md Sec. 11) with 5000 pairs.
const ROUGH: &str = "[[component]]\ntype = \"rough-subsurface\"\nn = 1.5\n\
    slopes = { distribution = \"exponential\", rms = 2.0 }\ng = 0.3\nreflectance = 0.05\nsamples = 5000\n";

/// A nearly white paint beneath a moderately rough surface, 1024 paths.
const RT: &str = "[[component]]\ntype = \"radiative-transfer\"\nn = 1.5\n\
    slopes = { distribution = \"gaussian\", rms = 0.3 }\ng = 0.3\nalbedo = 0.95\nsamples = 1024\n";

/// Eight scattered directions for `θi = 60°`, in and out of the plane of incidence.
fn directions() -> Vec<Geometry> {
    [
        (-70.0, 0.0),
        (-30.0, 0.0),
        (10.0, 0.0),
        (60.0, 0.0),
        (20.0, 45.0),
        (45.0, 90.0),
        (70.0, 135.0),
        (30.0, -60.0),
    ]
    .into_iter()
    .map(|(ts, ps)| Geometry::from_degrees(60.0, ts, ps).unwrap())
    .collect()
}

fn bench(c: &mut Criterion<ProcessCpuTime>) {
    let theta_i = 60f64.to_radians();
    let gs = directions();
    let mut group = c.benchmark_group("coated_monte_carlo");
    for (name, text) in [
        ("rough-subsurface", ROUGH.to_string()),
        (
            "rough-subsurface-matched-film",
            format!("{ROUGH}{MATCHED_FILM}"),
        ),
        ("rough-subsurface-film", format!("{ROUGH}{FILM}")),
    ] {
        let model = parse_model(&text, name).unwrap();
        let Component::RoughSubsurface(rs) = &model.components()[0].component else {
            unreachable!()
        };
        group.bench_function(format!("{name}/incident-side-5000"), |b| {
            b.iter(|| rs.incident_side(black_box(theta_i)))
        });
        let side = rs.incident_side(theta_i);
        group.bench_function(format!("{name}/8-directions-5000-pairs"), |b| {
            b.iter(|| {
                gs.iter()
                    .map(|g| rs.estimate_with(&side, black_box(g)).value[(0, 0)])
                    .sum::<f64>()
            })
        });
    }
    for (name, text) in [
        ("radiative-transfer", RT.to_string()),
        (
            "radiative-transfer-matched-film",
            format!("{RT}{MATCHED_FILM}"),
        ),
        ("radiative-transfer-film", format!("{RT}{FILM}")),
    ] {
        let model = parse_model(&text, name).unwrap();
        let Component::RadiativeTransfer(rt) = &model.components()[0].component else {
            unreachable!()
        };
        group.bench_function(format!("{name}/trace-1024-paths"), |b| {
            b.iter(|| rt.trace_paths(black_box(theta_i)))
        });
        let paths = rt.trace_paths(theta_i);
        eprintln!("{name}: stored flights {:?}", paths.flights());
        group.bench_function(format!("{name}/8-directions-1024-paths"), |b| {
            b.iter(|| {
                gs.iter()
                    .map(|g| rt.estimate_with(&paths, black_box(g)).value[(0, 0)])
                    .sum::<f64>()
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .with_measurement(ProcessCpuTime)
        .sample_size(20)
        .measurement_time(std::time::Duration::from_secs(3))
        .warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
