//! The evaluation plan shared by every front end: which geometries, what output, with or
//! without standard errors, validated into a plan and run.
//!
//! An [`EvalRequest`] names the geometries (a [`Scan`] at one incidence and azimuth, rows
//! of a geometry file, or flat arrays of angles) and the [`Output`]: the Mueller-matrix
//! BRDF, the scattered Stokes vector for an incident polarization, or that vector with
//! its polarization parameters (THEORY.md Sec. 2). [`EvalPlan::new`] validates it;
//! [`EvalPlan::run`] estimates Monte Carlo models in one batch (the incident side drawn
//! once per angle of incidence, Stokes vectors estimated directly with their covariance),
//! reporting progress; closed-form models are evaluated row by row, on demand, by
//! [`Evaluation::row`], so a front end can format or store rows in parallel chunks
//! without a table of estimates in memory.
//!
//! Every output is written in the request's polarization [`Basis`] (THEORY.md Sec. 12;
//! default [`Basis::Psps`], the s/p basis of each ray, in which nothing is converted), and
//! an incident polarization is given in it. A geometry at which the basis is undefined is
//! a [`PlanError::Basis`] naming its row, found by [`EvalPlan::new`] before anything is
//! evaluated.
//!
//! A plan built from a model file ([`EvalPlan::from_source`]) evaluates each geometry at
//! its vacuum wavelength — the request's wavelengths, else a geometry file's `wavelength`
//! column, else the source's own — with one model built per distinct wavelength and kept
//! for the whole evaluation (THEORY.md Sec. 14).
//!
//! The numbers of a row depend only on the model (at the row's wavelength), the geometry,
//! the output, the basis and whether standard errors were asked for — not on the front
//! end, the thread count, the order in which rows are taken or the other rows of the
//! plan.
//!
//! ```
//! use polscat::eval::{EvalPlan, EvalRequest, Geometries, Output, Value};
//! use polscat::{parse_model, Polarization};
//! let model = parse_model("[[component]]\ntype = \"lambertian\"\nreflectance = 0.5\n", "m.toml").unwrap();
//! let request = EvalRequest::new(
//!     Geometries::Scan { theta_i: 30.0, scan: "-60:60:30".parse().unwrap(), phi_s: 0.0 },
//!     Output::Parameters(Polarization::S),
//! );
//! let plan = EvalPlan::new(&model, request).unwrap();
//! let rows = plan.run(&|_| {}).unwrap().rows().unwrap();
//! assert_eq!(rows.len(), 5);
//! let Value::Parameters { value, .. } = rows[0].value else { unreachable!() };
//! assert!((value.brdf - 0.5 / std::f64::consts::PI).abs() < 1e-15 && value.dop == 0.0);
//! ```

use crate::config::{ConfigError, ModelSource};
use crate::data::GeometryRow;
use crate::geometry::{Geometry, GeometryError};
use crate::model::{Estimate, Model, StokesEstimate};
use crate::polar::{Basis, BasisChange, BasisError, Polarization, PolarizationParameters, Stokes};
use rayon::prelude::*;

mod scan;

pub use scan::{Scan, ScanError, MAX_SCAN_POINTS};

/// Where the geometries of an evaluation come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometries {
    /// A scan of `θs` at incidence `theta_i` and azimuth `phi_s` (degrees).
    Scan {
        /// Angle of incidence θi (degrees).
        theta_i: f64,
        /// The scattering angles.
        scan: Scan,
        /// Azimuth φs of the scan (degrees; 0 is the plane of incidence).
        phi_s: f64,
    },
    /// Validated rows, as a geometry file gives them ([`crate::data::read_geometries`]).
    Rows(Vec<GeometryRow>),
    /// Angles in degrees, one geometry per index, validated as they are evaluated (so an
    /// array front end converts each angle once); an invalid one is reported with its
    /// index.
    Degrees {
        /// θi of each geometry.
        theta_i: Vec<f64>,
        /// θs of each geometry (signed in-plane convention).
        theta_s: Vec<f64>,
        /// φs of each geometry.
        phi_s: Vec<f64>,
    },
}

