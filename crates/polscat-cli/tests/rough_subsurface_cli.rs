//! `polscat eval` on a Monte Carlo model: determinism across thread counts, standard-error
//! columns, and clean failure on bad `samples`.

use std::path::PathBuf;
use std::process::Command;

fn carc() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/carc.toml")
}

fn eval(threads: Option<&str>, args: &[&str]) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_polscat"));
    cmd.arg("eval").args(args);
    match threads {
        Some(t) => cmd.env("RAYON_NUM_THREADS", t),
        None => cmd.env_remove("RAYON_NUM_THREADS"),
    };
    cmd.output().unwrap()
}

#[test]
fn carc_scan_is_bit_identical_with_one_thread_or_many() {
    let model = carc();
    let args = [
        model.to_str().unwrap(),
        "--incidence",
        "60",
        "--scan=-89:89:4",
        "--stderr",
    ];
    let one = eval(Some("1"), &args);
    let many = eval(None, &args);
    let three = eval(Some("3"), &args);
    assert!(
        one.status.success(),
        "{}",
        String::from_utf8_lossy(&one.stderr)
    );
    assert_eq!(one.stdout, many.stdout);
    assert_eq!(one.stdout, three.stdout);
    // Progress goes to stderr only on a terminal: here nothing.
    assert!(one.stderr.is_empty());
    let text = String::from_utf8(one.stdout).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.ends_with("se30,se31,se32,se33"), "{header}");
    assert_eq!(text.lines().count(), 1 + 45);
    // The Monte Carlo part carries a non-zero standard error of m00.
    let cols: Vec<&str> = header.split(',').collect();
    let se00 = cols.iter().position(|c| *c == "se00").unwrap();
    for line in text.lines().skip(1) {
        let v: f64 = line.split(',').nth(se00).unwrap().parse().unwrap();
        assert!(v > 0.0 && v.is_finite(), "{line}");
    }
}

#[test]
fn polarization_output_has_standard_errors_of_every_parameter() {
    let model = carc();
    let out = eval(
        None,
        &[
            model.to_str().unwrap(),
            "--incidence",
            "60",
            "--scan=-60:60:30",
            "--polarization",
            "45",
            "--stderr",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for name in ["brdf_se", "eta_se", "dop_se", "docp_se", "I_se"] {
        let k = header.iter().position(|c| *c == name).unwrap();
        for line in text.lines().skip(1) {
            let v: f64 = line.split(',').nth(k).unwrap().parse().unwrap();
            assert!(v.is_finite() && v >= 0.0, "{name}: {line}");
        }
    }
}

#[test]
fn zero_samples_fail_with_a_message_and_no_output() {
    let dir = std::env::temp_dir().join(format!("polscat-mc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    let text = std::fs::read_to_string(carc())
        .unwrap()
        .replace("samples = 5000", "samples = 0");
    std::fs::write(&path, text).unwrap();
    let out = eval(
        None,
        &[path.to_str().unwrap(), "--incidence", "60", "--scan=0:10:5"],
    );
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("bad.toml") && err.contains("rough-subsurface") && err.contains("'samples'"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
