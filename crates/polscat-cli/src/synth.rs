//! `polscat synth`: a synthetic measured data set made from a model, for examples and
//! tests of `plot` and `fit` — never to be mistaken for a measurement (the file says so in
//! its first line).
//!
//! Noise model: the scattered Stokes vector `S = F S_i` is "measured" with independent
//! Gaussian errors, `σ_I = r·I` on the intensity (relative noise `r`, `--brdf-noise`) and
//! `σ_Q = σ_U = σ_V = p·I` on the polarized components (`--stokes-noise`). The reported
//! `brdf, eta, dop, docp` are those of the noisy Stokes vector, and their `_err` columns
//! the first-order (delta-method) standard errors of THEORY.md Sec. 2's parameters. The
//! random stream is a PCG64 seeded with `--seed`, so a file is reproducible exactly.

use crate::args;
use crate::io::{write_atomically, write_stdout};
use anyhow::bail;
use polscat::config::load_model_at;
use polscat::{Polarization, PolarizationParameters, Stokes};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use std::path::PathBuf;

/// Arguments of `polscat synth`.
#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// Model file (TOML) the data are made from.
    pub model: PathBuf,
    #[command(flatten)]
    pub scan: args::InPlaneScan,
    /// Incident polarization (default 45, the paper's goniometer).
    #[arg(long, allow_hyphen_values = true, default_value = "45")]
    pub polarization: Polarization,
    /// Relative standard deviation of the measured intensity.
    #[arg(long, default_value = "0.05", value_parser = args::number)]
    pub brdf_noise: f64,
    /// Standard deviation of Q, U, V relative to I.
    #[arg(long, default_value = "0.02", value_parser = args::number)]
    pub stokes_noise: f64,
    /// Seed of the random stream.
    #[arg(long, default_value = "1")]
    pub seed: u64,
    /// The wavelength to synthesize at; given, the data carry it in a `wavelength` column.
    #[command(flatten)]
    pub wavelength: args::WavelengthOption,
    /// Output CSV file (default: standard output).
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
}

pub fn run(a: SynthArgs) -> anyhow::Result<()> {
    let pol = a.polarization;
    let (r, p) = (a.brdf_noise, a.stokes_noise);
    if r <= 0.0 || p <= 0.0 {
        bail!("--brdf-noise and --stokes-noise must be positive (uncertainties are > 0)");
    }
    let wavelength = a.wavelength.wavelength;
    let model = load_model_at(&a.model, wavelength)?;
    let rows = a.scan.rows()?;
    let geometries: Vec<_> = rows.iter().map(|r| r.geometry).collect();
    let estimates = model.estimate_many(&geometries);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(a.seed);
    let model_name = a
        .model
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let (option, column) = match wavelength {
        Some(w) => (format!(" --wavelength {w}"), "wavelength,"),
        None => (String::new(), ""),
    };
    let mut out = format!(
        "# SYNTHETIC data, not a measurement: made by `polscat synth {model_name} --incidence {} --scan={} --polarization {pol} --brdf-noise {r} --stokes-noise {p} --seed {}{option}`\n\
         # (Gaussian noise on the Stokes vector: sigma_I = {r} I, sigma_Q = sigma_U = sigma_V = {p} I; _err columns are one standard deviation)\n\
         {column}theta_i,theta_s,phi_s,brdf,brdf_err,eta,eta_err,dop,dop_err,docp,docp_err\n",
        a.scan.incidence, a.scan.scan, a.seed
    );
    let mut buf = zmij::Buffer::new();
    for (row, e) in rows.iter().zip(&estimates) {
        let s = e.value * pol.stokes();
        let i = s[0];
        if i <= 0.0 {
            // No light: nothing that could be measured.
            continue;
        }
        let sigma = Stokes::new(r * i, p * i, p * i, p * i);
        let mut noisy = s;
        for k in 0..4 {
            let z: f64 = StandardNormal.sample(&mut rng);
            noisy[k] += sigma[k] * z;
        }
        if let Some(w) = wavelength {
            crate::output::push_f64(&mut out, &mut buf, w);
            out.push(',');
        }
        let v = PolarizationParameters::of(&noisy);
        let ve = PolarizationParameters::stderr_of(&noisy, &sigma);
        let values = [
            row.theta_i,
            row.theta_s,
            row.phi_s,
            v.brdf,
            ve.brdf,
            v.eta,
            ve.eta.min(90.0),
            v.dop,
            ve.dop,
            v.docp,
            ve.docp,
        ];
        for (k, x) in values.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            // Six significant digits are plenty for noisy data and keep the file small.
            let x: f64 = format!("{x:.6e}").parse().unwrap_or(*x);
            crate::output::push_f64(&mut out, &mut buf, x);
        }
        out.push('\n');
    }
    match &a.output {
        Some(path) => write_atomically(path, out.as_bytes()),
        None => write_stdout(out.as_bytes()),
    }
}
