//! The Monte Carlo model of volume scattering beneath a rough surface (THEORY.md Sec. 9):
//! its smooth limit, reciprocity, honest standard errors, robustness and determinism.

use polscat::config::parse_model;
use polscat::model::RoughSubsurface;
use polscat::{Component, Estimate, Geometry, Model};

mod common;
use common::reciprocal_partner;

fn model(text: &str) -> Model {
    parse_model(text, "test.toml").unwrap()
}

/// `g = 0.3`, except with `phase = "rayleigh"`, which has no `g`.
fn asymmetry_line(phase: &str) -> &'static str {
    if phase == "rayleigh" {
        ""
    } else {
        "g = 0.3"
    }
}

fn rough(n: f64, family: &str, rms: f64, phase: &str, samples: usize) -> Model {
    let g = asymmetry_line(phase);
    model(&format!(
        r#"
        [[component]]
        type = "rough-subsurface"
        n = {n}
        slopes = {{ distribution = "{family}", rms = {rms} }}
        {g}
        phase = "{phase}"
        albedo = 0.8
        reflectance = 0.4
        samples = {samples}
        "#
    ))
}

fn mc_component(m: &Model) -> &RoughSubsurface {
    match &m.components()[0].component {
        Component::RoughSubsurface(r) => r,
        _ => unreachable!(),
    }
}

fn carc(samples: usize) -> Model {
    rough(1.5, "exponential", 2.0, "rayleigh-hg", samples)
}

fn geometries() -> Vec<Geometry> {
    let mut v = Vec::new();
    for (ti, ts, ps) in [
        (60.0, -70.0, 0.0),
        (60.0, -30.0, 0.0),
        (60.0, 0.5, 0.0),
        (60.0, 45.0, 0.0),
        (60.0, 85.0, 0.0),
        (20.0, 40.0, 60.0),
        (45.0, 30.0, 135.0),
        (75.0, 60.0, -100.0),
    ] {
        v.push(Geometry::from_degrees(ti, ts, ps).unwrap());
    }
    v
}

#[test]
fn nearly_smooth_surface_equals_single_scatter_plus_diffuse() {
    for phase in ["rayleigh-hg", "hg", "rayleigh"] {
        let mc = rough(1.5, "exponential", 0.001, phase, 4000);
        let g = asymmetry_line(phase);
        let smooth = model(&format!(
            r#"
            [[component]]
            type = "single-scatter"
            n = 1.5
            {g}
            phase = "{phase}"
            albedo = 0.8
            [[component]]
            type = "diffuse"
            n = 1.5
            reflectance = 0.4
            "#
        ));
        for g in geometries() {
            let e = mc.estimate(&g);
            let exact = smooth.mueller(&g);
            let m00 = exact[(0, 0)];
            for r in 0..4 {
                for c in 0..4 {
                    let d = (e.value[(r, c)] - exact[(r, c)]).abs();
                    assert!(
                        d < 2e-3 * m00,
                        "{phase} {g:?} m{r}{c}: {} vs {} (m00 {m00})",
                        e.value[(r, c)],
                        exact[(r, c)]
                    );
                    // THEORY.md Sec. 9: the limit is exact; at rms 0.001 agreement is at
                    // the 1e-4 level, up to the Monte Carlo error.
                    assert!(
                        d < 1e-4 * m00 + 5.0 * e.stderr[(r, c)],
                        "{phase} {g:?} m{r}{c}: {d} vs se {}",
                        e.stderr[(r, c)]
                    );
                }
            }
        }
    }
}

#[test]
fn carc_model_is_reciprocal_within_its_errors() {
    let m = carc(20_000);
    for g in geometries() {
        let a = m.estimate(&g);
        let b = m.estimate(&g.reciprocal());
        let bt = reciprocal_partner(&b.value);
        let bse = b.stderr.transpose();
        for r in 0..4 {
            for c in 0..4 {
                let se = a.stderr[(r, c)].hypot(bse[(r, c)]);
                let d = (a.value[(r, c)] - bt[(r, c)]).abs();
                assert!(
                    d <= 5.0 * se + 1e-12,
                    "{g:?} m{r}{c}: {} vs {} (se {se})",
                    a.value[(r, c)],
                    bt[(r, c)]
                );
            }
        }
    }
}