/// What an evaluation gives at each geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Output {
    /// The Mueller-matrix BRDF (or BTDF), sr⁻¹, in the request's basis.
    Mueller,
    /// The scattered Stokes vector for unit incident light of this polarization, both in
    /// the request's basis.
    Stokes(Polarization),
    /// The scattered Stokes vector and its polarization parameters (THEORY.md Sec. 2).
    Parameters(Polarization),
}

/// An evaluation as a front end asks for it. Build it with [`EvalRequest::new`] and the
/// `with_*` methods (more options may be added without breaking callers).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct EvalRequest {
    /// The geometries.
    pub geometries: Geometries,
    /// What to compute at each.
    pub output: Output,
    /// Whether standard errors are wanted (of Monte Carlo estimates; 0 for closed forms).
    pub stderr: bool,
    /// The polarization basis of the output and of the incident polarization.
    pub basis: Basis,
    /// The vacuum wavelength (µm) of each geometry, in order (empty: each row's own, from
    /// a geometry file's `wavelength` column, or the model's).
    pub wavelengths: Vec<f64>,
}

impl EvalRequest {
    /// A request for `output` at `geometries`, without standard errors.
    pub fn new(geometries: Geometries, output: Output) -> Self {
        EvalRequest {
            geometries,
            output,
            stderr: false,
            basis: Basis::Psps,
            wavelengths: Vec::new(),
        }
    }

    /// The same request with a vacuum wavelength (µm) for each geometry, in order: the
    /// model is evaluated at each geometry's ([`EvalPlan::from_source`]).
    pub fn with_wavelengths(mut self, wavelengths: Vec<f64>) -> Self {
        self.wavelengths = wavelengths;
        self
    }

    /// The same request with (or without) standard errors.
    pub fn with_stderr(mut self, stderr: bool) -> Self {
        self.stderr = stderr;
        self
    }

    /// The same request written in the polarization basis `basis` (THEORY.md Sec. 12).
    pub fn with_basis(mut self, basis: Basis) -> Self {
        self.basis = basis;
        self
    }
}

/// The error of planning or running an evaluation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Angle arrays of different lengths.
    #[error("theta_i, theta_s and phi_s have different lengths ({0}, {1}, {2})")]
    Lengths(usize, usize, usize),
    /// A wavelength list of another length than the geometries.
    #[error("{wavelengths} wavelengths for {geometries} geometries")]
    Wavelengths {
        /// The number of wavelengths given.
        wavelengths: usize,
        /// The number of geometries.
        geometries: usize,
    },
    /// A geometry with a wavelength of its own, in a plan of one built model (which
    /// cannot be rebuilt at another wavelength); its row is `index + 1`.
    #[error("row {}: a wavelength per row needs the model file (an evaluation plan built from its source)", index + 1)]
    WavelengthWithoutSource {
        /// Position among the request's geometries.
        index: usize,
    },
    /// The model cannot be built at the wavelength of row `index + 1` (a wavelength
    /// outside a table it names, or out of range).
    #[error("row {} (wavelength {wavelength} µm): {error}", index + 1)]
    Model {
        /// Position of the first geometry at that wavelength.
        index: usize,
        /// The wavelength, µm.
        wavelength: f64,
        /// Why the model cannot be built there.
        error: ConfigError,
    },
    /// An invalid geometry, at flat position `index`.
    #[error("{error}")]
    Geometry {
        /// Position among the request's geometries.
        index: usize,
        /// What is wrong with it.
        error: GeometryError,
    },
    /// A geometry at which the request's basis is undefined; its row is `index + 1`
    /// (of a geometry file, or of a scan).
    #[error("row {}: {error}", index + 1)]
    Basis {
        /// Position among the request's geometries.
        index: usize,
        /// The basis.
        basis: Basis,
        /// Why it is undefined there.
        error: BasisError,
    },
}

