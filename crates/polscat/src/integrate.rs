//! Energy budgets: the directional–hemispherical reflectance (or transmittance) of a model.
//!
//! For unit incident Stokes irradiance `S_i` from the direction `θi`, the power scattered
//! into the hemisphere of the model's mode is
//!
//! ```text
//! S_hem = ∫ F(θi; θs, φs) S_i cos θs dΩs = ∫₀^{π/2} sin θs cos θs ∫_{−π}^{π} F S_i dφs dθs
//! ```
//!
//! (THEORY.md Sec. 1: `F` maps incident Stokes irradiance to scattered Stokes radiance).
//! `I` of `S_hem` is the directional–hemispherical reflectance (transmittance in
//! transmission mode); `Q, U, V` are the integrals of the scattered Stokes components, each
//! in the s/p basis of its own direction.
//!
//! The integral is a nested, globally adaptive Gauss–Kronrod (7/15-point) quadrature: over
//! `φs` at every `θs` node, and over `θs`. Facet components have narrow peaks for narrow
//! slope distributions (the specular direction in reflection, Snell's refraction direction
//! in transmission, THEORY.md Secs. 7–8), which a blind quadrature can step over; the
//! integrator puts break points at each peak and on a ladder of widths scaled by the slope
//! `rms` on both sides of it, so that every peak is sampled from the first pass on.
//!
//! The error estimate is that of `I`: the Gauss–Kronrod difference of every panel, the
//! inner integrals' own estimates carried through the outer rule, and, for Monte Carlo
//! components, their standard errors, summed linearly (a bound that holds whether or not
//! the estimates at different geometries are correlated). Subdivision stops once the
//! quadrature part is below the tolerance or below the carried Monte Carlo part, which no
//! subdivision can reduce.
//!
//! A Monte Carlo model is evaluated in batches: the inner integrals at the `θs` nodes of
//! an outer step are refined in lockstep, and the nodes every unfinished one needs in a
//! round are evaluated by one call of [`Model::estimate_many_with_progress`] — in
//! parallel, with the incident side of each Monte Carlo component drawn once per round
//! instead of once per node. Each estimate is the one [`Model::estimate`] gives at that
//! geometry, so the integral is the same, to the last bit, as point by point. Closed-form
//! models are evaluated node by node, the inner integrals of an outer step in parallel
//! (their evaluations are too cheap for batches to pay).

use crate::geometry::{Geometry, Mode};
use crate::model::{Component, Estimate, Model};
use crate::polar::Stokes;
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::{FRAC_PI_2, PI};

/// Tolerances and limits of [`hemispherical`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Target relative error of `I`.
    pub rel_tol: f64,
    /// Target absolute error of `I`.
    pub abs_tol: f64,
    /// Most panels of the outer (`θs`) quadrature, and of each inner (`φs`) one.
    pub max_panels: usize,
}

impl Default for Options {
    /// `rel_tol = 1e-10`, `abs_tol = 1e-12`, `max_panels = 400`.
    fn default() -> Self {
        Options {
            rel_tol: 1e-10,
            abs_tol: 1e-12,
            max_panels: 400,
        }
    }
}

/// The hemispherically integrated Stokes vector and its error estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hemispherical {
    /// `∫ F S_i cos θs dΩs` for the given incident Stokes vector (dimensionless: scattered
    /// power per unit incident power for `I_i = 1`).
    pub stokes: Stokes,
    /// Estimated absolute error of `stokes[0]` (quadrature plus Monte Carlo).
    pub error: f64,
    /// Model evaluations used.
    pub evaluations: usize,
}

/// The error of [`hemispherical`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// θi outside [0, π/2).
    #[error("incidence angle {0}° is outside [0°, 90°)")]
    Incidence(f64),
    /// A tolerance that is negative or not finite, or no panel allowed.
    #[error("invalid integration options: {0}")]
    Options(String),
}