#[test]
fn rough_subsurface_with_rayleigh_phase_is_reciprocal_within_its_errors() {
    let m = rough(1.5, "gaussian", 0.4, "rayleigh", 8192);
    for g in geometries() {
        let a = m.estimate(&g);
        let b = m.estimate(&g.reciprocal());
        assert_finite_and_physical(&a, &format!("{g:?}"));
        let bt = reciprocal_partner(&b.value);
        let bse = b.stderr.transpose();
        for r in 0..4 {
            for c in 0..4 {
                let se = a.stderr[(r, c)].hypot(bse[(r, c)]);
                let d = (a.value[(r, c)] - bt[(r, c)]).abs();
                assert!(
                    d <= 5.0 * se + 1e-12,
                    "{g:?} m{r}{c}: {} vs {} (se {se})",
                    a.value[(r, c)],
                    bt[(r, c)]
                );
            }
        }
    }
}

#[test]
fn estimates_over_seeds_scatter_as_their_standard_errors_say() {
    // Normalized deviations from a reference 64 times more precise: their mean square
    // should be ≈ 1 (a χ² coverage check over seeds, geometries and elements).
    for qmc in [true, false] {
        let base = mc_component(&carc(1000)).with_qmc(qmc);
        let reference = base.with_samples(64_000).with_seed(999_999);
        let mut sum_z2 = 0.0;
        let mut count = 0;
        let mut outside_3 = 0;
        for g in geometries().into_iter().take(5) {
            let truth = reference.estimate(&g);
            for seed in 0..40 {
                let e = base.with_seed(seed).estimate(&g);
                for (r, c) in [(0, 0), (0, 1), (1, 1), (2, 2), (3, 3), (2, 1)] {
                    let se = e.stderr[(r, c)].hypot(truth.stderr[(r, c)]);
                    if se == 0.0 {
                        // In the plane of incidence m21 vanishes exactly, error and all.
                        assert_eq!(e.value[(r, c)], truth.value[(r, c)]);
                        continue;
                    }
                    let z = (e.value[(r, c)] - truth.value[(r, c)]) / se;
                    sum_z2 += z * z;
                    count += 1;
                    if z.abs() > 3.0 {
                        outside_3 += 1;
                    }
                }
            }
        }
        let mean_z2 = sum_z2 / count as f64;
        assert!(
            (0.75..1.3).contains(&mean_z2),
            "qmc {qmc}: mean z² = {mean_z2} over {count}"
        );
        assert!(
            outside_3 <= count / 50,
            "qmc {qmc}: {outside_3} of {count} beyond 3 se"
        );
    }
}

#[test]
fn standard_error_falls_as_one_over_root_n() {
    let base = mc_component(&carc(1)).clone();
    let g = Geometry::from_degrees(60.0, 30.0, 0.0).unwrap();
    for qmc in [false, true] {
        let se = |n: usize| {
            // Average over seeds so that the estimate of the error is itself precise.
            (0..8)
                .map(|s| {
                    base.with_qmc(qmc)
                        .with_samples(n)
                        .with_seed(s)
                        .estimate(&g)
                        .stderr[(0, 0)]
                        .powi(2)
                })
                .sum::<f64>()
                .sqrt()
        };
        let ratio = se(1000) / se(16_000);
        // Independent pairs: exactly 1/√N. Scrambled Sobol points may do better (at best
        // N^(−3/2) for a smooth integrand: a ratio of 64), never worse.
        let (lo, hi) = if qmc { (3.4, 64.0) } else { (3.4, 4.7) };
        assert!((lo..hi).contains(&ratio), "qmc {qmc}: se ratio {ratio}");
    }
}

