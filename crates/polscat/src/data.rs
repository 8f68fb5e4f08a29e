//! Reading geometry lists and measured data (CSV, as CONTRACT.md describes).
//!
//! Both kinds of file have a header with `theta_i,theta_s,phi_s` (degrees), and may have a
//! `wavelength` column (µm) giving the vacuum wavelength of each row. A measured-data
//! file may add any of `brdf`, `eta` (degrees), `dop`, `docp` and the Mueller elements
//! `m00 … m33`, each optionally with an uncertainty column of the same name plus `_err`
//! (one standard deviation), an optional `polarization` column naming the incident
//! state, and an optional `basis` column naming the polarization basis of the row's
//! Mueller elements and states (`psps`, `xyxy` or `plane`, THEORY.md Sec. 12). Other columns are ignored; lines starting with `#` are comments; an empty cell
//! means "not measured at this point".

use crate::geometry::{Geometry, GeometryError, Mode};
use crate::polar::{Basis, Polarization};
use std::fmt;
use std::path::Path;

mod geometries;
use geometries::record_line;
pub use geometries::{read_geometries, PARALLEL_MIN_BYTES};

/// The error of reading a geometry or data file: it names the file, and the line and
/// column where there is one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {message}")]
pub struct DataError {
    /// File name.
    pub origin: String,
    /// What is wrong, and where.
    pub message: String,
}

/// A measurable quantity of a scattered beam.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// BRDF for the incident polarization with no analyzer (sr⁻¹).
    Brdf,
    /// Principal angle of polarization (degrees).
    Eta,
    /// Degree of polarization.
    Dop,
    /// Degree of circular polarization.
    Docp,
    /// Mueller-matrix element `m_rc` (sr⁻¹).
    Mueller(usize, usize),
}

impl Quantity {
    /// Every quantity, in column order.
    pub fn all() -> Vec<Quantity> {
        let mut v = vec![Quantity::Brdf, Quantity::Eta, Quantity::Dop, Quantity::Docp];
        v.extend((0..16).map(|i| Quantity::Mueller(i / 4, i % 4)));
        v
    }

    /// The column name.
    pub fn column(&self) -> String {
        match self {
            Quantity::Brdf => "brdf".into(),
            Quantity::Eta => "eta".into(),
            Quantity::Dop => "dop".into(),
            Quantity::Docp => "docp".into(),
            Quantity::Mueller(r, c) => format!("m{r}{c}"),
        }
    }
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.column())
    }
}

/// One geometry as written in a file, in degrees, with its validated form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometryRow {
    /// θi as written (degrees).
    pub theta_i: f64,
    /// θs as written (degrees; negative is the signed in-plane convention).
    pub theta_s: f64,
    /// φs as written (degrees).
    pub phi_s: f64,
    /// The validated geometry.
    pub geometry: Geometry,
    /// The vacuum wavelength of the row (µm), when the file has a `wavelength` column
    /// with a value in this row: the model is evaluated at it, overriding the model
    /// file's `wavelength` and any `--wavelength`.
    pub wavelength: Option<f64>,
}

impl GeometryRow {
    /// A row from angles in degrees, validated as [`Geometry::from_degrees`].
    ///
    /// # Errors
    /// [`GeometryError`] for angles outside the domain.
    pub fn from_degrees(theta_i: f64, theta_s: f64, phi_s: f64) -> Result<Self, GeometryError> {
        Ok(GeometryRow {
            theta_i,
            theta_s,
            phi_s,
            geometry: Geometry::from_degrees(theta_i, theta_s, phi_s)?,
            wavelength: None,
        })
    }

    /// The same row at the vacuum wavelength `wavelength` (µm; `None`: the model's).
    pub fn with_wavelength(self, wavelength: Option<f64>) -> Self {
        GeometryRow { wavelength, ..self }
    }

    /// The angles as evaluated, in degrees: `(θi, |θs|, φs)` with `φs + 180°` for a negative
    /// written `θs`.
    pub fn evaluated_degrees(&self) -> (f64, f64, f64) {
        if self.theta_s < 0.0 {
            (self.theta_i, -self.theta_s, self.phi_s + 180.0)
        } else {
            (self.theta_i, self.theta_s, self.phi_s)
        }
    }

