//! The fit itself and what it reports: the minimum, each parameter with its standard
//! errors, and every measured value beside the prediction.

use super::*;

/// One measured value beside the model's prediction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// Where it was measured.
    pub row: GeometryRow,
    /// At which wavelength (µm).
    pub wavelength: f64,
    /// The incident polarization.
    pub polarization: Polarization,
    /// What was measured.
    pub quantity: Quantity,
    /// The measured value (brdf in sr⁻¹, eta in degrees).
    pub measured: f64,
    /// Its uncertainty, if the file gives one.
    pub err: Option<f64>,
    /// The model's value, in the same units.
    pub model: f64,
    /// The weighted residual the fit minimizes (see the module documentation).
    pub residual: f64,
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FittedParameter {
    /// Its path (`component[1].g`, or a bare key when tied).
    pub path: String,
    /// The fitted value.
    pub value: f64,
    /// Its standard error from `(JᵀJ)⁻¹ · χ²/dof` (for a parameter on a bound, the
    /// curvature there); `None` only when it is on a bound and had to be held fixed to make
    /// the covariance regular.
    pub stderr: Option<f64>,
    /// The part of its error due to the Monte Carlo noise of the fixed random numbers
    /// (add in quadrature to `stderr`); 0 for closed-form models.
    pub stderr_monte_carlo: Option<f64>,
    /// The starting value.
    pub start: f64,
    /// Lower end of the search box.
    pub lower: f64,
    /// Upper end of the search box (`None` for unbounded).
    pub upper: Option<f64>,
    /// Whether the fit stopped on a bound.
    pub at_bound: bool,
}

/// The goodness of a fit at one wavelength of the data.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct WavelengthChi2 {
    /// The wavelength, µm.
    pub wavelength: f64,
    /// χ² of the values measured at it.
    pub chi2: f64,
    /// How many values were measured at it.
    pub residuals: usize,
    /// Its share of the degrees of freedom: its values, less the parameters of this
    /// wavelength alone (`PATH@each`) and its share (by values) of the shared ones.
    pub dof: f64,
    /// `chi2 / dof`.
    pub reduced_chi2: f64,
}

/// The result of a fit: values, uncertainties and goodness of fit.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FitReport {
    /// The model file.
    pub model: String,
    /// The data file.
    pub data: String,
    /// The fitted parameters, in the order given.
    pub parameters: Vec<FittedParameter>,
    /// Correlation matrix of the parameters (row-major; `None` for a parameter without a
    /// standard error).
    pub correlation: Vec<Vec<Option<f64>>>,
    /// `χ² = Σ r²` at the minimum.
    pub chi2: f64,
    /// Degrees of freedom: measured values − free parameters.
    pub dof: usize,
    /// `χ²/dof` (≈ 1 for a model that explains the data within their errors).
    pub reduced_chi2: f64,
    /// The number of measured values compared.
    pub residuals: usize,
    /// χ² by quantity.
    pub chi2_by_quantity: BTreeMap<String, f64>,
    /// χ² at each wavelength of the data, in increasing wavelength.
    pub chi2_by_wavelength: Vec<WavelengthChi2>,
    /// Solver iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Model evaluations over all points.
    pub evaluations: usize,
    /// Akaike information criterion `χ² + 2k` (k free parameters): compare fits of the
    /// same data; lower is better. Omits a constant common to every model of the data.
    pub aic: f64,
    /// Bayesian information criterion `χ² + k ln N` (N measured values), as `aic`.
    pub bic: f64,
    /// Whether the model has Monte Carlo components (nonzero standard errors).
    pub monte_carlo: bool,
    /// Notes on the set-up and the result.
    pub notes: Vec<String>,
}

impl FitReport {
    /// The fitted values, in parameter order.
    pub fn values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.value).collect()
    }
}

/// The smallest relative difference step of the Jacobian for Monte Carlo models.
///
/// Even with common random numbers, χ² of a Monte Carlo model has small ripples in the
/// slope width (the facet sampler's accept/reject decisions change discretely with it:
/// tens in χ² over 1e-4 in rms for the sintered-PTFE example). A step of 1e-5 measured
/// the ripples' slopes and stopped the solver inside one (docs/src/ptfe.md);
/// 1e-3 spans them.
pub const MONTE_CARLO_DIFFERENCE_STEP: f64 = 1e-3;

/// The smallest relative difference step of the Jacobian for models solved by
/// adding–doubling: the doubling of a lossless half-space leaves rounding noise of about
/// 1e-6 relative in the result, which a step of 1e-4 turns into about 1 % of a derivative
/// (docs/src/radiative-transfer.md).
pub const ADDING_DOUBLING_DIFFERENCE_STEP: f64 = 1e-4;

