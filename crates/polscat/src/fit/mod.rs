//! Fitting a model to a measured scan: bounded least squares with standard errors.
//!
//! The problem ([`ScanFit`]: a model file, a measured data set and the free parameters)
//! is kept apart from the solver ([`LevenbergMarquardt`], generic over any
//! [`LeastSquares`] problem). A fit minimizes
//!
//! ```text
//! χ² = Σ_points Σ_quantities r², with
//!   r = (ln F_model − ln F_data) / (σ/F_data)      for brdf (it spans decades),
//!   r = wrap₉₀(η_model − η_data) / σ               for eta, an axis: the difference is
//!                                                  taken modulo 180° into [−90°, 90°),
//!   r = (x_model − x_data) / σ                     for dop, docp and m00 … m33,
//! ```
//!
//! where `σ` is the quantity's `_err` column (unit weights, with a note, where there is
//! none), and the model's values come from its Mueller matrix applied to each point's
//! incident Stokes vector, `PolarizationParameters::of(F·S_in)` (THEORY.md Sec. 2).
//!
//! Parameters are applied by writing them into the model's TOML table and rebuilding the
//! model with [`crate::config::model_from_table`], so every component type the schema
//! knows — present or future, closed-form or Monte Carlo — can be fitted through its spec
//! table, with the same validation as a model file. Monte Carlo components keep their
//! `seed` during the fit (common random numbers), so χ² is a smooth function of the
//! parameters; the error of the one Monte Carlo realization is reported separately
//! ([`FittedParameter::stderr_monte_carlo`]).
//!
//! Standard errors come from the covariance `(JᵀJ)⁻¹ · χ²/dof` at the minimum; a
//! parameter that stops on a bound is flagged (`at_bound`), its standard error then being
//! the curvature of χ² there rather than a symmetric interval.
//!
//! # Examples
//! ```
//! use polscat::data::parse_measured;
//! use polscat::fit::{fit, LevenbergMarquardt, ScanFit};
//! use polscat::Polarization;
//! // A Lambertian reflector of reflectance 0.3 (brdf 0.3/π), measured to 1%.
//! let data = parse_measured(
//!     "theta_i,theta_s,phi_s,brdf,brdf_err\n\
//!      30,0,0,0.0955,0.001\n30,20,0,0.0954,0.001\n30,-40,0,0.0956,0.001\n",
//!     "white.csv", Polarization::Unpolarized).unwrap();
//! let model = "[[component]]\ntype = \"lambertian\"\nreflectance = 0.5  # a guess\n";
//! let problem = ScanFit::new(model, "white.toml", &data, &["reflectance".parse().unwrap()]).unwrap();
//! let report = fit(&problem, &LevenbergMarquardt::new(), |_| {}).unwrap();
//! let rho = &report.parameters[0];
//! assert!((rho.value - 0.3).abs() < 2.0 * rho.stderr.unwrap());
//! assert!(problem.fitted_text(&report.values()).unwrap().contains("# a guess"));
//! ```

mod job;
mod lm;
mod params;
mod report;

pub use job::{summary, FitJob, FitOutcome, FitRequest};
pub use lm::{LeastSquares, LevenbergMarquardt, Minimum, Progress, Termination};
pub use params::{edit_model_text, FreeParameter, FreeSpec, ParamKey, ParamPath, Wavelengths};
pub use report::{
    fit, Comparison, FitReport, FittedParameter, WavelengthChi2, ADDING_DOUBLING_DIFFERENCE_STEP,
    MONTE_CARLO_DIFFERENCE_STEP,
};

use crate::config::{self, ConfigError};
use crate::data::{GeometryRow, MeasuredData, Quantity};
use crate::geometry::Geometry;
use crate::model::{Estimate, Model};
use crate::polar::{Basis, BasisChange, BasisError, Polarization};
use crate::polar::{PolarizationParameters, Stokes};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::collections::BTreeMap;

