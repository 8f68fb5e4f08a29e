//! Runs the built `polscat` binary: `plot`, `integrate`, `paper` and `synth` on the
//! example files, checking the images it writes and the errors it gives.

mod common;

use common::{examples, polscat as run};
use std::path::{Path, PathBuf};
use std::process::Output;

fn example(name: &str) -> String {
    examples().join(name).display().to_string()
}

/// A fresh, empty scratch directory for one test.
fn scratch(test: &str) -> PathBuf {
    common::scratch("figures", test)
}

fn ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "polscat {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs a command that must fail; returns its error message.
fn fails(args: &[&str]) -> String {
    let out = run(args);
    assert!(!out.status.success(), "polscat {args:?} should fail");
    assert!(out.stdout.is_empty(), "nothing on stdout on error");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Parses an SVG file and returns (width, height, number of elements named `tag`, all text).
fn check_svg(path: &Path, tag: &str) -> (f64, f64, usize, String) {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed SVG");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    let dim = |a: &str| root.attribute(a).unwrap().parse::<f64>().unwrap();
    let count = doc
        .descendants()
        .filter(|n| n.tag_name().name() == tag)
        .count();
    let texts: String = doc
        .descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .flat_map(str::split_whitespace)
        .collect::<Vec<_>>()
        .join(" ");
    (dim("width"), dim("height"), count, texts)
}

/// Checks the PNG signature, decodes the image and returns its size; the image must not be
/// blank.
fn check_png(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG image data");
    let pixels = &buf[..info.buffer_size()];
    let dark = pixels.iter().filter(|&&b| b < 128).count();
    assert!(
        dark > 1000,
        "the image has drawing on it ({dark} dark bytes)"
    );
    (info.width, info.height)
}

fn data_rows(path: &str) -> usize {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("theta_i"))
        .count()
}

