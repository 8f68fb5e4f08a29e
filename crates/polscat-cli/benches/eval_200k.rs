//! Whole-process cost of `polscat eval MODEL --geometry FILE.csv` on 200,000 geometries,
//! for every closed-form model: read the CSV, evaluate on all cores, write the Mueller CSV.
//!
//! `cargo bench -p polscat-cli --bench eval_200k` builds the release binary, writes the
//! geometry file and the models into a temporary directory, and runs each model `RUNS`
//! times with stdout to a file, reporting the best and median wall time and the CPU time
//! (user + system, all threads) of the median run. `POLSCAT_EVAL_BIN=PATH` times another
//! build of `polscat` instead (for a before/after comparison under the same load).

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Instant;

const ROWS: usize = 200_000;
const RUNS: usize = 7;
/// Under `cargo test --benches` (no `--bench` flag): a smoke run of this size, once.
const TEST_ROWS: usize = 2_000;

const MODELS: &[(&str, &str)] = &[
    ("facet", "[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\n"),
    ("transmission", "mode = \"transmission\"\n[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\n"),
    ("single-scatter", "[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.3\n"),
    ("diffuse", "[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 0.93\n"),
    ("lambertian", "[[component]]\ntype = \"lambertian\"\nreflectance = 0.5\n"),
    ("maxwell-beard", "[[component]]\ntype = \"maxwell-beard\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\nrho_d = 0.1\n"),
    ("red-paint", include_str!("../../../examples/red-paint.toml")),
];

/// CPU time (user + system, seconds) of all waited-for children so far.
fn children_cpu() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct we own.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    assert_eq!(rc, 0);
    let t = |tv: libc::timeval| tv.tv_sec as f64 + tv.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// `rows` geometries with θi, θs uniform in [0°, 85°) and φs in [0°, 360°), printed the
/// way a measurement program would (6 decimals), from a fixed xorshift sequence.
fn write_geometry(path: &std::path::Path, rows: usize) {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    writeln!(f, "theta_i,theta_s,phi_s").unwrap();
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut uniform = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..rows {
        let (a, b, c) = (85.0 * uniform(), 85.0 * uniform(), 360.0 * uniform());
        writeln!(f, "{a:.6},{b:.6},{c:.6}").unwrap();
    }
    f.flush().unwrap();
}

fn main() {
    // `cargo bench` passes harness flags such as `--bench`; a filter selects models.
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `cargo bench` passes `--bench`; without it (`cargo test --benches`) this is a smoke run.
    let smoke = !args.iter().any(|a| a == "--bench");
    let (rows, runs) = if smoke { (TEST_ROWS, 1) } else { (ROWS, RUNS) };
    let filter: Vec<String> = args.into_iter().filter(|a| !a.starts_with("--")).collect();
    // POLSCAT_EVAL_BIN runs another build of the program (a before/after comparison on
    // the same machine load).
    let exe = std::env::var("POLSCAT_EVAL_BIN")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_polscat").to_string());
    let dir = tempfile::tempdir().unwrap();
    let geometry = dir.path().join("geometry.csv");
    write_geometry(&geometry, rows);
    let out_path = dir.path().join("out.csv");
    println!(
        "polscat eval --geometry ({rows} rows), {} threads available; best / median wall time, CPU time of the median run",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    for (name, text) in MODELS {
        if !filter.is_empty() && !filter.iter().any(|f| name.contains(f.as_str())) {
            continue;
        }
        let model = dir.path().join(format!("{name}.toml"));
        std::fs::write(&model, text).unwrap();
        let mut times: Vec<(f64, f64)> = (0..runs)
            .map(|_| {
                let out = std::fs::File::create(&out_path).unwrap();
                let cpu0 = children_cpu();
                let t0 = Instant::now();
                let status = Command::new(&exe)
                    .arg("eval")
                    .arg(&model)
                    .arg("--geometry")
                    .arg(&geometry)
                    .stdout(Stdio::from(out))
                    .status()
                    .unwrap();
                let wall = t0.elapsed().as_secs_f64();
                assert!(status.success(), "{name}: polscat failed");
                (wall, children_cpu() - cpu0)
            })
            .collect();
        let lines = std::fs::read_to_string(&out_path).unwrap().lines().count();
        assert_eq!(lines, rows + 1, "{name}: output rows");
        times.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (best, median) = (times[0].0, times[runs / 2]);
        println!(
            "{name:<16} best {:>7.1} ms   median {:>7.1} ms   cpu {:>7.1} ms   ({:.0} ns/row wall)",
            best * 1e3,
            median.0 * 1e3,
            median.1 * 1e3,
            median.0 * 1e9 / rows as f64
        );
    }
}
