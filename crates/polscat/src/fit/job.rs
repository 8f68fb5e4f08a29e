//! The fit as the front ends run it: read the model file and the measured data, choose
//! the free parameters, solve, and report — the command line's `polscat fit` and the
//! Python package's `fit` are this one pipeline.

use super::{fit, FitError, FitReport, FreeSpec, LevenbergMarquardt, Progress, ScanFit};
use crate::config::{parse_model, ConfigError};
use crate::data::{read_measured_where, RowFilter};
use crate::model::Model;
use crate::polar::{Basis, Polarization};
use std::path::PathBuf;

/// A fit as a front end asks for it. Build it with [`FitRequest::new`] and the `with_*`
/// methods (more options may be added without breaking callers).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct FitRequest {
    /// The model file (TOML): the starting values and everything held fixed.
    pub model: PathBuf,
    /// The measured-data file (CSV).
    pub data: PathBuf,
    /// The free parameters.
    pub free: Vec<FreeSpec>,
    /// The incident polarization of data rows without a `polarization` column.
    pub polarization: Polarization,
    /// The polarization basis of data rows without a `basis` column (THEORY.md Sec. 12):
    /// the model is converted into each row's basis before it is compared.
    pub basis: Basis,
    /// Only the data rows that pass every filter are fitted.
    pub filters: Vec<RowFilter>,
    /// The solver's iteration limit.
    pub max_iterations: usize,
    /// The relative step of the forward-difference Jacobian (`None`: the solver's default,
    /// raised to [`super::MONTE_CARLO_DIFFERENCE_STEP`] for Monte Carlo models and to
    /// [`super::ADDING_DOUBLING_DIFFERENCE_STEP`] for models solved by adding–doubling).
    pub difference_step: Option<f64>,
    /// The vacuum wavelength (µm) of the data rows without a `wavelength` column
    /// (`None`: the model file's).
    pub wavelength: Option<f64>,
}

impl FitRequest {
    /// A fit of `model` to `data` with the parameters `free` adjusted, for 45° incident
    /// light in the s/p basis where the data do not say, every row, at most 200
    /// iterations.
    pub fn new(model: impl Into<PathBuf>, data: impl Into<PathBuf>, free: Vec<FreeSpec>) -> Self {
        FitRequest {
            model: model.into(),
            data: data.into(),
            free,
            polarization: Polarization::Plus45,
            basis: Basis::Psps,
            filters: Vec::new(),
            max_iterations: 200,
            difference_step: None,
            wavelength: None,
        }
    }

    /// The same request with the model evaluated at `wavelength` (µm) where a data row
    /// gives none ([`ScanFit::with_wavelength`]).
    pub fn with_wavelength(mut self, wavelength: Option<f64>) -> Self {
        self.wavelength = wavelength;
        self
    }

    /// The same request with another default incident polarization.
    pub fn with_polarization(mut self, polarization: Polarization) -> Self {
        self.polarization = polarization;
        self
    }

    /// The same request with another default polarization basis ([`ScanFit::with_basis`]).
    pub fn with_basis(mut self, basis: Basis) -> Self {
        self.basis = basis;
        self
    }

    /// The same request fitting only the data rows that pass every filter.
    pub fn with_filters(mut self, filters: Vec<RowFilter>) -> Self {
        self.filters = filters;
        self
    }

    /// The same request with another iteration limit.
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// The same request with another relative step of the forward-difference Jacobian.
    /// For a model with Monte Carlo components the step is at least
    /// [`super::MONTE_CARLO_DIFFERENCE_STEP`]; a larger one spans more of the ripples that
    /// the paths' discrete choices leave in χ² at a fixed seed.
    pub fn with_difference_step(mut self, step: Option<f64>) -> Self {
        self.difference_step = step;
        self
    }
}

/// A fit set up and ready to run: the files read, the problem built.
#[derive(Clone, Debug)]
pub struct FitJob {
    problem: ScanFit,
    model_origin: String,
    solver: LevenbergMarquardt,
}

/// A finished fit: the problem, its report and the fitted model file.
#[derive(Clone, Debug)]
pub struct FitOutcome {
    /// The problem that was solved.
    pub problem: ScanFit,
    /// Values, standard errors, correlations, χ².
    pub report: FitReport,
    /// The model file's text with the fitted values, comments and layout kept.
    pub fitted_text: String,
    model_origin: String,
}

