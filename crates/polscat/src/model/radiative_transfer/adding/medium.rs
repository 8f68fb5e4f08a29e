//! The pigmented medium alone: its phase matrix in azimuthal Fourier modes on Gauss nodes,
//! and its reflection by vector adding–doubling (module docs of [`super`]).

use super::{a_block, Modes, Nodes};
use crate::polar::{Mueller, SpBasis, Vec3};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// The optical thickness of the thin layer the doubling starts from (at most; a finite
/// layer starts from `τ/2^K`). Its reflection and transmission are taken to first order in
/// scattering, each column scaled so that the layer scatters exactly the `ω(1 − e^{−τ₀/μ'})`
/// it extinguishes: what it neglects is then only where the light scattered twice within
/// it goes, not that it is lost (which, doubled to a conservative half-space, would act as
/// an absorption of order `τ₀/μ²` and cost the reflectance about 1e-3 at `τ₀ = 2⁻²⁴`).
const THIN: f64 = 1.0 / (1u64 << 24) as f64;

/// The thickest a half-space's doubling goes when its transmission has not fallen below
/// [`CONVERGED`] (a lossless medium, whose reflection approaches its limit like
/// `R∞ − a/τ + b/τ² − …`): the limit is then extrapolated from the last three doublings,
/// `(8 R(4τ) − 6 R(2τ) + R(τ))/3`, exact to `O(1/τ³)` (about 1e-6 here). Doubling further
/// would cost accuracy rather than gain it: a lossless layer's doubling loses about 2e-10
/// of its reflection per unit optical depth to rounding, which ill-conditioned solves
/// amplify, and that noise, unlike the extrapolation's error, is not smooth in the
/// parameters (a fit's difference steps would see it).
const THICKEST: f64 = 2048.0;

/// A half-space's doubling stops when no element of its transmission exceeds this.
const CONVERGED: f64 = 1e-13;

/// A direction of polar cosine `mu` (the magnitude) at azimuth `phi`, going up or down.
#[inline]
pub(super) fn direction(mu: f64, phi: f64, up: bool) -> Vec3 {
    let s = (1.0 - mu * mu).max(0.0).sqrt();
    let (sin_p, cos_p) = phi.sin_cos();
    Vec3::new(s * cos_p, s * sin_p, if up { mu } else { -mu })
}

/// The reflection and transmission operators of a homogeneous layer in one Fourier mode,
/// on the nodes of both hemispheres, quadrature weights included: `r` (light from above,
/// reflected up), `t` (from above, transmitted down, the direct beam on the diagonal), and
/// `rs`, `ts` the same for light from below.
#[derive(Clone, Debug)]
pub(super) struct Layer {
    pub r: DMatrix<f64>,
    pub t: DMatrix<f64>,
    pub rs: DMatrix<f64>,
    pub ts: DMatrix<f64>,
}

/// The phase matrix `ω Z` in Fourier modes between the nodes: for each mode, the four
/// hemisphere pairs (up ← down, down ← down, down ← up, up ← up) as raw 4×4 blocks in the
/// A representation (no quadrature weights), row-major over (out node, in node).
pub(super) struct PhaseModes {
    /// `[mode][pair][i * n + j]`.
    blocks: Vec<[Vec<Mueller>; 4]>,
    albedo: f64,
}

/// The hemisphere pairs of [`PhaseModes`]: (out up, in up).
const PAIRS: [(bool, bool); 4] = [(true, false), (false, false), (false, true), (true, true)];

