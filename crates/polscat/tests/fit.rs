//! Fitting models to synthetic scans of known parameters and known noise.

mod support;

use polscat::data::{parse_measured, MeasuredData};
use polscat::fit::{fit, FitError, FitReport, FreeSpec, LevenbergMarquardt, ScanFit};
use polscat::{parse_model, Polarization};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use support::synthetic::{scan, scan_data, NOISE};

/// The glossy red paint of the paper with a rougher surface: the truth of the fits.
const TRUTH: &str = r#"
# truth
[[component]]
type = "facet"
n = 1.5
slopes = { distribution = "gaussian", rms = 0.1 }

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

/// `TRUTH` with the four free parameters far from their true values.
const DISTANT_START: &str = r#"
# a distant start
[[component]]
type = "facet"
n = 1.5
slopes = { distribution = "gaussian", rms = 0.3 }   # true 0.1

[[component]]
type = "single-scatter"
n = 1.5
g = 0.0              # true 0.5
weight = 0.05        # true 0.2

[[component]]
type = "diffuse"
n = 1.5
reflectance = 0.2    # true 0.05
"#;

const FOUR: [&str; 4] = [
    "slopes.rms",
    "component[1].weight",
    "component[2].reflectance",
    "g",
];

fn specs(paths: &[&str]) -> Vec<FreeSpec> {
    paths.iter().map(|p| p.parse().unwrap()).collect()
}

fn synthetic(truth: &str, angles: &[f64], seed: u64) -> MeasuredData {
    let model = parse_model(truth, "truth.toml").unwrap();
    scan_data(&model, 60.0, angles, NOISE, &mut Pcg64::seed_from_u64(seed))
}

fn run(start: &str, data: &MeasuredData, free: &[&str]) -> Result<FitReport, FitError> {
    let problem = ScanFit::new(start, "start.toml", data, &specs(free))?;
    fit(&problem, &LevenbergMarquardt::new(), |_| {})
}

fn assert_within_sigmas(report: &FitReport, truth: &[f64], k: f64) {
    for (p, t) in report.parameters.iter().zip(truth) {
        let se = p.stderr.expect("interior parameter");
        assert!(
            (p.value - t).abs() < k * se,
            "{}: {} ± {se}, truth {t}",
            p.path,
            p.value
        );
    }
}

#[test]
fn red_paint_parameters_are_recovered_from_a_distant_start() {
    let data = synthetic(TRUTH, &scan(-85.0, 85.0, 1.0), 1);
    let report = run(DISTANT_START, &data, &FOUR).unwrap();
    assert_within_sigmas(&report, &[0.1, 0.2, 0.05, 0.5], 4.0);
    // χ²/dof of a correct model is 1 ± √(2/dof).
    let band = 4.0 * (2.0 / report.dof as f64).sqrt();
    assert!((report.reduced_chi2 - 1.0).abs() < band, "{report:?}");
    assert_eq!(report.residuals, 3 * 171);
    assert_eq!(report.dof, 3 * 171 - 4);
    assert!(!report.monte_carlo && report.notes.is_empty(), "{report:?}");
    for (i, row) in report.correlation.iter().enumerate() {
        assert!((row[i].unwrap() - 1.0).abs() < 1e-12);
        assert!(row.iter().all(|c| c.unwrap().abs() <= 1.0 + 1e-12));
    }
    let k = 4.0;
    let n = report.residuals as f64;
    assert!((report.aic - (report.chi2 + 2.0 * k)).abs() < 1e-9);
    assert!((report.bic - (report.chi2 + k * n.ln())).abs() < 1e-9);
}