/// Finite values and errors, `m00 ≥ 0`, and `|m0k| ≤ m00` (the first row of the Mueller
/// matrix of a physical sum).
fn assert_finite_and_physical(e: &Estimate, what: &str) {
    assert!(
        e.value.iter().chain(e.stderr.iter()).all(|x| x.is_finite()),
        "{what}: {}",
        e.value
    );
    assert!(e.value[(0, 0)] >= 0.0, "{what}: {}", e.value);
    for k in 1..4 {
        assert!(
            e.value[(0, k)].abs() <= e.value[(0, 0)] * (1.0 + 1e-12) + 1e-300,
            "{what}: {}",
            e.value
        );
    }
}

#[test]
fn grazing_directions_and_very_rough_surfaces_give_finite_values() {
    for family in ["gaussian", "exponential"] {
        for rms in [2.0, 3.5, 5.0, 20.0] {
            let m = rough(1.5, family, rms, "rayleigh-hg", 300);
            for (ti, ts, ps) in [
                (89.99, 90.0, 0.0),
                (89.99, -90.0, 0.0),
                (0.0, 0.0, 0.0),
                (0.0, 90.0, 33.0),
                (89.9, 89.9, 90.0),
                (60.0, 90.0, 180.0),
            ] {
                let g = Geometry::from_degrees(ti, ts, ps).unwrap();
                assert_finite_and_physical(
                    &m.estimate(&g),
                    &format!("{family} {rms} {ti} {ts} {ps}"),
                );
            }
        }
    }
}

#[test]
fn same_seed_gives_bit_identical_results_on_any_number_of_threads() {
    let m = carc(700);
    let scan: Vec<Geometry> = (-89..=89)
        .step_by(7)
        .map(|t| Geometry::from_degrees(60.0, t as f64, 0.0).unwrap())
        .chain(geometries())
        .collect();
    let run = |threads: usize| -> Vec<Estimate> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| m.estimate_many(&scan))
    };
    let one = run(1);
    let two = run(2);
    let three = run(3);
    assert_eq!(one, two);
    assert_eq!(one, three);
    // The same geometry evaluated alone gives the same numbers as in the scan.
    for (g, e) in scan.iter().zip(&one) {
        assert_eq!(m.estimate(g), *e);
    }
}

#[test]
fn different_seeds_give_different_estimates() {
    let a = mc_component(&carc(500)).clone();
    let g = Geometry::from_degrees(60.0, 20.0, 0.0).unwrap();
    let (x, y) = (a.with_seed(1).estimate(&g), a.with_seed(2).estimate(&g));
    assert_ne!(x.value, y.value);
    // … but agree within their errors.
    let d = (x.value[(0, 0)] - y.value[(0, 0)]).abs();
    assert!(d < 5.0 * x.stderr[(0, 0)].hypot(y.stderr[(0, 0)]));
}

#[test]
fn stokes_estimate_is_the_mueller_estimate_applied_to_the_incident_light() {
    let m = carc(800);
    let gs = geometries();
    let s_in = nalgebra::Vector4::new(1.0, 0.0, 1.0, 0.0);
    let stokes = m.stokes_many(&gs, &s_in, &|_| {});
    let mueller = m.estimate_many(&gs);
    for (s, e) in stokes.iter().zip(&mueller) {
        let direct = e.value * s_in;
        assert!((s.value - direct).abs().max() < 1e-15 * direct[0].abs());
        // I = m00 + m02 combines two correlated elements; its error is positive and no
        // larger than the sum of theirs.
        assert!(s.stderr[0] > 0.0);
        assert!(s.stderr[0] <= (e.stderr[(0, 0)] + e.stderr[(0, 2)]) * (1.0 + 1e-12));
    }
}

#[test]
fn elements_that_need_retardance_are_exactly_zero() {
    // Below the critical angle every Fresnel transmission coefficient is real.
    let m = carc(300);
    for g in geometries() {
        let e = m.estimate(&g);
        for (r, c) in [(0, 3), (1, 3), (2, 3), (3, 0), (3, 1), (3, 2)] {
            assert_eq!(e.value[(r, c)], 0.0);
            assert_eq!(e.stderr[(r, c)], 0.0);
        }
    }
}

