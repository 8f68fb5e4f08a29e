//! `--wavelength` on `eval`, `integrate`, `plot`, `fit` and `synth`, and a `wavelength` column in a
//! geometry or data file: the row's wavelength overrides the option, which overrides the
//! model file's.

mod common;

use common::polscat;
use std::path::{Path, PathBuf};

/// A dispersive, coated binder: its reflectance changes with wavelength.
const PAINT: &str = "wavelength = 0.55
[[component]]
type = \"facet\"
n = { cauchy = [1.5, 0.004] }
slopes = { distribution = \"gaussian\", rms = 0.2 }
films = [{ n = 1.38, thickness = 0.1 }]
[[component]]
type = \"lambertian\"
reflectance = 0.2
";

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn scratch(test: &str) -> PathBuf {
    common::scratch("wavelength-cli", test)
}

fn stdout(args: &[&str]) -> String {
    let out = polscat(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The numbers after the header of a CSV output, row by row.
fn rows(csv: &str) -> Vec<Vec<String>> {
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn the_wavelength_option_overrides_the_model_file_and_a_row_overrides_both() {
    let dir = scratch("override");
    let paint = write(&dir, "paint.toml", PAINT);
    let at_045 = write(
        &dir,
        "paint-045.toml",
        &PAINT.replace("wavelength = 0.55", "wavelength = 0.45"),
    );
    let scan = ["--incidence", "30", "--scan", "0:60:20"];
    let eval = |model: &str, extra: &[&str]| {
        let mut args = vec!["eval", model];
        args.extend(scan);
        args.extend(extra);
        stdout(&args)
    };
    assert_eq!(eval(&paint, &["--wavelength", "0.45"]), eval(&at_045, &[]));
    assert_ne!(eval(&paint, &[]), eval(&at_045, &[]));
    let integrate = |model: &str, extra: &[&str]| {
        let mut args = vec!["integrate", model, "--incidence", "30"];
        args.extend(extra);
        stdout(&args)
    };
    assert_eq!(
        integrate(&paint, &["--wavelength", "0.45"]),
        integrate(&at_045, &[])
    );

    // Rows at 0.45 µm and without a wavelength, evaluated with --wavelength 0.7.
    let geometry = write(
        &dir,
        "geometry.csv",
        "theta_i,theta_s,phi_s,wavelength\n30,20,0,0.45\n30,20,0,\n",
    );
    let plain = write(&dir, "plain.csv", "theta_i,theta_s,phi_s\n30,20,0\n");
    let got = rows(&stdout(&[
        "eval",
        &paint,
        "--geometry",
        &geometry,
        "--wavelength",
        "0.7",
    ]));
    let at = |w: &str| {
        rows(&stdout(&[
            "eval",
            &paint,
            "--geometry",
            &plain,
            "--wavelength",
            w,
        ]))
    };
    assert_eq!(got[0], at("0.45")[0]);
    assert_eq!(got[1], at("0.7")[0]);
    assert_ne!(got[0], got[1]);
}

#[test]
fn a_wavelength_outside_a_table_fails_naming_the_file_and_writes_nothing() {
    let dir = scratch("table");
    write(&dir, "binder.csv", "wavelength,n\n0.4,1.52\n0.7,1.50\n");
    let paint = write(
        &dir,
        "paint.toml",
        "[[component]]\ntype = \"facet\"\nn = { table = \"binder.csv\" }\n\
         slopes = { distribution = \"gaussian\", rms = 0.2 }\n",
    );
    let data = write(
        &dir,
        "data.csv",
        "theta_i,theta_s,phi_s,brdf\n30,20,0,0.5\n30,40,0,0.2\n30,60,0,0.1\n",
    );
    let fitted = dir.join("fitted.toml");
    let figure = dir.join("figure.svg");
    let cases: Vec<Vec<&str>> = vec![
        vec![
            "eval",
            &paint,
            "--incidence",
            "30",
            "--scan",
            "0:60:20",
            "--wavelength",
            "0.9",
        ],
        vec![
            "integrate",
            &paint,
            "--incidence",
            "30",
            "--wavelength",
            "0.9",
        ],
        vec![
            "plot",
            &paint,
            "--incidence",
            "30",
            "--scan",
            "0:60:20",
            "--wavelength",
            "0.9",
            "-o",
            figure.to_str().unwrap(),
        ],
        vec![
            "fit",
            &paint,
            &data,
            "--free",
            "slopes.rms",
            "-o",
            fitted.to_str().unwrap(),
            "--wavelength",
            "0.9",
        ],
    ];
    for args in cases {
        let out = polscat(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}");
        assert!(
            stderr.contains("binder.csv") && stderr.contains("key 'n'") && stderr.contains("0.9"),
            "{args:?}: {stderr}"
        );
    }
    assert!(!fitted.exists() && !figure.exists());
    let out = polscat(&[
        "eval",
        &paint,
        "--incidence",
        "30",
        "--scan",
        "0:60:20",
        "--wavelength",
        "0",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--wavelength"));
}

#[test]
fn fit_reads_the_wavelength_of_each_data_row() {
    let dir = scratch("fit");
    let paint = write(&dir, "paint.toml", PAINT);
    // The same geometry measured at two wavelengths differs only by the binder's index.
    let data = write(
        &dir,
        "data.csv",
        "wavelength,theta_i,theta_s,phi_s,brdf\n0.45,30,30,0,0.9\n0.7,30,30,0,0.85\n\
         0.45,30,50,0,0.08\n0.7,30,50,0,0.075\n",
    );
    let fitted = dir.join("fitted.toml");
    let report = dir.join("report.json");
    stdout(&[
        "fit",
        &paint,
        &data,
        "--free",
        "slopes.rms",
        "--polarization",
        "s",
        "-o",
        fitted.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(std::fs::read_to_string(&fitted).unwrap().contains("cauchy"));
}

#[test]
fn synthetic_data_at_a_wavelength_are_the_model_there_and_say_so() {
    let dir = scratch("synth");
    let paint = write(&dir, "paint.toml", PAINT);
    let at_045 = write(
        &dir,
        "paint-045.toml",
        &PAINT.replace("wavelength = 0.55", "wavelength = 0.45"),
    );
    let synth = |model: &str, extra: &[&str]| {
        let mut args = vec!["synth", model, "--incidence", "30", "--scan=-60:60:20"];
        args.extend(extra);
        stdout(&args)
    };
    let data = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .map(str::to_string)
            .collect()
    };
    let option = synth(&paint, &["--wavelength", "0.45"]);
    let file = synth(&at_045, &[]);
    let (option, file) = (data(&option), data(&file));
    assert!(
        option[0].starts_with("wavelength,theta_i,"),
        "{}",
        option[0]
    );
    assert_eq!(option.len(), file.len());
    // The same noisy values as the model file at 0.45 µm, behind a wavelength column.
    for (a, b) in option.iter().zip(&file).skip(1) {
        assert_eq!(a, &format!("0.45,{b}"));
    }
    // And not the model at its own wavelength.
    assert_ne!(data(&synth(&paint, &[]))[1..], file[1..]);
}