    /// The signed in-plane scattering angle: `θs` on the specular side (`cos φs > 0`),
    /// `−θs` on the source side. Useful for plotting in-plane scans.
    pub fn signed_theta_s(&self) -> f64 {
        let t = self.geometry.theta_s.to_degrees();
        if self.geometry.phi_s.cos() < 0.0 {
            -t
        } else {
            t
        }
    }
}

/// One measured value with its optional standard uncertainty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// What was measured.
    pub quantity: Quantity,
    /// The value.
    pub value: f64,
    /// One standard deviation, if the file gives it.
    pub err: Option<f64>,
}

/// One row of measured data.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasuredPoint {
    /// Where.
    pub row: GeometryRow,
    /// Incident polarization state of the row, in the row's basis.
    pub polarization: Polarization,
    /// The polarization basis of the row's Mueller elements, incident state and measured
    /// polarization (THEORY.md Sec. 12), when the file has a `basis` column with a value
    /// in this row; otherwise the fit's or plot's default applies.
    pub basis: Option<Basis>,
    /// The line of the file the row is on (1-based; 0 for data not read from a file).
    pub line: u64,
    /// The quantities measured there.
    pub observations: Vec<Observation>,
}

/// A measured data set.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasuredData {
    /// The file it came from.
    pub origin: String,
    /// The quantity columns present, in file order.
    pub quantities: Vec<Quantity>,
    /// The rows.
    pub points: Vec<MeasuredPoint>,
}

impl MeasuredData {
    /// Checks that the basis of every row (its `basis` column, or `default`) is defined at
    /// its geometry for a model of `mode` (THEORY.md Sec. 12).
    ///
    /// # Errors
    /// [`DataError`] naming the line of the first row where it is not (`plane` at exact
    /// forward or back scattering).
    pub fn check_basis(&self, default: Basis, mode: Mode) -> Result<(), DataError> {
        for p in &self.points {
            if let Err(e) = p.basis.unwrap_or(default).change(&p.row.geometry, mode) {
                return Err(DataError {
                    origin: self.origin.clone(),
                    message: format!("line {}: {e}", p.line),
                });
            }
        }
        Ok(())
    }
}

struct Table {
    origin: String,
    headers: Vec<String>,
    /// The `wavelength` column, if there is one.
    wavelength: Option<usize>,
    rows: Vec<(u64, csv::StringRecord)>,
}