#[test]
fn bad_samples_and_seeds_are_rejected_naming_the_key() {
    let base = r#"
        [[component]]
        type = "rough-subsurface"
        n = 1.5
        slopes = { distribution = "exponential", rms = 2.0 }
        g = 0.3
        reflectance = 0.05
    "#;
    for (extra, key) in [
        ("samples = 0", "samples"),
        ("samples = -3", "samples"),
        ("samples = 2.5", "samples"),
        ("samples = \"many\"", "samples"),
        ("samples = 100000000", "samples"),
        ("seed = -1", "seed"),
        ("seed = 0.5", "seed"),
        ("albedo = 1.5", "albedo"),
        ("phase = \"mie\"", "phase"),
        ("shadowing = true", "shadowing"),
        ("sampling = \"sobol\"", "sampling"),
    ] {
        let err = parse_model(&format!("{base}{extra}\n"), "paint.toml").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("paint.toml")
                && msg.contains("rough-subsurface")
                && msg.contains(&format!("'{key}'")),
            "{extra}: {msg}"
        );
    }
    let missing = base.replace("reflectance = 0.05", "");
    let msg = parse_model(&missing, "paint.toml").unwrap_err().to_string();
    assert!(
        msg.contains("'reflectance'") && msg.contains("missing"),
        "{msg}"
    );
    let transmission = format!("mode = \"transmission\"\n{base}");
    assert!(parse_model(&transmission, "paint.toml").is_err());
    // Defaults: 5000 samples, seed 1.
    let m = parse_model(base, "paint.toml").unwrap();
    assert_eq!(mc_component(&m).samples(), 5000);
    assert_eq!(mc_component(&m).seed(), 1);
}

#[test]
fn many_angles_of_incidence_are_evaluated_in_input_order() {
    // More distinct θi than are prepared at once, interleaved.
    let m = carc(64);
    let gs: Vec<Geometry> = (0..150)
        .map(|k| {
            let ti = ((k * 37) % 75) as f64 + 0.5;
            Geometry::from_degrees(ti, (k % 60) as f64 - 30.0, 10.0).unwrap()
        })
        .collect();
    let many = m.estimate_many(&gs);
    let s_in = nalgebra::Vector4::new(1.0, 1.0, 0.0, 0.0);
    let stokes = m.stokes_many(&gs, &s_in, &|_| {});
    for ((g, e), s) in gs.iter().zip(&many).zip(&stokes) {
        assert_eq!(*e, m.estimate(g));
        assert!((s.value - e.value * s_in).abs().max() <= 1e-15 * e.value[(0, 0)]);
    }
}

#[test]
fn few_samples_are_independent_pairs_with_their_own_error() {
    let few = mc_component(&carc(50)).clone();
    assert!(!few.uses_qmc() && few.replicates() == 1);
    assert!(mc_component(&carc(5000)).uses_qmc());
    let e = few.estimate(&Geometry::from_degrees(60.0, 10.0, 0.0).unwrap());
    assert!(e.stderr[(0, 0)] > 0.0 && e.stderr[(0, 0)] < e.value[(0, 0)]);
    // A single pair has no error estimate: zero, not NaN.
    let one = few
        .with_samples(1)
        .estimate(&Geometry::from_degrees(60.0, 10.0, 0.0).unwrap());
    assert!(one
        .value
        .iter()
        .chain(one.stderr.iter())
        .all(|x| x.is_finite()));
}