impl FitJob {
    /// Reads the model file and the measured data of `request` (the data origin then says
    /// which rows the filters kept) and sets up the problem.
    ///
    /// # Errors
    /// [`FitError::Config`] for an unreadable or invalid model file, [`FitError::Data`]
    /// for the data file, the set-up errors of [`ScanFit::new`], [`FitError::Basis`]
    /// naming the line of the first data row whose basis is undefined at its geometry, or
    /// [`FitError::DifferenceStep`].
    pub fn prepare(request: &FitRequest) -> Result<Self, FitError> {
        if let Some(x) = request.difference_step {
            if !(x.is_finite() && x > 0.0 && x < 0.5) {
                return Err(FitError::DifferenceStep(x));
            }
        }
        let model_origin = request.model.display().to_string();
        let text = std::fs::read_to_string(&request.model).map_err(|e| ConfigError::Read {
            origin: model_origin.clone(),
            message: e.to_string(),
        })?;
        let mut data = read_measured_where(&request.data, request.polarization, &request.filters)?;
        if !request.filters.is_empty() {
            // The report and summary say which rows were fitted.
            let kept: Vec<String> = request.filters.iter().map(|f| f.to_string()).collect();
            data.origin = format!("{} where {}", data.origin, kept.join(" and "));
        }
        let problem = ScanFit::new(&text, &model_origin, &data, &request.free)?
            .with_wavelength(request.wavelength)?
            .with_basis(request.basis)?;
        Ok(FitJob {
            problem,
            model_origin,
            solver: {
                let solver = LevenbergMarquardt::new().with_max_iterations(request.max_iterations);
                match request.difference_step {
                    Some(step) => solver.with_difference_step(step),
                    None => solver,
                }
            },
        })
    }

    /// The problem to be solved.
    pub fn problem(&self) -> &ScanFit {
        &self.problem
    }

    /// Solves the problem; `observe` sees each iteration (for a progress display).
    ///
    /// # Errors
    /// As [`fit`], or [`FitError::Edit`] if the fitted model file cannot be written.
    pub fn run(self, observe: impl FnMut(&Progress)) -> Result<FitOutcome, FitError> {
        let report = fit(&self.problem, &self.solver, observe)?;
        let fitted_text = self.problem.fitted_text(&report.values())?;
        Ok(FitOutcome {
            problem: self.problem,
            report,
            fitted_text,
            model_origin: self.model_origin,
        })
    }
}

impl FitOutcome {
    /// The fitted model, at the model file's wavelength — or, when the fitted file's
    /// per-wavelength tables (`PATH@each`) do not reach it, at the data's wavelength
    /// nearest to it.
    ///
    /// # Errors
    /// [`ConfigError`] if the fitted file does not validate (the bounds keep every value
    /// in its key's range, so it does).
    pub fn fitted_model(&self) -> Result<Model, ConfigError> {
        let at_file = parse_model(&self.fitted_text, &self.model_origin);
        let per_wavelength = self
            .problem
            .parameters()
            .iter()
            .any(|p| p.wavelength.is_some());
        match at_file {
            Err(_) if per_wavelength => {
                let own = self.problem.default_wavelength();
                let nearest = self
                    .problem
                    .data_wavelengths()
                    .into_iter()
                    .min_by(|a, b| (a - own).abs().total_cmp(&(b - own).abs()))
                    .unwrap_or(own);
                crate::config::parse_model_at(&self.fitted_text, &self.model_origin, Some(nearest))
            }
            m => m,
        }
    }

    /// The report as pretty-printed JSON, ending in a newline.
    pub fn report_json(&self) -> String {
        serde_json::to_string_pretty(&self.report).expect("a fit report serializes") + "\n"
    }

    /// The human-readable summary of the fit ([`summary`]).
    pub fn summary(&self) -> String {
        summary(&self.problem, &self.report)
    }
}

/// A value to `digits` significant digits.
fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    format!("{x:.decimals$}")
}

