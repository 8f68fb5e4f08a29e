//! The measured example `examples/ptfe/`: NIST's Mueller-matrix BRDF of sintered PTFE at
//! 633 nm. These tests keep the example honest (the file loads as described, the
//! committed fit is what the program finds) and record what the data say about their
//! polarization basis (README of the example): SCATMECH's xyxy (THEORY.md Sec. 12).

use polscat::data::{read_measured, MeasuredData, MeasuredPoint, Quantity};
use polscat::fit::{fit, FreeSpec, LevenbergMarquardt, ScanFit};
use polscat::{parse_model, Basis, BasisChange, Geometry, Mode, Mueller, Polarization};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/ptfe")
        .join(name)
}

fn data() -> MeasuredData {
    read_measured(&example("ptfe-633nm.csv"), Polarization::Plus45).unwrap()
}

/// The 4×4 measured Mueller matrix of a point (row-major), and `m00_err`.
fn mueller(p: &MeasuredPoint) -> ([f64; 16], f64) {
    let mut m = [f64::NAN; 16];
    let mut err = f64::NAN;
    for o in &p.observations {
        if let Quantity::Mueller(r, c) = o.quantity {
            m[4 * r + c] = o.value;
            if (r, c) == (0, 0) {
                err = o.err.unwrap();
            }
        }
    }
    (m, err)
}

/// Elements THEORY.md's s/p basis makes odd under φs → −φs for an isotropic sample: the
/// mirror y → −y reverses ŝ = k × ẑ and keeps p̂, so U and V change sign and
/// `F(−φs) = D F(φs) D`, `D = diag(1, 1, −1, −1)`.
fn odd_under_mirror(e: usize) -> bool {
    (e / 4 >= 2) != (e % 4 >= 2)
}

/// Points keyed by (θi, θs, φs mod 360) in hundredths of a degree.
fn keyed(d: &MeasuredData) -> HashMap<(i64, i64, i64), [f64; 16]> {
    let key = |x: f64| (x * 100.0).round() as i64;
    d.points
        .iter()
        .map(|p| {
            let r = p.row;
            (
                (
                    key(r.theta_i),
                    key(r.theta_s),
                    key(r.phi_s.rem_euclid(360.0)).rem_euclid(36000),
                ),
                mueller(p).0,
            )
        })
        .collect()
}

#[test]
fn ptfe_subset_is_the_633_nm_measurement_at_six_incidences_with_one_percent_errors() {
    let d = data();
    assert_eq!(d.points.len(), 1824);
    assert_eq!(
        d.quantities,
        (0..16)
            .map(|i| Quantity::Mueller(i / 4, i % 4))
            .collect::<Vec<_>>()
    );
    let mut per_incidence: Vec<(f64, usize)> = Vec::new();
    for p in &d.points {
        match per_incidence.iter_mut().find(|(t, _)| *t == p.row.theta_i) {
            Some((_, n)) => *n += 1,
            None => per_incidence.push((p.row.theta_i, 1)),
        }
        assert_eq!(p.observations.len(), 16);
        let (m, err) = mueller(p);
        assert!(m[0] > 0.0);
        // Every element's error is the estimate 1 % of m00 (to the file's 3 digits).
        assert!((err / m[0] - 0.01).abs() < 6e-5, "{err} vs {}", m[0]);
        for o in &p.observations {
            assert_eq!(o.err, Some(err));
        }
    }
    assert_eq!(
        per_incidence,
        vec![
            (0.001, 304),
            (15.0, 303),
            (30.0, 304),
            (45.0, 304),
            (60.0, 304),
            (75.0, 305)
        ]
    );
}