/// The directional–hemispherical reflectance (reflection mode) or transmittance
/// (transmission mode) of `model` for light of Stokes vector `s_in` incident at `theta_i`
/// (radians): `∫ F S_i cos θs dΩs` over the hemisphere of the mode, with an error estimate
/// of its `I`. Works on any model, Monte Carlo components included (evaluated in batches
/// that share their incident sides, see the module documentation).
///
/// # Examples
/// ```
/// use polscat::{integrate, parse_model, Stokes};
/// let white = parse_model("[[component]]\ntype = \"lambertian\"\nreflectance = 0.8\n", "l.toml").unwrap();
/// let r = integrate::hemispherical(&white, 0.5, &Stokes::new(1.0, 0.0, 0.0, 0.0),
///                                  &integrate::Options::default()).unwrap();
/// assert!((r.stokes[0] - 0.8).abs() < 1e-9);
/// ```
///
/// # Errors
/// [`IntegrateError`] for `θi ∉ [0, π/2)` or invalid options.
pub fn hemispherical(
    model: &Model,
    theta_i: f64,
    s_in: &Stokes,
    options: &Options,
) -> Result<Hemispherical, IntegrateError> {
    hemispherical_with_progress(model, theta_i, s_in, options, &|_| {})
}

/// [`hemispherical`], calling `progress(k)` each time `k` more model evaluations are done
/// (from any thread), for a front end's progress display. The total is not known in
/// advance: the quadrature refines until it meets its tolerance.
///
/// # Errors
/// As [`hemispherical`].
pub fn hemispherical_with_progress(
    model: &Model,
    theta_i: f64,
    s_in: &Stokes,
    options: &Options,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Hemispherical, IntegrateError> {
    if model.is_monte_carlo() {
        integrate_with(
            model,
            theta_i,
            s_in,
            options,
            Batches::Lockstep,
            |geometries| model.estimate_many_with_progress(geometries, progress),
        )
    } else {
        integrate_with(
            model,
            theta_i,
            s_in,
            options,
            Batches::PerNode,
            |geometries| {
                let out = geometries.iter().map(|g| model.estimate(g)).collect();
                progress(geometries.len());
                out
            },
        )
    }
}

/// How the inner (`φs`) integrals at the `θs` nodes of a refinement step are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Batches {
    /// In lockstep, each round's nodes of all of them in one batch: for Monte Carlo
    /// models, whose incident side is then drawn once per round and whose batch is
    /// evaluated in parallel.
    Lockstep,
    /// Each on its own, the integrals in parallel: for closed-form models, whose
    /// evaluations are too cheap to gain from batches and whose inner integrals refine
    /// for different numbers of rounds (late rounds of a lockstep would hold a few
    /// nodes each, evaluated on one core).
    PerNode,
}

/// The integral of [`hemispherical`], with the model evaluated by `evaluate` (estimates at
/// a batch of geometries, in input order).
fn integrate_with(
    model: &Model,
    theta_i: f64,
    s_in: &Stokes,
    options: &Options,
    batches: Batches,
    evaluate: impl Fn(&[Geometry]) -> Vec<Estimate> + Sync,
) -> Result<Hemispherical, IntegrateError> {
    if !(0.0..FRAC_PI_2).contains(&theta_i) {
        return Err(IntegrateError::Incidence(theta_i.to_degrees()));
    }
    let ok = |x: f64| x.is_finite() && x >= 0.0;
    if !ok(options.rel_tol) || !ok(options.abs_tol) || options.max_panels == 0 {
        return Err(IntegrateError::Options(format!("{options:?}")));
    }
    let hemisphere = Hemisphere {
        theta_i,
        s_in,
        peaks: peaks(model, theta_i),
        options,
    };
    let theta_breaks = break_points(
        0.0,
        FRAC_PI_2,
        hemisphere
            .peaks
            .iter()
            .flat_map(|p| ladder(p.theta, p.width)),
    );
    let r = adaptive(&theta_breaks, options, |thetas| match batches {
        Batches::Lockstep => hemisphere.azimuthal_integrals(thetas, &evaluate),
        Batches::PerNode => thetas
            .par_iter()
            .map(|&t| hemisphere.azimuthal_integrals(&[t], &evaluate)[0])
            .collect(),
    });
    Ok(Hemispherical {
        stokes: r.value,
        error: r.quad_err + r.carried_err,
        evaluations: r.evaluations,
    })
}