/// The error of setting up or running a fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The model file is invalid (or a value the fit tried is, which the bounds prevent).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The measured-data file is unreadable or invalid.
    #[error(transparent)]
    Data(#[from] crate::data::DataError),
    /// A parameter path that names no fittable parameter.
    #[error("free parameter '{path}': {message}")]
    Path {
        /// The path as given.
        path: String,
        /// Why, and what would be valid.
        message: String,
    },
    /// A bound outside the key's valid range, or an empty box.
    #[error("free parameter '{path}': {message}")]
    Bound {
        /// The path.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A data file without a usable measurement.
    #[error("{origin}: {message}")]
    NoData {
        /// The data file.
        origin: String,
        /// What is missing.
        message: String,
    },
    /// No free parameter, or as many as there are measurements.
    #[error("{origin}: {residuals} measured value(s) cannot determine {parameters} free parameter(s); free fewer parameters or measure more")]
    TooFewData {
        /// The data file.
        origin: String,
        /// The number of residuals.
        residuals: usize,
        /// The number of free parameters.
        parameters: usize,
    },
    /// The data do not determine some parameters separately.
    #[error("the fit is singular: {message}; the data cannot tell {} apart — fix one of them or free a different combination", degenerate.join(", "))]
    Singular {
        /// The degenerate parameters' paths.
        degenerate: Vec<String>,
        /// How they are degenerate.
        message: String,
    },
    /// The solver ran out of iterations.
    #[error("the fit did not converge in {iterations} iterations (χ² = {chi2:.6}); allow more iterations or start nearer")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// χ² reached.
        chi2: f64,
    },
    /// No free parameter was given.
    #[error("nothing to fit: give at least one free parameter")]
    NothingFree,
    /// A difference step outside `(0, 0.5)`.
    #[error("difference step {0} is out of range; valid: 0 < step < 0.5")]
    DifferenceStep(f64),
    /// The model text could not be edited.
    #[error("cannot write the fitted model: {message}")]
    Edit {
        /// Why.
        message: String,
    },
    /// A data row in a basis that is undefined at its geometry.
    #[error("{origin}: line {line}: {source}")]
    Basis {
        /// The data file.
        origin: String,
        /// The row's line in it.
        line: u64,
        /// What is wrong.
        #[source]
        source: BasisError,
    },
}

/// One measured value as the fit compares it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Term {
    quantity: Quantity,
    /// The measured value (`ln brdf` for brdf).
    value: f64,
    /// Its standard error on the compared scale (`σ/brdf` for brdf).
    sigma: f64,
    /// The value as measured (brdf itself, not its log).
    measured: f64,
    /// The uncertainty as the file gives it.
    err: Option<f64>,
}

/// One measured point: where, with what incident light, in which basis, and what was
/// measured.
#[derive(Clone, Debug, PartialEq)]
struct Point {
    row: GeometryRow,
    geometry: Geometry,
    polarization: Polarization,
    /// The incident state, in the point's basis.
    s_in: Stokes,
    /// The basis the data file gives for this row, if any.
    file_basis: Option<Basis>,
    /// Its line in the data file.
    line: u64,
    /// The change of the model's Mueller matrix into the point's basis.
    change: BasisChange,
    terms: Vec<Term>,
}

/// The least-squares problem of fitting a model file to a measured data set.
#[derive(Clone, Debug)]
pub struct ScanFit {
    model_text: String,
    model_origin: String,
    data_origin: String,
    mode: crate::geometry::Mode,
    basis: Basis,
    table: toml::Table,
    /// The wavelength (µm) of the rows without one of their own (`None`: the model
    /// file's).
    wavelength: Option<f64>,
    /// The model file's `wavelength` (or the default), µm.
    file_wavelength: f64,
    /// The distinct wavelengths of the rows (`None`: `wavelength`), in order of first
    /// appearance; the model is built once at each per evaluation.
    wavelengths: Vec<Option<f64>>,
    /// The index into `wavelengths` of each point.
    wavelength_of: Vec<usize>,
    params: Vec<FreeParameter>,
    points: Vec<Point>,
    residual_count: usize,
    quantities: Vec<Quantity>,
    notes: Vec<String>,
}

/// The opening of the note that says in which bases the data are compared.
const BASIS_NOTE: &str = "the model is compared in the data's polarization basis:";

