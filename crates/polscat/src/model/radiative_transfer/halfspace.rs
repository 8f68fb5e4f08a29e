//! The deep return of a homogeneous half-space: where a depolarized path, traced in depth
//! alone, crosses a plane far below the interface, the whole excursion beneath the plane is
//! replaced by one draw from the plane's reflection.
//!
//! # The table
//!
//! Beneath the plane the medium is homogeneous, index-matched (no interface) and infinitely
//! deep; the light is a scalar (depolarized) and only its direction cosine matters, so the
//! azimuth-averaged (Fourier mode 0) scalar transport equation describes it. It is solved
//! in discrete ordinates by adding–doubling (van de Hulst, *Multiple Light Scattering*
//! (1980), Ch. 4; Hansen & Travis, Space Sci. Rev. 16, 527 (1974), Sec. 3):
//!
//! * **Streams.** Gauss–Legendre nodes `μᵢ`, weights `wᵢ` on `(0, 1)` (`Σ wᵢ = 1`), the
//!   same in each hemisphere. Everything is a *photon-probability* matrix: `R[i][j]` is the
//!   probability that a photon entering a layer downward in stream `j` leaves it upward in
//!   stream `i`, `T[i][j]` that it leaves the far side in stream `i`. Energy is a column
//!   sum, and combining layers is a composition of Markov chains.
//! * **One scattering.** The azimuth-averaged phase function
//!   `p₀(μ, μ′) = (1/2π) ∫₀^{2π} p(μμ′ + √(1−μ²)√(1−μ′²) cos φ) dφ` (nested trapezoid
//!   rules in `φ`, geometrically convergent for the periodic integrand, refined to 1e-13:
//!   [`azimuth_average`]). A photon scattered from stream `j` goes
//!   into the same hemisphere's stream `i` with probability `B⁺[i][j] ∝ 2π wᵢ p₀(μᵢ, μⱼ)`,
//!   into the other's with `B⁻[i][j] ∝ 2π wᵢ p₀(μᵢ, −μⱼ)`; each column of `(B⁺; B⁻)` is
//!   normalized to 1 on the quadrature, so that a scattering keeps the photon exactly and a
//!   conservative medium (`ω = 1`) keeps energy to rounding.
//! * **A thin layer** of optical thickness `δ`, with `M = diag(μⱼ)`, the generators
//!   `A = ω B⁻ M⁻¹` (reflection) and `C = ω B⁺ M⁻¹ − M⁻¹` (transmission), to second order
//!   in `δ`: `R = δA + (δ²/2)(CA + AC)`, `T = I + δC + (δ²/2)(C² + A²)` (the Taylor
//!   expansion of the layer's Riccati equations `R′ = A + CR + RC + RAR`, `T′ = TC + TAR`).
//!   Its column sums are `1 + δ eᵀ(A + C) + (δ²/2) eᵀ(A + C)²`, exactly 1 when `ω = 1`.
//!   `δ` is a power of two small against the most grazing stream, `δ/μ₁ ≤ 2⁻¹⁶`
//!   ([`THIN_LAYER`]): the half-space's `R` then errs by `(δ/μ₁)²` times a constant,
//!   3e-13 for Henyey–Greenstein with `g = 0.9`.
//! * **Doubling.** A homogeneous layer is the same seen from either side, so two copies
//!   make `R₂ = R + T R (I − RR)⁻¹ T`, `T₂ = T (I − RR)⁻¹ T` (an LU solve). Doubling
//!   continues until `R` stops changing (the largest column sum of the change below
//!   [`CONVERGED`]): some thirty-five doublings when `ω < 1`, where `T` dies
//!   exponentially. When `ω = 1`, `T` falls only like `1/τ` and the deficit of `R`'s
//!   column sums with it, so that `R` stops changing only near `τ = 2⁴⁴`; instead the
//!   reflection is extrapolated to `τ = ∞` in powers of `1/τ`, converged near `τ = 2¹⁸`
//!   (some forty-five doublings), where its column sums are 1 to 1e-13; the table takes
//!   the returned probability as exactly 1. Each doubling restores the energy balance
//!   that rounding erodes ([`double_to_half_space`]).
//!
//! # The return of a continuous direction
//!
//! A path arrives with any `μ_in`; the table knows the nodes. Between the nodes `k` and
//! `k + 1` around `μ_in` (clamped outside the nodes), with the linear weights `λ`, `1 − λ`:
//! the returned total [`HalfSpaceReturn::albedo_of`] is the cubic in `√μ` through the four
//! nearest column sums `A_j`, and the returned distribution's shape is the mixture
//! `λ R[·][k] + (1 − λ) R[·][k+1]`, normalized. A draw picks node `k` with probability
//! `λ A_k / (λ A_k + (1 − λ) A_{k+1})`, then a stream from that node's column, and carries
//! the weight `albedo_of(μ_in)`, which does not depend on the draw.

