//! `polscat fit` across wavelengths: `@each`, `KEY.cauchy[J]` and `--plot-wavelengths`.

mod common;

use common::{examples, polscat};
use std::path::{Path, PathBuf};

/// Every eighth row of the four-wavelength PTFE subset (57 rows at each wavelength).
fn thinned(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(examples().join("ptfe/ptfe-4wavelengths.csv")).unwrap();
    let mut out = String::new();
    let mut k = 0;
    for line in text.lines() {
        if line.starts_with('#') || line.starts_with("wavelength,") {
            out += line;
            out.push('\n');
        } else {
            if k % 8 == 0 {
                out += line;
                out.push('\n');
            }
            k += 1;
        }
    }
    let path = dir.join("thin.csv");
    std::fs::write(&path, out).unwrap();
    path
}

const MODEL: &str = r#"# facet + diffuse with a dispersive binder
[[component]]
type = "facet"
n = { cauchy = [1.16, 0.0] }
slopes = { distribution = "gaussian", rms = 0.6 }

[[component]]
type = "diffuse"
n = { cauchy = [1.16, 0.0] }
reflectance = 0.99   # bulk
"#;

#[test]
fn a_fit_across_the_ptfe_wavelengths_writes_a_table_of_reflectances_and_the_figure() {
    let dir = common::scratch("fit-wavelengths", "ptfe");
    let data = thinned(&dir);
    let model = dir.join("fd.toml");
    std::fs::write(&model, MODEL).unwrap();
    let (fitted, report, png) = (
        dir.join("fitted.toml"),
        dir.join("report.json"),
        dir.join("wavelengths.png"),
    );
    let out = polscat(&[
        "fit",
        model.to_str().unwrap(),
        data.to_str().unwrap(),
        "--free",
        "n.cauchy[0]",
        "--free",
        "n.cauchy[1]",
        "--free",
        "slopes.rms",
        "--free",
        "reflectance@each",
        "-o",
        fitted.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--plot-wavelengths",
        png.to_str().unwrap(),
    ]);
    let summary = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{summary}");
    for w in ["0.351", "0.532", "0.633", "1.064"] {
        assert!(summary.contains(&format!("reflectance@{w}")), "{summary}");
    }
    assert!(summary.contains("χ² by wavelength: 0.351 µm"), "{summary}");
    let text = std::fs::read_to_string(&fitted).unwrap();
    assert!(text.contains("reflectance = { table = [[0.351, "), "{text}");
    assert!(
        text.contains("# bulk") && text.contains("n = { cauchy = ["),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let by = json["chi2_by_wavelength"].as_array().unwrap();
    assert_eq!(by.len(), 4);
    let sum: f64 = by.iter().map(|w| w["chi2"].as_f64().unwrap()).sum();
    assert!((sum - json["chi2"].as_f64().unwrap()).abs() < 1e-6 * sum);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    // The fitted file is a model file of the program, at each of the data's wavelengths.
    for w in ["0.351", "1.064"] {
        let e = polscat(&[
            "eval",
            fitted.to_str().unwrap(),
            "--incidence",
            "30",
            "--scan",
            "0:10:10",
            "--wavelength",
            w,
        ]);
        assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    }
}

#[test]
fn the_wavelength_figure_needs_a_parameter_of_each_wavelength_and_nothing_is_written_without() {
    let dir = common::scratch("fit-wavelengths", "none");
    let data = thinned(&dir);
    let model = dir.join("fd.toml");
    std::fs::write(&model, MODEL).unwrap();
    let (fitted, png) = (dir.join("fitted.toml"), dir.join("w.png"));
    let out = polscat(&[
        "fit",
        model.to_str().unwrap(),
        data.to_str().unwrap(),
        "--free",
        "slopes.rms",
        "-o",
        fitted.to_str().unwrap(),
        "--plot-wavelengths",
        png.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--plot-wavelengths") && err.contains("@each"),
        "{err}"
    );
    assert!(!fitted.exists() && !png.exists());
    // One shared value for a dispersion is refused, naming the key and the remedies.
    let out = polscat(&[
        "fit",
        model.to_str().unwrap(),
        data.to_str().unwrap(),
        "--free",
        "n",
        "-o",
        fitted.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("component[0].n is a dispersion") && err.contains("n.cauchy[J]"),
        "{err}"
    );
    assert!(!fitted.exists());
}
