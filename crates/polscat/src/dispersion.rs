//! Optical constants and colour-dependent scalars as functions of the vacuum wavelength
//! `λ` (µm), THEORY.md Sec. 14, and their model-file forms (CONTRACT.md, "Wavelength,
//! dispersion, films, shadowing").
//!
//! A value is one of
//!
//! * a number: `n = 1.5` — the same at every wavelength;
//! * a table: `n = { table = "binder.csv" }` — a CSV file (path relative to the model
//!   file) with a header row and columns `wavelength,n` or `wavelength,n,k` for an index,
//!   `wavelength,value` for a scalar; wavelengths strictly increasing; linear
//!   interpolation between rows and no extrapolation (a wavelength outside the table is an
//!   error naming the file);
//! * Cauchy: `n = { cauchy = [A, B, C] }` — `n = A + B/λ² + C/λ⁴` (one to three
//!   coefficients, B in µm², C in µm⁴);
//! * Sellmeier: `n = { sellmeier = { B = [B1, B2, B3], C = [C1, C2, C3] } }` —
//!   `n² = 1 + Σ B_j λ²/(λ² − C_j)` (C in µm²; any equal number of terms).
//!
//! Everything here is evaluated once per wavelength, when a model is prepared for it;
//! evaluating a model across a scan does not touch it.