/// The wrapped difference of two axis angles in degrees, in `[−90°, 90°)`.
pub fn axis_difference(a: f64, b: f64) -> f64 {
    (a - b + 90.0).rem_euclid(180.0) - 90.0
}

/// Natural log with a floor, so a model that vanishes at a point gives a large, finite
/// residual rather than `−∞`.
fn ln_floor(x: f64) -> f64 {
    x.max(1e-300).ln()
}

/// The model's value of `quantity` on the compared scale.
fn predicted(quantity: Quantity, e: &Estimate, p: &PolarizationParameters) -> f64 {
    match quantity {
        Quantity::Brdf => ln_floor(p.brdf),
        Quantity::Eta => p.eta,
        Quantity::Dop => p.dop,
        Quantity::Docp => p.docp,
        Quantity::Mueller(r, c) => e.value[(r, c)],
    }
}

/// The value of `quantity` for a model's Mueller matrix `m` (sr⁻¹) and incident Stokes
/// vector `s_in`, in the units of a measured-data file (brdf in sr⁻¹, eta in degrees).
pub fn model_quantity(quantity: Quantity, m: &crate::polar::Mueller, s_in: &Stokes) -> f64 {
    let p = PolarizationParameters::of(&(m * s_in));
    match quantity {
        Quantity::Brdf => p.brdf,
        Quantity::Eta => p.eta,
        Quantity::Dop => p.dop,
        Quantity::Docp => p.docp,
        Quantity::Mueller(r, c) => m[(r, c)],
    }
}

/// The residual of one term for the model's prediction.
fn residual(t: &Term, model: f64) -> f64 {
    match t.quantity {
        Quantity::Eta => axis_difference(model, t.value) / t.sigma,
        _ => (model - t.value) / t.sigma,
    }
}