/// The validated geometries of a plan.
#[derive(Clone, Debug, PartialEq)]
enum Source {
    Rows(Vec<GeometryRow>),
    Degrees {
        theta_i: Vec<f64>,
        theta_s: Vec<f64>,
        phi_s: Vec<f64>,
    },
}

/// The models of a plan: one given by the caller, or those built from a model file, one
/// per distinct wavelength of the geometries, with the model of each geometry.
#[derive(Clone, Debug)]
enum Models<'m> {
    One(&'m Model),
    Built {
        models: Vec<Model>,
        /// The index into `models` of each geometry (empty when there is one model).
        of_row: Vec<usize>,
    },
}

/// A validated evaluation of a model (at one wavelength, or at each geometry's).
#[derive(Clone, Debug)]
pub struct EvalPlan<'m> {
    models: Models<'m>,
    source: Source,
    output: Output,
    stderr: bool,
    basis: Basis,
}

/// The estimates made up front for a Monte Carlo model.
#[derive(Clone, Debug, Default)]
enum Batch {
    /// None: rows are evaluated on demand.
    #[default]
    None,
    Mueller(Vec<Estimate>),
    Stokes(Vec<StokesEstimate>),
}

/// A plan that has run: its rows, taken in any order, from any thread.
#[derive(Clone, Debug)]
pub struct Evaluation<'p> {
    plan: &'p EvalPlan<'p>,
    batch: Batch,
}

/// What was computed at one geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// The Mueller matrix; its standard errors are zero unless they were asked for.
    Mueller(Estimate),
    /// The scattered Stokes vector; its errors are zero unless they were asked for.
    Stokes(StokesEstimate),
    /// The scattered Stokes vector and its polarization parameters.
    Parameters {
        /// The Stokes vector (errors zero unless asked for).
        stokes: StokesEstimate,
        /// The parameters of `stokes.value`.
        value: PolarizationParameters,
        /// Their first-order standard errors, from the Stokes covariance, if asked for.
        stderr: Option<PolarizationParameters>,
    },
}

/// One evaluated geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// The geometry, as written and as evaluated.
    pub geometry: GeometryRow,
    /// What was computed there.
    pub value: Value,
}

/// The names of the parameter columns, in [`Row::push_values`] order.
const PARAMETER_NAMES: [&str; 8] = ["I", "Q", "U", "V", "brdf", "eta", "dop", "docp"];

impl<'m> EvalPlan<'m> {
    /// Validates `request` for `model`.
    ///
    /// # Errors
    /// [`PlanError`] for a scan at an invalid incidence or azimuth, angle arrays of
    /// different lengths, or (for a basis other than [`Basis::Psps`]) the first geometry,
    /// in order, that is invalid or at which the basis is undefined.
    pub fn new(model: &'m Model, request: EvalRequest) -> Result<Self, PlanError> {
        let EvalRequest {
            geometries,
            output,
            stderr,
            basis,
            wavelengths,
        } = request;
        let source = Self::validated_source(geometries)?;
        if let Some(index) = match &source {
            Source::Rows(rows) => rows.iter().position(|r| r.wavelength.is_some()),
            Source::Degrees { .. } => None,
        } {
            return Err(PlanError::WavelengthWithoutSource { index });
        }
        if !wavelengths.is_empty() {
            return Err(PlanError::WavelengthWithoutSource { index: 0 });
        }
        Self::finish(Models::One(model), source, (output, stderr, basis))
    }