#[test]
fn plot_of_the_example_paints_with_data_is_a_valid_svg_with_every_curve_and_point() {
    let dir = scratch("svg");
    let out = dir.join("red.svg");
    let data = example("red-paint-synthetic.csv");
    ok(&[
        "plot",
        &example("red-paint.toml"),
        &example("maxwell-beard.toml"),
        "--incidence",
        "60",
        "--scan=-89:89:1",
        "--data",
        &data,
        "-o",
        out.to_str().unwrap(),
    ]);
    let (w, h, circles, text) = check_svg(&out, "circle");
    assert!(w > 500.0 && h > w, "portrait figure {w}×{h}");
    for label in [
        "red-paint.toml",
        "maxwell-beard.toml",
        "red-paint-synthetic.csv",
        "BRDF (sr⁻¹)",
        "η (deg)",
        "scattering angle θs (deg)",
    ] {
        assert!(text.contains(label), "{label} in the figure");
    }
    // Every measured point in each of the four panels, plus the legend's marker.
    assert!(circles > 4 * data_rows(&data), "{circles} circles");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn plot_of_every_example_model_makes_an_svg_and_a_png() {
    let dir = scratch("every");
    let mut models: Vec<PathBuf> = std::fs::read_dir(examples())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    models.sort();
    assert!(models.len() >= 3, "{models:?}");
    for m in &models {
        let stem = m.file_stem().unwrap().to_string_lossy().into_owned();
        for ext in ["svg", "png"] {
            let out = dir.join(format!("{stem}.{ext}"));
            ok(&[
                "plot",
                m.to_str().unwrap(),
                "--incidence",
                "60",
                "--scan=-88:88:2",
                "-o",
                out.to_str().unwrap(),
            ]);
            if ext == "svg" {
                let (_, _, paths, text) = check_svg(&out, "polyline");
                assert!(paths >= 4, "{stem}: a curve in each panel ({paths})");
                assert!(text.contains(&format!("{stem}.toml")));
            } else {
                let (w, h) = check_png(&out);
                assert_eq!(w, 950, "{stem}: PNG width");
                assert!(h > w, "{stem}: PNG height {h}");
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn plot_refuses_an_unknown_output_extension_and_writes_nothing() {
    let dir = scratch("ext");
    let out = dir.join("figure.pdf");
    let e = fails(&[
        "plot",
        &example("white-paint.toml"),
        "--incidence",
        "60",
        "--scan=-80:80:10",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains(".svg or .png"), "{e}");
    assert!(!out.exists());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn plot_into_an_unwritable_place_fails_and_leaves_no_file() {
    let dir = scratch("unwritable");
    // A path under a regular file cannot be created, whoever runs the test.
    let blocker = dir.join("not-a-directory");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("figure.svg");
    let e = fails(&[
        "plot",
        &example("white-paint.toml"),
        "--incidence",
        "60",
        "--scan=-80:80:10",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("cannot write"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(left.len(), 1, "only the blocker is there: {left:?}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn plot_rejects_bad_data_files_naming_the_problem() {
    let dir = scratch("baddata");
    let cases = [
        ("missing.csv", "theta_i,theta_s,brdf\n60,10,0.1\n", "phi_s"),
        (
            "text.csv",
            "theta_i,theta_s,phi_s,brdf\n60,10,0,0.1\n60,20,0,lots\n",
            "line 3, column 'brdf'",
        ),
        (
            "negative.csv",
            "theta_i,theta_s,phi_s,brdf,brdf_err\n60,10,0,0.1,-0.01\n",
            "brdf_err",
        ),
        (
            "angle.csv",
            "theta_i,theta_s,phi_s,eta\n60,95,0,10\n",
            "theta_s",
        ),
        (
            "elsewhere.csv",
            "theta_i,theta_s,phi_s,brdf\n30,10,0,0.1\n",
            "no point at theta_i = 60",
        ),
    ];
    for (name, text, needle) in cases {
        let data = dir.join(name);
        std::fs::write(&data, text).unwrap();
        let out = dir.join(format!("{name}.svg"));
        let e = fails(&[
            "plot",
            &example("white-paint.toml"),
            "--incidence",
            "60",
            "--scan=-80:80:10",
            "--data",
            data.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(e.contains(needle) && e.contains(name), "{name}: {e}");
        assert!(!out.exists(), "{name}: no figure on error");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn plot_projects_measured_mueller_matrices_onto_the_plotted_polarization() {
    let dir = scratch("mueller");
    // `polscat eval` writes theta_i,theta_s,phi_s,m00…m33: a measured-data file as it is.
    let eval = ok(&[
        "eval",
        &example("red-paint.toml"),
        "--incidence",
        "60",
        "--scan=-80:80:10",
    ]);
    let data = dir.join("mueller.csv");
    std::fs::write(&data, &eval.stdout).unwrap();
    let out = dir.join("mueller.svg");
    ok(&[
        "plot",
        &example("red-paint.toml"),
        "--incidence",
        "60",
        "--scan=-89:89:1",
        "--polarization",
        "p",
        "--data",
        data.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let (_, _, circles, _) = check_svg(&out, "circle");
    assert_eq!(
        circles,
        4 * 17 + 1,
        "every point in every panel, and the legend"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn plot_refuses_data_measured_with_another_polarization() {
    let dir = scratch("otherpol");
    let data = dir.join("s.csv");
    std::fs::write(
        &data,
        "theta_i,theta_s,phi_s,polarization,brdf\n60,10,0,s,0.1\n60,20,0,s,0.1\n",
    )
    .unwrap();
    let out = dir.join("s.svg");
    let e = fails(&[
        "plot",
        &example("white-paint.toml"),
        "--incidence",
        "60",
        "--scan=-80:80:10",
        "--data",
        data.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("polarization 45"), "{e}");
    assert!(!out.exists());
    std::fs::remove_dir_all(dir).unwrap();
}

fn fresnel_reflectance(theta_i: f64, n: f64) -> f64 {
    let (s, c) = theta_i.to_radians().sin_cos();
    let ct = (1.0 - s * s / (n * n)).sqrt();
    let rs = (c - n * ct) / (c + n * ct);
    let rp = (n * c - ct) / (n * c + ct);
    0.5 * (rs * rs + rp * rp)
}

#[test]
fn integrate_gives_white_paint_all_light_but_the_specular_reflection() {
    let dir = scratch("integrate");
    let model = dir.join("white1.toml");
    std::fs::write(
        &model,
        "[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 1.0\n",
    )
    .unwrap();
    let out = ok(&[
        "integrate",
        model.to_str().unwrap(),
        "--incidence",
        "0:80:40",
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("theta_i,I,Q,U,V,error"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    for r in rows {
        let expected = 1.0 - fresnel_reflectance(r[0], 1.5);
        assert!(
            (r[1] - expected).abs() < 1e-9,
            "θi {}: {} vs {expected}",
            r[0],
            r[1]
        );
        assert!(r[5] < 1e-9 && r[5] >= 0.0);
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn integrate_rejects_an_incidence_outside_the_hemisphere() {
    let e = fails(&[
        "integrate",
        &example("white-paint.toml"),
        "--incidence",
        "90",
    ]);
    assert!(e.contains("--incidence"), "{e}");
    let e = fails(&[
        "integrate",
        &example("white-paint.toml"),
        "--incidence",
        "10",
        "--polarization",
        "sideways",
    ]);
    assert!(e.contains("--polarization"), "{e}");
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn paper_fig1_reproduces_the_btdf_peak_angles_and_writes_csv_and_svg() {
    let dir = scratch("fig1");
    ok(&["paper", "fig1", "--out", dir.to_str().unwrap()]);
    let (header, rows) = read_csv(&dir.join("fig1-peaks.csv"));
    assert_eq!(header, ["rms", "peak_theta_t"]);
    let paper = [(0.1, 36.0), (0.3, 40.6), (0.5, 46.7), (1.0, 56.6)];
    for (r, (rms, peak)) in rows.iter().zip(paper) {
        assert_eq!(r[0], rms);
        assert!(
            (r[1] - peak).abs() <= 0.05 + 1e-9,
            "rms {rms}: {} vs {peak}",
            r[1]
        );
    }
    let (header, rows) = read_csv(&dir.join("fig1-left.csv"));
    assert_eq!(header.len(), 5);
    for col in 1..5 {
        let max = rows.iter().map(|r| r[col]).fold(0.0, f64::max);
        assert!(max <= 1.0 + 1e-12 && max > 0.99, "normalized to the peak");
    }
    let (_, rows) = read_csv(&dir.join("fig1-right.csv"));
    // Narrowest slopes: sin of the mean angle ≈ sin θi / n at small angles.
    let r = rows
        .iter()
        .find(|r| (r[0] - 10f64.to_radians().sin()).abs() < 1e-12)
        .unwrap();
    assert!((r[1] - r[0] / 1.5).abs() < 0.005, "{r:?}");
    // Wider slopes refract less: a lower apparent index.
    assert!(r[4] > r[3] && r[3] > r[2] && r[2] > r[1], "{r:?}");
    for name in ["fig1-left.svg", "fig1-right.svg"] {
        let (_, _, _, text) = check_svg(&dir.join(name), "polyline");
        assert!(text.contains("not available"), "{name}: caption says so");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn paper_fig2_writes_the_white_and_red_paint_figures() {
    let dir = scratch("fig2");
    for (fig, columns) in [("fig2-white", 9), ("fig2-red", 13)] {
        let out = ok(&["paper", fig, "--out", dir.to_str().unwrap(), "--png"]);
        let listed = String::from_utf8(out.stdout).unwrap();
        assert_eq!(listed.lines().count(), 3, "{listed}");
        let (header, rows) = read_csv(&dir.join(format!("{fig}.csv")));
        assert_eq!(header.len(), columns);
        assert_eq!(rows.len(), 179);
        let (_, _, _, text) = check_svg(&dir.join(format!("{fig}.svg")), "polyline");
        assert!(text.contains("not available"));
        check_png(&dir.join(format!("{fig}.png")));
    }
    // The white paint's diffuse light comes out p-polarized: η = +90° (THEORY Sec. 11).
    let (header, rows) = read_csv(&dir.join("fig2-white.csv"));
    let eta = header.iter().position(|h| h == "diffuse_eta").unwrap();
    for r in rows.iter().filter(|r| r[0].abs() > 5.0) {
        assert!((r[eta].abs() - 90.0).abs() < 1e-6, "{r:?}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn paper_fig3_writes_the_carc_figure() {
    let dir = scratch("fig3");
    ok(&["paper", "fig3", "--out", dir.to_str().unwrap()]);
    let (header, rows) = read_csv(&dir.join("fig3.csv"));
    assert_eq!(header.len(), 13);
    assert_eq!(rows.len(), 179);
    let (_, _, _, text) = check_svg(&dir.join("fig3.svg"), "polyline");
    assert!(text.contains("not available"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn synth_regenerates_the_example_data_set_exactly() {
    // The command recorded in the file's first line.
    let out = ok(&[
        "synth",
        &example("red-paint.toml"),
        "--incidence",
        "60",
        "--scan=-80:80:4",
        "--polarization",
        "45",
        "--brdf-noise",
        "0.05",
        "--stokes-noise",
        "0.02",
        "--seed",
        "1",
    ]);
    let made = String::from_utf8(out.stdout).unwrap();
    let kept = std::fs::read_to_string(example("red-paint-synthetic.csv")).unwrap();
    assert!(kept.starts_with("# SYNTHETIC"));
    assert_eq!(made, kept);
}
