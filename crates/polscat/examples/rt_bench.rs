//! Speed and truncation measurements of the `radiative-transfer` component
//! (docs/src/radiative-transfer.md).
//!
//! `cargo run --release -p polscat --example rt_bench -- scan [PATHS…]`: the white paint
//! (n 1.5, Gaussian rms 0.3, rayleigh-hg, g 0.3, albedo 0.999, semi-infinite) over the
//! in-plane scan θi = 60°, θs = −89…89° by 1°: wall and CPU time, and the largest standard
//! errors relative to m00.
//!
//! `… -- truncation`: what the two approximations neglect, on the smooth white paint at
//! θi = 60° (θs = −80…80° by 10°): the same paths traced to fewer orders before the tail
//! treatment, and carried fully polarized for more orders.
//!
//! `… -- azimuth`: what tracing depolarized paths in depth alone neglects, against the same
//! models traced in three dimensions throughout (in and out of the plane, flat and rough).
//!
//! `… -- adding`: the deterministic solution (`method = "adding-doubling"`) of the scan of
//! `scan`: wall and CPU time from the model file to the last direction, and its
//! discretization error against a finer solution (more nodes and modes), beside the Monte
//! Carlo estimate of 16 384 paths.
//!
//! `… -- deep`: what the deep return of a half-space neglects and saves, against the same
//! models with every excursion beneath the deep plane traced step by step (the scan of
//! `scan`, flat and rough, lossless and absorbing).

use polscat::model::{RadiativeTransfer, TRACED_ORDERS};
use polscat::{parse_model, Component, Estimate, Geometry, Model};
use std::time::Instant;

