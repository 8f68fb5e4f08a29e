//! Large geometry files, which `polscat eval --geometry` reads and parses in parallel: the
//! same output as the same rows read in small pieces (which one streaming reader reads),
//! and the same error, for the first bad row in file order, with nothing on stdout.

use polscat::data::PARALLEL_MIN_BYTES;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn eval(model: &Path, geometry: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_polscat"))
        .arg("eval")
        .arg(model)
        .arg("--geometry")
        .arg(geometry)
        .output()
        .expect("the polscat binary runs")
}

fn red() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/red-paint.toml")
}

const HEADER: &str = "theta_i, theta_s ,phi_s,note\n";

/// `n` rows of assorted valid spellings (padding, CRLF, comments, blank lines, negative
/// θs, an extra column), each a whole line.
fn rows(n: usize) -> Vec<String> {
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..n)
        .map(|k| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let a = (x % 89_000) as f64 / 1000.0;
            let b = ((x >> 20) % 180_000) as f64 / 1000.0 - 90.0;
            let c = ((x >> 40) % 3_600_000) as f64 / 10_000.0;
            match k % 7 {
                0 => format!(" {a} ,{b},{c} ,x\r\n"),
                3 => format!("# row {k}\n{a},{b},{c},\n\n"),
                _ => format!("{a},{b},{c},y\n"),
            }
        })
        .collect()
}

fn write(dir: &Path, name: &str, rows: &[String]) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, format!("{HEADER}{}", rows.concat())).unwrap();
    path
}

#[test]
fn a_large_geometry_file_gives_the_output_of_its_rows_read_in_small_pieces() {
    let dir = tempfile::tempdir().unwrap();
    let all = rows(40_000);
    let whole = write(dir.path(), "whole.csv", &all);
    assert!(std::fs::metadata(&whole).unwrap().len() as usize > 2 * PARALLEL_MIN_BYTES);
    let out = eval(&red(), &whole);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let whole_text = String::from_utf8(out.stdout).unwrap();

    // The same rows in pieces well under the size read in parallel.
    let mut pieced = String::new();
    let (mut start, mut piece) = (0, 0);
    while start < all.len() {
        let mut end = start;
        let mut bytes = HEADER.len();
        while end < all.len() && bytes + all[end].len() < PARALLEL_MIN_BYTES / 4 {
            bytes += all[end].len();
            end += 1;
        }
        let path = write(dir.path(), &format!("piece-{piece}.csv"), &all[start..end]);
        let out = eval(&red(), &path);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        let (header, body) = text.split_once('\n').unwrap();
        if piece == 0 {
            pieced.push_str(header);
            pieced.push('\n');
        }
        pieced.push_str(body);
        (start, piece) = (end, piece + 1);
    }
    assert!(piece >= 8, "{piece} pieces");
    assert_eq!(whole_text.lines().count(), 40_001);
    assert!(
        whole_text == pieced,
        "the large file's output differs from its pieces'"
    );
}

#[test]
fn a_large_geometry_file_names_its_first_bad_row_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut all = rows(40_000);
    let n = all.len();
    all[5] = "60,abc,0,z\n".into();
    all[n - 10] = "95,10,0,z\n".into();
    all[n - 4] = "1,2\n".into();
    // The file line of row `k` of `rows` (the header is line 1).
    let line = |rows: &[String], k: usize| {
        2 + rows[..k]
            .iter()
            .map(|r| r.matches('\n').count())
            .sum::<usize>()
    };
    let cases = [
        // A bad row near the start and more near the end: the first is named.
        (
            all.clone(),
            format!(
                "line {}, column 'theta_s': 'abc' is not a finite number",
                line(&all, 5)
            ),
        ),
        (
            all[10..].to_vec(),
            format!(
                "line {}, column 'theta_i': incidence angle 95° is outside [0°, 90°)",
                line(&all[10..], n - 20)
            ),
        ),
        (
            all[n - 8..]
                .iter()
                .chain(&all[10..n - 8])
                .cloned()
                .collect(),
            "found record with 2 fields, but the previous record has 4 fields".to_string(),
        ),
    ];
    for (k, (rows, message)) in cases.iter().enumerate() {
        let path = write(dir.path(), &format!("bad-{k}.csv"), rows);
        assert!(std::fs::metadata(&path).unwrap().len() as usize > 2 * PARALLEL_MIN_BYTES);
        let out = eval(&red(), &path);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && out.stdout.is_empty(),
            "case {k}: {stderr}"
        );
        assert!(
            stderr.contains(&format!("{}: ", path.display())) && stderr.contains(message.as_str()),
            "case {k}: {stderr}"
        );
    }
    // The field-count error of the third case names the line of the short row, the 5th.
    let third = eval(&red(), &dir.path().join("bad-2.csv"));
    let expected = format!("line: {}", line(&cases[2].0, 4));
    assert!(
        String::from_utf8_lossy(&third.stderr).contains(&expected),
        "{expected}"
    );
}