impl PhaseModes {
    /// `ω Z` of the pigment (`phase(k₁, b₁, k₂, b₂)`, sr⁻¹, from `k₁` to `k₂` between their
    /// s/p bases) on `nodes`, in modes `0..=modes.max`, renormalized so that each direction's
    /// scattering sums to exactly `ω` over the nodes of both hemispheres.
    pub(super) fn new(
        nodes: &Nodes,
        modes: &Modes,
        albedo: f64,
        phase: &(dyn Fn(&Vec3, &SpBasis, &Vec3, &SpBasis) -> Mueller + Sync),
    ) -> Self {
        let n = nodes.len();
        let count = modes.count();
        // Every (pair, out node, in node): the Fourier integrals of the kernel over the
        // azimuth difference.
        let all: Vec<Vec<(Mueller, Mueller)>> = (0..4 * n * n)
            .into_par_iter()
            .map(|index| {
                let (pair, rest) = (index / (n * n), index % (n * n));
                let (i, j) = (rest / n, rest % n);
                let (out_up, in_up) = PAIRS[pair];
                let k_in = direction(nodes.mu[j], 0.0, in_up);
                let b_in = SpBasis::of(&k_in);
                modes.analyse(|phi| {
                    let k_out = direction(nodes.mu[i], phi, out_up);
                    phase(&k_in, &b_in, &k_out, &SpBasis::of(&k_out))
                })
            })
            .collect();
        // Renormalization: ∫ Z₀₀ dΩ over both hemispheres is 1 for every incident direction.
        let mut scale = vec![0.0; 2 * n];
        for (pair, &(_, in_up)) in PAIRS.iter().enumerate() {
            for i in 0..n {
                for j in 0..n {
                    let c0 = all[pair * n * n + i * n + j][0].0[(0, 0)];
                    scale[j + if in_up { n } else { 0 }] += nodes.w[i] * c0;
                }
            }
        }
        let blocks = (0..count)
            .map(|m| {
                std::array::from_fn(|pair| {
                    let in_up = PAIRS[pair].1;
                    (0..n * n)
                        .map(|rest| {
                            let j = rest % n;
                            let (c, s) = &all[pair * n * n + rest][m];
                            let factor = albedo / scale[j + if in_up { n } else { 0 }];
                            a_block(c, s) * factor
                        })
                        .collect()
                })
            })
            .collect();
        PhaseModes { blocks, albedo }
    }

    /// The single-scattering albedo `ω` in the blocks.
    pub(super) fn albedo(&self) -> f64 {
        self.albedo
    }

    /// The raw block of mode `m`, hemisphere pair `pair`, from in node `j` to out node `i`.
    #[inline]
    pub(super) fn block(&self, m: usize, pair: usize, i: usize, j: usize, n: usize) -> &Mueller {
        &self.blocks[m][pair][i * n + j]
    }
}

/// Builds an operator on the nodes from 4×4 blocks, with the column weights `μ_j w_j`.
pub(super) fn operator(nodes: &Nodes, block: impl Fn(usize, usize) -> Mueller) -> DMatrix<f64> {
    let n = nodes.len();
    let mut a = DMatrix::zeros(4 * n, 4 * n);
    for i in 0..n {
        for j in 0..n {
            let b = block(i, j) * (nodes.mu[j] * nodes.w[j]);
            a.view_mut((4 * i, 4 * j), (4, 4)).copy_from(&b);
        }
    }
    a
}

/// The diagonal direct transmission `e^{−τ/μ}` through a layer of thickness `tau`.
fn direct(nodes: &Nodes, tau: f64) -> DMatrix<f64> {
    DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        4 * nodes.len(),
        (0..4 * nodes.len()).map(|k| (-tau / nodes.mu[k / 4]).exp()),
    ))
}

/// `(1 − e^{−τ(1/μ + 1/μ')})/(μ + μ')`: single scattering back from a layer `τ` thick.
#[inline]
pub(super) fn back_factor(mu: f64, mu_in: f64, tau: f64) -> f64 {
    if tau.is_infinite() {
        return 1.0 / (mu + mu_in);
    }
    -(-tau * (1.0 / mu + 1.0 / mu_in)).exp_m1() / (mu + mu_in)
}

/// `(e^{−τ/μ} − e^{−τ/μ'})/(μ − μ')`: single scattering forward through a layer `τ` thick.
#[inline]
fn forward_factor(mu: f64, mu_in: f64, tau: f64) -> f64 {
    let d = 1.0 / mu_in - 1.0 / mu;
    let x = tau * d;
    let ratio = if x.abs() < 1e-12 {
        tau
    } else {
        -(-x).exp_m1() / d
    };
    (-tau / mu).exp() * ratio / (mu * mu_in)
}

