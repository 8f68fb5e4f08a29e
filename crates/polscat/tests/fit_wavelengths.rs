//! Fits across wavelengths: data rows at several wavelengths, parameters shared, per
//! wavelength (`@each`) and dispersion coefficients (`n.cauchy[J]`).

use polscat::config::parse_model_at;
use polscat::data::{parse_measured, GeometryRow};
use polscat::fit::{fit, LevenbergMarquardt, ScanFit};
use polscat::Polarization;

/// The truth: a binder of Cauchy index 1.48 + 0.006/λ², a surface of rms slope 0.15 and a
/// bulk whose reflectance differs at each wavelength.
const TRUTH: &str = r#"
[[component]]
type = "facet"
n = { cauchy = [1.48, 0.006] }
slopes = { distribution = "gaussian", rms = 0.15 }

[[component]]
type = "diffuse"
n = { cauchy = [1.48, 0.006] }
reflectance = { table = [[0.45, 0.08], [0.55, 0.3], [0.65, 0.6]] }
"#;

/// The start: far from the truth, one reflectance for every wavelength.
const START: &str = r#"
# a distant start
[[component]]
type = "facet"
n = { cauchy = [1.4, 0.0] }   # binder
slopes = { distribution = "gaussian", rms = 0.3 }

[[component]]
type = "diffuse"
n = { cauchy = [1.4, 0.0] }
reflectance = 0.2
"#;

const WAVELENGTHS: [f64; 3] = [0.45, 0.55, 0.65];

/// Noise-free in-plane brdf and dop at θi = 40°, for 45° incident light, at each of the
/// three wavelengths, with a `wavelength` column.
fn data_text() -> String {
    let mut text = String::from("wavelength,theta_i,theta_s,phi_s,brdf,brdf_err,dop,dop_err\n");
    for &w in &WAVELENGTHS {
        let model = parse_model_at(TRUTH, "truth.toml", Some(w)).unwrap();
        for k in 0..=32 {
            let ts = -80.0 + 5.0 * k as f64;
            let row = GeometryRow::from_degrees(40.0, ts, 0.0).unwrap();
            let s = model.mueller(&row.geometry) * Polarization::Plus45.stokes();
            let p = polscat::PolarizationParameters::of(&s);
            text += &format!(
                "{w},40,{ts},0,{},{},{},0.01\n",
                p.brdf,
                0.02 * p.brdf,
                p.dop
            );
        }
    }
    text
}

#[test]
fn a_fit_across_wavelengths_recovers_shared_dispersive_and_per_wavelength_parameters() {
    let data = parse_measured(&data_text(), "three.csv", Polarization::Plus45).unwrap();
    let free: Vec<_> = [
        "n.cauchy[0]",
        "n.cauchy[1]",
        "slopes.rms",
        "reflectance@each",
    ]
    .iter()
    .map(|p| p.parse().unwrap())
    .collect();
    let problem = ScanFit::new(START, "start.toml", &data, &free).unwrap();
    assert_eq!(problem.data_wavelengths(), WAVELENGTHS);
    let report = fit(&problem, &LevenbergMarquardt::new(), |_| {}).unwrap();
    let paths: Vec<&str> = report.parameters.iter().map(|p| p.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "n.cauchy[0]",
            "n.cauchy[1]",
            "slopes.rms",
            "reflectance@0.45",
            "reflectance@0.55",
            "reflectance@0.65"
        ]
    );
    let truth = [1.48, 0.006, 0.15, 0.08, 0.3, 0.6];
    for (p, t) in report.parameters.iter().zip(truth) {
        assert!(
            (p.value - t).abs() < 1e-6 * t.abs().max(1e-3),
            "{p:?} against {t}"
        );
    }
    assert!(report.chi2 < 1e-8, "{}", report.chi2);
    // χ² per wavelength: every wavelength's values, and shares of the dof that add up.
    let by = &report.chi2_by_wavelength;
    assert_eq!(
        by.iter().map(|w| w.wavelength).collect::<Vec<_>>(),
        WAVELENGTHS
    );
    assert!(by.iter().all(|w| w.residuals == 66));
    let dof: f64 = by.iter().map(|w| w.dof).sum();
    assert!(
        (dof - report.dof as f64).abs() < 1e-9,
        "{dof} {}",
        report.dof
    );
    assert!((by[0].dof - (66.0 - 1.0 - 3.0 / 3.0)).abs() < 1e-12);
    let chi2: f64 = by.iter().map(|w| w.chi2).sum();
    assert!((chi2 - report.chi2).abs() <= 1e-12 * report.chi2.max(1e-300));

    // The fitted file evaluates, at each wavelength, to the truth's model there.
    let fitted = problem.fitted_text(&report.values()).unwrap();
    assert!(fitted.contains("# binder"), "{fitted}");
    for &w in &WAVELENGTHS {
        let a = parse_model_at(&fitted, "fitted.toml", Some(w)).unwrap();
        let b = parse_model_at(TRUTH, "truth.toml", Some(w)).unwrap();
        let g = GeometryRow::from_degrees(40.0, 25.0, 30.0)
            .unwrap()
            .geometry;
        let (ma, mb) = (a.mueller(&g), b.mueller(&g));
        assert!((ma - mb).abs().max() < 1e-6 * mb[(0, 0)], "{w}: {ma} {mb}");
    }
}

#[test]
fn one_shared_value_cannot_stand_for_a_dispersion() {
    let data = parse_measured(&data_text(), "three.csv", Polarization::Plus45).unwrap();
    let e = ScanFit::new(
        TRUTH,
        "truth.toml",
        &data,
        &["reflectance".parse().unwrap()],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("component[1].reflectance is a dispersion") && e.contains("reflectance@each"),
        "{e}"
    );
}