use crate::polar::fresnel::legendre_nodes;
use nalgebra::DMatrix;
use std::f64::consts::PI;
use std::sync::OnceLock;

/// The coarsest trapezoid rule of the azimuth average of the phase function, in intervals
/// of `φ ∈ [0, π]`. The rules nest: each finer one adds the midpoints of the last.
const AZIMUTH_INTERVALS_MIN: usize = 16;

/// The finest such rule. The integrand is periodic and analytic, so the rule converges
/// geometrically, like `e^{−2Nd}` with `d` the distance of its nearest singularity from
/// the real axis: for Henyey–Greenstein `d ≥ arccosh((1 + g²)/2|g|)`, 0.105 at
/// `|g| = 0.9` (1e-13 at 256 intervals), 0.02 at `|g| = 0.98` (1e-13 at 1024).
const AZIMUTH_INTERVALS_MAX: usize = 4096;

/// Successive rules agreeing to this (relative) end the refinement.
const AZIMUTH_TOLERANCE: f64 = 1e-13;

/// The initial layer's optical thickness relative to the most grazing stream, `δ/μ₁`, at
/// most. The second-order initial layer makes the half-space's `R` err like `(δ/μ₁)²`:
/// by 3e-13 here for Henyey–Greenstein with `g = 0.9` (5e-12 at `2⁻¹⁴`, 1e-9 at `2⁻¹⁰`).
const THIN_LAYER: f64 = 1.0 / 65536.0;

/// Doubling stops when the largest column sum of `|R₂ − R|` falls below this.
const CONVERGED: f64 = 1e-13;

/// At most this many doublings (the medium is then `2¹⁶⁰` times thicker than the initial
/// layer; convergence comes long before).
const MAX_DOUBLINGS: usize = 160;

/// The return of a homogeneous, index-matched half-space (no interface): scalar transport,
/// azimuth-averaged (Fourier mode 0), by adding–doubling on Gauss nodes (module docs).
///
/// `mu_out` is returned as a node value `μᵢ`. The table is the discrete-ordinate solution:
/// its returned distribution is a Gauss quadrature of the continuous one, which integrates
/// every smooth function of `μ_out` (the depth of the next vertex after the plane, the
/// directions of the scatterings that follow) to the quadrature's accuracy. A continuous
/// value spread within a node's share of `(0, 1)` would need the reflection between the
/// nodes, which the table does not have, and would change the very moments the quadrature
/// gets right; the path it starts is at least ten mean free paths from anything observed.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct HalfSpaceReturn {
    /// The stream cosines `μᵢ`, ascending.
    mu: Vec<f64>,
    /// Their square roots, the variable of the interpolation of the albedo.
    root_mu: Vec<f64>,
    /// The probability `A_j = Σᵢ R[i][j]` that a photon entering in stream `j` returns.
    albedo: Vec<f64>,
    /// Column `j` of the returned distribution, cumulated and normalized:
    /// `cdf[j·n + i] = Σ_{i′ ≤ i} R[i′][j] / A_j`, the last exactly 1.
    cdf: Vec<f64>,
}

