//! Arguments shared by several commands, and parsers of the number arguments that have no
//! type of their own in the library; clap calls them (`value_parser = ...`), so an error
//! names the option and the value.

use anyhow::Context;
use polscat::data::read_geometries;
use polscat::data::GeometryRow;
use polscat::eval::{Geometries, Scan};
use polscat::Basis;

/// A finite number.
pub fn number(text: &str) -> Result<f64, String> {
    let x: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("'{text}' is not a number"))?;
    if !x.is_finite() {
        return Err(format!("'{text}' is not a finite number"));
    }
    Ok(x)
}

/// An angle of incidence in degrees, in `[0°, 90°)`.
pub fn incidence(text: &str) -> Result<f64, String> {
    let x = number(text)?;
    if !(0.0..90.0).contains(&x) {
        return Err(format!("{x}° is outside [0°, 90°)"));
    }
    Ok(x)
}

/// The polarization basis of a command's Mueller matrices and states (`eval`, `fit`,
/// `plot`), parsed by clap from the library's name of the basis.
#[derive(clap::Args, Debug)]
pub struct BasisOption {
    /// Polarization basis (THEORY.md Sec. 12): psps (the s/p basis of each ray), xyxy
    /// (regular at the normal) or plane (of scattering). eval writes its output, and reads
    /// --polarization, in it; fit and plot read the data rows without a basis column in
    /// it, and convert the model into each row's basis (plot draws its curves in it).
    #[arg(long, default_value_t = Basis::Psps)]
    pub basis: Basis,
}

/// A vacuum wavelength in µm, in the range a model file accepts.
pub fn wavelength(text: &str) -> Result<f64, String> {
    use polscat::dispersion::{WAVELENGTH_MAX, WAVELENGTH_MIN};
    let x = number(text)?;
    if !(WAVELENGTH_MIN..=WAVELENGTH_MAX).contains(&x) {
        return Err(format!(
            "{x} µm is outside [{WAVELENGTH_MIN:e}, {WAVELENGTH_MAX:e}] µm"
        ));
    }
    Ok(x)
}

/// The vacuum wavelength a command evaluates its model at (`eval`, `plot`, `integrate`,
/// `fit`).
#[derive(clap::Args, Debug)]
pub struct WavelengthOption {
    /// Vacuum wavelength in µm, overriding the model file's `wavelength`; a `wavelength`
    /// column of a geometry or data file overrides both, row by row.
    #[arg(long, value_name = "UM", value_parser = wavelength)]
    pub wavelength: Option<f64>,
}

/// An in-plane scan of the scattering angle at one angle of incidence (`plot`, `synth`).
#[derive(clap::Args, Debug)]
pub struct InPlaneScan {
    /// Angle of incidence θi in degrees, in [0, 90).
    #[arg(long, allow_hyphen_values = true, value_parser = incidence)]
    pub incidence: f64,
    /// Signed in-plane scan of θs, START:STOP:STEP in degrees (negative = source side).
    #[arg(long, allow_hyphen_values = true)]
    pub scan: Scan,
}

impl InPlaneScan {
    /// The geometries of the scan, in the plane of incidence.
    ///
    /// # Errors
    /// None in practice: clap has validated the incidence and the scan.
    pub fn rows(&self) -> anyhow::Result<Vec<GeometryRow>> {
        self.scan
            .rows(self.incidence, 0.0)
            .map_err(|e| anyhow::anyhow!("--scan: {e}"))
    }
}

/// The geometries of an evaluating command (`eval`, `color`): an in-plane scan at one
/// incidence, or the rows of a geometry file.
#[derive(clap::Args, Debug)]
pub struct GeometryOptions {
    /// Angle of incidence θi in degrees, in [0, 90).
    #[arg(long, allow_hyphen_values = true, requires = "scan", value_parser = incidence)]
    pub incidence: Option<f64>,
    /// Signed in-plane scan of θs, START:STOP:STEP in degrees (negative = source side).
    #[arg(
        long,
        allow_hyphen_values = true,
        requires = "incidence",
        conflicts_with = "geometry"
    )]
    pub scan: Option<Scan>,
    /// Azimuth φs of the scan in degrees (default 0, the plane of incidence).
    #[arg(
        long,
        visible_alias = "phi",
        allow_hyphen_values = true,
        default_value = "0",
        requires = "scan",
        value_parser = number
    )]
    pub azimuth: f64,
    /// CSV file whose header contains theta_i,theta_s,phi_s (degrees); other columns ignored.
    #[arg(long, required_unless_present = "scan")]
    pub geometry: Option<std::path::PathBuf>,
}

impl GeometryOptions {
    /// The geometries, and what errors name as their source (the file, or `--scan`).
    pub fn geometries(&self) -> anyhow::Result<(Geometries, String)> {
        Ok(match (&self.geometry, self.scan, self.incidence) {
            (Some(path), _, _) => (
                Geometries::Rows(read_geometries(path)?),
                path.display().to_string(),
            ),
            (None, Some(scan), theta_i) => (
                Geometries::Scan {
                    theta_i: theta_i.context("--incidence is required with --scan")?,
                    scan,
                    phi_s: self.azimuth,
                },
                "--scan".to_string(),
            ),
            (None, None, _) => anyhow::bail!("--scan or --geometry is required"),
        })
    }
}