fn cpu_seconds() -> f64 {
    // SAFETY: getrusage writes into the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// A model of one `radiative-transfer` component (binder index 1.5, rayleigh-hg) beneath
/// Gaussian slopes of width `rms` (0: a flat surface).
fn rt_model(rms: f64, g: f64, albedo: f64, samples: usize) -> Model {
    let slopes = if rms > 0.0 {
        format!("slopes = {{ distribution = \"gaussian\", rms = {rms} }}\n")
    } else {
        String::new()
    };
    rt_model_keys(
        &format!("n = 1.5\n{slopes}phase = \"rayleigh-hg\"\ng = {g}\nalbedo = {albedo}"),
        samples,
    )
}

/// The component of [`rt_model`].
fn rt_component(rms: f64, g: f64, albedo: f64, samples: usize) -> RadiativeTransfer {
    let m = rt_model(rms, g, albedo, samples);
    let Component::RadiativeTransfer(rt) = &m.components()[0].component else {
        unreachable!()
    };
    rt.clone()
}

/// The white paint of the speed target: rms 0.3, g 0.3, albedo 0.999.
fn white_paint(samples: usize) -> Model {
    rt_model(0.3, 0.3, 0.999, samples)
}

fn in_plane(theta_i: f64, from: i32, to: i32, step: usize) -> Vec<Geometry> {
    (from..=to)
        .step_by(step)
        .map(|t| {
            Geometry::from_degrees(theta_i, (t as f64).abs(), if t < 0 { 180.0 } else { 0.0 })
                .unwrap()
        })
        .collect()
}

/// The largest `se00/m00` and the largest `se_ij/m00` over the other elements.
fn worst(e: &[Estimate]) -> (f64, f64) {
    let mut w00: f64 = 0.0;
    let mut w: f64 = 0.0;
    for x in e {
        let m00 = x.value[(0, 0)];
        w00 = w00.max(x.stderr[(0, 0)] / m00);
        for i in 0..4 {
            for j in 0..4 {
                if i + j > 0 {
                    w = w.max(x.stderr[(i, j)] / m00);
                }
            }
        }
    }
    (w00, w)
}

/// The medians over the directions of `se00/m00` and of the largest `se_ij/m00` of the other
/// elements: less noisy than the largest, which picks the upper tail of 179 replicate
/// estimates of the errors.
fn median(e: &[Estimate]) -> (f64, f64) {
    let mid = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let se00 = e
        .iter()
        .map(|x| x.stderr[(0, 0)] / x.value[(0, 0)])
        .collect();
    let other = e
        .iter()
        .map(|x| {
            (1..16)
                .map(|k| x.stderr[(k / 4, k % 4)] / x.value[(0, 0)])
                .fold(0.0, f64::max)
        })
        .collect();
    (mid(se00), mid(other))
}

fn scan(paths: &[usize]) {
    let geometries = in_plane(60.0, -89, 89, 1);
    println!(
        "white paint, θi = 60°, θs = −89…89° by 1° ({} directions), {} threads",
        geometries.len(),
        rayon::current_num_threads()
    );
    println!(
        "{:>8} {:>9} {:>9} {:>10} {:>13} {:>13} {:>13} {:>13}",
        "paths",
        "wall (s)",
        "CPU (s)",
        "flights",
        "max se00/m00",
        "max se_ij/m00",
        "med se00/m00",
        "med se_ij/m00"
    );
    for &n in paths {
        let m = white_paint(n);
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let e = m.estimate_many(&geometries);
        let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
        let Component::RadiativeTransfer(rt) = &m.components()[0].component else {
            unreachable!()
        };
        let (p, d) = rt.paths(60f64.to_radians()).flights();
        let (w00, w) = worst(&e);
        let (m00, m) = median(&e);
        println!(
            "{n:>8} {wall:>9.3} {cpu:>9.3} {:>10} {w00:>13.4} {w:>13.4} {m00:>13.4} {m:>13.4}",
            p + d
        );
    }
}

fn smooth(albedo: f64, samples: usize) -> RadiativeTransfer {
    rt_component(0.0, 0.3, albedo, samples)
}

/// The largest differences between two scans: of m00 relative to m00, and of the other
/// elements relative to m00, with the largest of the combined standard errors likewise.
fn compare(a: &[Estimate], b: &[Estimate]) -> (f64, f64, f64, f64, f64) {
    let (mut d00, mut d, mut s00, mut s) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut sigmas = 0.0f64;
    for (x, y) in a.iter().zip(b) {
        let m00 = y.value[(0, 0)];
        for i in 0..4 {
            for j in 0..4 {
                let diff = (x.value[(i, j)] - y.value[(i, j)]).abs() / m00;
                let se = x.stderr[(i, j)].hypot(y.stderr[(i, j)]) / m00;
                if se > 0.0 {
                    sigmas = sigmas.max(diff / se);
                }
                if i + j == 0 {
                    d00 = d00.max(diff);
                    s00 = s00.max(se);
                } else {
                    d = d.max(diff);
                    s = s.max(se);
                }
            }
        }
    }
    (d00, d, s00, s, sigmas)
}

fn truncation() {
    let geometries = in_plane(60.0, -80, 80, 10);
    let t = 60f64.to_radians();
    println!(
        "traced orders M before the tail treatment (same paths; reference M = {TRACED_ORDERS}):"
    );
    println!(
        "{:>7} {:>8} {:>12} {:>12} {:>12} {:>12} {:>12}",
        "albedo", "M", "tail weight", "max Δm00/m00", "max Δmij/m00", "(se00/m00)", "(se/m00)"
    );
    for albedo in [1.0, 0.999, 0.99] {
        let reference = smooth(albedo, 2048);
        let e_ref: Vec<Estimate> = geometries.iter().map(|g| reference.estimate(g)).collect();
        for m in [100u32, 1_000, 10_000] {
            let short = reference.with_traced_orders(m);
            let paths = short.paths(t);
            let e: Vec<Estimate> = geometries
                .iter()
                .map(|g| short.estimate_with(&paths, g))
                .collect();
            let (d00, d, s00, s, _) = compare(&e, &e_ref);
            println!(
                "{albedo:>7} {m:>8} {:>12.2e} {d00:>12.2e} {d:>12.2e} {s00:>12.2e} {s:>12.2e}",
                paths.tail_weight()
            );
        }
        println!(
            "{albedo:>7} {TRACED_ORDERS:>8} {:>12.2e}",
            reference.paths(t).tail_weight()
        );
    }
    println!("orders carried fully polarized (default 30) against more:");
    println!(
        "{:>7} {:>8} {:>12} {:>12} {:>12} {:>12} {:>10}",
        "albedo", "K", "max Δm00/m00", "max Δmij/m00", "(se00/m00)", "(se/m00)", "max |Δ|/σ"
    );
    for albedo in [1.0, 0.999] {
        let base = smooth(albedo, 16384);
        let e_base: Vec<Estimate> = geometries.iter().map(|g| base.estimate(g)).collect();
        for k in [100u32, 300] {
            let more = base.with_polarized_orders(k);
            let e: Vec<Estimate> = geometries.iter().map(|g| more.estimate(g)).collect();
            let (d00, d, s00, s, sigmas) = compare(&e_base, &e);
            println!(
                "{albedo:>7} {k:>8} {d00:>12.2e} {d:>12.2e} {s00:>12.2e} {s:>12.2e} {sigmas:>10.2}"
            );
        }
    }
}

/// What tracing depolarized paths in depth alone neglects: the same model traced in three
/// dimensions throughout, in and out of the plane, flat and rough.
fn azimuth() {
    let mut geometries = in_plane(60.0, -80, 80, 20);
    for phi in [45.0, 90.0, 135.0] {
        for ts in [30.0, 60.0] {
            geometries.push(Geometry::from_degrees(60.0, ts, phi).unwrap());
        }
    }
    println!("depolarized paths in depth alone (default) against three dimensions throughout:");
    println!(
        "{:>7} {:>6} {:>5} {:>12} {:>12} {:>12} {:>12} {:>10}",
        "albedo", "rms", "g", "max Δm00/m00", "max Δmij/m00", "(se00/m00)", "(se/m00)", "max |Δ|/σ"
    );
    for (albedo, rms, g) in [(1.0, 0.0, 0.3), (0.999, 0.3, 0.3), (0.999, 0.3, 0.7)] {
        let rt = &rt_component(rms, g, albedo, 16384);
        let full = rt.with_azimuth_orders(u32::MAX);
        let a: Vec<Estimate> = geometries.iter().map(|x| rt.estimate(x)).collect();
        let b: Vec<Estimate> = geometries.iter().map(|x| full.estimate(x)).collect();
        let (d00, d, s00, s, sigmas) = compare(&a, &b);
        println!(
            "{albedo:>7} {rms:>6} {g:>5} {d00:>12.2e} {d:>12.2e} {s00:>12.2e} {s:>12.2e} {sigmas:>10.2}"
        );
    }
}

/// What the deep return of a half-space neglects, and what it saves: the same models with
/// every excursion beneath the deep plane traced step by step.
fn deep() {
    let geometries = in_plane(60.0, -89, 89, 1);
    let t = 60f64.to_radians();
    println!("deep return (default) against excursions traced step by step, 65 536 paths:");
    println!(
        "{:>7} {:>6} {:>5} {:>10} {:>14} {:>12} {:>12}",
        "albedo", "rms", "g", "max |Δ|/σ", "mean Δm00/m00", "trace (s)", "traced (s)"
    );
    for (albedo, rms, g) in [
        (1.0, 0.0, 0.3),
        (0.999, 0.0, 0.3),
        (0.999, 0.3, 0.7),
        (1.0, 0.25, 0.69),
    ] {
        let rt = &rt_component(rms, g, albedo, 65536);
        let traced = rt.with_deep_return(false);
        let timed = |model: &RadiativeTransfer| {
            let c0 = cpu_seconds();
            let paths = model.trace_paths(t);
            let cpu = cpu_seconds() - c0;
            let e: Vec<Estimate> = geometries
                .iter()
                .map(|x| model.estimate_with(&paths, x))
                .collect();
            (e, cpu)
        };
        let (a, ta) = timed(rt);
        let (b, tb) = timed(&traced);
        let (_, _, _, _, sigmas) = compare(&a, &b);
        let mean = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x.value[(0, 0)] - y.value[(0, 0)]) / y.value[(0, 0)])
            .sum::<f64>()
            / a.len() as f64;
        println!(
            "{albedo:>7} {rms:>6} {g:>5} {sigmas:>10.2} {:>13.3}% {ta:>12.2} {tb:>12.2}",
            mean * 100.0
        );
    }
}