impl Layer {
    /// A layer `tau` thick to first order in scattering, in mode `m`.
    fn thin(nodes: &Nodes, phase: &PhaseModes, m: usize, tau: f64) -> Layer {
        let n = nodes.len();
        let mu = &nodes.mu;
        // Per incident node, from above (pairs 0, 1) and from below (2, 3): the intensity
        // scattered over the nodes, against ω(1 − e^{−τ/μ'}) (ω is in the blocks).
        let scale = |back_pair: usize, forward_pair: usize| -> Vec<f64> {
            (0..n)
                .map(|j| {
                    let scattered: f64 = (0..n)
                        .map(|i| {
                            mu[i]
                                * nodes.w[i]
                                * (phase.block(0, back_pair, i, j, n)[(0, 0)]
                                    * back_factor(mu[i], mu[j], tau)
                                    + phase.block(0, forward_pair, i, j, n)[(0, 0)]
                                        * forward_factor(mu[i], mu[j], tau))
                        })
                        .sum();
                    let albedo = phase.albedo();
                    if scattered > 0.0 {
                        albedo * -(-tau / mu[j]).exp_m1() / scattered
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let (from_above, from_below) = (scale(0, 1), scale(2, 3));
        let back = |pair: usize, c: &[f64]| {
            operator(nodes, |i, j| {
                phase.block(m, pair, i, j, n) * (back_factor(mu[i], mu[j], tau) * c[j])
            })
        };
        let forward = |pair: usize, c: &[f64]| {
            operator(nodes, |i, j| {
                phase.block(m, pair, i, j, n) * (forward_factor(mu[i], mu[j], tau) * c[j])
            }) + direct(nodes, tau)
        };
        Layer {
            r: back(0, &from_above),
            t: forward(1, &from_above),
            rs: back(2, &from_below),
            ts: forward(3, &from_below),
        }
    }

    /// The layer twice as thick: this one on top of itself.
    fn doubled(&self) -> Layer {
        let dim = self.r.nrows();
        let id = DMatrix::<f64>::identity(dim, dim);
        let Layer { r, t, rs, ts } = self;
        // (1 − R R*)⁻¹ for light going up between the halves' facing sides, and
        // (1 − R* R)⁻¹ for light going down.
        let up = (&id - r * rs).lu();
        let down = (&id - rs * r).lu();
        let x_rt = up
            .solve(&(r * t))
            .expect("a physical layer's multiple reflection converges");
        let x_ts = up
            .solve(ts)
            .expect("a physical layer's multiple reflection converges");
        let y_t = down
            .solve(t)
            .expect("a physical layer's multiple reflection converges");
        let y_rsts = down
            .solve(&(rs * ts))
            .expect("a physical layer's multiple reflection converges");
        Layer {
            r: r + ts * x_rt,
            t: t * y_t,
            rs: rs + t * y_rsts,
            ts: ts * x_ts,
        }
    }

    /// The largest element of the transmission.
    fn transmitted(&self) -> f64 {
        self.t.amax()
    }
}

/// The reflection (light from above, reflected up) of the medium in mode `m`: a layer of
/// optical thickness `tau` (`inf`: a half-space), over a Lambertian substrate of
/// reflectance `substrate` when finite.
pub(super) fn reflection(
    nodes: &Nodes,
    phase: &PhaseModes,
    m: usize,
    tau: f64,
    substrate: f64,
) -> DMatrix<f64> {
    if tau.is_infinite() {
        let mut layer = Layer::thin(nodes, phase, m, THIN);
        let mut thickness = THIN;
        // R(τ/4), R(τ/2) of the current thickness τ.
        let mut earlier: [DMatrix<f64>; 2] = [layer.r.clone(), layer.r.clone()];
        while layer.transmitted() > CONVERGED {
            if thickness >= THICKEST {
                return (&layer.r * 8.0 - &earlier[1] * 6.0 + &earlier[0]) / 3.0;
            }
            let [_, half] = earlier;
            earlier = [half, layer.r.clone()];
            layer = layer.doubled();
            thickness *= 2.0;
        }
        return layer.r;
    }
    let doublings = (tau / THIN).log2().ceil().max(0.0) as i32;
    let mut layer = Layer::thin(nodes, phase, m, tau / 2f64.powi(doublings));
    for _ in 0..doublings {
        layer = layer.doubled();
    }
    if substrate == 0.0 || m > 0 {
        return layer.r;
    }
    // The depolarizing Lambertian substrate: L = (ρ_b/π) × flux, in mode 0 only, its
    // azimuth integral 2ρ_b on the intensity.
    let n = nodes.len();
    let bottom = operator(nodes, |_, _| {
        let mut b = Mueller::zeros();
        b[(0, 0)] = 2.0 * substrate;
        b
    });
    let dim = 4 * n;
    let id = DMatrix::<f64>::identity(dim, dim);
    let through = (&id - &bottom * &layer.rs)
        .lu()
        .solve(&(&bottom * &layer.t))
        .expect("a physical substrate's multiple reflection converges");
    &layer.r + &layer.ts * through
}
