//! The command line as CONTRACT.md describes it: every `eval` option, `polscat models`, and
//! a clear error — non-zero exit, message on stderr naming the file, component and key,
//! nothing on stdout, never a panic — for every kind of bad input.

use polscat::config::{COMPONENTS, SLOPE_PARAMS};
use polscat::{load_model, Geometry, Polarization};
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::polscat;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn white() -> String {
    repo()
        .join("examples/white-paint.toml")
        .display()
        .to_string()
}

fn red() -> String {
    repo().join("examples/red-paint.toml").display().to_string()
}

fn reference(name: &str) -> String {
    repo()
        .join("crates/polscat/tests/reference")
        .join(name)
        .display()
        .to_string()
}

/// A file with the given contents in a fresh temporary directory (kept alive by the guard).
fn file(name: &str, contents: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, contents).unwrap();
    (dir, path.display().to_string())
}

/// Success with a CSV on stdout: its header and rows of numbers.
fn table(out: &Output) -> (Vec<String>, Vec<Vec<f64>>) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "failed: {stderr}");
    let text = String::from_utf8(out.stdout.clone()).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header line")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap_or_else(|_| panic!("'{x}' in {l}")))
                .collect()
        })
        .collect();
    (header, rows)
}

/// Failure: non-zero exit, nothing on stdout, no panic, and stderr mentions every needle.
fn fails(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "succeeded; stderr: {stderr}");
    assert!(
        out.stdout.is_empty(),
        "stdout not empty: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    assert!(!stderr.trim().is_empty(), "no message");
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks '{n}': {stderr}");
    }
}

fn mueller_columns() -> Vec<String> {
    (0..16).map(|k| format!("m{}{}", k / 4, k % 4)).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-14 * a.abs().max(b.abs()) + 1e-300
}

#[test]
fn scan_includes_stop_when_it_falls_on_the_grid() {
    let (header, rows) = table(&polscat(&[
        "eval",
        &white(),
        "--incidence",
        "30",
        "--scan",
        "-80:80:10",
    ]));
    let mut want = vec!["theta_i".to_string(), "theta_s".into(), "phi_s".into()];
    want.extend(mueller_columns());
    assert_eq!(header, want);
    assert_eq!(rows.len(), 17);
    // Negative signed angles are reported as evaluated: θs ≥ 0 at φs + 180°.
    assert_eq!(&rows[0][..3], &[30.0, 80.0, 180.0]);
    assert_eq!(&rows[16][..3], &[30.0, 80.0, 0.0]);
    let (_, rows) = table(&polscat(&[
        "eval",
        &white(),
        "--incidence",
        "30",
        "--scan",
        "0:10:3",
    ]));
    let ts: Vec<f64> = rows.iter().map(|r| r[1]).collect();
    assert_eq!(
        ts,
        [0.0, 3.0, 6.0, 9.0],
        "STOP off the grid is not included"
    );
    let (_, rows) = table(&polscat(&[
        "eval",
        &white(),
        "--incidence",
        "0",
        "--scan",
        "10:0:-5",
    ]));
    assert_eq!(
        rows.iter().map(|r| r[1]).collect::<Vec<_>>(),
        [10.0, 5.0, 0.0]
    );
    let (_, rows) = table(&polscat(&[
        "eval",
        &white(),
        "--incidence",
        "45",
        "--scan",
        "0:1:0.1",
    ]));
    assert_eq!(rows.len(), 11, "a decimal step still reaches STOP");
}

#[test]
fn scan_values_are_the_library_values() {
    let model = load_model(Path::new(&red())).unwrap();
    let (_, rows) = table(&polscat(&[
        "eval",
        &red(),
        "--incidence",
        "20",
        "--scan",
        "-60:60:15",
        "--azimuth",
        "30",
    ]));
    assert_eq!(rows.len(), 9);
    for r in &rows {
        assert_eq!(r[0], 20.0);
        let g = Geometry::from_degrees(r[0], r[1], r[2]).unwrap();
        let m = model.mueller(&g);
        for k in 0..16 {
            assert!(
                close(r[3 + k], m[(k / 4, k % 4)]),
                "{r:?} m{k}: {} vs {}",
                r[3 + k],
                m[(k / 4, k % 4)]
            );
        }
    }
    // --azimuth moves the scan out of the plane: φs = 30° on the positive side, 210° on
    // the negative side.
    assert!(rows.iter().all(|r| r[2] == 30.0 || r[2] == 210.0));
    assert_eq!(rows.iter().filter(|r| r[2] == 210.0).count(), 4);
}

