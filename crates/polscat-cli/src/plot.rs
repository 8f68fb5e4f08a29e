//! `polscat plot`: the paper's figure of an in-plane scan ([`crate::figure`]) for model
//! files, with measured points.

use crate::args;
use crate::figure::{data_points, draw_scan_figure, scan_curve_in, Curve, FigureText, ImageFormat};
use anyhow::bail;
use polscat::config::load_model_at;
use polscat::data::{read_measured_where, RowFilter};
use polscat::{Mode, Polarization};
use std::path::PathBuf;

/// Arguments of `polscat plot`.
#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// Model files (TOML); one curve each, labelled by file name.
    #[arg(required = true)]
    pub models: Vec<PathBuf>,
    #[command(flatten)]
    pub scan: args::InPlaneScan,
    /// Incident polarization (s, p, 45, -45, R, L, unpolarized, or I,Q,U,V).
    #[arg(long, allow_hyphen_values = true, default_value = "45")]
    pub polarization: Polarization,
    /// Measured data (CSV with theta_i,theta_s,phi_s and any of brdf, eta, dop, docp,
    /// m00 … m33, each with an optional _err column); points in the plane of incidence at
    /// the given incidence are drawn with error bars.
    #[arg(long)]
    pub data: Option<PathBuf>,
    #[command(flatten)]
    pub basis: args::BasisOption,
    #[command(flatten)]
    pub wavelength: args::WavelengthOption,
    /// Keep only the data rows whose COLUMN equals VALUE (e.g. wavelength=0.633), for a
    /// file that holds several measurements; repeat to require several.
    #[arg(long = "where", value_name = "COLUMN=VALUE", requires = "data")]
    pub filters: Vec<RowFilter>,
    /// A title above the figure.
    #[arg(long)]
    pub title: Option<String>,
    /// Output figure, .svg or .png.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// The legend labels of model files: their file names, or the paths as given where two
/// names coincide.
fn labels(paths: &[PathBuf]) -> Vec<String> {
    let names: Vec<String> = paths
        .iter()
        .map(|p| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| p.display().to_string())
        })
        .collect();
    names
        .iter()
        .zip(paths)
        .map(|(n, p)| {
            if names.iter().filter(|m| *m == n).count() > 1 {
                p.display().to_string()
            } else {
                n.clone()
            }
        })
        .collect()
}

pub fn run(a: PlotArgs) -> anyhow::Result<()> {
    // Validate everything before computing anything.
    ImageFormat::of(&a.output)?;
    let pol = a.polarization;
    let filters = &a.filters;
    let rows = a.scan.rows()?;
    let theta_i = rows[0].theta_i;
    let models = a
        .models
        .iter()
        .map(|p| load_model_at(p, a.wavelength.wavelength))
        .collect::<Result<Vec<_>, _>>()?;
    let data = match &a.data {
        Some(path) => {
            let d = read_measured_where(path, pol, filters)?;
            for (m, p) in models.iter().zip(&a.models) {
                d.check_basis(a.basis.basis, m.mode())
                    .map_err(|e| anyhow::anyhow!("{e} (model {})", p.display()))?;
            }
            let points = data_points(&d, theta_i, pol);
            if points.is_empty() {
                bail!(
                    "{}: no point at theta_i = {theta_i}° in the plane of incidence measured with polarization {pol} (or with a full Mueller matrix)",
                    path.display()
                );
            }
            points
        }
        None => Vec::new(),
    };
    let s_in = pol.stokes();
    let curves: Vec<Curve> = models
        .iter()
        .zip(labels(&a.models))
        .map(|(m, label)| {
            scan_curve_in(m, label, &rows, &s_in, a.basis.basis)
                .map_err(|e| anyhow::anyhow!("--basis {}: --scan, {e}", a.basis.basis))
        })
        .collect::<anyhow::Result<_>>()?;
    let all_transmission = models.iter().all(|m| m.mode() == Mode::Transmission);
    let text = FigureText {
        title: a.title.clone(),
        caption: Some(format!(
            "θi = {theta_i}°, incident polarization {pol}, in the plane of incidence (negative angles: source side)."
        )),
        brdf_label: if all_transmission {
            "BTDF (sr⁻¹)".into()
        } else {
            "BRDF (sr⁻¹)".into()
        },
        angle_label: if all_transmission {
            "transmission angle θt (deg)".into()
        } else {
            "scattering angle θs (deg)".into()
        },
        data_label: a
            .data
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "measured".into()),
    };
    draw_scan_figure(&curves, &data, &text, &a.output)
}