use crate::polar::{Complex, Film};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The default vacuum wavelength, µm (a HeNe laser, as in the paper's measurements).
pub const DEFAULT_WAVELENGTH: f64 = 0.633;

/// The accepted wavelengths, µm: `WAVELENGTH_MIN ≤ λ ≤ WAVELENGTH_MAX`.
pub const WAVELENGTH_MIN: f64 = 1e-3;
/// See [`WAVELENGTH_MIN`].
pub const WAVELENGTH_MAX: f64 = 1e3;

/// An error of a value's model-file form, or of evaluating it, naming the key (dotted for
/// nested keys, e.g. `films[1].n`) and, for tables, the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key '{key}': {message}")]
pub struct ValueError {
    /// The key whose value is wrong.
    pub key: String,
    /// What is wrong and what is valid (names the file for tables).
    pub message: String,
}

impl ValueError {
    fn new(key: &str, message: impl Into<String>) -> Self {
        ValueError {
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// A table of values against wavelength read from a CSV file.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// The file, as named in errors.
    file: String,
    /// Column names after `wavelength`.
    names: Vec<String>,
    /// Strictly increasing wavelengths, µm.
    wavelengths: Vec<f64>,
    /// One vector per value column.
    columns: Vec<Vec<f64>>,
}

/// A table error's "row N" of CSV text (header row 1) as the inline table's "row N − 1".
fn renumber_rows(message: &str) -> String {
    let Some((before, after)) = message.split_once(": row ") else {
        return message.to_string();
    };
    let digits: String = after.chars().take_while(char::is_ascii_digit).collect();
    match digits.parse::<usize>() {
        Ok(n) => format!("{before}: row {}{}", n - 1, &after[digits.len()..]),
        Err(_) => message.to_string(),
    }
}

impl Table {
    /// Reads a table: a header row whose first column is `wavelength`, then rows of
    /// numbers with strictly increasing wavelengths in µm.
    ///
    /// # Errors
    /// A message naming the file (and row) when it cannot be read or is malformed.
    pub fn read(path: &Path) -> Result<Self, String> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read the table {file}: {e}"))?;
        Self::parse(&text, &file)
    }

    /// Parses the text of a table file; `file` names it in errors.
    ///
    /// # Errors
    /// A message naming the file (and row) when the text is malformed.
    pub fn parse(text: &str, file: &str) -> Result<Self, String> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let header = reader
            .headers()
            .map_err(|e| format!("{file}: {e}"))?
            .clone();
        let names: Vec<String> = header.iter().map(str::to_string).collect();
        if names.first().map(String::as_str) != Some("wavelength") || names.len() < 2 {
            return Err(format!(
                "{file}: the first row must name the columns, starting with 'wavelength' \
                 (µm) and at least one value column, got '{}'",
                names.join(",")
            ));
        }
        let mut wavelengths = Vec::new();
        let mut columns = vec![Vec::new(); names.len() - 1];
        for (i, record) in reader.records().enumerate() {
            // Row numbers as a reader counts them: the header is row 1.
            let row = i + 2;
            let record = record.map_err(|e| format!("{file}: row {row}: {e}"))?;
            if record.len() != names.len() {
                return Err(format!(
                    "{file}: row {row}: {} fields, the header has {}",
                    record.len(),
                    names.len()
                ));
            }
            let mut values = record.iter().zip(&names).map(|(field, name)| {
                field
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        format!("{file}: row {row}: {name} '{field}' is not a finite number")
                    })
            });
            let lambda = values.next().expect("the header has a wavelength")?;
            if lambda <= 0.0 {
                return Err(format!(
                    "{file}: row {row}: wavelength {lambda} must be positive (µm)"
                ));
            }
            if let Some(&last) = wavelengths.last() {
                if lambda <= last {
                    return Err(format!(
                        "{file}: row {row}: wavelengths must increase strictly ({lambda} after {last})"
                    ));
                }
            }
            wavelengths.push(lambda);
            for (column, value) in columns.iter_mut().zip(values) {
                column.push(value?);
            }
        }
        if wavelengths.is_empty() {
            return Err(format!("{file}: the table has no rows"));
        }
        Ok(Table {
            file: file.to_string(),
            names: names[1..].to_vec(),
            wavelengths,
            columns,
        })
    }

    /// A table written in the model file, `{ table = [[λ, v…], …] }`: rows of numbers, the
    /// wavelength (µm, strictly increasing) first, then the value (`[λ, n]` or
    /// `[λ, n, k]` for an index). It is named after `key` in errors.
    ///
    /// # Errors
    /// A message naming the key and the row (1-based) when a row is malformed.
    fn inline(rows: &[toml::Value], key: &str, columns: Columns) -> Result<Self, String> {
        let file = format!("the inline table of {key}");
        let mut text = String::new();
        for (i, row) in rows.iter().enumerate() {
            let cells: Option<Vec<f64>> = row
                .as_array()
                .map(|r| r.iter().map(number).collect::<Option<Vec<f64>>>())
                .unwrap_or(None);
            let Some(cells) = cells else {
                return Err(format!(
                    "{file}: row {}: expected an array of numbers [wavelength, value]",
                    i + 1
                ));
            };
            if i == 0 {
                let header = match (columns, cells.len()) {
                    (Columns::Index, 2) => "wavelength,n",
                    (Columns::Index, 3) => "wavelength,n,k",
                    (Columns::Index, _) => {
                        return Err(format!(
                            "{file}: rows are [wavelength, n] or [wavelength, n, k]"
                        ))
                    }
                    (Columns::Scalar, 2) => "wavelength,value",
                    (Columns::Scalar, _) => {
                        return Err(format!("{file}: rows are [wavelength, value]"))
                    }
                };
                text.push_str(header);
                text.push('\n');
            }
            let line: Vec<String> = cells.iter().map(|x| format!("{x:e}")).collect();
            text.push_str(&line.join(","));
            text.push('\n');
        }
        if rows.is_empty() {
            return Err(format!("{file}: the table has no rows"));
        }
        // Row numbers of the parsed text count the header as row 1; the inline rows from 1.
        Table::parse(&text, &file).map_err(|m| renumber_rows(&m))
    }

    /// The file, as named in errors.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The value column names (after `wavelength`).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The range of wavelengths covered, µm.
    pub fn range(&self) -> (f64, f64) {
        (
            self.wavelengths[0],
            self.wavelengths[self.wavelengths.len() - 1],
        )
    }

    /// Column `column` linearly interpolated at `λ`.
    ///
    /// # Errors
    /// A message naming the file when `λ` lies outside the table.
    pub fn value(&self, column: usize, lambda: f64) -> Result<f64, String> {
        let (lo, hi) = self.range();
        if !(lambda >= lo && lambda <= hi) {
            return Err(format!(
                "wavelength {lambda} µm is outside the table {} ({lo} to {hi} µm)",
                self.file
            ));
        }
        let w = &self.wavelengths;
        let y = &self.columns[column];
        // The first row at or beyond λ.
        let j = w.partition_point(|&x| x < lambda);
        if w[j] == lambda {
            return Ok(y[j]);
        }
        let f = (lambda - w[j - 1]) / (w[j] - w[j - 1]);
        Ok(y[j - 1] + f * (y[j] - y[j - 1]))
    }
}