#[test]
fn ptfe_data_have_the_mirror_symmetry_that_the_sp_basis_predicts() {
    let pts = keyed(&data());
    let (mut odd, mut even, mut pairs) = ([0.0; 16], [0.0; 16], 0usize);
    for (&(ti, ts, ps), m) in &pts {
        if !(1..18000).contains(&ps) {
            continue;
        }
        let Some(mirror) = pts.get(&(ti, ts, 36000 - ps)) else {
            continue;
        };
        pairs += 1;
        let m00 = 0.5 * (m[0] + mirror[0]);
        for e in 0..16 {
            odd[e] += (0.5 * (m[e] - mirror[e]) / m00).powi(2);
            even[e] += (0.5 * (m[e] + mirror[e]) / m00).powi(2);
        }
    }
    assert!(pairs > 600, "{pairs} mirror pairs");
    let rms = |s: f64| (s / pairs as f64).sqrt();
    for e in 0..16 {
        let (o, v) = (rms(odd[e]), rms(even[e]));
        println!(
            "m{}{}: odd part {o:.4}, even part {v:.4} (of m00)",
            e / 4,
            e % 4
        );
        // The part the symmetry forbids is at the noise level (1 % / √2 ≈ 0.007).
        let forbidden = if odd_under_mirror(e) { v } else { o };
        assert!(forbidden < 0.012, "m{}{}: {forbidden}", e / 4, e % 4);
    }
    // Where the elements are large, the allowed part is many times the forbidden one.
    for e in [6, 9] {
        assert!(rms(odd[e]) > 4.0 * rms(even[e]), "m{}{}", e / 4, e % 4);
    }
    for e in [5, 10, 15] {
        assert!(rms(even[e]) > 4.0 * rms(odd[e]), "m{}{}", e / 4, e % 4);
    }
}

#[test]
fn ptfe_data_are_reciprocal_within_their_noise() {
    // F(θi, θs, φs) = Q F(θs, θi, −φs)ᵀ Q, Q = diag(1, 1, −1, 1) (THEORY.md Sec. 1).
    let pts = keyed(&data());
    let q = [1.0, 1.0, -1.0, 1.0];
    let (mut sum, mut n, mut pairs) = (0.0, 0usize, 0usize);
    for (&(ti, ts, ps), m) in &pts {
        let partner = (ts, ti, (36000 - ps).rem_euclid(36000));
        if partner <= (ti, ts, ps) {
            continue; // each pair once; a geometry that is its own partner says nothing
        }
        let Some(r) = pts.get(&partner) else { continue };
        pairs += 1;
        for i in 0..4 {
            for j in 0..4 {
                let reciprocal = q[i] * r[4 * j + i] * q[j];
                sum += ((m[4 * i + j] - reciprocal) / m[0]).powi(2);
                n += 1;
            }
        }
    }
    let rms = (sum / n as f64).sqrt();
    println!("{pairs} reciprocal pairs, rms difference {rms:.4} of m00");
    assert!(pairs >= 10, "{pairs}");
    // Two independent 1 % errors differ by √2 %; allow for the estimate being rough.
    assert!(rms < 2.0 * 2f64.sqrt() * 0.01, "{rms}");
}

/// The mean over azimuth of `m11/m00` and its cos 2φs Fourier coefficient, at normal
/// incidence and `θs ≥ 20°`, for the measured matrices or a model's.
fn normal_incidence_m11_moments(d: &MeasuredData, m11_over_m00: &[f64]) -> (f64, f64, usize) {
    let (mut mean, mut cos2, mut n) = (0.0, 0.0, 0usize);
    for (p, &x) in d.points.iter().zip(m11_over_m00) {
        if p.row.theta_i < 0.01 && p.row.theta_s >= 20.0 {
            mean += x;
            cos2 += 2.0 * x * (2.0 * p.row.phi_s.to_radians()).cos();
            n += 1;
        }
    }
    (mean / n as f64, cos2 / n as f64, n)
}

#[test]
fn ptfe_normal_incidence_data_do_not_turn_with_azimuth_as_the_sp_basis_requires() {
    // At θi = 0.001° THEORY's incident basis is fixed (ŝ = −ŷ) while the scattered one
    // turns with φs, so an azimuthally isotropic sample has m11 ∝ cos 2φs. The fitted
    // model shows exactly that; the data instead have m11 of one sign at every azimuth,
    // as in a basis referred to the plane of scattering.
    let d = data();
    let measured: Vec<f64> = d
        .points
        .iter()
        .map(|p| {
            let (m, _) = mueller(p);
            m[5] / m[0]
        })
        .collect();
    let text = std::fs::read_to_string(example("facet-diffuse-fitted.toml")).unwrap();
    let model = parse_model(&text, "facet-diffuse-fitted.toml").unwrap();
    let geometries: Vec<Geometry> = d.points.iter().map(|p| p.row.geometry).collect();
    let predicted: Vec<f64> = model
        .estimate_many(&geometries)
        .iter()
        .map(|e| e.value[(1, 1)] / e.value[(0, 0)])
        .collect();
    let (data_mean, data_cos2, n) = normal_incidence_m11_moments(&d, &measured);
    let (model_mean, model_cos2, _) = normal_incidence_m11_moments(&d, &predicted);
    println!("normal incidence, {n} points: data <m11/m00> = {data_mean:.4}, cos 2φ coefficient {data_cos2:.4}; model {model_mean:.4}, {model_cos2:.4}");
    // Noise of a mean of n values of 1 %: 0.01/√n ≈ 0.0007 for n ≈ 200.
    let se = 0.01 / (n as f64).sqrt();
    assert!(n > 150);
    assert!(model_mean.abs() < 0.1 * model_cos2.abs(), "model");
    assert!(data_mean > 20.0 * se, "data mean {data_mean}");
    assert!(data_cos2.abs() < 0.5 * data_mean, "data cos 2φ {data_cos2}");
}