/// The Gauss–Legendre nodes `μᵢ` and weights `wᵢ` on `(0, 1)`, ascending.
fn hemisphere_nodes(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (x, w) = legendre_nodes(n);
    let mut nodes: Vec<(f64, f64)> = x
        .iter()
        .zip(&w)
        .map(|(&x, &w)| (0.5 * (1.0 + x), 0.5 * w))
        .collect();
    nodes.sort_by(|a, b| a.0.total_cmp(&b.0));
    nodes.into_iter().unzip()
}

/// `cos(kπ/N)`, `k = 0, …, N`, for the finest azimuth rule `N` =
/// [`AZIMUTH_INTERVALS_MAX`]; computed once.
fn azimuth_cosines() -> &'static [f64] {
    static COSINES: OnceLock<Vec<f64>> = OnceLock::new();
    COSINES.get_or_init(|| {
        let n = AZIMUTH_INTERVALS_MAX;
        (0..=n).map(|k| (k as f64 * PI / n as f64).cos()).collect()
    })
}

/// The azimuth average `(1/π) ∫₀^π p(a + b cos φ) dφ` of the phase function, by nested
/// trapezoid rules from [`AZIMUTH_INTERVALS_MIN`] intervals, refined until two successive
/// rules agree to [`AZIMUTH_TOLERANCE`] (or the finest is reached). `a + b cos φ` is
/// clamped to `[−1, 1]`, which it leaves only by rounding.
fn azimuth_average(density: &impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let cosines = azimuth_cosines();
    let f = |k: usize| density((a + b * cosines[k]).clamp(-1.0, 1.0));
    let mut intervals = AZIMUTH_INTERVALS_MIN;
    let mut stride = AZIMUTH_INTERVALS_MAX / intervals;
    let mut sum = 0.5 * (f(0) + f(AZIMUTH_INTERVALS_MAX))
        + (1..intervals).map(|k| f(k * stride)).sum::<f64>();
    let mut estimate = sum / intervals as f64;
    while intervals < AZIMUTH_INTERVALS_MAX {
        sum += (0..intervals)
            .map(|k| f(k * stride + stride / 2))
            .sum::<f64>();
        intervals *= 2;
        stride /= 2;
        let refined = sum / intervals as f64;
        let converged = (refined - estimate).abs() <= AZIMUTH_TOLERANCE * refined.abs();
        estimate = refined;
        if converged {
            break;
        }
    }
    estimate
}

/// The azimuth-averaged phase function between the streams: `(p₀(μᵢ, μⱼ), p₀(μᵢ, −μⱼ))`
/// for every pair (symmetric matrices).
fn azimuthal_kernel(density: &impl Fn(f64) -> f64, mu: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = mu.len();
    let sin: Vec<f64> = mu.iter().map(|&m| (1.0 - m * m).max(0.0).sqrt()).collect();
    let mut same = DMatrix::zeros(n, n);
    let mut other = DMatrix::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            let a = mu[i] * mu[j];
            let b = sin[i] * sin[j];
            let p_same = azimuth_average(density, a, b);
            let p_other = azimuth_average(density, -a, b);
            same[(i, j)] = p_same;
            same[(j, i)] = p_same;
            other[(i, j)] = p_other;
            other[(j, i)] = p_other;
        }
    }
    (same, other)
}

