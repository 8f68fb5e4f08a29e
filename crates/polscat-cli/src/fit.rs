//! `polscat fit`: adjust a model's parameters to a measured scan, with standard errors.

use crate::args;
use crate::fit_plot;
use crate::io::write_atomically;
use polscat::data::RowFilter;
use polscat::fit::{FitJob, FitRequest, FreeSpec, Progress};
use polscat::Polarization;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Arguments of `polscat fit`.
#[derive(clap::Args, Debug)]
pub struct FitArgs {
    /// Model file (TOML): the starting values and everything held fixed.
    pub model: PathBuf,
    /// Measured data (CSV): theta_i,theta_s,phi_s and any of brdf, eta, dop, docp,
    /// m00 … m33, each with an optional *_err column.
    pub data: PathBuf,
    /// A free parameter: component[I].KEY, component[I].slopes.rms, or a bare KEY tied
    /// across every component that has it; KEY.cauchy[J] for coefficient J of a Cauchy
    /// dispersion; a trailing @each for one value per wavelength of the data; optionally
    /// =LO:HI bounds (default: the key's valid range). Repeat for more.
    #[arg(
        long = "free",
        value_name = "PATH[=LO:HI]",
        required = true,
        allow_hyphen_values = true
    )]
    pub free: Vec<FreeSpec>,
    /// Where to write the fitted model (the model file with the fitted values, comments kept).
    #[arg(short = 'o', long = "output", value_name = "FITTED.toml")]
    pub output: PathBuf,
    /// Where to write the report (JSON): values, standard errors, correlations, χ², AIC/BIC.
    #[arg(long, value_name = "REPORT.json")]
    pub report: Option<PathBuf>,
    /// Incident polarization of rows without a `polarization` column.
    #[arg(long, allow_hyphen_values = true, default_value = "45")]
    pub polarization: Polarization,
    #[command(flatten)]
    pub basis: args::BasisOption,
    #[command(flatten)]
    pub wavelength: args::WavelengthOption,
    /// Draw the data, the fitted curves and the residuals (in standard errors) to an SVG file.
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
    /// For a fit across wavelengths: draw the parameters freed per wavelength (PATH@each)
    /// and the free dispersions against wavelength, with χ²/dof at each (.png or .svg).
    #[arg(long, value_name = "FIG.png")]
    pub plot_wavelengths: Option<PathBuf>,
    /// Keep only the data rows whose COLUMN equals VALUE (e.g. wavelength=0.633), for a
    /// file that holds several measurements; repeat to require several.
    #[arg(long = "where", value_name = "COLUMN=VALUE")]
    pub filters: Vec<RowFilter>,
    /// Iteration limit of the solver.
    #[arg(long, default_value_t = 200)]
    pub max_iterations: usize,
    /// Relative step of the finite-difference Jacobian (default 1.5e-8; at least 1e-3 for a
    /// model with Monte Carlo components, whose χ² at a fixed seed ripples on small scales:
    /// a larger step, e.g. 1e-2, spans more of the ripples).
    #[arg(long, value_name = "REL")]
    pub difference_step: Option<f64>,
}

pub fn run(a: FitArgs) -> anyhow::Result<()> {
    if let Some(path) = &a.plot {
        if path.extension().and_then(|e| e.to_str()) != Some("svg") {
            anyhow::bail!(
                "--plot {}: the fit figure is written as SVG; name it FIG.svg",
                path.display()
            );
        }
    }
    let wavelengths_format = a
        .plot_wavelengths
        .as_deref()
        .map(crate::figure::ImageFormat::of)
        .transpose()?;
    let request = FitRequest::new(&a.model, &a.data, a.free)
        .with_polarization(a.polarization)
        .with_basis(a.basis.basis)
        .with_filters(a.filters)
        .with_wavelength(a.wavelength.wavelength)
        .with_max_iterations(a.max_iterations)
        .with_difference_step(a.difference_step);
    let job = FitJob::prepare(&request)?;

    let bar = (job.problem().is_monte_carlo()? && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} fitting [{elapsed}] {msg}")
                .expect("valid template"),
        );
        bar.set_message("first iteration");
        bar.enable_steady_tick(std::time::Duration::from_millis(150));
        bar
    });
    let result = job.run(|p: &Progress| {
        if let Some(bar) = &bar {
            bar.set_message(format!(
                "iteration {}, {} evaluations, χ² = {:.6}",
                p.iteration, p.evaluations, p.chi2
            ));
        }
    });
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let outcome = result?;

    // Everything is made in memory first; files are written only once all succeeded.
    let svg = match &a.plot {
        Some(_) => Some(fit_plot::draw_fit_figure(
            &outcome.problem,
            &outcome.report,
        )?),
        None => None,
    };
    let wavelengths_figure = match (&a.plot_wavelengths, wavelengths_format) {
        (Some(path), Some(format)) => {
            let name = |p: &std::path::Path| {
                p.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default()
            };
            let title = format!("{} fitted to {}", name(&a.model), name(&a.data));
            let figure = crate::figure::wavelengths::of_fit(
                &outcome.problem,
                &outcome.report,
                &outcome.fitted_text,
                title,
                format,
            )
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "--plot-wavelengths {}: the fit has no parameter freed per wavelength (PATH@each) and no free dispersion coefficient",
                    path.display()
                )
            })?;
            Some(figure.image(format)?)
        }
        _ => None,
    };
    write_atomically(&a.output, outcome.fitted_text.as_bytes())?;
    if let Some(path) = &a.report {
        write_atomically(path, outcome.report_json().as_bytes())?;
    }
    if let (Some(path), Some(svg)) = (&a.plot, &svg) {
        write_atomically(path, svg.as_bytes())?;
    }
    if let (Some(path), Some(bytes)) = (&a.plot_wavelengths, &wavelengths_figure) {
        write_atomically(path, bytes)?;
    }
    eprint!("{}", outcome.summary());
    Ok(())
}