/// What the inner (`φs`) integrals share.
struct Hemisphere<'a> {
    theta_i: f64,
    s_in: &'a Stokes,
    peaks: Vec<Peak>,
    options: &'a Options,
}

impl Hemisphere<'_> {
    /// `sin θs cos θs ∫ F S_i dφs` at every `θs` of `thetas`. The inner integrals are
    /// refined in lockstep: each round gathers the nodes that every unfinished one needs
    /// and evaluates them in one batch, so a round costs one call of `evaluate` however
    /// many integrals it serves.
    fn azimuthal_integrals(
        &self,
        thetas: &[f64],
        evaluate: &(impl Fn(&[Geometry]) -> Vec<Estimate> + Sync),
    ) -> Vec<Sample> {
        let mut integrals: Vec<(f64, f64, Adaptive)> = thetas
            .iter()
            .map(|&theta_s| {
                let (sin, cos) = theta_s.sin_cos();
                // A peak at (θp, 0) has an azimuthal half-width of about w / sin θs.
                let phi_breaks = break_points(
                    -PI,
                    PI,
                    std::iter::once(0.0).chain(self.peaks.iter().flat_map(|p| {
                        let w = p.width / sin.max(1e-3);
                        ladder(0.0, w)
                    })),
                );
                let mut integral = Adaptive::new(&phi_breaks);
                if sin * cos == 0.0 {
                    // Nothing to integrate: the weight is zero (counted as one evaluation).
                    integral.result = Some(Sample::zero(1));
                }
                (theta_s, sin * cos, integral)
            })
            .collect();
        loop {
            let geometries: Vec<Geometry> = integrals
                .iter()
                .filter(|(_, _, q)| q.result.is_none())
                .flat_map(|&(theta_s, _, ref q)| {
                    q.wanted().map(move |phi_s| Geometry {
                        theta_i: self.theta_i,
                        theta_s,
                        phi_s,
                    })
                })
                .collect();
            if geometries.is_empty() {
                break;
            }
            let samples: Vec<Sample> = evaluate(&geometries)
                .iter()
                .map(|e| {
                    let (value, stderr) = e.stokes(self.s_in);
                    Sample {
                        value,
                        quad_err: 0.0,
                        carried_err: stderr[0],
                        evaluations: 1,
                    }
                })
                .collect();
            let mut rest = samples.as_slice();
            for (_, _, q) in integrals.iter_mut().filter(|(_, _, q)| q.result.is_none()) {
                let (mine, others) = rest.split_at(q.wanted_len());
                q.advance(mine, self.options);
                rest = others;
            }
        }
        integrals
            .into_iter()
            .map(|(_, weight, q)| {
                let r = q.result.expect("every inner integral has finished");
                if weight == 0.0 {
                    return r;
                }
                Sample {
                    value: r.value * weight,
                    quad_err: r.quad_err * weight,
                    carried_err: r.carried_err * weight,
                    evaluations: r.evaluations,
                }
            })
            .collect()
    }
}

/// A narrow peak of the integrand: polar angle of its direction (at `φs = 0`) and an
/// angular width (radians).
#[derive(Clone, Copy, Debug)]
struct Peak {
    theta: f64,
    width: f64,
}

/// Slope distributions wider than this have no peak that needs break points.
const BROAD_RMS: f64 = 0.5;

/// The peaks of the facet components: specular reflection at `θs = θi` (scattered angles
/// spread by about twice the facet tilt) or Snell refraction at `sin θt = sin θi / n`.
fn peaks(model: &Model, theta_i: f64) -> Vec<Peak> {
    let mut out = Vec::new();
    for w in model.components() {
        let facet = match &w.component {
            Component::Facet(f) => f,
            Component::MaxwellBeard(m) => m.facet(),
            _ => continue,
        };
        let rms = facet.slopes().rms();
        if rms >= BROAD_RMS {
            continue;
        }
        let peak = match model.mode() {
            Mode::Reflection => Peak {
                theta: theta_i,
                width: 2.0 * rms,
            },
            Mode::Transmission => Peak {
                theta: (theta_i.sin() / facet.index().re).min(1.0).asin(),
                width: rms,
            },
        };
        out.push(peak);
    }
    out
}