#[test]
fn standard_errors_are_honest_over_many_noise_draws() {
    // 200 independent noise draws of a coarse scan; the truth should fall within one
    // standard error of the fitted value in ~68.3% of them (binomial σ ≈ 3.3%).
    let angles = scan(-80.0, 80.0, 4.0);
    let truth = [0.1, 0.2, 0.05];
    let draws = 200;
    let mut inside = [0usize; 3];
    for seed in 0..draws {
        let data = synthetic(TRUTH, &angles, 1000 + seed);
        let report = run(
            TRUTH,
            &data,
            &[
                "slopes.rms",
                "component[1].weight",
                "component[2].reflectance",
            ],
        )
        .unwrap();
        for (k, (p, t)) in report.parameters.iter().zip(truth).enumerate() {
            if (p.value - t).abs() < p.stderr.unwrap() {
                inside[k] += 1;
            }
        }
    }
    for (k, count) in inside.iter().enumerate() {
        let fraction = *count as f64 / draws as f64;
        assert!(
            (0.60..=0.76).contains(&fraction),
            "parameter {k}: truth within 1σ in {fraction} of the draws"
        );
    }
}

#[test]
fn a_tied_refractive_index_is_fitted_as_one_value_in_every_component() {
    let truth = TRUTH.replace("n = 1.5", "n = 1.6");
    let data = synthetic(&truth, &scan(-85.0, 85.0, 2.0), 7);
    let problem = ScanFit::new(TRUTH, "start.toml", &data, &specs(&["n", "g"])).unwrap();
    assert_eq!(problem.parameters()[0].targets.len(), 3);
    let report = fit(&problem, &LevenbergMarquardt::new(), |_| {}).unwrap();
    assert_within_sigmas(&report, &[1.6, 0.5], 4.0);
    let fitted = problem.fitted_text(&report.values()).unwrap();
    let model = parse_model(&fitted, "fitted.toml").unwrap();
    let again = ScanFit::new(&fitted, "fitted.toml", &data, &specs(&["n"])).unwrap();
    let n = again.start()[0];
    assert!((n - report.parameters[0].value).abs() < 1e-9 * n, "{n}");
    assert_eq!(model.components().len(), 3);
    assert_eq!(
        fitted.matches(&format!("n = {}", again.start()[0])).count(),
        3,
        "{fitted}"
    );
}

#[test]
fn a_parameter_whose_optimum_lies_beyond_its_bound_is_pinned_there_and_reported() {
    let data = synthetic(TRUTH, &scan(-85.0, 85.0, 2.0), 3);
    let report = run(TRUTH, &data, &["component[1].g=0:0.3", "slopes.rms"]).unwrap();
    let g = &report.parameters[0];
    assert!(g.at_bound && g.value == 0.3 && g.stderr.is_some(), "{g:?}");
    let rms = &report.parameters[1];
    assert!(!rms.at_bound && rms.stderr.is_some());
    assert!(report
        .notes
        .iter()
        .any(|n| n.contains("component[1].g stopped at its bound 0.3")));
    // The true g fits far better: the bound costs χ².
    let free = run(TRUTH, &data, &["component[1].g", "slopes.rms"]).unwrap();
    assert!(free.chi2 < report.chi2 - 100.0);
    assert!(!free.parameters[0].at_bound);
}

