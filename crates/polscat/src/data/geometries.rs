//! Reading geometry lists: a large file is read and parsed in parallel, with the rows and
//! errors of the serial reader.

use super::{DataError, GeometryRow, Table};
use std::path::Path;

/// Reads the geometries of a CSV file whose header contains `theta_i,theta_s,phi_s`.
///
/// The file is read whole (a large regular file, at least [`PARALLEL_MIN_BYTES`], in
/// parallel parts). A large body is parsed in line-aligned chunks on all threads; a small
/// one, a body with a quoted field or bytes that are not UTF-8, and any file with a bad row
/// are parsed by one CSV reader, so the rows, and the error of the first bad row in file
/// order, are the same either way. The file is held in memory while it is parsed (its
/// rows take about 1.6 times as much).
///
/// # Errors
/// [`DataError`] for an unreadable file, missing columns, or a cell that is not a finite
/// number or is out of the angular domain (naming the line and column).
pub fn read_geometries(path: &Path) -> Result<Vec<GeometryRow>, DataError> {
    let origin = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| DataError {
        origin: origin.clone(),
        message: format!("cannot read: {e}"),
    })?;
    let bytes = match read_large_file(path, &file) {
        Some(bytes) => bytes,
        None => {
            let mut bytes = Vec::new();
            std::io::Read::read_to_end(&mut &file, &mut bytes).map_err(|e| DataError {
                origin: origin.clone(),
                message: format!("cannot read: {e}"),
            })?;
            bytes
        }
    };
    geometries_from_bytes(&bytes, origin, CHUNK_BYTES)
}

/// Geometry files of at least this many bytes (≈ 17 000 rows) are read and parsed in
/// parallel by [`read_geometries`]; smaller ones are parsed by one thread.
pub const PARALLEL_MIN_BYTES: usize = 2 * CHUNK_BYTES;

/// About how many bytes of a geometry file one parallel task parses.
const CHUNK_BYTES: usize = 1 << 18;

/// How many bytes of a large file one parallel task reads.
const READ_PART: usize = 1 << 20;

/// The whole of a regular file of at least [`PARALLEL_MIN_BYTES`], read in parts in
/// parallel (so the pages of the buffer are touched on all threads); `None` for a smaller
/// or special file, or if a read fails or the file grows meanwhile: the caller then
/// streams it, which reports any failure as it always has.
fn read_large_file(path: &Path, file: &std::fs::File) -> Option<Vec<u8>> {
    use rayon::prelude::*;
    use std::io::{Read, Seek};
    let meta = file.metadata().ok()?;
    if !meta.is_file() || meta.len() < PARALLEL_MIN_BYTES as u64 {
        return None;
    }
    let len = usize::try_from(meta.len()).ok()?;
    let parts = len.div_ceil(READ_PART);
    let mut bytes = vec![0u8; len];
    bytes
        .par_chunks_mut(READ_PART)
        .enumerate()
        .try_for_each(|(k, part)| -> std::io::Result<()> {
            let mut f = std::fs::File::open(path)?;
            f.seek(std::io::SeekFrom::Start((k * READ_PART) as u64))?;
            f.read_exact(part)?;
            if k + 1 == parts && f.read(&mut [0u8])? != 0 {
                return Err(std::io::ErrorKind::InvalidData.into());
            }
            Ok(())
        })
        .ok()?;
    Some(bytes)
}

/// The geometries of a whole file in memory: the header by the CSV reader, the body in
/// parallel chunks of about `chunk_bytes` when it is large and plain enough (see
/// [`geometries_parallel`]), else — and whenever a chunk holds anything but good rows —
/// by the same reader continuing after the header, which names the first bad row.
fn geometries_from_bytes(
    bytes: &[u8],
    origin: String,
    chunk_bytes: usize,
) -> Result<Vec<GeometryRow>, DataError> {
    let (table, rdr) = Table::open(bytes, origin)?;
    let cols = table.geometry_columns()?;
    let start = usize::try_from(rdr.position().byte()).map_or(bytes.len(), |b| b.min(bytes.len()));
    // The parallel parser reads the angles only; a file with a wavelength per row is read
    // by the serial reader.
    let parallel = match table.wavelength {
        None => geometries_parallel(&bytes[start..], table.headers.len(), cols, chunk_bytes),
        Some(_) => None,
    };
    match parallel {
        Some(rows) if !rows.is_empty() => Ok(rows),
        _ => geometries_serial(&table, rdr, cols, bytes),
    }
}