#[test]
fn geometry_file_columns_beyond_the_angles_are_ignored() {
    // A reference table, with its Mueller columns, passes as it is, and reproduces itself.
    let (_, rows) = table(&polscat(&[
        "eval",
        &reference("facet_gaussian.toml"),
        "--geometry",
        &reference("facet_gaussian.csv"),
    ]));
    let text = std::fs::read_to_string(reference("facet_gaussian.csv")).unwrap();
    let want: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), want.len());
    let top = want.iter().map(|r| r[3].abs()).fold(0.0, f64::max);
    for (got, want) in rows.iter().zip(&want) {
        assert_eq!(&got[..3], &want[..3]);
        for k in 3..19 {
            assert!(
                (got[k] - want[k]).abs() <= 1e-8 * want[3].abs().max(1e-10 * top),
                "{got:?}"
            );
        }
    }
    // Columns in another order, extra columns, comments.
    let (_dir, path) = file(
        "g.csv",
        "# measured spots\nwavelength,phi_s,note,theta_s,theta_i\n632.8,0,a,30,60\n632.8,180,b,-10,0\n",
    );
    let (_, rows) = table(&polscat(&["eval", &white(), "--geometry", &path]));
    assert_eq!(rows.len(), 2);
    assert_eq!(&rows[0][..3], &[60.0, 30.0, 0.0]);
    // θs = −10° at φs = 180° is evaluated as θs = 10° at φs = 360°.
    assert_eq!(&rows[1][..3], &[0.0, 10.0, 360.0]);
}

#[test]
fn every_polarization_name_gives_the_stokes_vector_of_its_state() {
    let model = load_model(Path::new(&red())).unwrap();
    let g = Geometry::from_degrees(40.0, 25.0, 0.0).unwrap();
    let m = model.mueller(&g);
    for (name, stokes) in [
        ("s", [1.0, 1.0, 0.0, 0.0]),
        ("p", [1.0, -1.0, 0.0, 0.0]),
        ("45", [1.0, 0.0, 1.0, 0.0]),
        ("-45", [1.0, 0.0, -1.0, 0.0]),
        ("R", [1.0, 0.0, 0.0, 1.0]),
        ("L", [1.0, 0.0, 0.0, -1.0]),
        ("unpolarized", [1.0, 0.0, 0.0, 0.0]),
        ("1,0.3,-0.4,0.5", [1.0, 0.3, -0.4, 0.5]),
    ] {
        assert_eq!(
            name.parse::<Polarization>().unwrap().stokes().as_slice(),
            &stokes,
            "{name}"
        );
        let (header, rows) = table(&polscat(&[
            "eval",
            &red(),
            "--incidence",
            "40",
            "--scan",
            "25:25:1",
            "--polarization",
            name,
        ]));
        assert_eq!(
            header.join(","),
            "theta_i,theta_s,phi_s,I,Q,U,V,brdf,eta,dop,docp"
        );
        let r = &rows[0];
        let s = m * polscat::Stokes::from(stokes);
        for k in 0..4 {
            assert!(close(r[3 + k], s[k]), "{name}: {r:?} vs {s}");
        }
        assert_eq!(r[7], r[3], "brdf = I");
        let dop = (s[1] * s[1] + s[2] * s[2] + s[3] * s[3]).sqrt() / s[0];
        assert!((r[9] - dop).abs() < 1e-14 && (r[10] - s[3] / s[0]).abs() < 1e-14);
        assert!((r[8] - 0.5 * s[2].atan2(s[1]).to_degrees()).abs() < 1e-12);
    }
}

#[test]
fn stderr_adds_standard_error_columns_that_are_zero_for_closed_forms() {
    let (header, rows) = table(&polscat(&[
        "eval",
        &red(),
        "--incidence",
        "10",
        "--scan",
        "0:40:20",
        "--stderr",
    ]));
    let mut want = vec!["theta_i".to_string(), "theta_s".into(), "phi_s".into()];
    want.extend(mueller_columns());
    want.extend((0..16).map(|k| format!("se{}{}", k / 4, k % 4)));
    assert_eq!(header, want);
    assert!(rows
        .iter()
        .all(|r| r.len() == 35 && r[19..].iter().all(|&x| x == 0.0)));
    let (header, rows) = table(&polscat(&[
        "eval",
        &red(),
        "--incidence",
        "10",
        "--scan",
        "0:40:20",
        "--stderr",
        "--polarization",
        "45",
    ]));
    assert_eq!(
        header.join(","),
        "theta_i,theta_s,phi_s,I,Q,U,V,brdf,eta,dop,docp,I_se,Q_se,U_se,V_se,brdf_se,eta_se,dop_se,docp_se"
    );
    for r in &rows {
        for k in [11, 12, 13, 14, 15, 17, 18] {
            assert_eq!(r[k], 0.0, "{}: {r:?}", header[k]);
        }
    }
}