/// Runs `solver` on `problem` and computes the report. `observe` sees each iteration.
///
/// # Errors
/// [`FitError::NotConverged`], [`FitError::Singular`] (naming the degenerate parameters),
/// or an evaluation error.
pub fn fit(
    problem: &ScanFit,
    solver: &LevenbergMarquardt,
    observe: impl FnMut(&Progress),
) -> Result<FitReport, FitError> {
    let lower: Vec<f64> = problem.params.iter().map(|p| p.lower).collect();
    let upper: Vec<f64> = problem.params.iter().map(|p| p.upper).collect();
    // With fixed random numbers a Monte Carlo estimate is nearly smooth in the parameters,
    // but a sample may still cross a discrete boundary (total internal reflection, the
    // horizon, an accept/reject test of the facet sampler) under a small change; a
    // difference step of MONTE_CARLO_DIFFERENCE_STEP averages over such kinks.
    let solver = if problem.is_monte_carlo()? {
        solver
            .clone()
            .with_difference_step(solver.difference_step().max(MONTE_CARLO_DIFFERENCE_STEP))
    } else if problem.is_adding_doubling()? {
        solver.clone().with_difference_step(
            solver
                .difference_step()
                .max(ADDING_DOUBLING_DIFFERENCE_STEP),
        )
    } else {
        solver.clone()
    };
    let min = solver.minimize(problem, &problem.start(), &lower, &upper, observe)?;
    if !min.termination.converged() {
        return Err(FitError::NotConverged {
            iterations: min.iterations,
            chi2: min.chi2,
        });
    }
    let n = problem.params.len();
    let at_bound: Vec<bool> = (0..n)
        .map(|i| {
            let tol = 1e-9 * min.x[i].abs().max(1.0);
            (min.x[i] - lower[i]).abs() <= tol || (min.x[i] - upper[i]).abs() <= tol
        })
        .collect();
    let interior: Vec<usize> = (0..n).filter(|&i| !at_bound[i]).collect();
    let dof = problem.residual_count - n;
    let reduced = min.chi2 / dof as f64;

    // The covariance of all free parameters, as is usual with bounds; a parameter on a bound
    // gets the curvature of χ² there. Only when that is singular because of parameters on
    // their bounds (a weight pinned at 0 takes its component's other parameters with it)
    // are those held fixed and the rest's covariance taken alone.
    let (_, model_err) = problem.residuals_with_model_error(&min.x)?;
    let monte_carlo = model_err.iter().any(|&m| m > 0.0);
    let all: Vec<usize> = (0..n).collect();
    let columns = |set: &[usize]| {
        DMatrix::from_fn(min.jacobian.nrows(), set.len(), |r, c| {
            min.jacobian[(r, set[c])]
        })
    };
    let (set, inv) = match covariance_unscaled(&columns(&all), &all, &problem.params) {
        Ok(inv) => (all, inv),
        Err(full) => {
            if interior.is_empty() || interior.len() == n {
                return Err(full);
            }
            let inv = covariance_unscaled(&columns(&interior), &interior, &problem.params)?;
            (interior, inv)
        }
    };
    let j = columns(&set);
    // Error of the fitted values due to the Monte Carlo noise of the model's prediction:
    // δx = −(JᵀJ)⁻¹ Jᵀ δr, with δr of standard deviations `model_err`, independent.
    let jm = DMatrix::from_fn(j.nrows(), j.ncols(), |r, c| j[(r, c)] * model_err[r]);
    let mc = &inv * (jm.transpose() * &jm) * &inv;
    let mut stderr = vec![None; n];
    let mut stderr_mc = vec![None; n];
    let mut correlation = vec![vec![None; n]; n];
    for (a, &i) in set.iter().enumerate() {
        stderr[i] = Some((inv[(a, a)] * reduced).sqrt());
        stderr_mc[i] = Some(mc[(a, a)].max(0.0).sqrt());
        for (b, &k) in set.iter().enumerate() {
            correlation[i][k] = Some(inv[(a, b)] / (inv[(a, a)] * inv[(b, b)]).sqrt());
        }
    }

    let mut chi2_by_quantity = BTreeMap::new();
    // χ² and the number of values at each distinct wavelength, increasing.
    let wavelengths = problem.data_wavelengths();
    let mut by_wavelength = vec![(0.0, 0usize); wavelengths.len()];
    let mut k = 0;
    for (p, lambda) in problem.points.iter().zip(problem.point_wavelengths()) {
        let w = wavelengths
            .iter()
            .position(|&v| super::params::same_wavelength(v, lambda))
            .expect("every point's wavelength is listed");
        for t in &p.terms {
            let r2 = min.residuals[k] * min.residuals[k];
            *chi2_by_quantity.entry(t.quantity.column()).or_insert(0.0) += r2;
            by_wavelength[w].0 += r2;
            by_wavelength[w].1 += 1;
            k += 1;
        }
    }
    let shared = problem
        .params
        .iter()
        .filter(|p| p.wavelength.is_none())
        .count() as f64;
    let chi2_by_wavelength = wavelengths
        .iter()
        .zip(&by_wavelength)
        .map(|(&wavelength, &(chi2, residuals))| {
            let own = problem
                .params
                .iter()
                .filter(|p| {
                    p.wavelength
                        .is_some_and(|w| super::params::same_wavelength(w, wavelength))
                })
                .count() as f64;
            let dof =
                residuals as f64 - own - shared * residuals as f64 / problem.residual_count as f64;
            WavelengthChi2 {
                wavelength,
                chi2,
                residuals,
                dof,
                reduced_chi2: chi2 / dof,
            }
        })
        .collect();
    let mut notes = problem.notes.clone();
    for (i, p) in problem.params.iter().enumerate() {
        if at_bound[i] && stderr[i].is_some() {
            notes.push(format!(
                "{} stopped at its bound {}: its stderr is the curvature of χ² there, not a symmetric confidence interval",
                p.path, min.x[i]
            ));
        } else if at_bound[i] {
            notes.push(format!(
                "{} stopped at its bound {}; the others are otherwise degenerate with it, so it is held fixed in the covariance and has no stderr",
                p.path, min.x[i]
            ));
        }
    }
    if monte_carlo {
        notes.push("the model has Monte Carlo components: their seeds were held fixed during the fit (common random numbers), so χ² is nearly smooth in the parameters (small ripples in slopes.rms remain: try more than one start); 'stderr' does not include the Monte Carlo error of the one realization, which 'stderr_monte_carlo' gives (add in quadrature)".into());
    }
    let kf = n as f64;
    let nf = problem.residual_count as f64;
    Ok(FitReport {
        model: problem.model_origin.clone(),
        data: problem.data_origin.clone(),
        parameters: problem
            .params
            .iter()
            .enumerate()
            .map(|(i, p)| FittedParameter {
                path: p.path.clone(),
                value: min.x[i],
                stderr: stderr[i],
                stderr_monte_carlo: stderr_mc[i],
                start: p.start,
                lower: p.lower,
                upper: p.upper.is_finite().then_some(p.upper),
                at_bound: at_bound[i],
            })
            .collect(),
        correlation,
        chi2: min.chi2,
        dof,
        reduced_chi2: reduced,
        residuals: problem.residual_count,
        chi2_by_quantity,
        chi2_by_wavelength,
        iterations: min.iterations,
        evaluations: min.evaluations,
        aic: min.chi2 + 2.0 * kf,
        bic: min.chi2 + kf * nf.ln(),
        monte_carlo,
        notes,
    })
}