/// The line (from 1) of the record `rdr` has just read from `bytes`, the whole input.
/// The reader's own record position is where it began reading, before any comment or
/// blank lines it skipped; its position after the record is past the record's `\n` (and
/// its line count past that line) when the record ends in one, and otherwise — a `\r`,
/// whose `\n` it takes with the next read, or the end of the input — still on the
/// record's line.
pub(super) fn record_line(rdr: &csv::Reader<&[u8]>, bytes: &[u8]) -> u64 {
    let end = rdr.position();
    let byte = usize::try_from(end.byte()).map_or(bytes.len(), |b| b.min(bytes.len()));
    match byte.checked_sub(1).map(|i| bytes[i]) {
        Some(b'\n') => end.line().saturating_sub(1).max(1),
        _ => end.line(),
    }
}

/// The rows after the header, read one record at a time from `rdr`, a reader of `bytes`
/// (the whole input, for the line numbers of errors).
fn geometries_serial(
    table: &Table,
    mut rdr: csv::Reader<&[u8]>,
    cols: [usize; 3],
    bytes: &[u8],
) -> Result<Vec<GeometryRow>, DataError> {
    let mut rows = Vec::new();
    let mut rec = csv::StringRecord::new();
    while table.next_record(&mut rdr, &mut rec)? {
        rows.push(table.geometry(record_line(&rdr, bytes), &rec, cols)?);
    }
    if rows.is_empty() {
        return Err(table.err("no geometry rows".into()));
    }
    Ok(rows)
}

/// The rows of a CSV body (the bytes after the header of `width` columns) parsed in
/// parallel chunks that begin after a `\n`, in file order; `None` when the body is
/// smaller than two chunks, or when any chunk holds a quote, bytes that are not UTF-8, a
/// record of another width, or a cell that is not a good angle.
///
/// Without quotes a `\n` always ends a record or a comment, so a CSV reader started
/// after one (with the same comment, delimiter and terminator settings) splits the rest
/// exactly as the reader of the whole file does; a cell is trimmed of white space and
/// parsed as [`Table::geometry`] parses it, so the rows are the same bit for bit. Anything
/// this path does not accept is left to the serial reader, which reports it.
fn geometries_parallel(
    body: &[u8],
    width: usize,
    cols: [usize; 3],
    chunk_bytes: usize,
) -> Option<Vec<GeometryRow>> {
    use rayon::prelude::*;
    use std::mem::MaybeUninit;
    let chunk_bytes = chunk_bytes.max(1);
    if body.len() < 2 * chunk_bytes {
        return None;
    }
    let mut chunks: Vec<&[u8]> = Vec::with_capacity(body.len() / chunk_bytes + 1);
    let mut rest = body;
    while rest.len() > chunk_bytes {
        match rest[chunk_bytes..].iter().position(|&b| b == b'\n') {
            Some(i) => {
                let (chunk, tail) = rest.split_at(chunk_bytes + i + 1);
                chunks.push(chunk);
                rest = tail;
            }
            None => break,
        }
    }
    if !rest.is_empty() {
        chunks.push(rest);
    }
    // Each chunk's rows go straight to their place in the result, a slot per possible
    // record; the gaps comments and blank lines leave are closed afterwards.
    let bounds: Vec<usize> = chunks.par_iter().map(|c| record_bound(c)).collect();
    let capacity: usize = bounds.iter().sum();
    let mut rows: Vec<GeometryRow> = Vec::with_capacity(capacity);
    let mut slots: Vec<&mut [MaybeUninit<GeometryRow>]> = Vec::with_capacity(chunks.len());
    let mut spare = &mut rows.spare_capacity_mut()[..capacity];
    for &b in &bounds {
        let (head, tail) = spare.split_at_mut(b);
        slots.push(head);
        spare = tail;
    }
    let counts: Vec<usize> = chunks
        .par_iter()
        .zip(slots)
        .map(|(chunk, out)| parse_chunk(chunk, width, cols, out))
        .collect::<Option<Vec<usize>>>()?;
    let spare = rows.spare_capacity_mut();
    let (mut len, mut offset) = (0, 0);
    for (&bound, &count) in bounds.iter().zip(&counts) {
        if offset != len {
            spare.copy_within(offset..offset + count, len);
        }
        len += count;
        offset += bound;
    }
    // SAFETY: chunk k wrote slots offset_k .. offset_k + counts[k] (offset_k the sum of
    // the bounds before it; `parse_chunk` returns how many it wrote), and the loop above
    // moved them, in order, to len_k .. len_k + counts[k] (len_k the sum of the counts
    // before it, ≤ offset_k): so slots 0 .. len are all written, and len ≤ capacity.
    unsafe { rows.set_len(len) };
    Some(rows)
}