/// A real quantity as a function of vacuum wavelength.
#[derive(Clone, Debug, PartialEq)]
pub enum Spectrum {
    /// The same at every wavelength.
    Constant(f64),
    /// A column of a table, linearly interpolated.
    Table {
        /// The table (shared by the `n` and `k` columns of one file).
        table: Arc<Table>,
        /// Which value column.
        column: usize,
    },
    /// `n = Σ_j c_j / λ^{2j}` (`A + B/λ² + C/λ⁴`).
    Cauchy(Vec<f64>),
    /// `n² = 1 + Σ B_j λ²/(λ² − C_j)`, `C_j` in µm².
    Sellmeier {
        /// Oscillator strengths `B_j`.
        b: Vec<f64>,
        /// Squared resonance wavelengths `C_j`, µm².
        c: Vec<f64>,
    },
}

impl Spectrum {
    /// The value at vacuum wavelength `λ` (µm).
    ///
    /// # Errors
    /// A message when `λ` lies outside a table (naming the file) or a Sellmeier `n²` is
    /// not positive there.
    pub fn at(&self, lambda: f64) -> Result<f64, String> {
        match self {
            Spectrum::Constant(x) => Ok(*x),
            Spectrum::Table { table, column } => table.value(*column, lambda),
            Spectrum::Cauchy(coefficients) => {
                let inv2 = 1.0 / (lambda * lambda);
                // Horner in 1/λ².
                Ok(coefficients.iter().rev().fold(0.0, |acc, c| acc * inv2 + c))
            }
            Spectrum::Sellmeier { b, c } => {
                let l2 = lambda * lambda;
                let n2 = 1.0 + b.iter().zip(c).map(|(b, c)| b * l2 / (l2 - c)).sum::<f64>();
                if n2 > 0.0 && n2.is_finite() {
                    Ok(n2.sqrt())
                } else {
                    Err(format!(
                        "the Sellmeier formula gives n² = {n2} at {lambda} µm (a resonance?)"
                    ))
                }
            }
        }
    }

    /// [`Spectrum::at`] with the error naming `key`.
    ///
    /// # Errors
    /// As [`Spectrum::at`], as a [`ValueError`].
    pub fn value_at(&self, key: &str, lambda: f64) -> Result<f64, ValueError> {
        self.at(lambda).map_err(|m| ValueError::new(key, m))
    }

    /// Whether the value is the same at every wavelength.
    pub fn is_constant(&self) -> bool {
        matches!(self, Spectrum::Constant(_))
    }
}

impl fmt::Display for Spectrum {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Spectrum::Constant(x) => write!(f, "{x}"),
            Spectrum::Table { table, column } => {
                write!(
                    f,
                    "{{ table = \"{}\" }} (column {})",
                    table.file, table.names[*column]
                )
            }
            Spectrum::Cauchy(c) => write!(f, "{{ cauchy = {c:?} }}"),
            Spectrum::Sellmeier { b, c } => {
                write!(f, "{{ sellmeier = {{ B = {b:?}, C = {c:?} }} }}")
            }
        }
    }
}

/// A complex refractive index `n + ik` as a function of wavelength.
#[derive(Clone, Debug, PartialEq)]
pub struct IndexSpectrum {
    /// The real part.
    pub n: Spectrum,
    /// The extinction coefficient.
    pub k: Spectrum,
}

impl IndexSpectrum {
    /// A constant index `n + ik`.
    pub fn constant(n: f64, k: f64) -> Self {
        IndexSpectrum {
            n: Spectrum::Constant(n),
            k: Spectrum::Constant(k),
        }
    }

    /// `n + ik` at `λ` (µm).
    ///
    /// # Errors
    /// As [`Spectrum::at`].
    pub fn at(&self, lambda: f64) -> Result<Complex, String> {
        Ok(Complex::new(self.n.at(lambda)?, self.k.at(lambda)?))
    }