/// The reflection of a semi-infinite layer, by doubling an initial layer with `δ/μ₁` at
/// most `thin` (module docs), from the generators `A` and `C` of albedo `albedo`.
///
/// Each doubling also carries the layer's absorptance `a_j = 1 − Σᵢ (R + T)[i][j]` by its
/// own recurrence of positive terms, `a₂ = a + a (I + R) (I − RR)⁻¹ T` (what each copy
/// absorbs of the light crossing it), and rescales the columns of `R₂`, `T₂` so that their
/// sums are `1 − a₂`. The formulas keep that balance exactly, but in rounding a thin
/// layer's `T ≈ I` carries absolute errors of the machine precision, which two copies
/// double: unchecked, some sixty doublings would make an error of `2⁶⁰ ε` of energy, a
/// spurious absorption. The rescaling moves each element by a relative `ε` only.
///
/// With `extrapolate` (for a conservative medium), the thickness `τ` is extrapolated to
/// infinity: a conservative layer's reflection approaches its limit like
/// `R(τ) = R∞ − D₁/τ + D₂/τ² − …` (the diffusion mode, van de Hulst (1980), Ch. 14; the
/// other modes die exponentially), so Richardson's extrapolation over three successive
/// doublings, `(8R(τ) − 6R(τ/2) + R(τ/4))/3`, leaves `O(τ⁻³)`, and doubling stops when two
/// successive extrapolations agree to [`CONVERGED`] — near `τ = 2¹⁷` to `2²¹` (Henyey–
/// Greenstein, `g` from 0 to 0.9) rather than the `2⁴⁴` to `2⁴⁸` at which `R` itself stops
/// changing. The extrapolation is non-negative element by element
/// (`R` grows with `τ`) and keeps the column sums at 1 to `O(τ⁻³)`.
fn double_to_half_space(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    albedo: f64,
    mu: &[f64],
    thin: f64,
    extrapolate: bool,
) -> DMatrix<f64> {
    let n = mu.len();
    // The initial layer: a power of two with δ/μ₁ ≤ thin.
    let delta = 2f64.powi((thin * mu[0]).log2().floor() as i32);
    let half_delta2 = 0.5 * delta * delta;
    let mut r = a * delta + (c * a + a * c) * half_delta2;
    let mut t = DMatrix::identity(n, n) + c * delta + (c * c + a * a) * half_delta2;
    // Its absorptance: the columns of A + C sum to −(1 − ω)/μⱼ, so
    // a = −δ eᵀ(A + C) − (δ²/2) eᵀ(A + C)² = (1 − ω) (δ m + (δ²/2) m (A + C)), m = (1/μⱼ).
    let m = DMatrix::from_fn(1, n, |_, j| 1.0 / mu[j]);
    let mut absorbed = (&m * delta + (&m * (a + c)) * half_delta2) * (1.0 - albedo);

    let identity = DMatrix::<f64>::identity(n, n);
    // The reflection two doublings back, and the last extrapolation.
    let mut r_before: Option<DMatrix<f64>> = None;
    let mut extrapolated: Option<DMatrix<f64>> = None;
    for _ in 0..MAX_DOUBLINGS {
        let bounce = (&identity - &r * &r).lu();
        // (I − RR)⁻¹ T: what crosses the copies' common plane downward, every bounce.
        let down = bounce
            .solve(&t)
            .expect("I − RR is regular for a probability kernel");
        let up = &r * &down;
        let mut r2 = &r + &t * &up;
        let mut t2 = &t * &down;
        let absorbed2 = &absorbed + &absorbed * (&down + &up);
        for j in 0..n {
            let total = r2.column(j).sum() + t2.column(j).sum();
            let scale = (1.0 - absorbed2[(0, j)]) / total;
            r2.column_mut(j).scale_mut(scale);
            t2.column_mut(j).scale_mut(scale);
        }
        let change = largest_column_change(&r2, &r);
        if extrapolate {
            if let Some(before) = &r_before {
                let next = (&r2 * 8.0 - &r * 6.0 + before) / 3.0;
                if let Some(last) = &extrapolated {
                    if largest_column_change(&next, last) <= CONVERGED {
                        return next;
                    }
                }
                extrapolated = Some(next);
            }
            r_before = Some(r.clone());
        }
        r = r2;
        t = t2;
        absorbed = absorbed2;
        if change <= CONVERGED {
            break;
        }
    }
    r
}