/// An upper bound of the records in a chunk: one per terminator (`\n`, or a `\r` not
/// followed by `\n`; a record ends at its first), plus one for an unterminated last line.
fn record_bound(chunk: &[u8]) -> usize {
    let lf = chunk.iter().filter(|&&b| b == b'\n').count();
    let cr = chunk.iter().filter(|&&b| b == b'\r').count();
    let crlf = if cr == 0 {
        0
    } else {
        chunk.windows(2).filter(|w| w == b"\r\n").count()
    };
    lf + cr - crlf + 1
}

/// Parses the records of one chunk into `out`, returning how many; `None` for anything
/// but good rows of `width` cells (the serial reader then names the fault), or more rows
/// than `out` holds.
fn parse_chunk(
    chunk: &[u8],
    width: usize,
    cols: [usize; 3],
    out: &mut [std::mem::MaybeUninit<GeometryRow>],
) -> Option<usize> {
    if chunk.contains(&b'"') || std::str::from_utf8(chunk).is_err() {
        return None;
    }
    // The settings of `Table::open` that split records: comment, delimiter, terminator.
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .flexible(true)
        .from_reader(chunk);
    let mut rec = csv::ByteRecord::new();
    let mut n = 0;
    while rdr.read_byte_record(&mut rec).ok()? {
        if rec.len() != width {
            return None;
        }
        let mut v = [0.0; 3];
        for (slot, &c) in v.iter_mut().zip(&cols) {
            // The serial reader trims ASCII then Unicode white space: `str::trim`.
            let cell = std::str::from_utf8(&rec[c]).ok()?.trim();
            *slot = cell.parse::<f64>().ok().filter(|x| x.is_finite())?;
        }
        out.get_mut(n)?
            .write(GeometryRow::from_degrees(v[0], v[1], v[2]).ok()?);
        n += 1;
    }
    Some(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::parse_measured;
    use crate::polar::Polarization;

    /// The rows of `bytes` as the streaming reader alone gives them.
    fn serial_reference(bytes: &[u8], origin: &str) -> Result<Vec<GeometryRow>, DataError> {
        let (table, rdr) = Table::open(bytes, origin.to_string())?;
        let cols = table.geometry_columns()?;
        geometries_serial(&table, rdr, cols, bytes)
    }

    /// Every field of every row, as bits: "the same rows" means bit for bit.
    fn bits(rows: &[GeometryRow]) -> Vec<[u64; 6]> {
        rows.iter()
            .map(|r| {
                let g = r.geometry;
                [r.theta_i, r.theta_s, r.phi_s, g.theta_i, g.theta_s, g.phi_s].map(f64::to_bits)
            })
            .collect()
    }

    /// A geometry file of `rows` rows in assorted but valid spellings: an extra column,
    /// padded cells, CRLF and lone-CR line ends, comments, blank lines, negative θs.
    fn large_geometry_text(rows: usize) -> String {
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut text = String::from("# a measurement plan\nid, theta_i ,theta_s,phi_s\n");
        for k in 0..rows {
            let r = next();
            let (a, b, c) = (
                (r % 89_000) as f64 / 1000.0,
                ((r >> 20) % 180_000) as f64 / 1000.0 - 90.0,
                ((r >> 40) % 3_600_000) as f64 / 10_000.0,
            );
            let end = ["\n", "\r\n", "\r"][(r >> 60) as usize % 3];
            match (r >> 8) % 16 {
                0 => text.push_str(&format!("{k}, {a} ,\t{b},{c:e}{end}")),
                1 => text.push_str(&format!("# row {k}\n{k},{a},{b},{c}{end}")),
                2 => text.push_str(&format!("\n{k},{a:.3},{b:.17},{c}\r\n\r\n")),
                _ => text.push_str(&format!("{k},{a},{b},{c}{end}")),
            }
        }
        text
    }

    fn temp_file(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let path = std::env::temp_dir().join(format!("polscat-{}-{name}", std::process::id()));
        std::fs::write(&path, bytes).unwrap();
        path
    }

    #[test]
    fn a_large_geometry_file_read_in_parallel_gives_the_rows_of_the_serial_reader() {
        let text = large_geometry_text(50_000);
        assert!(text.len() > 2 * PARALLEL_MIN_BYTES);
        let path = temp_file("large-good.csv", text.as_bytes());
        let read = read_geometries(&path);
        std::fs::remove_file(&path).unwrap();
        let serial = serial_reference(text.as_bytes(), &path.display().to_string()).unwrap();
        assert_eq!(serial.len(), 50_000);
        assert_eq!(bits(&read.unwrap()), bits(&serial));
        // The rows really came from the parallel chunks, not from the fallback.
        let (table, rdr) = Table::open(text.as_bytes(), String::new()).unwrap();
        let start = rdr.position().byte() as usize;
        let cols = table.geometry_columns().unwrap();
        let parallel =
            geometries_parallel(&text.as_bytes()[start..], 4, cols, CHUNK_BYTES).unwrap();
        assert_eq!(bits(&parallel), bits(&serial));
    }

    #[test]
    fn a_large_geometry_file_reports_its_first_bad_row_as_the_serial_reader_does() {
        let good = large_geometry_text(50_000);
        let lines: Vec<&str> = good.split_inclusive('\n').collect();
        let n = lines.len();
        let with = |edits: &[(usize, &str)]| -> Vec<u8> {
            let mut out = String::new();
            for (i, line) in lines.iter().enumerate() {
                match edits.iter().find(|(at, _)| *at == i) {
                    Some((_, bad)) => out.push_str(bad),
                    None => out.push_str(line),
                }
            }
            out.into_bytes()
        };
        let cases: [(Vec<u8>, &str); 6] = [
            // A bad row near the start and one near the end: the first is reported.
            (
                with(&[(6, "7,60,abc,0\n"), (n - 3, "9,95,10,0\n")]),
                "line 7, column 'theta_s': 'abc'",
            ),
            (
                with(&[(n - 3, "9,95,10,0\n")]),
                "column 'theta_i': incidence angle 95°",
            ),
            (with(&[(n - 40, "1,2,3\n")]), "found record with 3 fields"),
            (
                with(&[(n / 2, "1,20,,5\n")]),
                "column 'theta_s': empty cell",
            ),
            (
                with(&[(n / 3, "1,20,\"30\",5\n"), (n - 2, "1,inf,3,4\n")]),
                "'inf' is not a finite number",
            ),
            (
                {
                    let mut b = with(&[]);
                    let at = b.len() - 10;
                    b.insert(at, 0xFF);
                    b
                },
                "invalid utf-8",
            ),
        ];
        for (k, (bytes, needle)) in cases.iter().enumerate() {
            let path = temp_file(&format!("large-bad-{k}.csv"), bytes);
            let origin = path.display().to_string();
            let read = read_geometries(&path).unwrap_err();
            std::fs::remove_file(&path).unwrap();
            let serial = serial_reference(bytes, &origin).unwrap_err();
            assert_eq!(read, serial, "case {k}");
            assert!(
                read.to_string().starts_with(&origin) && read.to_string().contains(needle),
                "case {k}: {read}"
            );
        }
    }

    #[test]
    fn chunked_parsing_agrees_with_the_serial_reader_on_awkward_bodies() {
        let bodies = [
            "theta_i,theta_s,phi_s\n1,2,3\n4,5,6\n7,8,9\n10,11,12\n",
            "theta_i,theta_s,phi_s\r\n1,2,3\r\n\r\n4,5,6\r\n#c\r\n7,8,9\r\n10,11,12",
            "theta_i,theta_s,phi_s\r1,2,3\r4,5,6\r#comment to the next LF\r7,8,9\n10,11,12\r",
            "theta_i,theta_s,phi_s\n\n\n# x\n 1 ,\t2\t,3\u{a0}\n4,5,6\n\n#7,8,9\n10,11,12\n",
            "theta_i,theta_s,phi_s,x\n1,2,3,é\n4,5,6,\n7,8,9,#\n10,11,12,z\n",
            "theta_i,theta_s,phi_s\n1,2,3\n4,5,#6\n7,8,9\n",
            "theta_i,theta_s,phi_s\n1,2,3\n4,5,6\n \n7,8,9\n",
            "theta_i,theta_s,phi_s\n1,2,3\n4,5,6,7\n7,8,9\n",
            "theta_i,theta_s,phi_s\n1,2,3\n\"4\",5,6\n7,8,9\n10,11,12\n",
            "theta_i,theta_s,phi_s\n1,2,3\n4,-95,6\n7,8,9\n10,11,12\n",
            "theta_i,theta_s,phi_s\n1,2,3\n4,5,6\n7,8,1e400\n10,11,12\n",
            "theta_i,theta_s,phi_s\n1,2,3\n4,5,6\n7,8,9\n10,11,\n",
            "theta_i,theta_s,phi_s\n# only comments\n\n#\n\n# and blank lines\n\n",
        ];
        for body in bodies {
            let serial = serial_reference(body.as_bytes(), "b.csv");
            for chunk in [1, 2, 3, 5, 8, 13, 21, 64] {
                let chunked = geometries_from_bytes(body.as_bytes(), "b.csv".into(), chunk);
                match (&chunked, &serial) {
                    (Ok(a), Ok(b)) => assert_eq!(bits(a), bits(b), "{body:?} in chunks of {chunk}"),
                    _ => assert_eq!(chunked, serial, "{body:?} in chunks of {chunk}"),
                }
            }
        }
        // The plain bodies are taken by the parallel path itself.
        let plain = bodies[2].as_bytes();
        let (table, rdr) = Table::open(plain, String::new()).unwrap();
        let start = rdr.position().byte() as usize;
        let cols = table.geometry_columns().unwrap();
        let rows = geometries_parallel(&plain[start..], 3, cols, 4).unwrap();
        assert_eq!(bits(&rows), bits(&serial_reference(plain, "").unwrap()));
    }

    #[test]
    fn errors_name_the_line_of_the_bad_row_after_comments_and_blank_lines() {
        let head = "theta_i,theta_s,phi_s";
        for (body, line) in [
            ("60,10,0\n60,abc,0\n", 3),
            ("60,10,0\n\n# c\n\n60,abc,0\n", 6),
            ("60,10,0\n# c\n60,abc,0", 4),
            ("60,10,0\r\n\r\n# c\r\n60,abc,0\r\n\r\n", 5),
            ("60,10,0\r\n60,abc,0", 3),
            ("# a\n# b\n60,abc,0\n60,10,0\n", 4),
        ] {
            let sep = if body.contains('\r') { "\r\n" } else { "\n" };
            let text = format!("{head}{sep}{body}");
            let e = serial_reference(text.as_bytes(), "g.csv").unwrap_err();
            assert!(
                e.to_string()
                    .contains(&format!("line {line}, column 'theta_s'")),
                "{body:?}: {e}"
            );
            let path = temp_file("lines.csv", text.as_bytes());
            let e = read_geometries(&path).unwrap_err();
            std::fs::remove_file(&path).unwrap();
            assert!(
                e.to_string().contains(&format!("line {line},")),
                "{body:?}: {e}"
            );
        }
        // Measured data the same way.
        let text = "theta_i,theta_s,phi_s,brdf\n60,10,0,0.1\n# x\n\n60,20,0,zz\n";
        let e = parse_measured(text, "m.csv", Polarization::Unpolarized).unwrap_err();
        assert!(e.to_string().contains("line 5"), "{e}");
    }
}