/// Break points at `center` and `center ± width·2^k`, `k = −2 … 3`.
fn ladder(center: f64, width: f64) -> impl Iterator<Item = f64> {
    std::iter::once(center).chain((-2..=3).flat_map(move |k| {
        let d = width * 2f64.powi(k);
        [center - d, center + d]
    }))
}

/// The sorted, de-duplicated break points inside `[a, b]`, with `a` and `b`.
fn break_points(a: f64, b: f64, inner: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = std::iter::once(a)
        .chain(std::iter::once(b))
        .chain(inner.filter(|x| *x > a && *x < b))
        .collect();
    v.sort_by(|x, y| x.total_cmp(y));
    // Panels narrower than this carry no information and only cost evaluations.
    let min_gap = (b - a) * 1e-9;
    v.dedup_by(|x, y| (*x - *y).abs() < min_gap);
    v
}

/// One evaluation of an integrand, or the integral over one panel.
#[derive(Clone, Copy, Debug)]
struct Sample {
    value: Stokes,
    /// Quadrature error (of I) that subdividing can reduce.
    quad_err: f64,
    /// Error (of I) carried from below: inner quadratures and Monte Carlo.
    carried_err: f64,
    evaluations: usize,
}

impl Sample {
    fn zero(evaluations: usize) -> Self {
        Sample {
            value: Stokes::zeros(),
            quad_err: 0.0,
            carried_err: 0.0,
            evaluations,
        }
    }
}

/// Kronrod 15-point abscissae on [−1, 1] (non-negative half; the Gauss 7-point nodes are
/// the odd-indexed ones and 0).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod 15-point weights, matching [`XGK`].
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_18,
    0.140_653_259_715_525_92,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_83,
];
/// Gauss 7-point weights at `XGK[1], XGK[3], XGK[5], XGK[7]`.
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// A panel of the adaptive quadrature, ordered by its reducible error.
#[derive(Clone, Copy, Debug)]
struct Panel {
    a: f64,
    b: f64,
    result: Sample,
}

impl PartialEq for Panel {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Panel {}
impl PartialOrd for Panel {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Panel {
    fn cmp(&self, other: &Self) -> Ordering {
        self.result.quad_err.total_cmp(&other.result.quad_err)
    }
}

/// The 15 abscissae of the Kronrod rule on `[a, b]`, in the order the weights use.
fn nodes(a: f64, b: f64) -> [f64; 15] {
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    let mut x = [c; 15];
    for j in 0..7 {
        x[2 * j] = c - h * XGK[j];
        x[2 * j + 1] = c + h * XGK[j];
    }
    x
}

/// Gauss–Kronrod 7/15 on one panel, from the integrand at its [`nodes`].
fn panel(a: f64, b: f64, samples: &[Sample]) -> Panel {
    debug_assert_eq!(samples.len(), 15);
    let h = 0.5 * (b - a);
    let mut kronrod = Stokes::zeros();
    let mut gauss = Stokes::zeros();
    let mut carried = 0.0;
    let mut evaluations = 0;
    for (i, s) in samples.iter().enumerate() {
        // Node i is x[i] = c ∓ h XGK[i / 2] (the centre, i = 14, is a Gauss node too).
        let j = i / 2;
        kronrod += s.value * WGK[j];
        carried += WGK[j] * (s.quad_err + s.carried_err);
        if j % 2 == 1 {
            gauss += s.value * WG[j / 2];
        }
        evaluations += s.evaluations;
    }
    Panel {
        a,
        b,
        result: Sample {
            value: kronrod * h,
            quad_err: ((kronrod[0] - gauss[0]) * h).abs(),
            carried_err: carried * h,
            evaluations,
        },
    }
}

/// One globally adaptive Gauss–Kronrod integral, advanced a batch of nodes at a time: the
/// panel with the largest error is halved until the total reducible error meets the
/// tolerance (or is below the carried error, or `max_panels` is reached). Each step wants
/// the integrand at the nodes of its new panels ([`Adaptive::wanted`]), so that a caller
/// can evaluate the nodes of many integrals together.
struct Adaptive {
    heap: BinaryHeap<Panel>,
    /// Panels whose nodes are wanted next.
    pending: Vec<(f64, f64)>,
    /// Evaluations of the panels that were halved.
    evaluations: usize,
    /// The integral, once finished.
    result: Option<Sample>,
}

impl Adaptive {
    /// The integral over the panels between consecutive `breaks`, not yet evaluated.
    fn new(breaks: &[f64]) -> Self {
        Adaptive {
            heap: BinaryHeap::new(),
            pending: breaks.windows(2).map(|w| (w[0], w[1])).collect(),
            evaluations: 0,
            result: None,
        }
    }