#[test]
fn json_output_holds_the_same_records_as_csv() {
    for extra in [&[][..], &["--polarization", "R", "--stderr"][..]] {
        let mut args = vec!["eval", &*red(), "--incidence", "30", "--scan", "-30:30:30"]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
        args.extend(extra.iter().map(|s| s.to_string()));
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let (header, rows) = table(&polscat(&argv));
        let mut jargs = argv.clone();
        jargs.extend(["--format", "json"]);
        let out = polscat(&jargs);
        assert!(out.status.success());
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
        let records = v.as_array().expect("an array");
        assert_eq!(records.len(), rows.len());
        for (rec, row) in records.iter().zip(&rows) {
            let obj = rec.as_object().expect("objects");
            assert_eq!(obj.len(), header.len());
            for (name, x) in header.iter().zip(row) {
                // serde_json's default float parser may be 1 ulp off the shortest form.
                let j = obj[name]
                    .as_f64()
                    .unwrap_or_else(|| panic!("{name} is not a number"));
                assert!(close(j, *x), "{name}: {j} vs {x}");
            }
        }
    }
}

#[test]
fn models_lists_every_component_type_and_key() {
    let out = polscat(&["models"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for c in COMPONENTS {
        assert!(
            text.lines().any(|l| l == c.type_name),
            "type {} missing",
            c.type_name
        );
        for p in c.params {
            assert!(
                text.contains(p.key) && text.contains(p.doc),
                "{}.{} missing",
                c.type_name,
                p.key
            );
        }
    }
    for p in SLOPE_PARAMS {
        assert!(text.contains(p.key) && text.contains(p.doc));
    }
    let out = polscat(&["models", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    let types: Vec<&str> = v["components"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["type"].as_str().unwrap())
        .collect();
    assert_eq!(
        types,
        COMPONENTS.iter().map(|c| c.type_name).collect::<Vec<_>>()
    );
}

#[test]
fn models_say_that_indices_reflectances_and_albedos_may_vary_with_wavelength() {
    let out = polscat(&["models", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    for c in v["components"].as_array().unwrap() {
        for p in c["params"].as_array().unwrap() {
            let key = p["key"].as_str().unwrap();
            let dispersive = ["n", "k", "reflectance", "albedo", "substrate"].contains(&key);
            assert_eq!(
                p["dispersion"].is_string(),
                dispersive,
                "{}.{key}: {}",
                c["type"],
                p["dispersion"]
            );
            assert_eq!(
                p["values"].as_str().unwrap().contains("dispersion"),
                dispersive
            );
        }
    }
    let text = String::from_utf8(polscat(&["models"]).stdout).unwrap();
    assert!(text.contains("a number or a dispersion: { table = \"f.csv\" } (wavelength,n"));
}

#[test]
fn models_as_csv_has_one_record_per_parameter_of_every_component_type() {
    let out = polscat(&["models", "--format", "csv"]);
    assert!(out.status.success());
    let mut reader = csv::Reader::from_reader(out.stdout.as_slice());
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_string)
        .collect();
    assert_eq!(
        header,
        ["type", "modes", "key", "unit", "values", "default", "doc"]
    );
    let records: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let mut expected: Vec<(&str, &str, &str)> = COMPONENTS
        .iter()
        .flat_map(|c| c.params.iter().map(|p| (c.type_name, p.key, p.doc)))
        .collect();
    expected.extend(SLOPE_PARAMS.iter().map(|p| ("slopes", p.key, p.doc)));
    let got: Vec<(&str, &str, &str)> = records.iter().map(|r| (&r[0], &r[2], &r[6])).collect();
    assert_eq!(got, expected);
    // A parameter's modes are its component's; the facet is the one that transmits.
    let facet = records.iter().find(|r| &r[0] == "facet").unwrap();
    assert_eq!(&facet[1], "reflection transmission");
}

#[test]
fn a_wavelength_outside_an_index_table_fails_naming_the_file_with_nothing_on_stdout() {
    let (dir, model) = file(
        "paint.toml",
        "wavelength = 0.9\n[[component]]\ntype = \"facet\"\nn = { table = \"binder.csv\" }\n\
         slopes = { distribution = \"gaussian\", rms = 0.2 }\n",
    );
    std::fs::write(
        dir.path().join("binder.csv"),
        "wavelength,n\n0.4,1.52\n0.7,1.50\n",
    )
    .unwrap();
    let out = polscat(&["eval", &model, "--incidence", "10", "--scan", "0:10:5"]);
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
    let stderr = String::from_utf8_lossy(&out.stderr);
    for needle in ["component[0] (facet)", "key 'n'", "binder.csv"] {
        assert!(stderr.contains(needle), "{needle}: {stderr}");
    }
}

#[test]
fn bad_arguments_are_errors_with_nothing_on_stdout() {
    let w = white();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--incidence", "90", "--scan", "0:10:5"],
            &["--incidence", "90"],
        ),
        (
            &["--incidence", "-1", "--scan", "0:10:5"],
            &["--incidence", "-1"],
        ),
        (
            &["--incidence", "120", "--scan", "0:10:5"],
            &["--incidence"],
        ),
        (
            &["--incidence", "nan", "--scan", "0:10:5"],
            &["--incidence"],
        ),
        (
            &["--incidence", "abc", "--scan", "0:10:5"],
            &["--incidence", "abc"],
        ),
        (
            &["--incidence", "10", "--scan", "0:10:0"],
            &["--scan", "STEP"],
        ),
        (&["--incidence", "10", "--scan", "0:10"], &["--scan"]),
        (&["--incidence", "10", "--scan", "0:x:1"], &["--scan", "x"]),
        (&["--incidence", "10", "--scan", "0:10:-1"], &["--scan"]),
        (
            &["--incidence", "10", "--scan", "0:100:10"],
            &["--scan", "100"],
        ),
        (
            &["--incidence", "10", "--scan", "0:10:5", "--azimuth", "east"],
            &["--azimuth", "east"],
        ),
        (
            &[
                "--incidence",
                "10",
                "--scan",
                "0:10:5",
                "--polarization",
                "diagonal",
            ],
            &["--polarization", "diagonal"],
        ),
        (
            &[
                "--incidence",
                "10",
                "--scan",
                "0:10:5",
                "--polarization",
                "1,2,0,0",
            ],
            &["--polarization"],
        ),
        (
            &[
                "--incidence",
                "10",
                "--scan",
                "0:10:5",
                "--polarization",
                "1,0,0",
            ],
            &["--polarization"],
        ),
        (
            &["--incidence", "10", "--scan", "0:10:5", "--format", "xml"],
            &["xml"],
        ),
        (&["--incidence", "10"], &["--scan"]),
        (&[], &["--geometry"]),
    ];
    for (args, needles) in cases {
        let mut argv = vec!["eval", w.as_str()];
        argv.extend_from_slice(args);
        fails(&polscat(&argv), needles);
    }
    fails(
        &polscat(&[
            "eval",
            "no-such-model.toml",
            "--incidence",
            "10",
            "--scan",
            "0:10:5",
        ]),
        &["no-such-model.toml"],
    );
    fails(&polscat(&["frobnicate"]), &["frobnicate"]);
}

#[test]
fn bad_geometry_files_are_errors_naming_file_line_and_column() {
    let w = white();
    let cases: &[(&str, &[&str])] = &[
        ("theta_i,theta_s\n10,20\n", &["phi_s", "missing"]),
        (
            "theta_i,theta_s,phi_s\n10,NaN,0\n",
            &["line 2", "theta_s", "NaN"],
        ),
        (
            "theta_i,theta_s,phi_s\n10,20,0\n10,inf,0\n",
            &["line 3", "theta_s"],
        ),
        ("theta_i,theta_s,phi_s\n10,20\n", &["line"]),
        (
            "theta_i,theta_s,phi_s\n10,,0\n",
            &["line 2", "theta_s", "empty"],
        ),
        (
            "theta_i,theta_s,phi_s\n10,x,0\n",
            &["line 2", "theta_s", "'x'"],
        ),
        (
            "theta_i,theta_s,phi_s\n90,20,0\n",
            &["line 2", "theta_i", "90"],
        ),
        (
            "theta_i,theta_s,phi_s\n10,95,0\n",
            &["line 2", "theta_s", "95"],
        ),
        ("theta_i,theta_s,phi_s\n", &["no geometry rows"]),
        ("", &["theta_i"]),
    ];
    for (contents, needles) in cases {
        let (_dir, path) = file("bad.csv", contents);
        let mut n = needles.to_vec();
        n.push("bad.csv");
        fails(&polscat(&["eval", &w, "--geometry", &path]), &n);
    }
    fails(
        &polscat(&["eval", &w, "--geometry", "no-such-geometry.csv"]),
        &["no-such-geometry.csv"],
    );
}

#[test]
fn every_model_file_error_names_the_file_component_and_key() {
    let facet = |extra: &str| {
        format!("[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = {{ distribution = \"gaussian\", rms = 0.1 }}\n{extra}")
    };
    let cases: Vec<(String, Vec<&str>)> = vec![
        (facet("colour = 1\n"), vec!["component[0]", "colour", "unknown key"]),
        ("[[component]]\ntype = \"facet\"\nslopes = { distribution = \"gaussian\", rms = 0.1 }\n".into(), vec!["component[0]", "'n'", "missing"]),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\n".into(), vec!["component[0]", "slopes", "missing"]),
        ("[[component]]\ntype = \"single-scatter\"\nn = 1.5\n".into(), vec!["component[0]", "'g'", "missing"]),
        ("[[component]]\ntype = \"diffuse\"\nn = 1.5\n".into(), vec!["reflectance", "missing"]),
        ("[[component]]\nn = 1.5\n".into(), vec!["component[0]", "type", "missing"]),
        ("[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 1.0\n".into(), vec!["'g'", "-1 < g < 1"]),
        ("[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = -1\n".into(), vec!["'g'", "-1 < g < 1"]),
        ("[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.2\nalbedo = 1.5\n".into(), vec!["albedo", "out of range"]),
        ("[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.2\nalbedo = -0.1\n".into(), vec!["albedo"]),
        ("[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.2\nphase = \"mie\"\n".into(), vec!["phase", "mie"]),
        ("[[component]]\ntype = \"facet\"\nn = 0\nslopes = { distribution = \"gaussian\", rms = 0.1 }\n".into(), vec!["'n'", "out of range"]),
        ("[[component]]\ntype = \"facet\"\nn = -1.5\nslopes = { distribution = \"gaussian\", rms = 0.1 }\n".into(), vec!["'n'", "out of range"]),
        (facet("k = -0.1\n"), vec!["'k'", "out of range"]),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0 }\n".into(), vec!["slopes.rms", "out of range"]),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = -0.1 }\n".into(), vec!["slopes.rms"]),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"lorentzian\", rms = 0.1 }\n".into(), vec!["slopes.distribution", "lorentzian"]),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\" }\n".into(), vec!["slopes.rms", "missing"]),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.1, tilt = 2 }\n".into(), vec!["slopes.tilt", "unknown"]),
        ("[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 1.01\n".into(), vec!["reflectance", "out of range"]),
        ("[[component]]\ntype = \"lambertian\"\nreflectance = -0.5\n".into(), vec!["reflectance", "out of range"]),
        (facet("weight = -1\n"), vec!["weight", "out of range"]),
        (facet("weight = \"heavy\"\n"), vec!["weight", "number"]),
        ("[[component]]\ntype = \"glitter\"\n".into(), vec!["component[0]", "type", "glitter"]),
        ("mode = \"absorption\"\n".to_string() + &facet(""), vec!["mode", "absorption"]),
        ("mode = \"reflection\"\n".into(), vec!["component", "at least one"]),
        ("".into(), vec!["component"]),
        ("component = []\n".into(), vec!["component", "at least one"]),
        ("flavour = 1\n".to_string() + &facet(""), vec!["flavour", "unknown key"]),
        ("mode = \"transmission\"\n".to_string() + &facet("") + "[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 0.5\n", vec!["component[1]", "diffuse", "transmission"]),
        ("mode = \"transmission\"\n[[component]]\ntype = \"facet\"\nn = 1.5\nk = 0.1\nslopes = { distribution = \"gaussian\", rms = 0.1 }\n".into(), vec!["component[0]", "'k'", "transmission"]),
        (facet("") + "[[component]]\ntype = \"maxwell-beard\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.2 }\nomega = 0\n", vec!["component[1]", "maxwell-beard", "omega"]),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\nn = 1.6\n".into(), vec!["line"]),
        ("[[component]\ntype = \"facet\"\n".into(), vec!["TOML", "line 1"]),
    ];
    for (text, needles) in &cases {
        let (_dir, path) = file("paint.toml", text);
        let mut n = needles.clone();
        n.push("paint.toml");
        fails(
            &polscat(&["eval", &path, "--incidence", "10", "--scan", "0:10:5"]),
            &n,
        );
    }
}
