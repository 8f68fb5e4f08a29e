//! `polscat eval`: a model's Mueller-matrix BRDF on a scan or a geometry list, through the
//! library's evaluation plan ([`polscat::eval`]).

use crate::args;
use crate::output::{write_table, Format};
use polscat::config::ModelSource;
use polscat::eval::{EvalPlan, EvalRequest, Output, PlanError};
use polscat::Polarization;
use std::path::PathBuf;

/// Arguments of `polscat eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Model file (TOML).
    pub model: PathBuf,
    #[command(flatten)]
    pub geometries: args::GeometryOptions,
    /// Incident polarization (s, p, 45, -45, R, L, unpolarized, or I,Q,U,V): output the
    /// scattered Stokes vector and brdf, eta, dop, docp instead of the Mueller matrix.
    #[arg(long, allow_hyphen_values = true)]
    pub polarization: Option<Polarization>,
    /// Add standard-error columns (se00 … se33, or *_se with --polarization).
    #[arg(long)]
    pub stderr: bool,
    #[command(flatten)]
    pub basis: args::BasisOption,
    #[command(flatten)]
    pub wavelength: args::WavelengthOption,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
}

/// A progress bar on stderr for the batch of a Monte Carlo evaluation of `len`
/// geometries, shown only when stderr is a terminal (hidden otherwise, so pipes and logs
/// stay clean).
pub fn progress_bar(plan: &EvalPlan<'_>) -> indicatif::ProgressBar {
    if plan.len() < 2 {
        return indicatif::ProgressBar::hidden();
    }
    monte_carlo_progress(
        plan.model(),
        Some(plan.len() as u64),
        "polscat eval",
        "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} geometries (eta {eta})",
    )
}

/// A progress display on stderr, drawn from `template` (an indicatif template) with
/// `prefix`, of `len` steps (`None`: not known in advance), for the slow evaluations of a
/// Monte Carlo model; hidden for closed-form models or when stderr is not a terminal.
pub fn monte_carlo_progress(
    model: &polscat::Model,
    len: Option<u64>,
    prefix: &'static str,
    template: &str,
) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !model.is_monte_carlo() || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::with_draw_target(
        len,
        indicatif::ProgressDrawTarget::stderr_with_hz(10),
    );
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar.set_prefix(prefix);
    bar
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let model = ModelSource::load(&a.model)?.with_wavelength(a.wavelength.wavelength)?;
    let (geometries, source) = a.geometries.geometries()?;
    let output = match a.polarization {
        None => Output::Mueller,
        Some(p) => Output::Parameters(p),
    };
    let request = EvalRequest::new(geometries, output)
        .with_stderr(a.stderr)
        .with_basis(a.basis.basis);
    let plan = EvalPlan::from_source(&model, request).map_err(|e| match e {
        PlanError::Basis { basis, .. } => anyhow::anyhow!("--basis {basis}: {source}, {e}"),
        e => anyhow::anyhow!("{source}: {e}"),
    })?;
    // A Monte Carlo model is estimated here, in one batch, with a progress bar; a
    // closed-form one row by row as the records are formatted, in the parallel chunks of
    // `write_table`, so no table of estimates is held in memory.
    let bar = progress_bar(&plan);
    let evaluation = plan.run(&|k| bar.inc(k as u64));
    bar.finish_and_clear();
    let evaluation = evaluation?;
    write_table(&plan.columns(), evaluation.len(), a.format, |i, v| {
        evaluation.row(i)?.push_values(a.stderr, v);
        Ok(())
    })
}