impl Table {
    fn read(path: &Path) -> Result<Table, DataError> {
        let origin = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| DataError {
            origin: origin.clone(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_bytes(&bytes, origin)
    }

    /// The header of a CSV stream, and the reader positioned at its first record.
    fn open<R: std::io::Read>(
        reader: R,
        origin: String,
    ) -> Result<(Table, csv::Reader<R>), DataError> {
        let mut rdr = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .flexible(false)
            .buffer_capacity(1 << 16)
            .from_reader(reader);
        let headers: Vec<String> = match rdr.headers() {
            Ok(h) => h.iter().map(str::to_string).collect(),
            Err(e) => {
                return Err(DataError {
                    origin,
                    message: format!("cannot read the header: {e}"),
                })
            }
        };
        let wavelength = headers.iter().position(|h| h == "wavelength");
        let table = Table {
            origin,
            headers,
            wavelength,
            rows: Vec::new(),
        };
        Ok((table, rdr))
    }

    /// Reads the next record into `rec`; `Ok(false)` at the end.
    fn next_record<R: std::io::Read>(
        &self,
        rdr: &mut csv::Reader<R>,
        rec: &mut csv::StringRecord,
    ) -> Result<bool, DataError> {
        rdr.read_record(rec).map_err(|e| self.err(format!("{e}")))
    }

    fn from_bytes(bytes: &[u8], origin: String) -> Result<Table, DataError> {
        let (mut table, mut rdr) = Self::open(bytes, origin)?;
        let mut rec = csv::StringRecord::new();
        while table.next_record(&mut rdr, &mut rec)? {
            table.rows.push((record_line(&rdr, bytes), rec.clone()));
        }
        Ok(table)
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    fn err(&self, message: String) -> DataError {
        DataError {
            origin: self.origin.clone(),
            message,
        }
    }

    fn geometry_columns(&self) -> Result<[usize; 3], DataError> {
        let names = ["theta_i", "theta_s", "phi_s"];
        let found: Vec<Option<usize>> = names.iter().map(|n| self.column(n)).collect();
        let missing: Vec<&str> = names
            .iter()
            .zip(&found)
            .filter(|(_, f)| f.is_none())
            .map(|(n, _)| *n)
            .collect();
        if !missing.is_empty() {
            return Err(self.err(format!(
                "missing column(s) {} (the header must contain theta_i,theta_s,phi_s)",
                missing.join(", ")
            )));
        }
        Ok([found[0].unwrap(), found[1].unwrap(), found[2].unwrap()])
    }

    fn number(
        &self,
        line: u64,
        rec: &csv::StringRecord,
        col: usize,
    ) -> Result<Option<f64>, DataError> {
        let cell = rec.get(col).unwrap_or("");
        if cell.is_empty() {
            return Ok(None);
        }
        match cell.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(self.err(format!(
                "line {line}, column '{}': '{cell}' is not a finite number",
                self.headers[col]
            ))),
        }
    }

    fn geometry(
        &self,
        line: u64,
        rec: &csv::StringRecord,
        cols: [usize; 3],
    ) -> Result<GeometryRow, DataError> {
        let mut v = [0.0; 3];
        for (slot, &c) in v.iter_mut().zip(&cols) {
            *slot = self.number(line, rec, c)?.ok_or_else(|| {
                self.err(format!(
                    "line {line}, column '{}': empty cell",
                    self.headers[c]
                ))
            })?;
        }
        let row = GeometryRow::from_degrees(v[0], v[1], v[2]).map_err(|e| {
            let col = match e {
                GeometryError::Incidence(_) => "theta_i",
                _ => "theta_s",
            };
            self.err(format!("line {line}, column '{col}': {e}"))
        })?;
        let wavelength = match self.wavelength {
            Some(c) => match self.number(line, rec, c)? {
                Some(w) => Some(
                    crate::dispersion::parse_wavelength(&toml::Value::Float(w), "wavelength")
                        .map_err(|e| {
                            self.err(format!("line {line}, column 'wavelength': {}", e.message))
                        })?,
                ),
                None => None,
            },
            None => None,
        };
        Ok(row.with_wavelength(wavelength))
    }
}

/// A selection of the rows of a measured-data file by the value of one of its other
/// columns, written `COLUMN=VALUE` (e.g. `wavelength=0.633`): a row is kept when that
/// cell is a number equal to `VALUE` to 1e-9 relative (so `0.633` matches `0.6330`).
///
/// A file that holds several measurements side by side — the same geometries at several
/// wavelengths, say — is fitted or plotted one measurement at a time this way.
#[derive(Clone, Debug, PartialEq)]
pub struct RowFilter {
    /// The column's name as in the header.
    pub column: String,
    /// The value a kept row has in that column.
    pub value: f64,
}

impl RowFilter {
    /// Whether `x` counts as equal to the selected value.
    pub fn matches(&self, x: f64) -> bool {
        (x - self.value).abs() <= 1e-9 * self.value.abs().max(x.abs()).max(1e-300)
    }
}

impl std::str::FromStr for RowFilter {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (column, value) = s
            .split_once('=')
            .ok_or_else(|| format!("'{s}': expected COLUMN=VALUE, e.g. wavelength=0.633"))?;
        let column = column.trim();
        if column.is_empty() {
            return Err(format!("'{s}': the column name is empty"));
        }
        let value: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| format!("'{s}': '{}' is not a finite number", value.trim()))?;
        Ok(RowFilter {
            column: column.to_string(),
            value,
        })
    }
}

impl fmt::Display for RowFilter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.column, self.value)
    }
}

