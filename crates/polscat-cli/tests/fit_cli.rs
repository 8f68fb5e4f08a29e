//! `polscat fit` run as a program, on the synthetic demo scan in `examples/`.

mod common;

use common::{examples, polscat};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    common::scratch("fit-cli", name)
}

const FREE: [&str; 8] = [
    "--free",
    "slopes.rms",
    "--free",
    "component[1].weight",
    "--free",
    "component[2].reflectance",
    "--free",
    "g",
];

#[test]
fn fitting_the_demo_scan_writes_the_fitted_model_the_report_and_the_figure() {
    let dir = scratch("demo");
    let (fitted, report, figure) = (
        dir.join("fitted.toml"),
        dir.join("report.json"),
        dir.join("fit.svg"),
    );
    let start = examples().join("red-paint-start.toml");
    let data = examples().join("fit-demo-synthetic.csv");
    let mut args = vec!["fit", start.to_str().unwrap(), data.to_str().unwrap()];
    args.extend(FREE);
    args.extend([
        "-o",
        fitted.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--plot",
        figure.to_str().unwrap(),
    ]);
    let out = polscat(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(out.stdout.is_empty());
    assert!(
        stderr.contains("χ²/dof") && stderr.contains("component[2].reflectance"),
        "{stderr}"
    );

    // The demo scan was made from examples/red-paint.toml: the fit lands near it.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let truth = [0.05, 0.2, 0.05, 0.5];
    for (p, t) in json["parameters"].as_array().unwrap().iter().zip(truth) {
        let (v, se) = (p["value"].as_f64().unwrap(), p["stderr"].as_f64().unwrap());
        assert!((v - t).abs() < 4.0 * se, "{p}");
        assert_eq!(p["at_bound"], false);
    }
    for key in ["chi2", "dof", "iterations", "aic", "bic", "correlation"] {
        assert!(!json[key].is_null(), "{key} missing from {json}");
    }
    assert_eq!(json["dof"], 3 * 171 - 4);

    // The fitted file is the start file with new values: same comments, same lines.
    let start_text = std::fs::read_to_string(&start).unwrap();
    let fitted_text = std::fs::read_to_string(&fitted).unwrap();
    assert_eq!(start_text.lines().count(), fitted_text.lines().count());
    let changed: Vec<_> = start_text
        .lines()
        .zip(fitted_text.lines())
        .filter(|(a, b)| a != b)
        .collect();
    assert_eq!(changed.len(), 4, "{changed:?}");
    assert!(polscat::parse_model(&fitted_text, "fitted.toml").is_ok());

    let svg = std::fs::read_to_string(&figure).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("residual"));
    // Drawn by `polscat plot`'s renderer: its panel labels, the bundled font's family,
    // a legend with the data, the fit and each quantity's residuals.
    for text in [
        "BRDF (sr⁻¹)",
        "P (DOP)",
        "η (deg)",
        "residual (σ)",
        "scattering angle θs (deg)",
        "brdf residual",
        "dop residual",
        "eta residual",
        "χ²/dof = ",
        "font-family=\"sans-serif\"",
    ] {
        assert!(svg.contains(text), "{text} missing from the fit figure");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_fit_that_fails_writes_nothing_and_says_why() {
    let dir = scratch("fail");
    let fitted = dir.join("fitted.toml");
    let report = dir.join("report.json");
    let start = examples().join("red-paint-start.toml");
    let data = examples().join("fit-demo-synthetic.csv");
    let png = dir.join("fit.png");
    let cases: [(&[&str], &str); 6] = [
        (
            &["--free", "g", "--plot", png.to_str().unwrap()],
            "written as SVG",
        ),
        (&["--free", "component[3].g"], "3 component(s)"),
        (&["--free", "component[1].g=-3:1"], "-1 < g < 1"),
        (
            &[
                "--free",
                "component[2].weight",
                "--free",
                "component[2].reflectance",
            ],
            "cannot tell component[2].weight, component[2].reflectance apart",
        ),
        (
            &["--free", "g", "--max-iterations", "1"],
            "did not converge",
        ),
        (
            &["--free", "g", "--difference-step", "0"],
            "difference step 0 is out of range",
        ),
    ];
    for (free, needle) in cases {
        let mut args = vec!["fit", start.to_str().unwrap(), data.to_str().unwrap()];
        args.extend(free);
        args.extend([
            "-o",
            fitted.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ]);
        let out = polscat(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains(needle),
            "{free:?}: {stderr}"
        );
        assert!(!fitted.exists() && !report.exists(), "{free:?}");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "no partial files"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