    /// Whether the index is the same at every wavelength.
    pub fn is_constant(&self) -> bool {
        self.n.is_constant() && self.k.is_constant()
    }
}

/// How to find the files a model names: tables are relative to the model file's directory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FileContext {
    /// The directory of the model file (`None`: the current directory).
    pub base: Option<PathBuf>,
}

impl FileContext {
    /// The context of a model file at `path`.
    pub fn of_model_file(path: &Path) -> Self {
        FileContext {
            base: path.parent().map(Path::to_path_buf),
        }
    }

    fn resolve(&self, file: &str) -> PathBuf {
        match &self.base {
            Some(dir) if Path::new(file).is_relative() => dir.join(file),
            _ => PathBuf::from(file),
        }
    }
}

fn number(value: &toml::Value) -> Option<f64> {
    match value {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn numbers(value: &toml::Value, key: &str, what: &str) -> Result<Vec<f64>, ValueError> {
    let toml::Value::Array(items) = value else {
        return Err(ValueError::new(
            key,
            format!("{what} must be an array of numbers"),
        ));
    };
    items
        .iter()
        .map(|v| {
            number(v).filter(|x| x.is_finite()).ok_or_else(|| {
                ValueError::new(key, format!("{what} must hold finite numbers, got {v}"))
            })
        })
        .collect()
}

/// What a table of a value must contain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Columns {
    /// `wavelength,n` or `wavelength,n,k`.
    Index,
    /// `wavelength,value` (or `wavelength,KEY`).
    Scalar,
}

const FORMS: &str = "a number, { table = \"file.csv\" }, { cauchy = [A, B, C] } or \
                     { sellmeier = { B = [...], C = [...] } }";

/// Parses one of the dispersion forms; tables are checked for the columns `columns` asks.
fn parse_spectrum(
    value: &toml::Value,
    key: &str,
    files: &FileContext,
    columns: Columns,
) -> Result<(Spectrum, Option<Spectrum>), ValueError> {
    if let Some(x) = number(value) {
        return Ok((Spectrum::Constant(x), None));
    }
    let toml::Value::Table(form) = value else {
        return Err(ValueError::new(
            key,
            format!("expected {FORMS}, got {}", value.type_str()),
        ));
    };
    let mut entries = form.iter();
    let (Some((kind, body)), None) = (entries.next(), entries.next()) else {
        return Err(ValueError::new(
            key,
            format!("expected exactly one of table, cauchy, sellmeier: {FORMS}"),
        ));
    };
    match kind.as_str() {
        "table" => {
            let table = match body {
                toml::Value::String(file) => Table::read(&files.resolve(file)),
                toml::Value::Array(rows) => Table::inline(rows, key, columns),
                _ => Err(
                    "table must name a CSV file, e.g. { table = \"n.csv\" }, or list its \
                     rows, e.g. { table = [[0.4, 0.9], [0.7, 0.95]] }"
                        .to_string(),
                ),
            }
            .map_err(|m| ValueError::new(key, m))?;
            let names: Vec<String> = table.names().to_vec();
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            let leaf = key.rsplit('.').next().unwrap_or(key);
            match columns {
                Columns::Index => {
                    if !(names == ["n"] || names == ["n", "k"]) {
                        return Err(ValueError::new(key, format!(
                            "the table {} must have columns wavelength,n or wavelength,n,k, got wavelength,{}",
                            table.file(),
                            names.join(",")
                        )));
                    }
                    let table = Arc::new(table);
                    let k = (names.len() == 2).then(|| Spectrum::Table {
                        table: table.clone(),
                        column: 1,
                    });
                    Ok((Spectrum::Table { table, column: 0 }, k))
                }
                Columns::Scalar => {
                    if !(names.len() == 1 && (names[0] == "value" || names[0] == leaf)) {
                        return Err(ValueError::new(
                            key,
                            format!(
                            "the table {} must have columns wavelength,value, got wavelength,{}",
                            table.file(),
                            names.join(",")
                        ),
                        ));
                    }
                    Ok((
                        Spectrum::Table {
                            table: Arc::new(table),
                            column: 0,
                        },
                        None,
                    ))
                }
            }
        }
        "cauchy" => {
            let c = numbers(body, key, "cauchy")?;
            if c.is_empty() || c.len() > 3 {
                return Err(ValueError::new(
                    key,
                    format!(
                        "cauchy takes 1 to 3 coefficients [A, B, C], got {}",
                        c.len()
                    ),
                ));
            }
            Ok((Spectrum::Cauchy(c), None))
        }
        "sellmeier" => {
            let toml::Value::Table(t) = body else {
                return Err(ValueError::new(
                    key,
                    "sellmeier must be a table { B = [...], C = [...] }",
                ));
            };
            if let Some(other) = t.keys().find(|k| *k != "B" && *k != "C") {
                return Err(ValueError::new(
                    key,
                    format!("sellmeier has only B and C, got '{other}'"),
                ));
            }
            let get = |name: &str| {
                t.get(name)
                    .ok_or_else(|| ValueError::new(key, format!("sellmeier needs {name} = [...]")))
                    .and_then(|v| numbers(v, key, &format!("sellmeier.{name}")))
            };
            let (b, c) = (get("B")?, get("C")?);
            if b.len() != c.len() || b.is_empty() {
                return Err(ValueError::new(
                    key,
                    format!(
                        "sellmeier needs as many C as B terms, at least one (got {} and {})",
                        b.len(),
                        c.len()
                    ),
                ));
            }
            if let Some(bad) = c.iter().find(|c| **c < 0.0) {
                return Err(ValueError::new(
                    key,
                    format!("sellmeier C (µm²) must be ≥ 0, got {bad}"),
                ));
            }
            Ok((Spectrum::Sellmeier { b, c }, None))
        }
        other => Err(ValueError::new(
            key,
            format!("unknown form '{other}'; expected {FORMS}"),
        )),
    }
}

/// Parses a refractive index from the value of `n` and, if given, of `k` (keys named
/// `n_key`, `k_key` in errors): `n` in any form of the module docs, a table with a `k`
/// column supplying `k` too; `k` a number or a `wavelength,value` table (default 0).
///
/// # Errors
/// [`ValueError`] naming the key, and the file for tables.
///
/// # Examples
/// ```
/// use polscat::dispersion::{parse_index, FileContext};
/// let n: toml::Value = toml::from_str::<toml::Table>("n = { cauchy = [1.5, 0.004] }")
///     .unwrap()["n"].clone();
/// let index = parse_index(&n, "n", None, "k", &FileContext::default()).unwrap();
/// assert!((index.at(0.5).unwrap().re - 1.516).abs() < 1e-12);
/// ```
pub fn parse_index(
    n: &toml::Value,
    n_key: &str,
    k: Option<&toml::Value>,
    k_key: &str,
    files: &FileContext,
) -> Result<IndexSpectrum, ValueError> {
    let (n_spectrum, k_from_table) = parse_spectrum(n, n_key, files, Columns::Index)?;
    let k_spectrum = match (k, k_from_table) {
        (Some(_), Some(Spectrum::Table { table, .. })) => {
            return Err(ValueError::new(
                k_key,
                format!(
                    "k is given twice: by the k column of {} and by this key",
                    table.file()
                ),
            ))
        }
        (Some(k), _) => parse_scalar(k, k_key, files)?,
        (None, Some(k)) => k,
        (None, None) => Spectrum::Constant(0.0),
    };
    Ok(IndexSpectrum {
        n: n_spectrum,
        k: k_spectrum,
    })
}

/// Parses a colour-dependent scalar (`reflectance`, `albedo`, `substrate`, `k`): a number
/// or any form of the module docs, tables with columns `wavelength,value`.
///
/// # Errors
/// [`ValueError`] naming the key, and the file for tables.
pub fn parse_scalar(
    value: &toml::Value,
    key: &str,
    files: &FileContext,
) -> Result<Spectrum, ValueError> {
    parse_spectrum(value, key, files, Columns::Scalar).map(|(s, _)| s)
}

/// Checks a top-level `wavelength` (µm).
///
/// # Errors
/// [`ValueError`] for a non-number or one outside `[WAVELENGTH_MIN, WAVELENGTH_MAX]`.
pub fn parse_wavelength(value: &toml::Value, key: &str) -> Result<f64, ValueError> {
    match number(value) {
        Some(x) if (WAVELENGTH_MIN..=WAVELENGTH_MAX).contains(&x) => Ok(x),
        Some(x) => Err(ValueError::new(key, format!(
            "wavelength must satisfy {WAVELENGTH_MIN:e} ≤ wavelength ≤ {WAVELENGTH_MAX:e} (µm), got {x}"
        ))),
        None => Err(ValueError::new(key, format!("expected a number (µm), got {}", value.type_str()))),
    }
}

/// One film of a `films = [...]` list: its index and thickness (µm).
#[derive(Clone, Debug, PartialEq)]
pub struct FilmSpec {
    /// Complex index as a function of wavelength.
    pub index: IndexSpectrum,
    /// Thickness, µm.
    pub thickness: f64,
}

/// The films of a `films = [...]` list (as grown on the binder) at one wavelength.
///
/// # Errors
/// [`ValueError`] naming `KEY[i].n` (or `.k`) when an index is outside a table or
/// unphysical (`n ≤ 0`, `k < 0`).
pub fn films_at(films: &[FilmSpec], key: &str, lambda: f64) -> Result<Vec<Film>, ValueError> {
    films
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let n_key = format!("{key}[{i}].n");
            let k_key = format!("{key}[{i}].k");
            let n = f.index.n.value_at(&n_key, lambda)?;
            let k = f.index.k.value_at(&k_key, lambda)?;
            if n.is_nan() || n <= 0.0 {
                return Err(ValueError::new(
                    &n_key,
                    format!("n must be > 0, got {n} at {lambda} µm"),
                ));
            }
            if k.is_nan() || k < 0.0 {
                return Err(ValueError::new(
                    &k_key,
                    format!("k must be ≥ 0, got {k} at {lambda} µm"),
                ));
            }
            Ok(Film {
                n: Complex::new(n, k),
                thickness: f.thickness,
            })
        })
        .collect()
}