/// The human-readable summary of a fit: what was fitted, a table of the parameters, χ²
/// and the information criteria, strong correlations and the notes.
pub fn summary(problem: &ScanFit, r: &FitReport) -> String {
    let quantities: Vec<String> = problem.quantities().iter().map(|q| q.column()).collect();
    let mut s = format!(
        "fit of {} to {}: {} measured values ({}), {} free parameter(s); converged in {} iterations ({} evaluations)\n",
        r.model,
        r.data,
        r.residuals,
        quantities.join(", "),
        r.parameters.len(),
        r.iterations,
        r.evaluations
    );
    let width = r
        .parameters
        .iter()
        .map(|p| p.path.len())
        .max()
        .unwrap_or(0)
        .max(9);
    let mc_header = if r.monte_carlo { "  stderr (MC)" } else { "" };
    s += &format!(
        "  {:width$}  {:>14}  {:>12}{mc_header}  {:>12}\n",
        "parameter", "value", "stderr", "start"
    );
    for p in &r.parameters {
        let se = match (p.stderr, p.at_bound) {
            (_, true) => "at bound".to_string(),
            (Some(e), _) => sig(e, 3),
            (None, _) => "-".into(),
        };
        let mc = match p.stderr_monte_carlo {
            Some(e) if r.monte_carlo => format!("  {:>11}", sig(e, 3)),
            None if r.monte_carlo => format!("  {:>11}", "-"),
            _ => String::new(),
        };
        s += &format!(
            "  {:width$}  {:>14}  {:>12}{mc}  {:>12}\n",
            p.path,
            sig(p.value, 8),
            se,
            p.start
        );
    }
    s += &format!(
        "  χ² = {:.3}, dof = {}, χ²/dof = {:.4}; AIC = {:.3}, BIC = {:.3}\n",
        r.chi2, r.dof, r.reduced_chi2, r.aic, r.bic
    );
    let by: Vec<String> = r
        .chi2_by_quantity
        .iter()
        .map(|(q, c)| format!("{q} {c:.3}"))
        .collect();
    s += &format!("  χ² by quantity: {}\n", by.join(", "));
    if r.chi2_by_wavelength.len() > 1 {
        let by: Vec<String> = r
            .chi2_by_wavelength
            .iter()
            .map(|w| {
                format!(
                    "{} µm {:.3} (χ²/dof {:.4})",
                    w.wavelength, w.chi2, w.reduced_chi2
                )
            })
            .collect();
        s += &format!("  χ² by wavelength: {}\n", by.join(", "));
    }
    for i in 0..r.parameters.len() {
        for k in i + 1..r.parameters.len() {
            if let Some(c) = r.correlation[i][k] {
                if c.abs() > 0.9 {
                    s += &format!(
                        "  strongly correlated: {} and {} ({c:+.4})\n",
                        r.parameters[i].path, r.parameters[k].path
                    );
                }
            }
        }
    }
    for n in &r.notes {
        s += &format!("  note: {n}\n");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("polscat-fit-job-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn a_lambertian_fit_recovers_the_reflectance_and_keeps_the_comments() {
        let model = scratch(
            "lambert.toml",
            "[[component]]\ntype = \"lambertian\"\nreflectance = 0.5  # a guess\n",
        );
        // brdf 0.3/π = 0.0955, at two wavelengths; only the 0.633 rows are fitted.
        let data = scratch(
            "lambert.csv",
            "theta_i,theta_s,phi_s,wavelength,brdf,brdf_err\n\
             30,0,0,0.633,0.0955,0.001\n30,20,0,0.633,0.0954,0.001\n30,-40,0,0.633,0.0956,0.001\n\
             30,0,0,0.5,0.2,0.001\n",
        );
        let request = FitRequest::new(&model, &data, vec!["reflectance".parse().unwrap()])
            .with_polarization(Polarization::Unpolarized)
            .with_filters(vec!["wavelength=0.633".parse().unwrap()]);
        let job = FitJob::prepare(&request).unwrap();
        assert_eq!(job.problem().residual_count(), 3);
        let outcome = job.run(|_| {}).unwrap();
        let rho = &outcome.report.parameters[0];
        assert!(
            (rho.value - 0.3).abs() < 2.0 * rho.stderr.unwrap(),
            "{rho:?}"
        );
        assert!(outcome.fitted_text.contains("# a guess"));
        assert!(outcome.report.data.ends_with("where wavelength=0.633"));
        let fitted = outcome.fitted_model().unwrap();
        assert_eq!(fitted.components()[0].component.type_name(), "lambertian");
        assert!(outcome.report_json().ends_with("}\n"));
        assert!(outcome.summary().contains("reflectance"));
    }

    #[test]
    fn unreadable_files_are_errors_naming_them() {
        let data = scratch("empty.csv", "theta_i,theta_s,phi_s,brdf\n30,0,0,0.1\n");
        let missing = FitRequest::new("no-such-model.toml", &data, vec![]);
        let e = FitJob::prepare(&missing).unwrap_err().to_string();
        assert!(
            e.starts_with("no-such-model.toml: cannot read the model file"),
            "{e}"
        );
        let model = scratch(
            "lambert2.toml",
            "[[component]]\ntype = \"lambertian\"\nreflectance = 0.5\n",
        );
        let no_data = FitRequest::new(&model, "no-such-data.csv", vec![]);
        let e = FitJob::prepare(&no_data).unwrap_err().to_string();
        assert!(e.starts_with("no-such-data.csv"), "{e}");
    }
}
