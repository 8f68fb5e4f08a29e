//! A bounded Levenberg–Marquardt solver for nonlinear least squares, kept apart from any
//! particular problem (the [`LeastSquares`] trait), after the argmin split of problem and
//! solver.
//!
//! Minimizes `χ²(x) = Σ rᵢ(x)²` over a box `lᵢ ≤ xᵢ ≤ uᵢ`. Each iteration solves the damped
//! normal equations `(JᵀJ + λ diag(JᵀJ)) δ = −Jᵀr` (Marquardt's scaling, so the step does
//! not depend on the units of the parameters) for the parameters not held at a bound, and
//! projects the step onto the box. A parameter is held at a bound when it sits there and
//! the gradient pushes it outwards (an active-set projection, which, unlike a smooth
//! change of variables, leaves the curvature at the solution undistorted for the
//! covariance). The damping follows Nielsen's gain-ratio update. The Jacobian is taken by
//! forward differences, each column evaluated in parallel.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// A nonlinear least-squares problem: weighted residuals of `parameter_count` parameters.
pub trait LeastSquares: Sync {
    /// The error of an evaluation.
    type Error: Send;
    /// The number of parameters.
    fn parameter_count(&self) -> usize;
    /// The weighted residuals `rᵢ(x)` (each a difference divided by its standard error).
    ///
    /// # Errors
    /// When the model cannot be evaluated at `x`.
    fn residuals(&self, x: &[f64]) -> Result<DVector<f64>, Self::Error>;
}

/// Why the solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// The relative decrease of χ² fell below the tolerance.
    ChiSquareConverged,
    /// The relative step fell below the tolerance.
    StepConverged,
    /// The projected gradient vanished.
    GradientConverged,
    /// No step along the damped direction decreases χ² any more.
    NoFurtherDecrease,
    /// The iteration limit was reached first.
    MaxIterations,
}

impl Termination {
    /// Whether the solver stopped at a minimum (rather than out of iterations).
    pub fn converged(&self) -> bool {
        !matches!(self, Termination::MaxIterations)
    }
}

/// The state the solver reports to an observer after each accepted iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Iterations done.
    pub iteration: usize,
    /// Residual evaluations done.
    pub evaluations: usize,
    /// Current χ².
    pub chi2: f64,
}

/// The outcome of a minimization.
#[derive(Clone, Debug, PartialEq)]
pub struct Minimum {
    /// The parameters at the minimum.
    pub x: Vec<f64>,
    /// The residuals there.
    pub residuals: DVector<f64>,
    /// The Jacobian `∂rᵢ/∂xⱼ` there.
    pub jacobian: DMatrix<f64>,
    /// `Σ rᵢ²`.
    pub chi2: f64,
    /// Iterations (Jacobian evaluations) done.
    pub iterations: usize,
    /// Residual evaluations done, including those of the Jacobian.
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// The bounded Levenberg–Marquardt solver; a builder with MINPACK-like defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct LevenbergMarquardt {
    max_iterations: usize,
    ftol: f64,
    xtol: f64,
    gtol: f64,
    difference_step: f64,
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        LevenbergMarquardt {
            max_iterations: 200,
            ftol: 1e-10,
            xtol: 1e-10,
            gtol: 1e-12,
            difference_step: 1.5e-8,
        }
    }
}