#[test]
fn polarization_parameters_scatter_as_their_standard_errors_say() {
    // η, P and P_c of 45° light, with delta-method errors from the Stokes covariance.
    use polscat::PolarizationParameters;
    let s_in = nalgebra::Vector4::new(1.0, 0.0, 1.0, 0.0);
    let gs: Vec<Geometry> = [-50.0, 0.0, 40.0, 75.0]
        .iter()
        .map(|&t| Geometry::from_degrees(60.0, t, 20.0).unwrap())
        .collect();
    for qmc in [true, false] {
        let base = mc_component(&carc(1000)).with_qmc(qmc);
        let truth_model = Model::new(
            polscat::Mode::Reflection,
            vec![polscat::Weighted {
                weight: 1.0,
                component: Component::RoughSubsurface(base.with_samples(64_000).with_seed(77)),
            }],
        )
        .unwrap();
        let truth = truth_model.stokes_many(&gs, &s_in, &|_| {});
        let (mut sum_z2, mut count) = (0.0, 0);
        for seed in 0..40 {
            let m = Model::new(
                polscat::Mode::Reflection,
                vec![polscat::Weighted {
                    weight: 1.0,
                    component: Component::RoughSubsurface(base.with_seed(seed)),
                }],
            )
            .unwrap();
            for (e, t) in m.stokes_many(&gs, &s_in, &|_| {}).iter().zip(&truth) {
                let (p, pt) = (
                    PolarizationParameters::of(&e.value),
                    PolarizationParameters::of(&t.value),
                );
                let se = PolarizationParameters::stderr_with_covariance(&e.value, &e.covariance);
                let set = PolarizationParameters::stderr_with_covariance(&t.value, &t.covariance);
                for (x, xt, s, st) in [
                    (p.eta, pt.eta, se.eta, set.eta),
                    (p.dop, pt.dop, se.dop, set.dop),
                    (p.docp, pt.docp, se.docp, set.docp),
                ] {
                    if s.hypot(st) == 0.0 {
                        // P_c of linear light: V = m33·0 is exactly zero here.
                        assert_eq!(x, xt);
                        continue;
                    }
                    let z = (x - xt) / s.hypot(st);
                    sum_z2 += z * z;
                    count += 1;
                }
                // The diagonal of the covariance is the square of the standard error.
                for k in 0..4 {
                    assert!(
                        (e.covariance[(k, k)].sqrt() - e.stderr[k]).abs() <= 1e-12 * e.stderr[k]
                    );
                }
            }
        }
        let mean_z2 = sum_z2 / count as f64;
        assert!(
            (0.7..1.4).contains(&mean_z2),
            "qmc {qmc}: mean z² {mean_z2}"
        );
    }
}

#[test]
fn quasi_random_pairs_reach_the_error_of_ten_times_as_many_independent_pairs() {
    // The variance reduction the default sampling is built for (docs/src/monte-carlo.md, "Variance
    // reduction"): on the CARC parameters 512 quasi-random pairs (1024 with the
    // depolarizing phase function) scatter over seeds no more than 5000 independent pairs
    // (geometric mean of the variance ratios over geometries and elements; measured 1.23
    // and 1.13 with 100 seeds), at less than a tenth of their cost.
    for (phase, pairs) in [("rayleigh-hg", 512), ("hg", 1024)] {
        let carc = model(&format!(
            r#"
            [[component]]
            type = "rough-subsurface"
            n = 1.5
            slopes = {{ distribution = "exponential", rms = 2.0 }}
            g = 0.3
            phase = "{phase}"
            reflectance = 0.05
            "#
        ));
        let base = mc_component(&carc);
        let quasi = base.with_samples(pairs);
        let independent = base.with_samples(5000).with_qmc(false);
        let seeds = 24;
        let variance = |m: &RoughSubsurface, g: &Geometry, first_seed: u64| -> Vec<f64> {
            let runs: Vec<Estimate> = (0..seeds)
                .map(|s| m.with_seed(first_seed + s).estimate(g))
                .collect();
            let mut out = Vec::new();
            for r in 0..4 {
                for c in 0..4 {
                    let mean = runs.iter().map(|e| e.value[(r, c)]).sum::<f64>() / seeds as f64;
                    let var = runs
                        .iter()
                        .map(|e| (e.value[(r, c)] - mean).powi(2))
                        .sum::<f64>()
                        / (seeds - 1) as f64;
                    out.push(var);
                }
            }
            out
        };
        let (mut log_ratio, mut cases) = (0.0, 0);
        for (ts, ps) in [
            (-60.0, 0.0),
            (-20.0, 0.0),
            (20.0, 0.0),
            (60.0, 0.0),
            (40.0, 90.0),
        ] {
            let g = Geometry::from_degrees(60.0, ts, ps).unwrap();
            let (v_ind, v_qmc) = (variance(&independent, &g, 1000), variance(&quasi, &g, 5000));
            for (a, b) in v_ind.iter().zip(&v_qmc) {
                // Elements that vanish exactly (retardance; the in-plane mirror pairs) have
                // no variance under either sampling.
                if *a > 0.0 {
                    assert!(*b > 0.0);
                    log_ratio += (a / b).ln();
                    cases += 1;
                }
            }
        }
        let ratio = (log_ratio / cases as f64).exp();
        assert!(
            cases >= 25 && ratio > 0.8,
            "{phase}, {cases} cases: var(5000 independent) / var({pairs} quasi-random) = {ratio}"
        );
    }
}