    /// Validates `request` for the model file `model`, built once at each distinct
    /// wavelength of the geometries (the request's wavelengths, else each row's
    /// `wavelength`, else the source's own); each geometry is evaluated with the model
    /// of its wavelength.
    ///
    /// # Errors
    /// As [`EvalPlan::new`]; [`PlanError::Wavelengths`] for a wavelength list of another
    /// length than the geometries, [`PlanError::Model`] naming the first row at a
    /// wavelength the model cannot be built at.
    pub fn from_source(model: &ModelSource, request: EvalRequest) -> Result<Self, PlanError> {
        let EvalRequest {
            geometries,
            output,
            stderr,
            basis,
            wavelengths,
        } = request;
        let source = Self::validated_source(geometries)?;
        let len = match &source {
            Source::Rows(rows) => rows.len(),
            Source::Degrees { theta_i, .. } => theta_i.len(),
        };
        let wavelength = |k: usize| -> Option<f64> {
            if !wavelengths.is_empty() {
                return Some(wavelengths[k]);
            }
            match &source {
                Source::Rows(rows) => rows[k].wavelength,
                Source::Degrees { .. } => None,
            }
        };
        if !wavelengths.is_empty() && wavelengths.len() != len {
            return Err(PlanError::Wavelengths {
                wavelengths: wavelengths.len(),
                geometries: len,
            });
        }
        // The distinct wavelengths in order of first appearance, with the row of each.
        let mut distinct: Vec<(Option<f64>, usize)> = Vec::new();
        let mut of_row = Vec::with_capacity(len);
        for k in 0..len {
            let w = wavelength(k);
            let same = |d: &(Option<f64>, usize)| d.0.map(f64::to_bits) == w.map(f64::to_bits);
            let index = match distinct.iter().position(same) {
                Some(i) => i,
                None => {
                    distinct.push((w, k));
                    distinct.len() - 1
                }
            };
            of_row.push(index);
        }
        if distinct.is_empty() {
            distinct.push((None, 0));
        }
        let models = distinct
            .iter()
            .map(|&(w, index)| {
                model.model_at(w).map_err(|error| PlanError::Model {
                    index,
                    wavelength: w.unwrap_or(f64::NAN),
                    error,
                })
            })
            .collect::<Result<Vec<Model>, _>>()?;
        if models.len() == 1 {
            of_row.clear();
        }
        Self::finish(
            Models::Built { models, of_row },
            source,
            (output, stderr, basis),
        )
    }

    fn finish(
        models: Models<'m>,
        source: Source,
        (output, stderr, basis): (Output, bool, Basis),
    ) -> Result<Self, PlanError> {
        let plan = EvalPlan {
            models,
            source,
            output,
            stderr,
            basis,
        };
        if plan.basis != Basis::Psps {
            plan.validate()?;
        }
        Ok(plan)
    }

    fn validated_source(geometries: Geometries) -> Result<Source, PlanError> {
        Ok(match geometries {
            Geometries::Scan {
                theta_i,
                scan,
                phi_s,
            } => Source::Rows(scan.rows(theta_i, phi_s).map_err(|error| {
                PlanError::Geometry {
                    // Every row of a scan shares the failing incidence or azimuth.
                    index: 0,
                    error,
                }
            })?),
            Geometries::Rows(rows) => Source::Rows(rows),
            Geometries::Degrees {
                theta_i,
                theta_s,
                phi_s,
            } => {
                if theta_i.len() != theta_s.len() || theta_i.len() != phi_s.len() {
                    return Err(PlanError::Lengths(
                        theta_i.len(),
                        theta_s.len(),
                        phi_s.len(),
                    ));
                }
                Source::Degrees {
                    theta_i,
                    theta_s,
                    phi_s,
                }
            }
        })
    }

    /// The model (the first, when there is one per wavelength).
    pub fn model(&self) -> &Model {
        match &self.models {
            Models::One(m) => m,
            Models::Built { models, .. } => &models[0],
        }
    }

    /// The models, one per distinct wavelength of the geometries (in order of first
    /// appearance), or the one model of the plan.
    pub fn models(&self) -> &[Model] {
        match &self.models {
            Models::One(m) => std::slice::from_ref(*m),
            Models::Built { models, .. } => models,
        }
    }