#[test]
fn quick_fit_of_facet_diffuse_to_ptfe_reproduces_the_committed_values() {
    let start = std::fs::read_to_string(example("facet-diffuse.toml")).unwrap();
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(example("facet-diffuse-report.json")).unwrap(),
    )
    .unwrap();
    let specs: Vec<FreeSpec> = ["n", "slopes.rms", "component[1].reflectance"]
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    let d = data();
    let problem = ScanFit::new(&start, "facet-diffuse.toml", &d, &specs).unwrap();
    let r = fit(&problem, &LevenbergMarquardt::new(), |_| {}).unwrap();
    let committed = report["parameters"].as_array().unwrap();
    assert_eq!(committed.len(), 3);
    for (p, c) in r.parameters.iter().zip(committed) {
        assert_eq!(p.path, c["path"].as_str().unwrap());
        let (value, stderr) = (c["value"].as_f64().unwrap(), c["stderr"].as_f64().unwrap());
        assert!(
            (p.value - value).abs() < 0.01 * stderr,
            "{}: {} vs committed {value} ± {stderr}",
            p.path,
            p.value
        );
        assert!(
            (p.stderr.unwrap() / stderr - 1.0).abs() < 1e-3,
            "{}",
            p.path
        );
    }
    let chi2 = report["chi2"].as_f64().unwrap();
    assert!((r.chi2 / chi2 - 1.0).abs() < 1e-6, "{} vs {chi2}", r.chi2);
    assert_eq!(r.dof, report["dof"].as_u64().unwrap() as usize);
    // The fitted model file is the one committed.
    let fitted = problem.fitted_text(&r.values()).unwrap();
    let committed_fitted = std::fs::read_to_string(example("facet-diffuse-fitted.toml")).unwrap();
    let model_a = parse_model(&fitted, "a").unwrap();
    let model_b = parse_model(&committed_fitted, "b").unwrap();
    let g = Geometry::from_degrees(60.0, 30.0, 40.0).unwrap();
    let (a, b) = (model_a.mueller(&g), model_b.mueller(&g));
    assert!((a - b).abs().max() < 1e-6 * a[(0, 0)]);
}

#[test]
fn monte_carlo_fit_is_smooth_enough_that_small_and_large_difference_steps_agree() {
    // With its seed held, a Monte Carlo model's χ² must be smooth in the parameters for
    // Levenberg–Marquardt to work. The rejection sampler used before made it ripple: a
    // Jacobian step of 1e-5 (relative) stopped in a ripple at χ² 160 938, the step `fit`
    // uses for Monte Carlo models (MONTE_CARLO_DIFFERENCE_STEP) reached 160 887. The
    // rejection-free quasi-random facet map moves smoothly with the slopes, so both steps
    // now reach the same, lower minimum (θi = 60° and 75°, 609 rows, 500 pairs: 159 782).
    use polscat::fit::MONTE_CARLO_DIFFERENCE_STEP;
    let mut d = data();
    d.points.retain(|p| p.row.theta_i >= 60.0);
    // The rows read in the s/p basis, for which the numbers above were found: this is a
    // test of the sampler's smoothness, not of the data.
    d.points.iter_mut().for_each(|p| p.basis = None);
    let start = std::fs::read_to_string(example("facet-rough-subsurface.toml"))
        .unwrap()
        .replace("n = 1.35", "n = 1.16");
    let specs: Vec<FreeSpec> = ["slopes.rms", "g", "reflectance"]
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    let problem = ScanFit::new(&start, "facet-rough-subsurface.toml", &d, &specs).unwrap();
    let (lower, upper) = ([0.05, -0.99, 0.0], [2.0, 0.99, 1.0]);
    let chi2 = |step: f64| {
        let m = LevenbergMarquardt::new()
            .with_difference_step(step)
            .minimize(&problem, &problem.start(), &lower, &upper, |_| {})
            .unwrap();
        println!(
            "step {step:e}: χ² = {:.3} at {:?} after {} iterations",
            m.chi2, m.x, m.iterations
        );
        m.chi2
    };
    let (tiny, used) = (chi2(1e-5), chi2(MONTE_CARLO_DIFFERENCE_STEP));
    assert!((used - tiny).abs() < 1.0, "{used} vs {tiny}");
    assert!(used < 160_887.0 - 100.0, "{used}");
}

