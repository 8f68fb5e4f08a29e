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
        let (same, other) = azimuthal_kernel(&density, &mu);

        // Scattering probabilities between streams, each column normalized on the
        // quadrature; then the generators A = ω B⁻ M⁻¹ and C = ω B⁺ M⁻¹ − M⁻¹.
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
mod tests {
    use super::*;
    use crate::phase::HenyeyGreenstein;
    use rand::{Rng, SeedableRng};
    use rand_distr::Exp1;
    use rand_pcg::Pcg64;

    fn isotropic(_: f64) -> f64 {
        1.0 / (4.0 * PI)
    }

    fn hg(g: f64) -> impl Fn(f64) -> f64 {
        let p = HenyeyGreenstein::new(g).unwrap();
        move |c| p.eval(c)
    }

    /// Gauss–Legendre nodes and weights on `(0, top)`, on geometric panels
    /// `[0, s], [s, 10s], …, [top/10, top]` that resolve functions varying on the scale of
    /// their distance from 0 (a logarithm, `1/(μ + x)` for small `μ`).
    fn graded_nodes(top: f64, smallest: f64, per_panel: usize) -> (Vec<f64>, Vec<f64>) {
        let (x, w) = legendre_nodes(per_panel);
        let mut edges = vec![0.0];
        let mut e = top;
        while e > smallest {
            edges.push(e);
            e /= 10.0;
        }
        edges[1..].reverse();
        let mut nodes = Vec::new();
        let mut weights = Vec::new();
        for pair in edges.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            for (&x, &w) in x.iter().zip(&w) {
                nodes.push(a + 0.5 * (b - a) * (1.0 + x));
                weights.push(0.5 * (b - a) * w);
            }
        }
        (nodes, weights)
    }

    /// Chandrasekhar's H-function of isotropic scattering with albedo ω, by iterating its
    /// equation `H(μ) = 1/(1 − (ω/2) μ ∫₀¹ H(μ′)/(μ + μ′) dμ′)` (Radiative Transfer (1950),
    /// Ch. V) on a graded grid, then evaluating the right side at any `μ`.
    struct HFunction {
        omega: f64,
        x: Vec<f64>,
        w: Vec<f64>,
        h: Vec<f64>,
    }

    impl HFunction {
        fn new(omega: f64) -> Self {
            let (x, w) = graded_nodes(1.0, 1e-9, 24);
            let mut f = HFunction {
                omega,
                h: vec![1.0; x.len()],
                x,
                w,
            };
            for _ in 0..100_000 {
                let h: Vec<f64> = f.x.iter().map(|&m| f.at(m)).collect();
                let change = h
                    .iter()
                    .zip(&f.h)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                f.h = h;
                if change < 1e-15 {
                    break;
                }
            }
            f
        }

        fn at(&self, mu: f64) -> f64 {
            let integral: f64 = (0..self.x.len())
                .map(|k| self.w[k] * self.h[k] / (mu + self.x[k]))
                .sum();
            1.0 / (1.0 - 0.5 * self.omega * mu * integral)
        }
    }

    /// H by the explicit solution of its equation (a Wiener–Hopf factorization), for
    /// isotropic scattering
    /// `ln H(μ) = −(μ/π) ∫₀^{π/2} ln(1 − ω θ cot θ) / (cos²θ + μ² sin²θ) dθ`.
    fn h_closed_form(omega: f64, mu: f64) -> f64 {
        let (t, v) = graded_nodes(PI / 4.0, 1e-9, 24);
        let integrand = |theta: f64| {
            // 1 − θ cot θ = θ²/3 + θ⁴/45 + …, which the direct form cancels for small θ.
            let one_minus = if theta < 1e-3 {
                theta * theta / 3.0 + theta.powi(4) / 45.0
            } else {
                1.0 - theta / theta.tan()
            };
            let log = (1.0 - omega + omega * one_minus).ln();
            let (s, c) = theta.sin_cos();
            log / (c * c + mu * mu * s * s)
        };
        // [0, π/4] graded towards 0, [π/4, π/2] towards π/2.
        let integral: f64 = t
            .iter()
            .zip(&v)
            .map(|(&t, &v)| v * (integrand(t) + integrand(PI / 2.0 - t)))
            .sum();
        (-mu / PI * integral).exp()
    }

    /// The generators `A`, `C` of [`HalfSpaceReturn::new`].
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

    /// The returned flux moments `Σᵢ R[i][j] μᵢ^k`, `k = 0, 1, 2`, of node `j`.
    fn table_moments(table: &HalfSpaceReturn, j: usize) -> [f64; 3] {
        let r = table.reflection();
        let mut m = [0.0; 3];
        for (i, &mu) in table.mu.iter().enumerate() {
            m[0] += r[(i, j)];
            m[1] += r[(i, j)] * mu;
            m[2] += r[(i, j)] * mu * mu;
        }
        m
    }

    /// Brute-force random walks in the half-space `z > 0` (optical depth), entering at
    /// `z = 0` with direction cosine `mu_in` downward, with analog absorption: the means
    /// and standard errors of `1`, `μ_out` and `μ_out²` over the walks, each counted as 0
    /// for a walk that is absorbed.
    fn random_walk_moments(
        g: f64,
        albedo: f64,
        mu_in: f64,
        walks: usize,
        seed: u64,
    ) -> [(f64, f64); 3] {
        let phase = HenyeyGreenstein::new(g).unwrap();
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut sum = [0.0; 3];
        let mut sum2 = [0.0; 3];
        for _ in 0..walks {
            let mut z = 0.0;
            // Direction cosine, positive downward.
            let mut c = mu_in;
            let returned = loop {
                let ell: f64 = rng.sample(Exp1);
                z += ell * c;
                if z <= 0.0 {
                    break Some(-c);
                }
                if rng.gen::<f64>() >= albedo {
                    break None;
                }
                let cos_t = phase.sample_cos_theta(rng.gen());
                let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                let phi = 2.0 * PI * rng.gen::<f64>();
                c = (c * cos_t + sin_t * (1.0 - c * c).max(0.0).sqrt() * phi.cos())
                    .clamp(-1.0, 1.0);
            };
            if let Some(mu) = returned {
                for (k, x) in [1.0, mu, mu * mu].into_iter().enumerate() {
                    sum[k] += x;
                    sum2[k] += x * x;
                }
            }
        }
        let n = walks as f64;
        std::array::from_fn(|k| {
            let mean = sum[k] / n;
            (mean, ((sum2[k] / n - mean * mean) / (n - 1.0)).sqrt())
        })
    }

    /// Compares the table's returned moments at node `j` with random walks, within `k`
    /// standard errors.
    fn assert_matches_random_walks(
        g: f64,
        albedo: f64,
        nodes: usize,
        j: usize,
        walks: usize,
        k: f64,
    ) {
        let table = HalfSpaceReturn::new(hg(g), albedo, nodes);
        let mu_in = table.mu[j];
        let expected = table_moments(&table, j);
        let walked = random_walk_moments(g, albedo, mu_in, walks, 0x5eed + j as u64);
        for (m, (&e, &(mean, se))) in expected.iter().zip(&walked).enumerate() {
            println!(
                "g {g} ω {albedo} μ_in {mu_in:.4} moment {m}: table {e:.6}, walks {mean:.6} ± {se:.6} ({:+.2}σ)",
                (mean - e) / se
            );
            assert!(
                (mean - e).abs() < k * se,
                "g {g}, μ_in {mu_in}: moment {m} of the return is {e} in the table, {mean} ± {se} by random walks"
            );
        }
    }

    #[test]
    fn conservative_half_space_returns_every_photon() {
        // Henyey–Greenstein with g = 0 is isotropic scattering.
        for g in [0.0, 0.3, 0.7, 0.9, -0.7] {
            for nodes in [16, 32] {
                // The computed reflection's column sums, which the table then takes as 1.
                let (mu, w) = hemisphere_nodes(nodes);
                let (a, c) = generators(hg(g), 1.0, &mu, &w);
                let r = double_to_half_space(&a, &c, 1.0, &mu, THIN_LAYER, true);
                for j in 0..nodes {
                    let returned = r.column(j).sum();
                    assert!(
                        (returned - 1.0).abs() < 1e-12,
                        "g {g}, {nodes} nodes, stream {j}: returns {returned}"
                    );
                }
                let table = HalfSpaceReturn::new(hg(g), 1.0, nodes);
                for mu_in in [1e-4, 0.01, 0.1, 0.25, 0.5, 0.77, 0.9, 0.999, 1.0] {
                    let albedo = table.albedo_of(mu_in);
                    assert!(
                        (albedo - 1.0).abs() < 1e-15,
                        "μ_in {mu_in}: albedo {albedo}"
                    );
                    let (_, weight) = table.sample(mu_in, 0.3, 0.6);
                    assert_eq!(weight, albedo);
                }
            }
        }
    }

    #[test]
    fn tables_of_few_streams_keep_energy() {
        for nodes in 1..=3 {
            let (mu, w) = hemisphere_nodes(nodes);
            let (a, c) = generators(hg(0.4), 1.0, &mu, &w);
            let white = double_to_half_space(&a, &c, 1.0, &mu, THIN_LAYER, true);
            for j in 0..nodes {
                assert!((white.column(j).sum() - 1.0).abs() < 1e-12, "{nodes} nodes");
            }
            let grey = HalfSpaceReturn::new(hg(0.4), 0.9, nodes);
            for mu_in in [0.05, 0.3, 0.6, 1.0] {
                let a = grey.albedo_of(mu_in);
                assert!(
                    a > 0.0 && a < 1.0,
                    "{nodes} nodes, μ_in {mu_in}: albedo {a}"
                );
                let (mu_out, weight) = grey.sample(mu_in, 0.7, 0.2);
                assert_eq!(weight, a);
                assert!(grey.mu.contains(&mu_out));
            }
        }
    }

    #[test]
    fn black_medium_returns_nothing() {
        let table = HalfSpaceReturn::new(hg(0.5), 0.0, 8);
        for mu_in in [0.01, 0.5, 1.0] {
            assert_eq!(table.albedo_of(mu_in), 0.0);
            let (mu_out, weight) = table.sample(mu_in, 0.5, 0.5);
            assert_eq!(weight, 0.0);
            assert!(mu_out > 0.0 && mu_out < 1.0);
        }
    }

    #[test]
    fn h_function_by_iteration_matches_its_closed_form_and_chandrasekhars_table() {
        for omega in [0.9, 0.99, 0.999] {
            let h = HFunction::new(omega);
            for mu in [0.001, 0.01, 0.1, 0.5, 1.0] {
                let closed = h_closed_form(omega, mu);
                assert!(
                    (h.at(mu) - closed).abs() < 1e-12,
                    "ω {omega}, μ {mu}: {} vs {closed}",
                    h.at(mu)
                );
            }
            // The zeroth moment: ∫₀¹ H dμ = (2/ω)(1 − √(1 − ω)) (Chandrasekhar (1950), Ch. V).
            let alpha0: f64 = (0..h.x.len()).map(|k| h.w[k] * h.h[k]).sum();
            let exact = 2.0 / omega * (1.0 - (1.0 - omega).sqrt());
            assert!(
                (alpha0 - exact).abs() < 1e-12,
                "ω {omega}: ∫H = {alpha0}, not {exact}"
            );
        }
        // Conservative scattering, Chandrasekhar's (1950) table of H: H(0.5) = 2.0128,
        // H(1) = 2.9078.
        assert!((h_closed_form(1.0, 0.5) - 2.0128).abs() < 1e-4);
        assert!((h_closed_form(1.0, 1.0) - 2.9078).abs() < 1e-4);
    }

    #[test]
    fn isotropic_albedo_is_chandrasekhars_plane_albedo() {
        // At the nodes the table is the discrete-ordinate solution; between them the cubic
        // in √μ follows H, whose slope is infinite at 0 (H − 1 grows like −μ ln μ).
        let nodes = 32;
        for omega in [0.9, 0.99, 0.999] {
            let table = HalfSpaceReturn::new(isotropic, omega, nodes);
            let h = HFunction::new(omega);
            let plane_albedo = |mu: f64| 1.0 - h.at(mu) * (1.0 - omega).sqrt();
            let between = table.mu.windows(2).map(|p| 0.5 * (p[0] + p[1]));
            for mu in table.mu.iter().copied().chain(between) {
                let (a, exact) = (table.albedo_of(mu), plane_albedo(mu));
                assert!(
                    (a - exact).abs() < 1e-5,
                    "ω {omega}, μ_in {mu}: albedo {a}, Chandrasekhar {exact}"
                );
            }
        }
    }

    #[test]
    fn isotropic_returned_flux_is_chandrasekhars_reflection() {
        // The flux returned per unit μ from incidence μ₀ is 2πμ R(μ, μ₀) with
        // R = (ω/4π) H(μ)H(μ₀)/(μ + μ₀) per unit incident flux: stream i's share of it is
        // wᵢ (ω/2) μᵢ H(μᵢ) H(μ₀)/(μᵢ + μ₀).
        let nodes = 32;
        let (_, w) = hemisphere_nodes(nodes);
        for omega in [0.9, 0.999] {
            let table = HalfSpaceReturn::new(isotropic, omega, nodes);
            let r = table.reflection();
            let h = HFunction::new(omega);
            for (j, &mu0) in table.mu.iter().enumerate() {
                for (i, &mu) in table.mu.iter().enumerate() {
                    let exact = w[i] * 0.5 * omega * mu * h.at(mu) * h.at(mu0) / (mu + mu0);
                    let rel = (r[(i, j)] - exact) / exact;
                    assert!(
                        rel.abs() < 1e-4,
                        "ω {omega}, μ₀ {mu0}, μ {mu}: {} vs {exact}",
                        r[(i, j)]
                    );
                }
            }
        }
    }

    #[test]
    fn reflection_is_reciprocal() {
        // Helmholtz: R(μ, μ₀) per unit incident flux is symmetric, so R[i][j]/(wᵢ μᵢ) is.
        let nodes = 24;
        let (_, w) = hemisphere_nodes(nodes);
        for (g, omega) in [(0.0, 0.95), (0.3, 0.999), (0.5, 1.0)] {
            let table = HalfSpaceReturn::new(hg(g), omega, nodes);
            let r = table.reflection();
            let mu = &table.mu;
            for i in 0..nodes {
                for j in 0..i {
                    let x = r[(i, j)] / (w[i] * mu[i]);
                    let y = r[(j, i)] / (w[j] * mu[j]);
                    assert!(
                        ((x - y) / x).abs() < 1e-11,
                        "g {g}, ω {omega}, ({i}, {j}): {x} vs {y}"
                    );
                }
            }
        }
    }

    #[test]
    fn hg_return_matches_random_walks() {
        // Two incidences, 2·10⁵ walks each: standard errors ~1e-3 of the albedo.
        let nodes = 32;
        assert_matches_random_walks(0.3, 0.999, nodes, 8, 200_000, 4.0);
        assert_matches_random_walks(0.3, 0.999, nodes, 27, 200_000, 4.0);
    }

    #[test]
    #[ignore = "long: 4·10⁶ walks at each of six incidences"]
    fn hg_return_matches_random_walks_long() {
        let nodes = 32;
        for g in [0.3, 0.7, 0.9] {
            for j in [8, 27] {
                assert_matches_random_walks(g, 0.999, nodes, j, 4_000_000, 4.0);
            }
        }
    }

    #[test]
    fn draws_carry_the_albedo_and_follow_the_table() {
        let table = HalfSpaceReturn::new(hg(0.5), 0.99, 16);
        let n = table.mu.len();
        let r = table.reflection();
        let draws = 1_000_000;
        let mut rng = Pcg64::seed_from_u64(17);
        // Between nodes 5 and 6, at a third of the way; and below the first node.
        for (mu_in, k, lambda) in [
            (
                table.mu[5] + (table.mu[6] - table.mu[5]) / 3.0,
                5,
                2.0 / 3.0,
            ),
            (0.5 * table.mu[0], 0, 1.0),
        ] {
            let weight = table.albedo_of(mu_in);
            let mut counts = vec![0usize; n];
            for _ in 0..draws {
                let (mu_out, w) = table.sample(mu_in, rng.gen(), rng.gen());
                assert_eq!(w, weight);
                counts[table.mu.iter().position(|&m| m == mu_out).unwrap()] += 1;
            }
            let mix = |i: usize| {
                if lambda == 1.0 {
                    r[(i, k)]
                } else {
                    lambda * r[(i, k)] + (1.0 - lambda) * r[(i, k + 1)]
                }
            };
            let total: f64 = (0..n).map(mix).sum();
            let chi2 = |p: &dyn Fn(usize) -> f64| -> f64 {
                (0..n)
                    .map(|i| {
                        let e = draws as f64 * p(i);
                        (counts[i] as f64 - e).powi(2) / e
                    })
                    .sum()
            };
            // 15 degrees of freedom: mean 15, standard deviation 5.5.
            let fits = chi2(&|i| mix(i) / total);
            assert!(fits < 45.0, "μ_in {mu_in}: χ² {fits}");
            if lambda < 1.0 {
                // The test can fail: the next node's column alone is far off.
                let a_next: f64 = (0..n).map(|i| r[(i, k + 1)]).sum();
                let wrong = chi2(&|i| r[(i, k + 1)] / a_next);
                assert!(wrong > 200.0, "χ² of the wrong column {wrong}");
            }
        }
    }

    #[test]
    fn azimuthal_kernel_converges_for_peaked_phase_functions() {
        // Against a fixed, fine midpoint rule in φ.
        let (mu, _) = hemisphere_nodes(32);
        let points = 16384;
        let cos_phi: Vec<f64> = (0..points)
            .map(|k| ((k as f64 + 0.5) * PI / points as f64).cos())
            .collect();
        for g in [0.3, 0.9, -0.9, 0.98] {
            let density = hg(g);
            let (same, other) = azimuthal_kernel(&density, &mu);
            for j in 0..mu.len() {
                for i in 0..mu.len() {
                    let a = mu[i] * mu[j];
                    let b = ((1.0 - mu[i] * mu[i]) * (1.0 - mu[j] * mu[j])).sqrt();
                    for (sign, kernel) in [(1.0, &same), (-1.0, &other)] {
                        let fine = cos_phi
                            .iter()
                            .map(|&c| density((sign * a + b * c).clamp(-1.0, 1.0)))
                            .sum::<f64>()
                            / points as f64;
                        let got = kernel[(i, j)];
                        assert!(
                            ((got - fine) / fine).abs() < 1e-12,
                            "g {g}, ({i}, {j}, {sign}): {got} vs {fine}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn extrapolation_in_thickness_is_the_semi_infinite_limit() {
        // For ω = 1, the extrapolated reflection against doubling until R stops changing.
        let nodes = 32;
        let (mu, w) = hemisphere_nodes(nodes);
        for g in [0.0, 0.5, 0.9, -0.7] {
            let (a, c) = generators(hg(g), 1.0, &mu, &w);
            let doubled = double_to_half_space(&a, &c, 1.0, &mu, THIN_LAYER, false);
            let extrapolated = double_to_half_space(&a, &c, 1.0, &mu, THIN_LAYER, true);
            let d = largest_column_change(&extrapolated, &doubled);
            assert!(d < 3e-13, "g {g}: the extrapolation is off by {d}");
            let deficit = (0..nodes)
                .map(|j| (1.0 - extrapolated.column(j).sum()).abs())
                .fold(0.0, f64::max);
            assert!(deficit < 1e-13, "g {g}: column sums off 1 by {deficit}");
        }
    }

    #[test]
    fn initial_layer_is_thin_enough() {
        // Thinner initial layers change the half-space's reflection only in rounding.
        let nodes = 32;
        let (mu, w) = hemisphere_nodes(nodes);
        for (g, omega) in [(0.9, 1.0), (0.3, 0.999)] {
            let (a, c) = generators(hg(g), omega, &mu, &w);
            let used = double_to_half_space(&a, &c, omega, &mu, THIN_LAYER, omega == 1.0);
            let thinner =
                double_to_half_space(&a, &c, omega, &mu, THIN_LAYER / 256.0, omega == 1.0);
            let d = (&used - &thinner).abs().max();
            assert!(d < 1e-12, "g {g}, ω {omega}: R moves by {d}");
        }
    }

    #[test]
    fn table_builds_the_same_as_the_generators_used_here() {
        let nodes = 16;
        let (mu, w) = hemisphere_nodes(nodes);
        let (a, c) = generators(hg(0.6), 0.97, &mu, &w);
        let direct = double_to_half_space(&a, &c, 0.97, &mu, THIN_LAYER, false);
        let table = HalfSpaceReturn::new(hg(0.6), 0.97, nodes);
        assert!((&direct - table.reflection()).abs().max() < 1e-15);
    }

    #[test]
    #[ignore = "timing; run with --release --ignored --nocapture"]
    fn build_time() {
        for nodes in [16, 24, 32] {
            for g in [0.3, 0.7] {
                for omega in [1.0, 0.999] {
                    // The fastest of 20 builds: the machine may be shared.
                    let each = (0..20)
                        .map(|_| {
                            let start = std::time::Instant::now();
                            std::hint::black_box(HalfSpaceReturn::new(hg(g), omega, nodes));
                            start.elapsed()
                        })
                        .min()
                        .unwrap();
                    println!("nodes {nodes}, g {g}, ω {omega}: {each:?}");
                }
            }
        }
    }
}