    /// The model that geometry `k` is evaluated with.
    #[inline]
    pub fn model_of(&self, k: usize) -> &Model {
        match &self.models {
            Models::One(m) => m,
            Models::Built { models, of_row } if of_row.is_empty() => &models[0],
            Models::Built { models, of_row } => &models[of_row[k]],
        }
    }

    /// The output asked for.
    pub fn output(&self) -> Output {
        self.output
    }

    /// Whether standard errors were asked for.
    pub fn stderr(&self) -> bool {
        self.stderr
    }

    /// The polarization basis of the output.
    pub fn basis(&self) -> Basis {
        self.basis
    }

    /// The number of geometries.
    pub fn len(&self) -> usize {
        match &self.source {
            Source::Rows(rows) => rows.len(),
            Source::Degrees { theta_i, .. } => theta_i.len(),
        }
    }

    /// Whether there is no geometry.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether [`EvalPlan::run`] estimates every row up front (a Monte Carlo model), so
    /// that it reports progress and takes a while.
    pub fn is_batched(&self) -> bool {
        self.models().iter().any(Model::is_monte_carlo)
    }

    /// The geometry at position `k`.
    ///
    /// # Errors
    /// [`PlanError::Geometry`] for an invalid angle of a [`Geometries::Degrees`] request.
    #[inline]
    pub fn geometry(&self, k: usize) -> Result<GeometryRow, PlanError> {
        match &self.source {
            Source::Rows(rows) => Ok(rows[k]),
            Source::Degrees {
                theta_i,
                theta_s,
                phi_s,
            } => GeometryRow::from_degrees(theta_i[k], theta_s[k], phi_s[k])
                .map_err(|error| PlanError::Geometry { index: k, error }),
        }
    }

    /// The change from the s/p basis into the plan's basis at `geometry`, position `k`.
    ///
    /// # Errors
    /// [`PlanError::Basis`] where the basis is undefined.
    #[inline]
    fn change(&self, k: usize, geometry: &Geometry) -> Result<BasisChange, PlanError> {
        self.basis
            .change(geometry, self.model().mode())
            .map_err(|error| PlanError::Basis {
                index: k,
                basis: self.basis,
                error,
            })
    }

    /// The first invalid geometry, or geometry at which the basis is undefined, in order,
    /// if there is one.
    ///
    /// # Errors
    /// Its [`PlanError::Geometry`] or [`PlanError::Basis`].
    pub fn validate(&self) -> Result<(), PlanError> {
        (0..self.len()).try_for_each(|k| {
            let row = self.geometry(k)?;
            self.change(k, &row.geometry).map(|_| ())
        })
    }

