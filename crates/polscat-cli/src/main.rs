//! `polscat`: the command line over the polscat library (CONTRACT.md).

mod args;
mod color;
mod eval;
mod export;
mod figure;
mod fit;
mod fit_plot;
mod integrate;
mod io;
mod models;
mod output;
mod paper;
mod plot;
mod synth;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Polarized light scattering by glossy and matte paints: Mueller-matrix BRDF models.
#[derive(Parser, Debug)]
#[command(name = "polscat", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate a model's Mueller-matrix BRDF (or BTDF) on a scan or a list of geometries.
    Eval(eval::EvalArgs),
    /// The colour of a model's scattered light under D65 at each geometry: CIE 1931 XYZ,
    /// x y, L*a*b* and sRGB, from the model at every wavelength of 380–780 nm.
    Color(color::ColorArgs),
    /// Fit a model's parameters to a measured scan, with standard errors.
    Fit(fit::FitArgs),
    /// Directional–hemispherical reflectance (or transmittance) with an error estimate.
    Integrate(integrate::IntegrateArgs),
    /// Draw the paper's figure of an in-plane scan (brdf, dop, docp, eta) for model files,
    /// with measured points, as SVG or PNG.
    Plot(plot::PlotArgs),
    /// Recompute the model curves of the source paper's figures (CSV and SVG).
    Paper(paper::PaperArgs),
    /// Make a synthetic measured data set (labelled as such) from a model, with noise.
    Synth(synth::SynthArgs),
    /// Write a model as a measured polarized BSDF table (Mitsuba 3's measured_polarized).
    Export(export::ExportArgs),
    /// List every component type with its parameters, units, defaults and ranges.
    Models(models::ModelsArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Eval(a) => eval::run(a),
        Command::Models(a) => models::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Color(a) => color::run(a),
        Command::Integrate(a) => integrate::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Paper(a) => paper::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Export(a) => export::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if io::is_broken_pipe(&e) {
                return ExitCode::SUCCESS;
            }
            eprintln!("polscat: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