/// `(JᵀJ)⁻¹` for the columns `interior` of the Jacobian, or the degenerate parameters.
fn covariance_unscaled(
    j: &DMatrix<f64>,
    interior: &[usize],
    params: &[FreeParameter],
) -> Result<DMatrix<f64>, FitError> {
    let m = j.ncols();
    let norms: Vec<f64> = (0..m).map(|c| j.column(c).norm()).collect();
    let dead: Vec<String> = (0..m)
        .filter(|&c| norms[c] == 0.0 || !norms[c].is_finite())
        .map(|c| params[interior[c]].path.clone())
        .collect();
    if !dead.is_empty() {
        return Err(FitError::Singular {
            message: format!("χ² does not depend on {}", dead.join(", ")),
            degenerate: dead,
        });
    }
    // Column-normalized, so the condition number measures correlation, not units.
    let jn = DMatrix::from_fn(j.nrows(), m, |r, c| j[(r, c)] / norms[c]);
    let svd = jn.clone().svd(false, true);
    let s = &svd.singular_values;
    let smax = s.max();
    let (kmin, smin) = s.argmin();
    // Forward differences are good to ~1e-7 relative; a normalized singular value below
    // 1e-6 is a linear combination the data do not constrain (|correlation| > 1 − 5e-13).
    if smin < 1e-6 * smax {
        let v_t = svd.v_t.as_ref().expect("asked for V");
        let row = v_t.row(kmin);
        let degenerate: Vec<String> = (0..m)
            .filter(|&c| row[c].abs() > 0.1)
            .map(|c| params[interior[c]].path.clone())
            .collect();
        return Err(FitError::Singular {
            message: format!(
                "a combination of {} leaves χ² unchanged (normalized singular value {:.1e})",
                degenerate.join(", "),
                smin / smax
            ),
            degenerate,
        });
    }
    let inv_n = (jn.transpose() * &jn)
        .try_inverse()
        .ok_or_else(|| FitError::Singular {
            degenerate: params.iter().map(|p| p.path.clone()).collect(),
            message: "JᵀJ cannot be inverted".into(),
        })?;
    Ok(DMatrix::from_fn(m, m, |a, b| {
        inv_n[(a, b)] / (norms[a] * norms[b])
    }))
}