impl LevenbergMarquardt {
    /// The solver with default tolerances (200 iterations; relative χ² and step tolerances
    /// 1e-10).
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the iteration limit.
    pub fn with_max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n.max(1);
        self
    }

    /// Sets the relative step of the forward-difference Jacobian (default 1.5e-8 ≈ √ε; a
    /// larger step suits objectives that are smooth only on larger scales, such as Monte
    /// Carlo estimates with fixed random numbers).
    pub fn with_difference_step(mut self, step: f64) -> Self {
        self.difference_step = step;
        self
    }

    /// The relative step of the forward-difference Jacobian.
    pub fn difference_step(&self) -> f64 {
        self.difference_step
    }

    /// Sets the relative χ²-decrease tolerance.
    pub fn with_ftol(mut self, ftol: f64) -> Self {
        self.ftol = ftol;
        self
    }

    /// Minimizes `problem` from `start` within `[lower, upper]` (the start is clamped into
    /// the box), calling `observe` after each iteration.
    ///
    /// # Errors
    /// The problem's error, from the first evaluation that fails.
    pub fn minimize<P: LeastSquares>(
        &self,
        problem: &P,
        start: &[f64],
        lower: &[f64],
        upper: &[f64],
        mut observe: impl FnMut(&Progress),
    ) -> Result<Minimum, P::Error> {
        let n = problem.parameter_count();
        assert!(start.len() == n && lower.len() == n && upper.len() == n);
        let clamp = |x: &mut [f64]| {
            for ((xi, lo), hi) in x.iter_mut().zip(lower).zip(upper) {
                *xi = xi.clamp(*lo, *hi);
            }
        };
        let mut x = start.to_vec();
        clamp(&mut x);
        let mut r = problem.residuals(&x)?;
        let mut chi2 = r.norm_squared();
        let mut evaluations = 1;
        let mut j = jacobian(problem, &x, &r, upper, self.difference_step)?;
        evaluations += n;
        let mut lambda = -1.0;
        let mut nu = 2.0;
        let mut iterations = 0;
        let termination = loop {
            if iterations >= self.max_iterations {
                break Termination::MaxIterations;
            }
            iterations += 1;
            let a = j.transpose() * &j;
            let g = j.transpose() * &r;
            // Hold a parameter that sits on a bound with the descent direction −g pointing out.
            let free: Vec<usize> = (0..n)
                .filter(|&i| {
                    let at_lo = x[i] <= lower[i] && g[i] > 0.0;
                    let at_hi = x[i] >= upper[i] && g[i] < 0.0;
                    !(at_lo || at_hi)
                })
                .collect();
            let gmax = free.iter().map(|&i| g[i].abs()).fold(0.0, f64::max);
            if free.is_empty() || gmax <= self.gtol * chi2.max(f64::MIN_POSITIVE) {
                break Termination::GradientConverged;
            }
            let m = free.len();
            let af = DMatrix::from_fn(m, m, |p, q| a[(free[p], free[q])]);
            let gf = DVector::from_fn(m, |p, _| g[free[p]]);
            let dmax = (0..m).map(|p| af[(p, p)]).fold(0.0, f64::max);
            // Marquardt's scaling, with a floor so that a parameter without influence does not
            // make the damped system singular.
            let diag: Vec<f64> = (0..m).map(|p| af[(p, p)].max(1e-12 * dmax)).collect();
            if lambda < 0.0 {
                lambda = 1e-3;
            }
            let mut accepted = None;
            while lambda < 1e16 {
                let mut damped = af.clone();
                for (p, d) in diag.iter().enumerate() {
                    damped[(p, p)] += lambda * d;
                }
                let Some(delta) = damped.cholesky().map(|c| c.solve(&(-&gf))) else {
                    lambda *= nu;
                    nu *= 2.0;
                    continue;
                };
                let mut trial = x.clone();
                for (p, &i) in free.iter().enumerate() {
                    trial[i] += delta[p];
                }
                clamp(&mut trial);
                let step = DVector::from_fn(n, |i, _| trial[i] - x[i]);
                if step.iter().all(|&s| s == 0.0) {
                    break;
                }
                let r_trial = problem.residuals(&trial)?;
                evaluations += 1;
                let chi2_trial = r_trial.norm_squared();
                // Predicted decrease of the linear model for the projected step.
                let predicted = -(2.0 * g.dot(&step) + step.dot(&(&a * &step)));
                let actual = chi2 - chi2_trial;
                if actual > 0.0 && chi2_trial.is_finite() {
                    let rho = if predicted > 0.0 {
                        actual / predicted
                    } else {
                        1.0
                    };
                    lambda *= f64::max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0).powi(3));
                    nu = 2.0;
                    accepted = Some((trial, r_trial, chi2_trial, step, actual, predicted));
                    break;
                }
                lambda *= nu;
                nu *= 2.0;
            }
            let Some((trial, r_trial, chi2_trial, step, actual, predicted)) = accepted else {
                break Termination::NoFurtherDecrease;
            };
            let xnorm = trial.iter().map(|v| v * v).sum::<f64>().sqrt();
            let small_step = step.norm() <= self.xtol * (xnorm + self.xtol);
            let small_decrease =
                actual <= self.ftol * chi2 && predicted.abs() <= self.ftol * chi2 * 2.0;
            x = trial;
            r = r_trial;
            chi2 = chi2_trial;
            j = jacobian(problem, &x, &r, upper, self.difference_step)?;
            evaluations += n;
            observe(&Progress {
                iteration: iterations,
                evaluations,
                chi2,
            });
            if small_decrease {
                break Termination::ChiSquareConverged;
            }
            if small_step {
                break Termination::StepConverged;
            }
        };
        Ok(Minimum {
            x,
            residuals: r,
            jacobian: j,
            chi2,
            iterations,
            evaluations,
            termination,
        })
    }
}

