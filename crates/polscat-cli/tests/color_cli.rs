//! `polscat color`: the colour of a model's scattered light under D65, per geometry.

mod common;

use common::{examples, polscat};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    common::scratch("color", name)
}

/// The CSV's header and rows of numbers.
fn table(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

#[test]
fn the_red_paint_is_red_off_the_highlight_and_whitens_in_it() {
    let dir = scratch("red");
    let (csv, png) = (dir.join("red.csv"), dir.join("red.png"));
    let model = examples().join("red-paint-spectral.toml");
    let out = polscat(&[
        "color",
        model.to_str().unwrap(),
        "--incidence",
        "45",
        "--scan",
        "-80:80:5",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.is_empty());
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let (header, rows) = table(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(
        header.join(","),
        "theta_i,theta_s,phi_s,X,Y,Z,x,y,L,a,b,R_linear,G_linear,B_linear,R,G,B"
    );
    assert_eq!(rows.len(), 33);
    let (ts, ps, a, b, red, green) = (
        column(&header, "theta_s"),
        column(&header, "phi_s"),
        column(&header, "a"),
        column(&header, "b"),
        column(&header, "R"),
        column(&header, "G"),
    );
    for r in &rows {
        let specular = r[ps] == 0.0 && (r[ts] - 45.0).abs() < 1e-9;
        let far = r[ps] == 180.0 || (r[ts] - 45.0).abs() >= 20.0;
        if specular {
            // The binder's white reflection dominates: almost no chroma.
            assert!(r[a] < 5.0 && r[b] < 2.0, "{r:?}");
        } else if far {
            assert!(
                r[a] > 30.0 && r[b] > 15.0 && r[red] > 2.0 * r[green],
                "{r:?}"
            );
        }
    }
}

#[test]
fn a_wavelength_of_the_colour_grid_outside_a_table_is_an_error_and_nothing_is_written() {
    let dir = scratch("range");
    std::fs::write(dir.join("rho.csv"), "wavelength,value\n0.4,0.1\n0.7,0.6\n").unwrap();
    let model = dir.join("short.toml");
    std::fs::write(
        &model,
        "[[component]]\ntype = \"lambertian\"\nreflectance = { table = \"rho.csv\" }\n",
    )
    .unwrap();
    let csv = dir.join("out.csv");
    let out = polscat(&[
        "color",
        model.to_str().unwrap(),
        "--incidence",
        "0",
        "--scan",
        "0:10:5",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("short.toml") && err.contains("rho.csv") && err.contains("reflectance"),
        "{err}"
    );
    assert!(!csv.exists());
    assert!(out.stdout.is_empty());
}

#[test]
fn a_lambertian_white_has_luminance_100_and_the_white_point_of_d65() {
    let dir = scratch("white");
    let model = dir.join("white.toml");
    std::fs::write(
        &model,
        "[[component]]\ntype = \"lambertian\"\nreflectance = 1\n",
    )
    .unwrap();
    let out = polscat(&[
        "color",
        model.to_str().unwrap(),
        "--incidence",
        "30",
        "--scan",
        "-60:60:30",
        "--phi",
        "90",
        "--step",
        "10",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = table(&String::from_utf8(out.stdout).unwrap());
    assert_eq!(rows.len(), 5);
    for r in &rows {
        assert!((r[column(&header, "Y")] - 100.0).abs() < 1e-9);
        assert!((r[column(&header, "x")] - 0.3127).abs() < 2e-4);
        assert!((r[column(&header, "y")] - 0.3290).abs() < 2e-4);
        assert_eq!(r[column(&header, "R")], 255.0);
    }
    assert_eq!(rows[0][column(&header, "phi_s")], 270.0);
}

#[test]
fn a_geometry_file_gives_the_colours_of_its_rows_whatever_its_wavelength_column() {
    let dir = scratch("geometry");
    let with = dir.join("with.csv");
    std::fs::write(
        &with,
        "wavelength,theta_i,theta_s,phi_s\n0.5,45,-30,0\n0.7,45,45,0\n",
    )
    .unwrap();
    let model = examples().join("red-paint-spectral.toml");
    let run = |args: &[&str]| {
        let mut all = vec!["color", model.to_str().unwrap()];
        all.extend_from_slice(args);
        let out = polscat(&all);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let from_file = run(&["--geometry", with.to_str().unwrap()]);
    let (_, rows) = table(&from_file);
    assert_eq!(rows.len(), 2);
    let scan = run(&["--incidence", "45", "--scan", "-30:45:75"]);
    assert_eq!(from_file, scan);
}