#[test]
fn quasi_random_and_independent_pairs_estimate_the_same_mueller_matrix() {
    // The smooth map with its weights and the shared exit facets must leave the estimator
    // unbiased: against many exact (rejection-sampled) independent pairs, every element
    // agrees within five combined standard errors, for both slope families and phase
    // functions, in and out of the plane of incidence.
    for (family, rms, phase) in [
        ("exponential", 2.0, "rayleigh-hg"),
        ("exponential", 2.0, "hg"),
        ("gaussian", 0.5, "rayleigh-hg"),
    ] {
        let m = rough(1.5, family, rms, phase, 4096);
        let quasi = mc_component(&m).with_seed(7);
        let exact = quasi.with_samples(100_000).with_qmc(false);
        let mut worst: f64 = 0.0;
        for g in geometries() {
            let (a, b) = (quasi.estimate(&g), exact.estimate(&g));
            for r in 0..4 {
                for c in 0..4 {
                    let se = a.stderr[(r, c)].hypot(b.stderr[(r, c)]);
                    if se == 0.0 {
                        assert_eq!(a.value[(r, c)], 0.0);
                        assert_eq!(b.value[(r, c)], 0.0);
                        continue;
                    }
                    let z = (a.value[(r, c)] - b.value[(r, c)]) / se;
                    worst = worst.max(z.abs());
                    assert!(
                        z.abs() < 5.0,
                        "{family} {rms} {phase} {g:?} m{r}{c}: {} vs {} (z = {z})",
                        a.value[(r, c)],
                        b.value[(r, c)]
                    );
                }
            }
        }
        assert!(
            worst > 0.5,
            "{family} {phase}: suspiciously close ({worst})"
        );
    }
}

#[test]
fn extreme_parameters_give_finite_estimates() {
    // Every index, slope width and asymmetry a model file may hold, with quasi-random and
    // independent pairs: finite values and errors, non-negative m00, |m0k| ≤ m00.
    let edges = [
        (89.99, 90.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 90.0, 33.0),
        (45.0, 30.0, 135.0),
        (89.9, -89.9, 0.0),
    ];
    let check = |m: &Model, what: &str| {
        for &(ti, ts, ps) in &edges {
            let g = Geometry::from_degrees(ti, ts, ps).unwrap();
            assert_finite_and_physical(&m.estimate(&g), &format!("{what} at {ti} {ts} {ps}"));
        }
    };
    for family in ["gaussian", "exponential"] {
        for phase in ["rayleigh-hg", "hg", "rayleigh"] {
            for n in [0.5, 1.0, 1.0001, 3.0, 1000.0] {
                for rms in [1e-12, 1e-6, 0.001, 0.1, 1e3, 1e6] {
                    for samples in [1, 64, 256] {
                        let m = rough(n, family, rms, phase, samples);
                        check(&m, &format!("{family} {phase} n {n} rms {rms} N {samples}"));
                    }
                }
            }
            if phase == "rayleigh" {
                continue;
            }
            for g in [-0.999999, 0.999999] {
                let text = format!(
                    "[[component]]\ntype = \"rough-subsurface\"\nn = 1.5\n\
                     slopes = {{ distribution = \"{family}\", rms = 2.0 }}\ng = {g}\n\
                     phase = \"{phase}\"\nreflectance = 0.99\nsamples = 256\n"
                );
                check(&model(&text), &format!("{family} {phase} g {g}"));
            }
        }
    }
}