#[test]
fn a_fit_that_cannot_separate_weight_from_reflectance_names_both() {
    // The diffuse component is w·ρ/(π(1 − ρR))·(geometry): w and ρ act only together.
    let data = synthetic(TRUTH, &scan(-85.0, 85.0, 5.0), 4);
    let e = run(
        TRUTH,
        &data,
        &["component[2].weight", "component[2].reflectance", "g"],
    )
    .unwrap_err();
    let FitError::Singular { degenerate, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(
        degenerate,
        &["component[2].weight", "component[2].reflectance"]
    );
    assert!(e.to_string().contains("cannot tell"), "{e}");
}

#[test]
fn a_parameter_without_influence_is_reported_as_degenerate() {
    let model = TRUTH.replace("reflectance = 0.05", "reflectance = 0.05\nweight = 0");
    let data = synthetic(TRUTH, &scan(-85.0, 85.0, 5.0), 5);
    let e = run(&model, &data, &["component[2].reflectance=0.01:1", "g"]).unwrap_err();
    assert!(
        matches!(&e, FitError::Singular { degenerate, .. } if degenerate == &["component[2].reflectance"]),
        "{e}"
    );
}

#[test]
fn data_without_a_usable_value_are_refused() {
    let text = "theta_i,theta_s,phi_s,brdf,dop\n60,10,0,,\n60,20,0,-1,\n";
    let data = parse_measured(text, "empty.csv", Polarization::Plus45).unwrap();
    let e = run(TRUTH, &data, &["g"]).unwrap_err().to_string();
    assert!(e.starts_with("empty.csv: no usable measured value"), "{e}");
    let one = parse_measured(
        "theta_i,theta_s,phi_s,dop\n60,10,0,0.5\n",
        "one.csv",
        Polarization::Plus45,
    )
    .unwrap();
    let e = run(TRUTH, &one, &["g", "slopes.rms"])
        .unwrap_err()
        .to_string();
    assert!(e.contains("1 measured value(s) cannot determine 2"), "{e}");
    let e = run(TRUTH, &one, &[]).unwrap_err();
    assert_eq!(e, FitError::NothingFree);
}

#[test]
fn values_without_uncertainties_are_fitted_with_unit_weights_and_a_note() {
    let mut data = synthetic(TRUTH, &scan(-85.0, 85.0, 5.0), 6);
    for p in &mut data.points {
        for o in &mut p.observations {
            o.err = None;
        }
    }
    let start = TRUTH
        .replace("g = 0.5", "g = 0.0")
        .replace("weight = 0.2", "weight = 0.05");
    let report = run(&start, &data, &["g", "component[1].weight"]).unwrap();
    assert!(
        report.notes.iter().any(|n| n.contains("no brdf_err")),
        "{report:?}"
    );
    assert_within_sigmas(&report, &[0.5, 0.2], 4.0);
}

#[test]
fn mueller_elements_alone_determine_the_weights() {
    let model = parse_model(TRUTH, "truth.toml").unwrap();
    let mut text = String::from("theta_i,theta_s,phi_s");
    for k in 0..16 {
        text += &format!(",m{}{},m{}{}_err", k / 4, k % 4, k / 4, k % 4);
    }
    text += "\n";
    for t in scan(-80.0, 80.0, 10.0) {
        let g = polscat::Geometry::from_degrees(60.0, t, 0.0).unwrap();
        let m = model.mueller(&g);
        text += &format!("60,{t},0");
        for k in 0..16 {
            // Noiseless, with a nominal 1e-4 sr⁻¹ uncertainty.
            text += &format!(",{:e},1e-4", m[(k / 4, k % 4)]);
        }
        text += "\n";
    }
    let data = parse_measured(&text, "mueller.csv", Polarization::Plus45).unwrap();
    let report = run(
        &DISTANT_START.replace("rms = 0.3", "rms = 0.1"),
        &data,
        &["component[1].weight", "component[2].reflectance", "g"],
    )
    .unwrap();
    let v = report.values();
    assert!(
        (v[0] - 0.2).abs() < 1e-6 && (v[1] - 0.05).abs() < 1e-6 && (v[2] - 0.5).abs() < 1e-6,
        "{report:?}"
    );
    assert!(report.chi2 < 1e-6);
}

#[test]
fn a_rough_subsurface_component_is_fitted_with_common_random_numbers() {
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
samples = 2000
seed = 1
"#;
    let start = MC_TRUTH
        .replace("g = 0.3", "g = 0.0")
        .replace("reflectance = 0.3", "reflectance = 0.1");
    // The data come from another, ten times longer realization, so that the Monte Carlo
    // error of the fitted model does not cancel against that of the data.
    let reference = MC_TRUTH
        .replace("samples = 2000", "samples = 20000")
        .replace("seed = 1", "seed = 99");
    let data = synthetic(&reference, &scan(-80.0, 80.0, 5.0), 11);
    let report = run(
        &start,
        &data,
        &["component[1].g", "component[1].reflectance"],
    )
    .unwrap();
    assert!(report.monte_carlo);
    assert!(report
        .notes
        .iter()
        .any(|n| n.contains("common random numbers")));
    // Truth within 4σ, the Monte Carlo part of the error included.
    for (p, t) in report.parameters.iter().zip([0.3, 0.3]) {
        let se = p.stderr.unwrap().hypot(p.stderr_monte_carlo.unwrap());
        assert!(
            (p.value - t).abs() < 4.0 * se,
            "{}: {} ± {se}",
            p.path,
            p.value
        );
        assert!(p.stderr_monte_carlo.unwrap() > 0.0);
    }
}

#[test]
fn eta_is_compared_as_an_axis_so_a_half_turn_changes_nothing() {
    let data = synthetic(TRUTH, &scan(-85.0, 85.0, 5.0), 8);
    let mut turned = data.clone();
    for p in &mut turned.points {
        for o in &mut p.observations {
            if o.quantity == polscat::data::Quantity::Eta {
                o.value += if o.value < 0.0 { 180.0 } else { -180.0 };
            }
        }
    }
    let free = ["g", "component[1].weight"];
    let a = run(TRUTH, &data, &free).unwrap();
    let b = run(TRUTH, &turned, &free).unwrap();
    assert!(
        (a.chi2 - b.chi2).abs() < 1e-9 * a.chi2,
        "{} vs {}",
        a.chi2,
        b.chi2
    );
    // The same minimum, to far within the standard errors (the solver's tolerance).
    for (p, q) in a.parameters.iter().zip(&b.parameters) {
        assert!(
            (p.value - q.value).abs() < 1e-3 * p.stderr.unwrap(),
            "{p:?} {q:?}"
        );
    }
}

#[test]
fn each_row_is_compared_for_its_own_incident_polarization() {
    // Noiseless brdf and dop for s and p incident light, in one file: only with each row's
    // own polarization does the truth fit exactly.
    let model = parse_model(TRUTH, "truth.toml").unwrap();
    let mut text = String::from("theta_i,theta_s,phi_s,polarization,brdf,brdf_err,dop,dop_err\n");
    for pol in [Polarization::S, Polarization::P] {
        for t in scan(-80.0, 80.0, 10.0) {
            let g = polscat::Geometry::from_degrees(60.0, t, 0.0).unwrap();
            let p = polscat::PolarizationParameters::of(&(model.mueller(&g) * pol.stokes()));
            text += &format!(
                "60,{t},0,{pol},{:e},{:e},{:e},0.01\n",
                p.brdf,
                0.05 * p.brdf,
                p.dop
            );
        }
    }
    let data = parse_measured(&text, "sp.csv", Polarization::Plus45).unwrap();
    let start = TRUTH.replace("g = 0.5", "g = 0.1");
    let report = run(&start, &data, &["g", "component[1].weight"]).unwrap();
    assert!(report.chi2 < 1e-8, "{report:?}");
    assert!((report.parameters[0].value - 0.5).abs() < 1e-5);
}

/// Noiseless `m00`, `m11`, `m12` and `m21` of `TRUTH` out of the plane of incidence near
/// the normal, written in `basis` (a `basis` column when `column`).
fn mueller_data_in(basis: polscat::Basis, column: bool) -> MeasuredData {
    let model = parse_model(TRUTH, "truth.toml").unwrap();
    let mut text =
        String::from("theta_i,theta_s,phi_s,m00,m00_err,m11,m11_err,m12,m12_err,m21,m21_err");
    text += if column { ",basis\n" } else { "\n" };
    for ts in [5.0, 20.0, 40.0] {
        for ps in [30.0, 90.0, 150.0, 240.0] {
            let g = polscat::Geometry::from_degrees(10.0, ts, ps).unwrap();
            let change = basis.change(&g, model.mode()).unwrap();
            let m = change.mueller(&model.mueller(&g));
            text += &format!(
                "10,{ts},{ps},{:e},1e-4,{:e},1e-4,{:e},1e-4,{:e},1e-4",
                m[(0, 0)],
                m[(1, 1)],
                m[(1, 2)],
                m[(2, 1)]
            );
            if column {
                text += &format!(",{basis}");
            }
            text += "\n";
        }
    }
    parse_measured(&text, "bases.csv", Polarization::Plus45).unwrap()
}

fn fit_in(data: &MeasuredData, basis: polscat::Basis) -> FitReport {
    let problem = ScanFit::new(
        &DISTANT_START.replace("rms = 0.3", "rms = 0.1"),
        "start.toml",
        data,
        &specs(&["component[1].weight", "component[2].reflectance", "g"]),
    )
    .unwrap()
    .with_basis(basis)
    .unwrap();
    fit(&problem, &LevenbergMarquardt::new(), |_| {}).unwrap()
}

#[test]
fn data_in_another_basis_are_fitted_by_converting_the_model() {
    use polscat::Basis;
    for basis in [Basis::Xyxy, Basis::Plane] {
        let data = mueller_data_in(basis, false);
        let right = fit_in(&data, basis);
        let v = right.values();
        assert!(right.chi2 < 1e-6, "{basis}: {right:?}");
        assert!(
            (v[0] - 0.2).abs() < 1e-6 && (v[2] - 0.5).abs() < 1e-6,
            "{basis}: {v:?}"
        );
        // The same numbers read as s/p-basis data cannot be fitted.
        let wrong = fit_in(&data, Basis::Psps);
        assert!(
            wrong.chi2 > 1e3,
            "{basis} read as psps: χ² = {}",
            wrong.chi2
        );
    }
}

#[test]
fn a_basis_column_overrides_the_fits_default() {
    use polscat::Basis;
    let data = mueller_data_in(Basis::Xyxy, true);
    for default in Basis::ALL {
        assert!(fit_in(&data, default).chi2 < 1e-6, "default {default}");
    }
}

#[test]
fn plane_basis_data_at_back_scattering_are_refused_naming_the_line() {
    let text = "theta_i,theta_s,phi_s,m11,m11_err\n20,30,0,0.01,1e-4\n20,20,180,0.01,1e-4\n";
    let data = parse_measured(text, "retro.csv", Polarization::Plus45).unwrap();
    let problem = ScanFit::new(TRUTH, "truth.toml", &data, &specs(&["g"])).unwrap();
    let e = problem.with_basis(polscat::Basis::Plane).unwrap_err();
    assert!(matches!(e, FitError::Basis { line: 3, .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.starts_with("retro.csv: line 3: ") && msg.contains("back scattering"),
        "{msg}"
    );
}

#[test]
fn a_paint_solved_by_adding_doubling_is_fitted_back_to_its_parameters() {
    // Deterministic radiative transfer: a smooth χ², the difference step held above the
    // doubling's rounding noise, and the truth recovered within its standard errors.
    let paint = |g: f64, d: f64| {
        format!(
            "[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = {{ distribution = \"gaussian\", rms = 0.3 }}\n\n\
             [[component]]\ntype = \"radiative-transfer\"\nmethod = \"adding-doubling\"\nn = 1.5\n\
             slopes = {{ distribution = \"gaussian\", rms = 0.3 }}\ng = {g}\nalbedo = 0.999\ndepolarization = {d}\n"
        )
    };
    let data = synthetic(&paint(0.3, 0.2), &scan(-80.0, 80.0, 5.0), 3);
    let report = run(&paint(0.2, 0.05), &data, &["g", "depolarization"]).unwrap();
    assert_within_sigmas(&report, &[0.3, 0.2], 4.0);
    assert!(!report.monte_carlo, "{report:?}");
}