    /// The column names of [`Row::push_values`]: `theta_i,theta_s,phi_s`, then `m00 … m33`
    /// (and `se00 … se33`) for the Mueller matrix, or `I,Q,U,V` (and `I_se …`) for the
    /// Stokes vector, or `I,Q,U,V,brdf,eta,dop,docp` (and each `*_se`) for parameters.
    pub fn columns(&self) -> Vec<String> {
        let mut columns: Vec<String> = ["theta_i", "theta_s", "phi_s"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let names: Vec<String> = match self.output {
            Output::Mueller => (0..16).map(|k| format!("{}{}", k / 4, k % 4)).collect(),
            Output::Stokes(_) => PARAMETER_NAMES[..4].iter().map(|s| s.to_string()).collect(),
            Output::Parameters(_) => PARAMETER_NAMES.iter().map(|s| s.to_string()).collect(),
        };
        let mueller = self.output == Output::Mueller;
        columns.extend(
            names
                .iter()
                .map(|n| if mueller { format!("m{n}") } else { n.clone() }),
        );
        if self.stderr {
            columns.extend(names.iter().map(|n| {
                if mueller {
                    format!("se{n}")
                } else {
                    format!("{n}_se")
                }
            }));
        }
        columns
    }

    /// Runs the plan: a Monte Carlo model is estimated at every geometry now, in parallel,
    /// calling `progress(k)` each time `k` more geometries are done (from any thread);
    /// closed-form models are evaluated later, by [`Evaluation::row`].
    ///
    /// # Errors
    /// [`PlanError::Geometry`] naming the first invalid geometry of a Monte Carlo run.
    pub fn run(&self, progress: &(dyn Fn(usize) + Sync)) -> Result<Evaluation<'_>, PlanError> {
        let batch = if self.is_batched() {
            let geometries = (0..self.len())
                .map(|k| self.geometry(k).map(|r| r.geometry))
                .collect::<Result<Vec<Geometry>, _>>()?;
            // A Monte Carlo component's samples are converted into the basis before their
            // spread is taken, so the errors are exact.
            let basis_error = |e: crate::polar::BasisRowError| PlanError::Basis {
                index: e.index,
                basis: self.basis,
                error: e.source,
            };
            // Each model estimates the geometries at its wavelength, which are put back in
            // order; a geometry's numbers do not depend on the others in its batch.
            let groups = self.groups();
            match self.output {
                Output::Mueller => Batch::Mueller(scatter(&groups, self.len(), |m, rows| {
                    let g: Vec<Geometry> = rows.iter().map(|&k| geometries[k]).collect();
                    m.estimate_many_in(&g, self.basis, progress)
                        .map_err(|e| basis_error(at_row(e, rows)))
                })?),
                Output::Stokes(p) | Output::Parameters(p) => {
                    Batch::Stokes(scatter(&groups, self.len(), |m, rows| {
                        let g: Vec<Geometry> = rows.iter().map(|&k| geometries[k]).collect();
                        m.stokes_many_in(&g, &p.stokes(), self.basis, progress)
                            .map_err(|e| basis_error(at_row(e, rows)))
                    })?)
                }
            }
        } else {
            Batch::None
        };
        Ok(Evaluation { plan: self, batch })
    }
}

impl EvalPlan<'_> {
    /// Each model with the positions of the geometries it evaluates, in order.
    fn groups(&self) -> Vec<(&Model, Vec<usize>)> {
        let models = self.models();
        match &self.models {
            Models::Built { of_row, .. } if !of_row.is_empty() => {
                let mut rows = vec![Vec::new(); models.len()];
                for (k, &m) in of_row.iter().enumerate() {
                    rows[m].push(k);
                }
                models.iter().zip(rows).collect()
            }
            _ => vec![(&models[0], (0..self.len()).collect())],
        }
    }
}

/// A basis error of a batch, at the position of its geometry among all the plan's.
fn at_row(mut e: crate::polar::BasisRowError, rows: &[usize]) -> crate::polar::BasisRowError {
    e.index = rows[e.index];
    e
}

/// The results of each group's `estimate`, put back in the order of the plan's
/// geometries (`len` of them).
fn scatter<T: Copy, E>(
    groups: &[(&Model, Vec<usize>)],
    len: usize,
    estimate: impl Fn(&Model, &[usize]) -> Result<Vec<T>, E>,
) -> Result<Vec<T>, E> {
    if let [(model, _)] = groups {
        return estimate(model, &(0..len).collect::<Vec<_>>());
    }
    let mut out: Vec<Option<T>> = vec![None; len];
    for (model, rows) in groups {
        for (value, &k) in estimate(model, rows)?.into_iter().zip(rows) {
            out[k] = Some(value);
        }
    }
    Ok(out
        .into_iter()
        .map(|v| v.expect("every geometry is in one group"))
        .collect())
}