#[test]
fn ptfe_file_says_its_rows_are_in_the_xyxy_basis() {
    let d = data();
    assert!(d.points.iter().all(|p| p.basis == Some(Basis::Xyxy)));
}

/// The PTFE data with each row's Mueller matrix rewritten by `convert(row)`, and the
/// file's basis column set aside (so that `ScanFit::with_basis` decides).
fn rewritten(convert: impl Fn(&MeasuredPoint) -> BasisChange) -> MeasuredData {
    let mut d = data();
    for p in &mut d.points {
        p.basis = None;
        let (m, _) = mueller(p);
        let converted = convert(p).mueller(&Mueller::from_row_slice(&m));
        for o in &mut p.observations {
            if let Quantity::Mueller(r, c) = o.quantity {
                o.value = converted[(r, c)];
            }
        }
    }
    d
}

/// χ² and χ² of `m12 + m21` of the example's closed-form fits (facet + diffuse,
/// Maxwell–Beard) of `d` read in `basis`.
fn closed_form_fits(d: &MeasuredData, basis: Basis) -> [(f64, f64); 2] {
    [
        (
            "facet-diffuse.toml",
            &["n", "slopes.rms", "component[1].reflectance"][..],
        ),
        (
            "maxwell-beard.toml",
            &["n", "slopes.rms", "rho_d", "rho_v"][..],
        ),
    ]
    .map(|(file, free)| {
        let start = std::fs::read_to_string(example(file)).unwrap();
        let specs: Vec<FreeSpec> = free.iter().map(|s| s.parse().unwrap()).collect();
        let problem = ScanFit::new(&start, file, d, &specs)
            .unwrap()
            .with_basis(basis)
            .unwrap();
        let r = fit(&problem, &LevenbergMarquardt::new(), |_| {}).unwrap();
        let off = r.chi2_by_quantity["m12"] + r.chi2_by_quantity["m21"];
        println!(
            "{file} read as {basis}: χ² = {:.1}, m12 + m21 {off:.1}",
            r.chi2
        );
        (r.chi2, off)
    })
}

#[test]
fn ptfe_data_fit_best_when_read_in_scatmechs_xyxy_basis() {
    // The README's table: every model fits best with the data read in xyxy, and mostly
    // through m12 and m21, which the plane basis leaves as bad as the s/p basis.
    let d = rewritten(|_| BasisChange::identity());
    let psps = closed_form_fits(&d, Basis::Psps);
    let xyxy = closed_form_fits(&d, Basis::Xyxy);
    let plane = closed_form_fits(&d, Basis::Plane);
    for k in 0..2 {
        assert!(
            xyxy[k].0 < 0.92 * plane[k].0 && plane[k].0 < psps[k].0,
            "model {k}"
        );
        assert!(xyxy[k].1 < 0.65 * psps[k].1, "model {k}: m12 + m21");
        assert!(
            plane[k].1 > 0.95 * psps[k].1,
            "model {k}: m12 + m21 in plane"
        );
    }
}

#[test]
fn ptfe_data_turned_the_other_way_fit_worse_than_in_the_sp_basis() {
    // The xyxy basis turns the scattered ray's s/p basis by +φs. Data turned by −φs
    // instead, written back into the s/p basis, fit worse than the data read as psps;
    // turned by +φs they fit exactly as the model converted into xyxy does (their 1 %
    // errors are the same for every element of a row, so χ² is the same either way).
    let turned = |sense: bool| {
        rewritten(move |p| {
            let c = Basis::Xyxy
                .change(&p.row.geometry, Mode::Reflection)
                .unwrap();
            let c = if sense {
                c
            } else {
                BasisChange::new(*c.c_incident(), c.c_scattered().transpose())
            };
            c.inverse()
        })
    };
    let as_read = closed_form_fits(&rewritten(|_| BasisChange::identity()), Basis::Psps);
    let forward = closed_form_fits(&turned(true), Basis::Psps);
    let backward = closed_form_fits(&turned(false), Basis::Psps);
    let in_xyxy = closed_form_fits(&rewritten(|_| BasisChange::identity()), Basis::Xyxy);
    for k in 0..2 {
        assert!(
            (forward[k].0 / in_xyxy[k].0 - 1.0).abs() < 1e-6,
            "model {k}"
        );
        assert!(backward[k].0 > as_read[k].0, "model {k}");
    }
}