impl ScanFit {
    /// The problem of fitting the model file `model_text` (named `model_origin` in errors)
    /// to `data`, with the free parameters `free`.
    ///
    /// # Errors
    /// [`FitError::Config`] for an invalid model, [`FitError::Path`] / [`FitError::Bound`]
    /// for a bad free parameter, [`FitError::NoData`] when no measured value is usable,
    /// [`FitError::TooFewData`] when there are no more values than parameters.
    pub fn new(
        model_text: &str,
        model_origin: &str,
        data: &MeasuredData,
        free: &[FreeSpec],
    ) -> Result<Self, FitError> {
        // Validate first, for the messages of a model file (with line numbers).
        let mode = config::parse_model(model_text, model_origin)?.mode();
        let table: toml::Table =
            model_text
                .parse()
                .map_err(|e: toml::de::Error| ConfigError::Syntax {
                    origin: model_origin.to_string(),
                    message: e.message().to_string(),
                })?;
        if free.is_empty() {
            return Err(FitError::NothingFree);
        }
        // The model file's wavelength (validated above), that of rows without their own.
        let file_wavelength = table
            .get("wavelength")
            .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .unwrap_or(crate::dispersion::DEFAULT_WAVELENGTH);
        // The distinct wavelengths of the data, for parameters freed at each (`@each`).
        let mut data_wavelengths: Vec<f64> = Vec::new();
        for p in &data.points {
            let w = p.row.wavelength.unwrap_or(file_wavelength);
            if !data_wavelengths
                .iter()
                .any(|&v| params::same_wavelength(v, w))
            {
                data_wavelengths.push(w);
            }
        }
        data_wavelengths.sort_by(f64::total_cmp);
        let (params, mut notes) = params::resolve(&table, model_origin, free, &data_wavelengths)?;

        let mut points = Vec::with_capacity(data.points.len());
        let mut unweighted = BTreeMap::new();
        let mut nonpositive = 0;
        let mut quantities = Vec::new();
        for p in &data.points {
            let mut terms = Vec::with_capacity(p.observations.len());
            for o in &p.observations {
                let term = match o.quantity {
                    Quantity::Brdf => {
                        if o.value <= 0.0 {
                            nonpositive += 1;
                            continue;
                        }
                        Term {
                            quantity: o.quantity,
                            value: o.value.ln(),
                            sigma: o.err.map_or(1.0, |e| e / o.value),
                            measured: o.value,
                            err: o.err,
                        }
                    }
                    q => Term {
                        quantity: q,
                        value: o.value,
                        sigma: o.err.unwrap_or(1.0),
                        measured: o.value,
                        err: o.err,
                    },
                };
                if o.err.is_none() {
                    *unweighted.entry(o.quantity.column()).or_insert(0usize) += 1;
                }
                if !quantities.contains(&o.quantity) {
                    quantities.push(o.quantity);
                }
                terms.push(term);
            }
            if !terms.is_empty() {
                points.push(Point {
                    row: p.row,
                    geometry: p.row.geometry,
                    polarization: p.polarization,
                    s_in: p.polarization.stokes(),
                    file_basis: p.basis,
                    line: p.line,
                    change: BasisChange::identity(),
                    terms,
                });
            }
        }
        if nonpositive > 0 {
            notes.push(format!(
                "{nonpositive} brdf value(s) ≤ 0 left out: brdf is compared on a log scale"
            ));
        }
        for (q, count) in &unweighted {
            let scale = if q == "brdf" {
                "σ = 1 on ln brdf"
            } else if q == "eta" {
                "σ = 1°"
            } else {
                "σ = 1"
            };
            notes.push(format!(
                "{count} {q} value(s) have no {q}_err: unit weights ({scale}); the standard errors are scaled by χ²/dof"
            ));
        }
        let residual_count: usize = points.iter().map(|p| p.terms.len()).sum();
        if residual_count == 0 {
            return Err(FitError::NoData {
                origin: data.origin.clone(),
                message: "no usable measured value (every quantity cell is empty, or brdf ≤ 0)"
                    .into(),
            });
        }
        if residual_count <= params.len() {
            return Err(FitError::TooFewData {
                origin: data.origin.clone(),
                residuals: residual_count,
                parameters: params.len(),
            });
        }
        quantities.sort_by_key(|q| Quantity::all().iter().position(|a| a == q));
        let mut wavelengths: Vec<Option<f64>> = Vec::new();
        let wavelength_of = points
            .iter()
            .map(|p| {
                let w = p.row.wavelength;
                let bits = |x: &Option<f64>| x.map(f64::to_bits);
                match wavelengths.iter().position(|v| bits(v) == bits(&w)) {
                    Some(i) => i,
                    None => {
                        wavelengths.push(w);
                        wavelengths.len() - 1
                    }
                }
            })
            .collect();
        let fit = ScanFit {
            model_text: model_text.to_string(),
            model_origin: model_origin.to_string(),
            data_origin: data.origin.clone(),
            mode,
            basis: Basis::Psps,
            table,
            wavelength: None,
            file_wavelength,
            wavelengths,
            wavelength_of,
            params,
            points,
            residual_count,
            quantities,
            notes,
        };
        // The model must build at every wavelength of the data.
        fit.models_at(&fit.start())?;
        fit.with_basis(Basis::Psps)
    }

    /// The problem with the model evaluated at `wavelength` (µm) for the data rows
    /// without a `wavelength` column (`None`: at the model file's `wavelength`).
    ///
    /// # Errors
    /// [`FitError::Config`] for a wavelength out of range or outside a table the model
    /// names.
    pub fn with_wavelength(mut self, wavelength: Option<f64>) -> Result<Self, FitError> {
        let (old, new) = (
            self.lambda(&None),
            wavelength.unwrap_or(self.file_wavelength),
        );
        if self.wavelengths.contains(&None) && !params::same_wavelength(old, new) {
            // The parameters freed per wavelength that served the rows without one now
            // serve them at the new wavelength.
            let taken = self.data_wavelengths();
            for p in &mut self.params {
                if p.wavelength
                    .is_some_and(|w| params::same_wavelength(w, old))
                {
                    if taken.iter().any(|&w| params::same_wavelength(w, new)) {
                        return Err(FitError::Path {
                            path: p.path.clone(),
                            message: format!(
                                "the rows without a wavelength are now at {new} µm, which other rows have too: give every row its wavelength"
                            ),
                        });
                    }
                    p.wavelength = Some(new);
                    let base = p.path.split('@').next().unwrap_or(&p.path).to_string();
                    p.path = format!("{base}@{new}");
                }
            }
        }
        self.wavelength = wavelength;
        self.models_at(&self.start())?;
        Ok(self)
    }

