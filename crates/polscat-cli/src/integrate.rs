//! `polscat integrate`: directional–hemispherical reflectance (or transmittance) of a model.

use crate::args;
use crate::eval::monte_carlo_progress;
use crate::output::{write_table, Format};
use anyhow::{anyhow, bail, Context};
use polscat::config::load_model_at;
use polscat::eval::Scan;
use polscat::integrate::{hemispherical_with_progress, Options};
use polscat::Polarization;
use std::path::PathBuf;

/// Arguments of `polscat integrate`.
#[derive(clap::Args, Debug)]
pub struct IntegrateArgs {
    /// Model file (TOML).
    pub model: PathBuf,
    /// Angle of incidence θi in degrees, in [0, 90); or START:STOP:STEP for one row per
    /// angle.
    #[arg(long, allow_hyphen_values = true)]
    pub incidence: String,
    /// Incident polarization (s, p, 45, -45, R, L, unpolarized, or I,Q,U,V).
    #[arg(long, allow_hyphen_values = true, default_value = "unpolarized")]
    pub polarization: Polarization,
    /// Target relative error of I.
    #[arg(long, default_value = "1e-10", value_parser = args::number)]
    pub rel_tol: f64,
    #[command(flatten)]
    pub wavelength: args::WavelengthOption,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
}

/// The incidence angles of `--incidence`: one number, or a `START:STOP:STEP` list.
fn incidences(text: &str) -> anyhow::Result<Vec<f64>> {
    let angles = if text.contains(':') {
        let scan: Scan = text.parse().map_err(|e| anyhow!("--incidence: {e}"))?;
        scan.angles().collect()
    } else {
        vec![args::number(text).map_err(|e| anyhow!("--incidence: {e}"))?]
    };
    for &t in &angles {
        if !(0.0..90.0).contains(&t) {
            bail!("--incidence: {t}° is outside [0°, 90°)");
        }
    }
    Ok(angles)
}

pub fn run(a: IntegrateArgs) -> anyhow::Result<()> {
    let pol = a.polarization;
    let rel_tol = a.rel_tol;
    if rel_tol <= 0.0 {
        bail!("--rel-tol: must be positive, got {rel_tol}");
    }
    let angles = incidences(&a.incidence)?;
    let model = load_model_at(&a.model, a.wavelength.wavelength)?;
    let s_in = pol.stokes();
    let options = Options {
        rel_tol,
        ..Options::default()
    };
    // The number of evaluations is not known in advance: a Monte Carlo integral shows a
    // spinner with the count so far.
    let bar = monte_carlo_progress(
        &model,
        None,
        "polscat integrate",
        "{prefix} [{elapsed_precise}] {spinner} {msg}: {human_pos} evaluations",
    );
    let tick = |k: usize| bar.inc(k as u64);
    let results = angles
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            bar.set_message(format!("θi = {t}° ({}/{})", k + 1, angles.len()));
            hemispherical_with_progress(&model, t.to_radians(), &s_in, &options, &tick)
                .with_context(|| format!("integrating at θi = {t}°"))
        })
        .collect::<anyhow::Result<Vec<_>>>();
    bar.finish_and_clear();
    let results = results?;
    let columns: Vec<String> = ["theta_i", "I", "Q", "U", "V", "error"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    write_table(&columns, results.len(), a.format, |i, v| {
        v.push(angles[i]);
        v.extend(results[i].stokes.iter());
        v.push(results[i].error);
        Ok(())
    })
}