#[test]
fn pigment_polarizance_and_retardance_fit_ptfe_better_and_give_its_circular_polarization() {
    // The README's models (d) and (e), evaluated with fewer paths (the relative facts
    // survive the Monte Carlo error): the pigment's own polarizance and
    // retardance lower χ² of the polarization elements several-fold, and give the data's
    // negative circular polarization for 45° incident light (Pc = m32/m00 in the plane,
    // −0.05 … −0.07 at θi = 60°, θs = 45…65°), which (d) has not (no total internal reflection at
    // n ≈ 1.06).
    let d = data();
    let evaluate = |file: &str| {
        let committed = std::fs::read_to_string(example(file)).unwrap();
        let text = committed.replace("samples = 2048", "samples = 512");
        let problem = ScanFit::new(&text, file, &d, &["n".parse().unwrap()]).unwrap();
        let rows = problem.compare(&problem.start()).unwrap();
        let chi2 = |names: &[&str]| -> f64 {
            rows.iter()
                .filter(|c| names.contains(&c.quantity.to_string().as_str()))
                .map(|c| c.residual * c.residual)
                .sum()
        };
        let pol = chi2(&["m01", "m10", "m02", "m20"]);
        let all = chi2(&[
            "m00", "m01", "m02", "m03", "m10", "m11", "m12", "m13", "m20", "m21", "m22", "m23",
            "m30", "m31", "m32", "m33",
        ]);
        // Pc of 45° light in the plane (s/p basis), on the specular side, θs = 55…75°.
        let g: Vec<Geometry> = [55.0, 65.0, 75.0]
            .iter()
            .map(|&t| Geometry::from_degrees(60.0, t, 0.0).unwrap())
            .collect();
        // (At the committed 2048 paths: Pc is a few hundredths, as large as the Monte Carlo
        // error of 512 paths.)
        let model = parse_model(&committed, file).unwrap();
        let pc: Vec<f64> = model
            .estimate_many(&g)
            .iter()
            .map(|e| {
                let m = e.value;
                (m[(3, 0)] + m[(3, 2)]) / (m[(0, 0)] + m[(0, 2)])
            })
            .collect();
        (all, pol, pc)
    };
    let (all_d, pol_d, pc_d) = evaluate("facet-radiative-transfer-fitted.toml");
    let (all_e, pol_e, pc_e) = evaluate("facet-radiative-transfer-retarding-fitted.toml");
    println!("(d) χ² {all_d:.0}, m01 m10 m02 m20 {pol_d:.0}, Pc {pc_d:?}");
    println!("(e) χ² {all_e:.0}, m01 m10 m02 m20 {pol_e:.0}, Pc {pc_e:?}");
    assert!(all_e < 0.9 * all_d);
    assert!(pol_e < 0.5 * pol_d);
    for (x, y) in pc_d.iter().zip(&pc_e) {
        assert!(x.abs() < 0.005, "(d) Pc {x}");
        assert!(*y < -0.02, "(e) Pc {y}");
    }
}

#[test]
fn the_deterministic_transfer_fits_ptfe_best_and_reproduces_its_report() {
    // Model (f): (e) solved by adding-doubling and fitted from (e)'s values. Deterministic,
    // so the committed fitted file gives exactly the χ² of its report, below (e)'s.
    let d = data();
    let file = "facet-radiative-transfer-adding-fitted.toml";
    let text = std::fs::read_to_string(example(file)).unwrap();
    let problem = ScanFit::new(&text, file, &d, &["n".parse().unwrap()]).unwrap();
    let chi2: f64 = problem
        .compare(&problem.start())
        .unwrap()
        .iter()
        .map(|c| c.residual * c.residual)
        .sum();
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(example("facet-radiative-transfer-adding-report.json")).unwrap(),
    )
    .unwrap();
    let reported = report["chi2"].as_f64().unwrap();
    // The file holds the fitted values to ten digits.
    assert!(
        (chi2 - reported).abs() < 1e-4 * reported,
        "{chi2} vs {reported}"
    );
    assert!(
        chi2 < 0.8 * 117_196.0,
        "(f) χ² {chi2} against (e)'s 117 196"
    );
}