fn adding() {
    let geometries = in_plane(60.0, -89, 89, 1);
    let cases = [
        (
            "white paint (n 1.5, rms 0.3, g 0.3, ω 0.999)",
            "n = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\ng = 0.3\nalbedo = 0.999",
        ),
        (
            "PTFE (e) (n 1.0567, rms 0.256, g 0.695, ω 1, d 0.25, π 0.25, δ₀ −24°)",
            "n = 1.05665\nslopes = { distribution = \"gaussian\", rms = 0.25604 }\ng = 0.69518\nalbedo = 1.0\ndepolarization = 0.2508\npolarizance = 0.25\nretardance = -24.4",
        ),
    ];
    println!(
        "adding-doubling, θi = 60°, θs = −89…89° by 1° ({} directions), {} threads",
        geometries.len(),
        rayon::current_num_threads()
    );
    for (name, keys) in cases {
        let m = model_of(&format!("{keys}\nmethod = \"adding-doubling\""));
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let e = m.estimate_many(&geometries);
        let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
        let Component::RadiativeTransfer(rt) = &m.components()[0].component else {
            unreachable!()
        };
        let (nodes, modes) = rt.adding_resolution();
        let fine = Model::new(
            polscat::geometry::Mode::Reflection,
            vec![polscat::model::Weighted {
                weight: 1.0,
                component: Component::RadiativeTransfer(
                    rt.with_resolution(nodes * 3 / 2, modes * 3 / 2),
                ),
            }],
        )
        .unwrap();
        let reference = fine.estimate_many(&geometries);
        let (d00, d, _, _, _) = compare(&e, &reference);
        println!("{name}");
        println!("  wall {wall:.3} s, CPU {cpu:.3} s; against 1.5× the nodes and modes: max |Δm00|/m00 {d00:.1e}, max |Δm_ij|/m00 {d:.1e}");
        let mc = rt_model_keys(keys, 16384).estimate_many(&geometries);
        let (d00, d, s00, s, sigmas) = compare(&e, &mc);
        println!("  against 16 384 paths: max |Δm00|/m00 {d00:.1e} (their se {s00:.1e}), max |Δm_ij|/m00 {d:.1e} (se {s:.1e}), max |Δ|/σ {sigmas:.2}");
    }
}

/// A Monte Carlo `radiative-transfer` model of the given keys and paths.
fn rt_model_keys(keys: &str, samples: usize) -> Model {
    model_of(&format!("{keys}\nsamples = {samples}"))
}

/// A model of one `radiative-transfer` component with the given keys.
fn model_of(keys: &str) -> Model {
    parse_model(
        &format!("[[component]]\ntype = \"radiative-transfer\"\n{keys}\n"),
        "rt.toml",
    )
    .unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("truncation") => truncation(),
        Some("azimuth") => azimuth(),
        Some("deep") => deep(),
        Some("adding") => adding(),
        Some("scan") | None => {
            let paths: Vec<usize> = args.iter().skip(1).map(|s| s.parse().unwrap()).collect();
            scan(if paths.is_empty() {
                &[4096, 16384]
            } else {
                &paths
            });
        }
        Some(other) => panic!("unknown measurement {other}"),
    }
}