    /// The problem with `basis` as the polarization basis of the data rows that do not
    /// name one in a `basis` column (default [`Basis::Psps`]). The model's Mueller
    /// matrices are converted into each row's basis (THEORY.md Sec. 12) before they are
    /// compared; the data are not touched, and each row's incident state is read in its
    /// basis.
    ///
    /// # Errors
    /// [`FitError::Basis`] naming the first row whose basis is undefined at its geometry
    /// (`plane` at exact forward or back scattering).
    pub fn with_basis(mut self, basis: Basis) -> Result<Self, FitError> {
        self.basis = basis;
        self.notes.retain(|n| !n.starts_with(BASIS_NOTE));
        let mut named: Vec<&str> = Vec::new();
        for p in &self.points {
            let name = p.file_basis.unwrap_or(basis).name();
            if !named.contains(&name) {
                named.push(name);
            }
        }
        if named != ["psps"] {
            self.notes.push(format!(
                "{BASIS_NOTE} {} (THEORY.md Sec. 12; rows without a basis column: {basis})",
                named.join(", ")
            ));
        }
        for p in &mut self.points {
            let b = p.file_basis.unwrap_or(basis);
            p.change = b
                .change(&p.geometry, self.mode)
                .map_err(|source| FitError::Basis {
                    origin: self.data_origin.clone(),
                    line: p.line,
                    source,
                })?;
        }
        Ok(self)
    }

    /// The basis of the data rows without a `basis` column ([`ScanFit::with_basis`]).
    pub fn basis(&self) -> Basis {
        self.basis
    }

    /// The free parameters, in the order given.
    pub fn parameters(&self) -> &[FreeParameter] {
        &self.params
    }