/// Reads a measured-data file. `default_polarization` applies to rows without a
/// `polarization` column (CONTRACT.md: default 45°).
///
/// # Errors
/// [`DataError`] for missing geometry columns, no quantity column, non-numeric cells,
/// negative or zero uncertainties, angles out of range, or an unknown polarization or
/// basis.
pub fn read_measured(
    path: &Path,
    default_polarization: Polarization,
) -> Result<MeasuredData, DataError> {
    read_measured_where(path, default_polarization, &[])
}

/// [`read_measured`], keeping only the rows that satisfy every one of `filters`
/// (none: every row).
///
/// # Errors
/// As [`read_measured`]; also a filter naming a column the file does not have (the error
/// lists the columns), a non-numeric cell in a filtered column (its line), and a
/// selection that keeps no row (the error lists the values the column does hold).
pub fn read_measured_where(
    path: &Path,
    default_polarization: Polarization,
    filters: &[RowFilter],
) -> Result<MeasuredData, DataError> {
    let table = Table::read(path)?;
    measured_from_table(table, default_polarization, filters)
}

/// [`read_measured`] from text in memory; `origin` names it in errors.
///
/// # Errors
/// As [`read_measured`].
pub fn parse_measured(
    text: &str,
    origin: &str,
    default_polarization: Polarization,
) -> Result<MeasuredData, DataError> {
    let table = Table::from_bytes(text.as_bytes(), origin.to_string())?;
    measured_from_table(table, default_polarization, &[])
}

/// [`parse_measured`] with row filters, as [`read_measured_where`].
///
/// # Errors
/// As [`read_measured_where`].
pub fn parse_measured_where(
    text: &str,
    origin: &str,
    default_polarization: Polarization,
    filters: &[RowFilter],
) -> Result<MeasuredData, DataError> {
    let table = Table::from_bytes(text.as_bytes(), origin.to_string())?;
    measured_from_table(table, default_polarization, filters)
}

/// The column of each filter, or an error naming the missing one and the columns there are.
fn filter_columns(table: &Table, filters: &[RowFilter]) -> Result<Vec<usize>, DataError> {
    filters
        .iter()
        .map(|f| {
            table.column(&f.column).ok_or_else(|| {
                table.err(format!(
                    "no column '{}' to select rows by ({f}); the columns are {}",
                    f.column,
                    table.headers.join(",")
                ))
            })
        })
        .collect()
}

/// Whether a row passes every filter; a non-numeric cell in a filtered column is an error.
fn row_selected(
    table: &Table,
    line: u64,
    rec: &csv::StringRecord,
    filters: &[RowFilter],
    fcols: &[usize],
) -> Result<bool, DataError> {
    for (f, &c) in filters.iter().zip(fcols) {
        match table.number(line, rec, c)? {
            Some(x) if f.matches(x) => {}
            _ => return Ok(false),
        }
    }
    Ok(true)
}

/// The error of a selection that kept no row: the distinct values of each filtered column.
fn nothing_selected(table: &Table, filters: &[RowFilter], fcols: &[usize]) -> DataError {
    let held: Vec<String> = filters
        .iter()
        .zip(fcols)
        .map(|(f, &c)| {
            let mut values: Vec<String> = Vec::new();
            for (_, rec) in &table.rows {
                let v = rec.get(c).unwrap_or("").to_string();
                if !v.is_empty() && !values.contains(&v) {
                    values.push(v);
                }
            }
            let shown = values.len().min(12);
            let more = if values.len() > shown { ", …" } else { "" };
            format!("'{}' holds {}{more}", f.column, values[..shown].join(", "))
        })
        .collect();
    let sel: Vec<String> = filters.iter().map(|f| f.to_string()).collect();
    table.err(format!(
        "no data row has {}; {}",
        sel.join(" and "),
        held.join("; ")
    ))
}