/// The forward-difference Jacobian at `x` (residuals `r` there) with relative step `step`,
/// stepping inwards at an upper bound. Columns are evaluated in parallel.
fn jacobian<P: LeastSquares>(
    problem: &P,
    x: &[f64],
    r: &DVector<f64>,
    upper: &[f64],
    step: f64,
) -> Result<DMatrix<f64>, P::Error> {
    let n = x.len();
    let columns: Result<Vec<DVector<f64>>, P::Error> = (0..n)
        .into_par_iter()
        .map(|i| {
            // A relative step, with an absolute floor for parameters near zero.
            let mut h = step * x[i].abs().max(1e-4);
            if x[i] + h > upper[i] {
                h = -h;
            }
            let mut xh = x.to_vec();
            xh[i] += h;
            let rh = problem.residuals(&xh)?;
            Ok((rh - r) / h)
        })
        .collect();
    Ok(DMatrix::from_columns(&columns?))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y = a·exp(−b t)` at t = 0..9, noiseless.
    struct Decay {
        t: Vec<f64>,
        y: Vec<f64>,
    }

    impl LeastSquares for Decay {
        type Error = ();
        fn parameter_count(&self) -> usize {
            2
        }
        fn residuals(&self, x: &[f64]) -> Result<DVector<f64>, ()> {
            Ok(DVector::from_iterator(
                self.t.len(),
                self.t
                    .iter()
                    .zip(&self.y)
                    .map(|(t, y)| x[0] * (-x[1] * t).exp() - y),
            ))
        }
    }

    fn decay() -> Decay {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let y = t.iter().map(|t| 3.0 * (-0.4 * t).exp()).collect();
        Decay { t, y }
    }

    #[test]
    fn noiseless_exponential_decay_is_recovered_from_far_away() {
        let m = LevenbergMarquardt::new()
            .minimize(&decay(), &[0.5, 2.0], &[0.0, 0.0], &[10.0, 10.0], |_| {})
            .unwrap();
        assert!(m.termination.converged());
        assert!(
            (m.x[0] - 3.0).abs() < 1e-6 && (m.x[1] - 0.4).abs() < 1e-6,
            "{m:?}"
        );
        assert!(m.chi2 < 1e-12);
    }

    #[test]
    fn a_minimum_outside_the_box_stops_on_its_bound() {
        let m = LevenbergMarquardt::new()
            .minimize(&decay(), &[1.0, 0.1], &[0.0, 0.0], &[2.0, 10.0], |_| {})
            .unwrap();
        assert_eq!(m.x[0], 2.0);
        assert!(m.x[1] < 0.4 && m.termination.converged(), "{m:?}");
    }
}