/// The largest film thickness accepted, µm.
pub const MAX_FILM_THICKNESS: f64 = 1e6;

/// Parses `films = [ { n = …, k = …, thickness = … }, … ]` (as grown on the binder; `n`,
/// `k` in any form of the module docs, `thickness` in µm, `0 ≤ thickness ≤ 1e6`).
///
/// # Errors
/// [`ValueError`] naming `KEY[i].FIELD`.
pub fn parse_films(
    value: &toml::Value,
    key: &str,
    files: &FileContext,
) -> Result<Vec<FilmSpec>, ValueError> {
    let toml::Value::Array(items) = value else {
        return Err(ValueError::new(
            key,
            format!(
                "expected an array of films [{{ n = 1.38, thickness = 0.1 }}, …], got {}",
                value.type_str()
            ),
        ));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let here = |field: &str| format!("{key}[{i}].{field}");
            let toml::Value::Table(t) = item else {
                return Err(ValueError::new(&format!("{key}[{i}]"), format!(
                    "a film is a table {{ n = …, k = …, thickness = … }}, got {}",
                    item.type_str()
                )));
            };
            if let Some(other) = t.keys().find(|k| !["n", "k", "thickness"].contains(&k.as_str())) {
                return Err(ValueError::new(&here(other), "unknown key; a film has n, k and thickness"));
            }
            let n = t
                .get("n")
                .ok_or_else(|| ValueError::new(&here("n"), "missing; a film needs n and thickness"))?;
            let index = parse_index(n, &here("n"), t.get("k"), &here("k"), files)?;
            let thickness = t
                .get("thickness")
                .ok_or_else(|| ValueError::new(&here("thickness"), "missing; a film needs n and thickness (µm)"))
                .and_then(|v| {
                    number(v).ok_or_else(|| ValueError::new(&here("thickness"), format!("expected a number (µm), got {}", v.type_str())))
                })?;
            if !(0.0..=MAX_FILM_THICKNESS).contains(&thickness) {
                return Err(ValueError::new(&here("thickness"), format!(
                    "thickness must satisfy 0 ≤ thickness ≤ {MAX_FILM_THICKNESS:e} (µm), got {thickness}"
                )));
            }
            Ok(FilmSpec { index, thickness })
        })
        .collect()
}

#[cfg(test)]
mod tests;