    /// The nodes the next step needs: 15 per pending panel.
    fn wanted(&self) -> impl Iterator<Item = f64> + '_ {
        self.pending.iter().flat_map(|&(a, b)| nodes(a, b))
    }

    /// The number of [`Adaptive::wanted`] nodes.
    fn wanted_len(&self) -> usize {
        15 * self.pending.len()
    }

    /// Takes the integrand at the wanted nodes, then halves the worst panel or finishes.
    fn advance(&mut self, samples: &[Sample], options: &Options) {
        debug_assert_eq!(samples.len(), self.wanted_len());
        let new = self
            .pending
            .iter()
            .zip(samples.chunks_exact(15))
            .map(|(&(a, b), s)| panel(a, b, s));
        if self.heap.is_empty() {
            // Heapified at once, the first panels sit in the order they always have, so
            // sums over the heap round the same way from one version to the next.
            self.heap = new.collect();
        } else {
            for p in new {
                self.heap.push(p);
            }
        }
        self.pending.clear();
        let total = |heap: &BinaryHeap<Panel>| {
            heap.iter().fold(Sample::zero(0), |mut acc, p| {
                acc.value += p.result.value;
                acc.quad_err += p.result.quad_err;
                acc.carried_err += p.result.carried_err;
                acc.evaluations += p.result.evaluations;
                acc
            })
        };
        let finished = |heap: &BinaryHeap<Panel>, evaluations: usize| {
            let t = total(heap);
            Sample {
                evaluations: evaluations + t.evaluations,
                ..t
            }
        };
        let t = total(&self.heap);
        let tol = options.abs_tol.max(options.rel_tol * t.value[0].abs());
        if t.quad_err <= tol.max(t.carried_err) || self.heap.len() >= options.max_panels {
            self.result = Some(finished(&self.heap, self.evaluations));
            return;
        }
        let Some(worst) = self.heap.pop() else {
            self.result = Some(t);
            return;
        };
        let mid = 0.5 * (worst.a + worst.b);
        if mid <= worst.a || mid >= worst.b {
            // The panel cannot be halved in floating point: keep it and stop.
            self.heap.push(worst);
            self.result = Some(finished(&self.heap, self.evaluations));
            return;
        }
        self.evaluations += worst.result.evaluations;
        self.pending = vec![(worst.a, mid), (mid, worst.b)];
    }
}

/// The adaptive integral over the panels between consecutive `breaks` of an integrand that
/// `f` evaluates at a batch of points (in input order).
fn adaptive(breaks: &[f64], options: &Options, mut f: impl FnMut(&[f64]) -> Vec<Sample>) -> Sample {
    let mut q = Adaptive::new(breaks);
    loop {
        if let Some(r) = q.result {
            return r;
        }
        let x: Vec<f64> = q.wanted().collect();
        let samples = f(&x);
        q.advance(&samples, options);
    }
}

#[cfg(test)]
mod tests;