/// The largest column sum of `|x − y|`.
fn largest_column_change(x: &DMatrix<f64>, y: &DMatrix<f64>) -> f64 {
    (0..x.ncols())
        .map(|j| {
            (0..x.nrows())
                .map(|i| (x[(i, j)] - y[(i, j)]).abs())
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

/// The generators `A = ω B⁻ M⁻¹` and `C = ω B⁺ M⁻¹ − M⁻¹` of a thin layer on the streams
/// `mu` (weights `w`), from the scattering probabilities between streams, each column
/// normalized on the quadrature.
fn generators(
    density: impl Fn(f64) -> f64,
    albedo: f64,
    mu: &[f64],
    w: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = mu.len();
    let (same, other) = azimuthal_kernel(&density, mu);
    let mut a = DMatrix::zeros(n, n);
    let mut c = DMatrix::zeros(n, n);
    for j in 0..n {
        let total: f64 = (0..n).map(|i| w[i] * (same[(i, j)] + other[(i, j)])).sum();
        let scale = albedo / (total * mu[j]);
        for i in 0..n {
            a[(i, j)] = w[i] * other[(i, j)] * scale;
            c[(i, j)] = w[i] * same[(i, j)] * scale;
        }
        c[(j, j)] -= 1.0 / mu[j];
    }
    (a, c)
}

impl HalfSpaceReturn {
    /// The return table of a half-space of scalar phase function `density(cos θ)` (sr⁻¹,
    /// integrating to 1 over the sphere) and single-scattering albedo `albedo` ω, on
    /// `nodes` Gauss nodes per hemisphere.
    ///
    /// # Panics
    /// Unless `0 ≤ ω ≤ 1` and `nodes ≥ 1`, or if the doubling meets a singular system
    /// (it cannot for a probability kernel: `RR` has spectral radius below 1).
    pub(super) fn new(density: impl Fn(f64) -> f64, albedo: f64, nodes: usize) -> Self {
        assert!(
            (0.0..=1.0).contains(&albedo),
            "albedo {albedo} outside [0, 1]"
        );
        assert!(nodes >= 1, "at least one node per hemisphere");
        let n = nodes;
        let (mu, w) = hemisphere_nodes(n);
        let (a, c) = generators(&density, albedo, &mu, &w);

        let r = double_to_half_space(&a, &c, albedo, &mu, THIN_LAYER, albedo == 1.0);
        let mut returned = Vec::with_capacity(n);
        let mut cdf = Vec::with_capacity(n * n);
        for j in 0..n {
            let column = r.column(j);
            let total: f64 = column.iter().sum();
            // A conservative half-space returns every photon: its computed column sums
            // fall short of 1 by the extrapolation's remainder (1e-13 at most) alone.
            returned.push(if albedo == 1.0 { 1.0 } else { total });
            let mut running = 0.0;
            for i in 0..n {
                running += column[i];
                // A medium that returns nothing (ω = 0) draws no stream; any
                // distribution serves, the weight being 0.
                cdf.push(if total > 0.0 {
                    running / total
                } else {
                    (i + 1) as f64 / n as f64
                });
            }
            cdf[j * n + n - 1] = 1.0;
        }
        HalfSpaceReturn {
            root_mu: mu.iter().map(|m| m.sqrt()).collect(),
            mu,
            albedo: returned,
            cdf,
        }
    }

    /// The neighbouring nodes of `mu_in` and their linear weights: node `k` with weight
    /// `λ`, node `k + 1` with `1 − λ` (no second node when `λ = 1`, as outside the nodes).
    fn bracket(&self, mu_in: f64) -> (usize, f64) {
        let n = self.mu.len();
        // A NaN takes the first node, as it has no bracket.
        if n == 1 || mu_in.is_nan() || mu_in <= self.mu[0] {
            return (0, 1.0);
        }
        if mu_in >= self.mu[n - 1] {
            return (n - 1, 1.0);
        }
        let k = self.mu.partition_point(|&m| m <= mu_in) - 1;
        let lambda = (self.mu[k + 1] - mu_in) / (self.mu[k + 1] - self.mu[k]);
        (k, lambda)
    }

    /// The probability that light entering the half-space across its top plane with
    /// direction cosine `mu_in ∈ (0, 1]` (downward) ever comes back up across that plane:
    /// the table's column sums `A_j` (1 when ω = 1), interpolated between nodes by the cubic
    /// in `√μ` through the four nearest, clamped outside the nodes and to `[0, 1]`. The
    /// returned total is smooth in `mu_in` except at 0, where it goes like `μ ln μ` (so does
    /// Chandrasekhar's `H`): a cubic in `√μ` follows that 5 times better in the first
    /// interval and 10 times better beyond than a cubic in `μ`, and linear interpolation
    /// would err by `h² A″/8`, 1.5e-4 at ω = 0.9 on 32 nodes.
    pub(super) fn albedo_of(&self, mu_in: f64) -> f64 {
        let n = self.mu.len();
        let (k, lambda) = self.bracket(mu_in);
        if lambda == 1.0 {
            return self.albedo[k];
        }
        if n < 4 {
            return lambda * self.albedo[k] + (1.0 - lambda) * self.albedo[k + 1];
        }
        let first = k.saturating_sub(1).min(n - 4);
        let nodes = &self.root_mu[first..first + 4];
        let x = mu_in.sqrt();
        let mut sum = 0.0;
        for (a, &x_a) in nodes.iter().enumerate() {
            let mut basis = 1.0;
            for (b, &x_b) in nodes.iter().enumerate() {
                if b != a {
                    basis *= (x - x_b) / (x_a - x_b);
                }
            }
            sum += basis * self.albedo[first + a];
        }
        sum.clamp(0.0, 1.0)
    }

    /// One return, for uniform numbers `u1, u2 ∈ [0,1)`: `(mu_out, weight)` with `mu_out`
    /// the upward direction cosine at the plane (a node value, see the type's docs) and
    /// `weight` = [`HalfSpaceReturn::albedo_of`]`(mu_in)`, so that `E[weight · f(mu_out)]`
    /// is the half-space's returned flux distribution for every `f`: its total is
    /// `albedo_of(mu_in)`, its shape the mixture `λ R[·][k] + (1 − λ) R[·][k+1]` of the
    /// neighbouring nodes' columns with the linear weights of `mu_in`, normalized. `u1`
    /// picks the node (`k` with probability `λ A_k / (λ A_k + (1 − λ) A_{k+1})`), `u2` the
    /// returned stream from that node's column.
    pub(super) fn sample(&self, mu_in: f64, u1: f64, u2: f64) -> (f64, f64) {
        let n = self.mu.len();
        let (k, lambda) = self.bracket(mu_in);
        let weight = self.albedo_of(mu_in);
        if weight <= 0.0 {
            return (self.mu[k], 0.0);
        }
        let node = if lambda == 1.0 {
            k
        } else {
            let near = lambda * self.albedo[k];
            if u1 * (near + (1.0 - lambda) * self.albedo[k + 1]) < near {
                k
            } else {
                k + 1
            }
        };
        let column = &self.cdf[node * n..(node + 1) * n];
        let i = column.partition_point(|&c| c <= u2).min(n - 1);
        (self.mu[i], weight)
    }

    /// The photon-probability reflection matrix `R[i][j]`, from the table.
    #[cfg(test)]
    fn reflection(&self) -> DMatrix<f64> {
        let n = self.mu.len();
        DMatrix::from_fn(n, n, |i, j| {
            let below = if i == 0 { 0.0 } else { self.cdf[j * n + i - 1] };
            self.albedo[j] * (self.cdf[j * n + i] - below)
        })
    }
}

#[cfg(test)]
mod tests;