    /// The starting values.
    pub fn start(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.start).collect()
    }

    /// Notes about the set-up (unit weights, values left out, clamped starts).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// The quantities compared, in column order.
    pub fn quantities(&self) -> &[Quantity] {
        &self.quantities
    }

    /// The number of measured values compared.
    pub fn residual_count(&self) -> usize {
        self.residual_count
    }

    /// The model with the free parameters set to `x`.
    ///
    /// # Errors
    /// [`FitError::Config`] if `x` is outside the keys' ranges.
    pub fn model_at(&self, x: &[f64]) -> Result<Model, FitError> {
        let t = params::apply(&self.table, &self.params, x, Some(self.lambda(&None)));
        Ok(config::model_from_table_at(
            &t,
            &self.model_origin,
            self.wavelength,
        )?)
    }

    /// The model with the free parameters set to `x` at the wavelength of a data row
    /// (`None`: the problem's, as [`ScanFit::model_at`]).
    ///
    /// # Errors
    /// As [`ScanFit::models_at`].
    pub fn model_at_wavelength(
        &self,
        x: &[f64],
        wavelength: Option<f64>,
    ) -> Result<Model, FitError> {
        // The shared parameters and those freed at this wavelength (`@each`).
        let t = params::apply(&self.table, &self.params, x, Some(self.lambda(&wavelength)));
        Ok(config::model_from_table_at(
            &t,
            &self.model_origin,
            wavelength.or(self.wavelength),
        )?)
    }

    /// The models with the free parameters set to `x`, one per distinct wavelength of
    /// the data rows (in the order of [`ScanFit::wavelengths`]).
    ///
    /// # Errors
    /// [`FitError::Config`] if `x` is outside the keys' ranges, or a wavelength outside a
    /// table the model names.
    pub fn models_at(&self, x: &[f64]) -> Result<Vec<Model>, FitError> {
        self.wavelengths
            .iter()
            .map(|w| {
                // The shared parameters and those freed at this wavelength (`@each`).
                let t = params::apply(&self.table, &self.params, x, Some(self.lambda(w)));
                Ok(config::model_from_table_at(
                    &t,
                    &self.model_origin,
                    w.or(self.wavelength),
                )?)
            })
            .collect()
    }

    /// The distinct wavelengths (µm) the data rows are evaluated at, in order of first
    /// appearance (`None`: the rows without a `wavelength`, at the problem's wavelength).
    pub fn wavelengths(&self) -> &[Option<f64>] {
        &self.wavelengths
    }

    /// The wavelength (µm) of the rows without one of their own: `--wavelength`'s, else
    /// the model file's.
    pub fn default_wavelength(&self) -> f64 {
        self.lambda(&None)
    }

    /// The wavelength (µm) an entry of [`ScanFit::wavelengths`] stands for.
    fn lambda(&self, w: &Option<f64>) -> f64 {
        w.or(self.wavelength).unwrap_or(self.file_wavelength)
    }

    /// The distinct wavelengths (µm) of the data, increasing: the rows' own, and the
    /// problem's for the rows without one.
    pub fn data_wavelengths(&self) -> Vec<f64> {
        let mut out: Vec<f64> = self.wavelengths.iter().map(|w| self.lambda(w)).collect();
        out.sort_by(f64::total_cmp);
        out
    }

    /// The wavelength (µm) of each point, in data order.
    fn point_wavelengths(&self) -> Vec<f64> {
        self.wavelength_of
            .iter()
            .map(|&i| self.lambda(&self.wavelengths[i]))
            .collect()
    }

    /// The model file's text with the free parameters set to `x`, comments and layout kept.
    ///
    /// # Errors
    /// [`FitError::Edit`] if the text cannot be edited.
    pub fn fitted_text(&self, x: &[f64]) -> Result<String, FitError> {
        edit_model_text(&self.model_text, &self.params, x)
    }

    /// Whether the model has Monte Carlo components: its estimate at the first point has a
    /// nonzero standard error at the starting values.
    ///
    /// # Errors
    /// As [`ScanFit::model_at`].
    pub fn is_monte_carlo(&self) -> Result<bool, FitError> {
        let model = self.model_at(&self.start())?;
        let e = model.estimate(&self.points[0].geometry);
        Ok(e.stderr.iter().any(|&s| s > 0.0))
    }

    /// Whether the model has a component solved by adding–doubling, whose result rounding
    /// leaves noisy at about 1e-6 (a lossless half-space's doubling).
    ///
    /// # Errors
    /// As [`ScanFit::model_at`].
    pub fn is_adding_doubling(&self) -> Result<bool, FitError> {
        let model = self.model_at(&self.start())?;
        Ok(model.components().iter().any(|w| {
            matches!(&w.component, crate::model::Component::RadiativeTransfer(r)
                if r.method() == crate::model::Method::AddingDoubling)
        }))
    }

    /// Every measured value beside the model's prediction with parameters `x`, in data
    /// order (for plots and residual tables).
    ///
    /// # Errors
    /// As [`ScanFit::model_at`].
    pub fn compare(&self, x: &[f64]) -> Result<Vec<Comparison>, FitError> {
        let estimates = self.estimates(&self.models_at(x)?);
        let lambdas = self.point_wavelengths();
        let mut out = Vec::with_capacity(self.residual_count);
        for ((p, e), &wavelength) in self.points.iter().zip(&estimates).zip(&lambdas) {
            let pp = PolarizationParameters::of(&(e.value * p.s_in));
            for t in &p.terms {
                let compared = predicted(t.quantity, e, &pp);
                out.push(Comparison {
                    row: p.row,
                    wavelength,
                    polarization: p.polarization,
                    quantity: t.quantity,
                    measured: t.measured,
                    err: t.err,
                    model: if t.quantity == Quantity::Brdf {
                        pp.brdf
                    } else {
                        compared
                    },
                    residual: residual(t, compared),
                });
            }
        }
        Ok(out)
    }

    /// The model's estimates at every point, each in its point's basis: closed forms point
    /// by point in parallel; Monte Carlo models as one batch, so that each incident side is
    /// drawn once per angle of incidence rather than once per point (the numbers are the
    /// same either way).
    ///
    /// Each point is evaluated with the model of its wavelength (`models` as
    /// [`ScanFit::models_at`] gives them); a point's numbers do not depend on the other
    /// points of its batch.
    fn estimates(&self, models: &[Model]) -> Vec<Estimate> {
        if let [model] = models {
            return Self::estimates_of(model, &self.points.iter().collect::<Vec<_>>());
        }
        let mut out: Vec<Option<Estimate>> = vec![None; self.points.len()];
        for (i, model) in models.iter().enumerate() {
            let rows: Vec<usize> = (0..self.points.len())
                .filter(|&k| self.wavelength_of[k] == i)
                .collect();
            let points: Vec<&Point> = rows.iter().map(|&k| &self.points[k]).collect();
            for (e, &k) in Self::estimates_of(model, &points).into_iter().zip(&rows) {
                out[k] = Some(e);
            }
        }
        out.into_iter()
            .map(|e| e.expect("every point has a wavelength"))
            .collect()
    }

    /// One model's estimates at `points`.
    fn estimates_of(model: &Model, points: &[&Point]) -> Vec<Estimate> {
        if model.shares_work() {
            let geometries: Vec<_> = points.iter().map(|p| p.geometry).collect();
            let changes: Vec<_> = points.iter().map(|p| p.change).collect();
            return model.estimate_many_changed(&geometries, &changes, &|_| {});
        }
        points
            .par_iter()
            .with_min_len(8)
            .map(|p| p.change.estimate(&model.estimate(&p.geometry)))
            .collect()
    }

    /// Residuals and, per residual, the standard error of the model's prediction (nonzero
    /// only for Monte Carlo components) in the same units.
    fn residuals_with_model_error(
        &self,
        x: &[f64],
    ) -> Result<(DVector<f64>, DVector<f64>), FitError> {
        let estimates = self.estimates(&self.models_at(x)?);
        let mut r = Vec::with_capacity(self.residual_count);
        let mut m = Vec::with_capacity(self.residual_count);
        for (p, e) in self.points.iter().zip(&estimates) {
            let s = e.value * p.s_in;
            let se =
                (e.stderr.component_mul(&e.stderr) * p.s_in.component_mul(&p.s_in)).map(f64::sqrt);
            let pp = PolarizationParameters::of(&s);
            let pe = PolarizationParameters::stderr_of(&s, &se);
            for t in &p.terms {
                r.push(residual(t, predicted(t.quantity, e, &pp)));
                let model_se = match t.quantity {
                    Quantity::Brdf if pp.brdf > 0.0 => pe.brdf / pp.brdf,
                    Quantity::Brdf => 0.0,
                    Quantity::Eta => pe.eta,
                    Quantity::Dop => pe.dop,
                    Quantity::Docp => pe.docp,
                    Quantity::Mueller(i, j) => e.stderr[(i, j)],
                };
                m.push(model_se / t.sigma);
            }
        }
        Ok((DVector::from_vec(r), DVector::from_vec(m)))
    }
}

impl LeastSquares for ScanFit {
    type Error = FitError;

    fn parameter_count(&self) -> usize {
        self.params.len()
    }

    fn residuals(&self, x: &[f64]) -> Result<DVector<f64>, FitError> {
        let estimates = self.estimates(&self.models_at(x)?);
        let mut r = Vec::with_capacity(self.residual_count);
        for (p, e) in self.points.iter().zip(&estimates) {
            let pp = PolarizationParameters::of(&(e.value * p.s_in));
            r.extend(
                p.terms
                    .iter()
                    .map(|t| residual(t, predicted(t.quantity, e, &pp))),
            );
        }
        Ok(DVector::from_vec(r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_differences_wrap_as_axes() {
        assert!((axis_difference(89.0, -89.0) - (-2.0)).abs() < 1e-12);
        assert!((axis_difference(-89.0, 89.0) - 2.0).abs() < 1e-12);
        assert!((axis_difference(10.0, 5.0) - 5.0).abs() < 1e-12);
        assert!((axis_difference(100.0, -80.0)).abs() < 1e-12);
    }
}