fn measured_from_table(
    table: Table,
    default_polarization: Polarization,
    filters: &[RowFilter],
) -> Result<MeasuredData, DataError> {
    let cols = table.geometry_columns()?;
    let fcols = filter_columns(&table, filters)?;
    let pol_col = table.column("polarization");
    let basis_col = table.column("basis");
    let mut quantities = Vec::new();
    let mut qcols = Vec::new();
    for q in Quantity::all() {
        if let Some(c) = table.column(&q.column()) {
            quantities.push(q);
            qcols.push((q, c, table.column(&format!("{}_err", q.column()))));
        }
    }
    if quantities.is_empty() {
        return Err(table.err(
            "no measured quantity: expected at least one column of brdf, eta, dop, docp, m00 … m33"
                .into(),
        ));
    }
    let mut points = Vec::with_capacity(table.rows.len());
    for (line, rec) in &table.rows {
        if !row_selected(&table, *line, rec, filters, &fcols)? {
            continue;
        }
        let row = table.geometry(*line, rec, cols)?;
        let polarization = match pol_col {
            Some(c) if !rec.get(c).unwrap_or("").is_empty() => rec[c]
                .parse::<Polarization>()
                .map_err(|e| table.err(format!("line {line}, column 'polarization': {e}")))?,
            _ => default_polarization,
        };
        let basis = match basis_col {
            Some(c) if !rec.get(c).unwrap_or("").trim().is_empty() => Some(
                rec[c]
                    .parse::<Basis>()
                    .map_err(|e| table.err(format!("line {line}, column 'basis': {e}")))?,
            ),
            _ => None,
        };
        let mut observations = Vec::new();
        for &(quantity, c, ec) in &qcols {
            let Some(value) = table.number(*line, rec, c)? else {
                continue;
            };
            let err = match ec {
                Some(ec) => match table.number(*line, rec, ec)? {
                    Some(e) if e > 0.0 => Some(e),
                    Some(e) => {
                        return Err(table.err(format!(
                            "line {line}, column '{}': uncertainty {e} must be positive",
                            table.headers[ec]
                        )))
                    }
                    None => None,
                },
                None => None,
            };
            if quantity == Quantity::Eta && value.abs() > 180.0 {
                return Err(table.err(format!(
                    "line {line}, column 'eta': {value}° is outside [-180°, 180°]"
                )));
            }
            observations.push(Observation {
                quantity,
                value,
                err,
            });
        }
        points.push(MeasuredPoint {
            row,
            polarization,
            basis,
            line: *line,
            observations,
        });
    }
    if points.is_empty() && !filters.is_empty() && !table.rows.is_empty() {
        return Err(nothing_selected(&table, filters, &fcols));
    }
    if points.is_empty() {
        return Err(table.err("no data rows".into()));
    }
    Ok(MeasuredData {
        origin: table.origin,
        quantities,
        points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measured_file_with_errors_and_gaps_is_read() {
        let text = "theta_i,theta_s,phi_s,brdf,brdf_err,eta,wavelength\n60,-30,0,0.1,0.01,,633\n60,30,0,0.2,0.02,85,633\n";
        let d = parse_measured(text, "x.csv", Polarization::Plus45).unwrap();
        assert_eq!(d.quantities, vec![Quantity::Brdf, Quantity::Eta]);
        assert_eq!(d.points[0].observations.len(), 1);
        assert_eq!(d.points[1].observations[1].value, 85.0);
        assert!((d.points[0].row.signed_theta_s() + 30.0).abs() < 1e-12);
    }

    #[test]
    fn a_basis_column_names_each_rows_basis() {
        let text =
            "theta_i,theta_s,phi_s,m12,basis\n0,10,30,0.1,xyxy\n0,10,60,0.2,\n0,10,90,0.3,plane\n";
        let d = parse_measured(text, "b.csv", Polarization::Plus45).unwrap();
        let bases: Vec<_> = d.points.iter().map(|p| p.basis).collect();
        assert_eq!(bases, [Some(Basis::Xyxy), None, Some(Basis::Plane)]);
        assert_eq!(d.points[2].line, 4);
        let bad = "theta_i,theta_s,phi_s,m12,basis\n0,10,30,0.1,psps\n0,10,30,0.1,sp\n";
        let e = parse_measured(bad, "b.csv", Polarization::Plus45)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("b.csv") && e.contains("line 3, column 'basis'") && e.contains("'sp'"),
            "{e}"
        );
    }

    #[test]
    fn a_row_at_back_scattering_in_the_plane_basis_is_named_by_its_line() {
        // Line 3 is back along the incident ray; its own column says plane, the default
        // xyxy is defined everywhere.
        let text = "theta_i,theta_s,phi_s,m12,basis\n20,10,30,0.1,\n20,20,180,0.2,plane\n";
        let d = parse_measured(text, "b.csv", Polarization::Plus45).unwrap();
        let e = d.check_basis(Basis::Xyxy, Mode::Reflection).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("b.csv: line 3: the plane basis is undefined"),
            "{e}"
        );
        let mut psps = d.clone();
        psps.points[1].basis = None;
        assert!(psps.check_basis(Basis::Psps, Mode::Reflection).is_ok());
        assert!(psps.check_basis(Basis::Plane, Mode::Reflection).is_err());
    }

    #[test]
    fn bad_measured_files_are_rejected_with_their_line_and_column() {
        let cases = [
            ("theta_i,theta_s,brdf\n1,2,3\n", "phi_s"),
            ("theta_i,theta_s,phi_s,brdf\n60,10,0,abc\n", "'brdf'"),
            (
                "theta_i,theta_s,phi_s,brdf,brdf_err\n60,10,0,1,-0.1\n",
                "brdf_err",
            ),
            ("theta_i,theta_s,phi_s,brdf\n95,10,0,1\n", "theta_i"),
            (
                "theta_i,theta_s,phi_s,other\n60,10,0,1\n",
                "no measured quantity",
            ),
        ];
        for (text, needle) in cases {
            let e = parse_measured(text, "bad.csv", Polarization::Plus45)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle) && e.starts_with("bad.csv"), "{e}");
        }
    }

    #[test]
    fn row_filters_keep_only_the_rows_with_the_selected_value() {
        let text = "wavelength,theta_i,theta_s,phi_s,brdf\n0.633,60,30,0,0.1\n0.532,60,30,0,0.2\n0.6330,60,40,0,0.3\n";
        let f: RowFilter = "wavelength=0.633".parse().unwrap();
        let d = parse_measured_where(text, "w.csv", Polarization::Plus45, &[f]).unwrap();
        let values: Vec<f64> = d.points.iter().map(|p| p.observations[0].value).collect();
        assert_eq!(values, vec![0.1, 0.3]);
        let all = parse_measured_where(text, "w.csv", Polarization::Plus45, &[]).unwrap();
        assert_eq!(all.points.len(), 3);
    }

    #[test]
    fn row_filters_that_select_nothing_say_what_the_file_holds() {
        let text = "wavelength,theta_i,theta_s,phi_s,brdf\n0.633,60,30,0,0.1\n0.532,60,30,0,0.2\n";
        let none = parse_measured_where(
            text,
            "w.csv",
            Polarization::Plus45,
            &["wavelength=0.5".parse().unwrap()],
        )
        .unwrap_err()
        .to_string();
        assert!(
            none.contains("w.csv") && none.contains("0.633, 0.532"),
            "{none}"
        );
        let missing = parse_measured_where(
            text,
            "w.csv",
            Polarization::Plus45,
            &["lambda=0.5".parse().unwrap()],
        )
        .unwrap_err()
        .to_string();
        assert!(
            missing.contains("no column 'lambda'") && missing.contains("wavelength,theta_i"),
            "{missing}"
        );
        let bad = "wavelength,theta_i,theta_s,phi_s,brdf\nred,60,30,0,0.1\n";
        let cell = parse_measured_where(
            bad,
            "w.csv",
            Polarization::Plus45,
            &["wavelength=1".parse().unwrap()],
        )
        .unwrap_err()
        .to_string();
        assert!(
            cell.contains("line 2") && cell.contains("'wavelength'"),
            "{cell}"
        );
        for wrong in ["wavelength", "=0.6", "wavelength=red", "wavelength=inf"] {
            assert!(wrong.parse::<RowFilter>().is_err(), "{wrong}");
        }
    }
}
