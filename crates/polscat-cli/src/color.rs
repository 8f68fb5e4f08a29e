//! `polscat color`: the colour of a model's scattered light under D65 at each geometry
//! (CIE 1931 XYZ, x y, L*a*b*, sRGB), through the library's [`SpectralModel`].

use crate::args;
use crate::eval::monte_carlo_progress;
use crate::figure::color::ColorFigure;
use crate::figure::ImageFormat;
use crate::io::{write_atomically, write_stdout};
use crate::output::push_f64;
use polscat::color::{ColorRow, SpectralModel, Step, COLOR_COLUMNS};
use polscat::eval::Geometries;
use polscat::Polarization;
use std::path::PathBuf;

/// Arguments of `polscat color`.
#[derive(clap::Args, Debug)]
pub struct ColorArgs {
    /// Model file (TOML); its dispersions and spectral tables are evaluated at every
    /// wavelength of the colour grid (380–780 nm).
    pub model: PathBuf,
    #[command(flatten)]
    pub geometries: args::GeometryOptions,
    /// Incident polarization (s, p, 45, -45, R, L, unpolarized, or I,Q,U,V); default
    /// unpolarized, whose scattered intensity is m00.
    #[arg(long, allow_hyphen_values = true, default_value = "unpolarized")]
    pub polarization: Polarization,
    /// Wavelength step of the colour sums, 5 or 10 nm.
    #[arg(long, default_value = "5", value_parser = step)]
    pub step: Step,
    /// Write the CSV to this file (whole or not at all) instead of standard output.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// Also draw the colours against the scattering angle (.png or .svg): sRGB swatches,
    /// L*, a* and b*, and x, y.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Title of the figure (default: the model file and the incidence).
    #[arg(long, requires = "plot")]
    pub title: Option<String>,
}

fn step(text: &str) -> Result<Step, String> {
    text.trim()
        .parse::<u32>()
        .ok()
        .and_then(Step::from_nm)
        .ok_or_else(|| format!("'{text}' is not 5 or 10 (nm)"))
}

/// The CSV of colour rows, with a header line.
pub fn csv_of(rows: &[ColorRow]) -> String {
    let mut s = COLOR_COLUMNS.join(",");
    s.push('\n');
    let mut buf = zmij::Buffer::new();
    for r in rows {
        for (k, v) in r.values().iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            push_f64(&mut s, &mut buf, *v);
        }
        s.push('\n');
    }
    s
}

pub fn run(a: ColorArgs) -> anyhow::Result<()> {
    let plot_format = a.plot.as_deref().map(ImageFormat::of).transpose()?;
    let spectral = SpectralModel::load(&a.model, a.step)?;
    let (geometries, source) = a.geometries.geometries()?;
    let rows_per_model = match &geometries {
        Geometries::Scan { scan, .. } => scan.len(),
        Geometries::Rows(r) => r.len(),
        Geometries::Degrees { theta_i, .. } => theta_i.len(),
    };
    let total = (spectral.distinct_count() * rows_per_model) as u64;
    let bar = match spectral.models().iter().find(|m| m.is_monte_carlo()) {
        Some(m) if total > 1 => monte_carlo_progress(
            m,
            Some(total),
            "polscat color",
            "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} geometry × wavelength (eta {eta})",
        ),
        _ => indicatif::ProgressBar::hidden(),
    };
    let rows = spectral.colors(geometries, a.polarization, &|k| bar.inc(k as u64));
    bar.finish_and_clear();
    let rows = rows.map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let csv = csv_of(&rows);
    if let (Some(path), Some(format)) = (&a.plot, plot_format) {
        let mut signed: Vec<(f64, ColorRow)> = rows
            .iter()
            .map(|r| (r.geometry.signed_theta_s(), *r))
            .collect();
        signed.sort_by(|x, y| x.0.total_cmp(&y.0));
        let title = a.title.clone().unwrap_or_else(|| {
            let name = a
                .model
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            match a.geometries.incidence {
                Some(t) => format!("{name}: colour under D65 at θi = {t}°"),
                None => format!("{name}: colour under D65"),
            }
        });
        let bytes = ColorFigure::new(title, &signed, format).image(format)?;
        write_atomically(path, &bytes)?;
    }
    match &a.out {
        Some(path) => write_atomically(path, csv.as_bytes()),
        None => write_stdout(csv.as_bytes()),
    }
}