impl Evaluation<'_> {
    /// The number of rows.
    pub fn len(&self) -> usize {
        self.plan.len()
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.plan.is_empty()
    }

    /// The plan that ran.
    pub fn plan(&self) -> &EvalPlan<'_> {
        self.plan
    }

    /// The row at position `k`: taken from the batch of a Monte Carlo model, evaluated
    /// now for a closed-form one.
    ///
    /// # Errors
    /// [`PlanError::Geometry`] for an invalid angle of a [`Geometries::Degrees`] request,
    /// [`PlanError::Basis`] where the basis is undefined.
    #[inline]
    pub fn row(&self, k: usize) -> Result<Row, PlanError> {
        let plan = self.plan;
        let geometry = plan.geometry(k)?;
        let g = &geometry.geometry;
        // The identity for the s/p basis (which converts nothing); the batch of a Monte
        // Carlo model is already in the plan's basis.
        let change = match &self.batch {
            Batch::None => plan.change(k, g)?,
            _ => BasisChange::identity(),
        };
        let estimate = || match &self.batch {
            Batch::Mueller(e) => e[k],
            _ if plan.stderr => change.estimate(&plan.model_of(k).estimate(g)),
            _ => Estimate::exact(change.mueller(&plan.model_of(k).mueller(g))),
        };
        // Stokes vectors come from the model's estimate whether or not errors are asked
        // for: its exact zeros are +0 where a lone component's matrix may hold −0, which
        // decides η = ½ atan2(U, Q) of unpolarized light, so the parameters of a row do not
        // depend on the stderr option. The incident state is given in the plan's basis, and
        // applied to the matrix written in it (a closed form has no errors to carry).
        let stokes = |s_in: &Stokes| match &self.batch {
            Batch::Stokes(s) => s[k],
            _ => change
                .estimate(&plan.model_of(k).estimate(g))
                .stokes_estimate(s_in),
        };
        let value = match plan.output {
            Output::Mueller => Value::Mueller(estimate()),
            Output::Stokes(p) => Value::Stokes(stokes(&p.stokes())),
            Output::Parameters(p) => {
                let stokes = stokes(&p.stokes());
                Value::Parameters {
                    stokes,
                    value: PolarizationParameters::of(&stokes.value),
                    stderr: plan.stderr.then(|| {
                        PolarizationParameters::stderr_with_covariance(
                            &stokes.value,
                            &stokes.covariance,
                        )
                    }),
                }
            }
        };
        Ok(Row { geometry, value })
    }

    /// Every row, in order, evaluated in parallel.
    ///
    /// # Errors
    /// [`PlanError::Geometry`] naming the first invalid geometry (or
    /// [`PlanError::Basis`] the first at which the basis is undefined).
    pub fn rows(&self) -> Result<Vec<Row>, PlanError> {
        let rows: Result<Vec<Row>, PlanError> = (0..self.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|k| self.row(k))
            .collect();
        rows.map_err(|e| self.plan.validate().err().unwrap_or(e))
    }
}

impl Row {
    /// Appends the numbers of the row in the order of [`EvalPlan::columns`] (`stderr` as
    /// the plan's): the angles as evaluated, then the values row-major, then their
    /// standard errors.
    pub fn push_values(&self, stderr: bool, out: &mut Vec<f64>) {
        let (ti, ts, ps) = self.geometry.evaluated_degrees();
        out.extend([ti, ts, ps]);
        match &self.value {
            Value::Mueller(e) => {
                // nalgebra is column-major; the output is row-major.
                out.extend((0..16).map(|k| e.value[(k / 4, k % 4)]));
                if stderr {
                    out.extend((0..16).map(|k| e.stderr[(k / 4, k % 4)]));
                }
            }
            Value::Stokes(s) => {
                out.extend(s.value.iter());
                if stderr {
                    out.extend(s.stderr.iter());
                }
            }
            Value::Parameters {
                stokes,
                value,
                stderr: se,
            } => {
                let p = value;
                out.extend(stokes.value.iter());
                out.extend([p.brdf, p.eta, p.dop, p.docp]);
                if stderr {
                    let pe = se.unwrap_or_else(|| {
                        PolarizationParameters::stderr_with_covariance(
                            &stokes.value,
                            &stokes.covariance,
                        )
                    });
                    out.extend(stokes.stderr.iter());
                    out.extend([pe.brdf, pe.eta, pe.dop, pe.docp]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
