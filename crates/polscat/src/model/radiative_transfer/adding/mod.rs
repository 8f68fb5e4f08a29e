//! The deterministic solution of the same radiative transfer (`method = "adding-doubling"`):
//! vector adding–doubling in azimuthal Fourier modes on Gauss nodes, with the rough
//! interface's operators (docs/src/radiative-transfer.md, "Adding–doubling").
//!
//! # The representation
//!
//! Inside the binder, radiance is a Stokes vector (in the s/p basis of its direction, which
//! rotates with the azimuth) on `n` Gauss nodes `μ_i` per hemisphere — composite, split at
//! the critical cosine, where internal reflection turns total and the integrands kink. Every
//! operator here (the medium's reflection, the interface's internal reflection, their
//! product) commutes with rotations about the normal and with the mirror `y → −y`, under
//! which `U` and `V` change sign. Its kernel `K(Δφ)` then splits into even elements (the
//! `IQ × IQ` and `UV × UV` blocks) and odd ones (the two cross blocks), and maps the
//! functions `(cos mφ on I, Q; sin mφ on U, V)` of each mode `m` onto themselves by the
//! matrix `[[Ĉ, −Ŝ], [Ŝ, Ĉ]]` of its Fourier integrals `Ĉ = ∫ K cos mΔ dΔ`,
//! `Ŝ = ∫ K sin mΔ dΔ` ([`a_block`]). The other parity (`sin` on `I, Q`, `cos` on `U, V`)
//! sees `Δ A Δ`, `Δ = diag(1, 1, −1, −1)`. Products of operators are products of these
//! matrices, mode by mode.
//!
//! # The solution
//!
//! * **The medium** (pigment beneath an index-matched, transparent top): its reflection `R`
//!   by adding–doubling from a layer `2⁻²⁴` thick to a half-space (until its transmission
//!   falls below 1e-13; a lossless half-space is extrapolated in `1/τ` from `τ = 2048`)
//!   or to the layer's thickness over its Lambertian substrate ([`medium`]).
//! * **The interface from inside**: the internal reflection `ρ` — Fresnel's complex
//!   binder → air amplitudes, through facets drawn from the projected area the upward ray
//!   sees, exactly as the Monte Carlo paths meet it; light a facet reflects upward meets the
//!   surface again, `ρ_eff = ρ↓ (1 − ρ↑)⁻¹` ([`surface`]).
//! * **The upwelling radiance beneath the surface** solves `U = S + R ρ_eff U`: `S` is the
//!   medium's reflection of the light the entry facets refract in, each facet a direction of
//!   its own (the medium's reflection interpolated in its incident cosine), and
//!   `U = (1 − R ρ_eff)⁻¹ S` mode by mode.
//! * **The exit** averages, over the exit facets seen from the scattered direction (a
//!   tensor Gauss rule through the smooth map of the facet density), the radiance `U` in
//!   the internal direction each facet refracts into the scattered one, interpolated in its
//!   cosine and summed over the modes at its azimuth, times the facet's Mueller
//!   transmittance and `1/n²`, as the next events of the Monte Carlo paths do.
//!
//! `max_order = 1` replaces `R` by the exact single-scattering kernel of the layer and `ρ`
//! by nothing (what scatters once cannot return after an internal reflection);
//! `min_order = 2` is every order less that.

mod medium;
mod surface;

use super::cache::KeyedCache;
use super::{Method, RadiativeTransfer};
use crate::config::ParamError;
use crate::geometry::{Geometry, Mode};
use crate::model::Estimate;
use crate::polar::fresnel::legendre_nodes;
use crate::polar::{Mueller, SpBasis, Vec3};
use medium::{back_factor, direction, PhaseModes};
use nalgebra::{DMatrix, Dyn, LU};
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};
use std::sync::Arc;

impl RadiativeTransfer {
    /// The Gauss nodes per hemisphere and the highest Fourier mode of the adding–doubling
    /// solution: [`RadiativeTransfer::with_resolution`]'s, or those chosen from the phase
    /// function by brackets of `|g|` ([`resolution`]: 16 nodes and modes to 14 up to 0.35,
    /// to 24 up to 0.55, beneath a binder with a critical angle, 24 otherwise; 24 and 40 up
    /// to 0.8; 32 and 48 beyond).
    pub fn adding_resolution(&self) -> (usize, usize) {
        let g = self.phase.hg.g().abs();
        self.resolution
            .unwrap_or_else(|| resolution(g, critical_split(self.n).is_some()))
    }

    /// The same model with the adding–doubling solution on `nodes` Gauss nodes per
    /// hemisphere (at least 8) and Fourier modes up to `modes`, for measuring its
    /// discretization error.
    pub fn with_resolution(&self, nodes: usize, modes: usize) -> Self {
        RadiativeTransfer {
            resolution: Some((nodes.max(8), modes)),
            ..self.clone()
        }
    }

    /// The same model solved by `method`.
    ///
    /// # Errors
    /// [`ParamError`] naming `min_order` or `max_order` when adding–doubling is asked for
    /// orders it does not separate: it solves every order, the first alone
    /// (`max_order = 1`), or every order but the first (`min_order = 2`).
    pub fn with_method(self, method: Method) -> Result<Self, ParamError> {
        if method == Method::AddingDoubling {
            self.orders()?;
        }
        Ok(RadiativeTransfer {
            method,
            transfer: TransferCache::default(),
            ..self
        })
    }

    /// How the model is solved.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The orders an adding–doubling solution keeps.
    fn orders(&self) -> Result<Orders, ParamError> {
        match (self.min_order, self.max_order) {
            (1, None) => Ok(Orders::All),
            (1, Some(1)) => Ok(Orders::Single),
            (2, None) => Ok(Orders::Multiple),
            (min, max) => Err(ParamError {
                key: if max.is_some() { "max_order" } else { "min_order" }.into(),
                message: format!(
                    "method = \"adding-doubling\" solves every order, the first alone (max_order = 1) or every order but the first (min_order = 2), not orders {min} to {}; use method = \"monte-carlo\" for other orders",
                    max.map_or("all".to_string(), |m| m.to_string())
                ),
            }),
        }
    }

    /// The deterministic upwelling radiance beneath the surface at `theta_i` (radians),
    /// solved once per angle of incidence and kept (adding–doubling only).
    pub fn incidence(&self, theta_i: f64) -> Arc<Incidence> {
        let orders = self.orders().expect("orders checked with the method");
        self.transfer.incidence(self, orders, theta_i)
    }

    /// The adding–doubling estimate at one geometry (no standard errors: it is
    /// deterministic).
    pub(super) fn transfer_estimate(&self, g: &Geometry) -> Estimate {
        self.estimate_with_incidence(&self.incidence(g.theta_i), g)
    }

    /// The adding–doubling estimate at one geometry from the upwelling radiance solved for
    /// its angle of incidence ([`RadiativeTransfer::incidence`]).
    pub fn estimate_with_incidence(&self, incidence: &Incidence, g: &Geometry) -> Estimate {
        let orders = self.orders().expect("orders checked with the method");
        Estimate {
            value: self
                .transfer
                .transfer(self, orders)
                .mueller(self, incidence, g),
            stderr: Mueller::zeros(),
        }
    }
}

/// Nodes used by the local interpolation in the polar cosine.
const LOCAL: usize = 6;

/// Gauss–Legendre nodes per dimension of the facet rules (entry and exit).
pub const FACET_NODES: usize = 16;

/// Gauss nodes on `(0, 1)` for the polar cosines of one hemisphere.
#[derive(Clone, Debug)]
pub(super) struct Nodes {
    pub mu: Vec<f64>,
    pub w: Vec<f64>,
}

impl Nodes {
    /// `count` nodes, half on `(0, split)` and half on `(split, 1)` when a split is given,
    /// ascending: Gauss–Legendre in `u` on each panel `(a, b)` through
    /// `μ = a + (b − a) sin²(πu/2)`. Near the critical cosine the transmittance and the
    /// phase of total reflection go like `sqrt(|μ − μc|)`, which the map makes smooth;
    /// near the normal `sqrt(1 − μ)` is linear in `u`, so that the modes' `sin^m θ` are too.
    fn new(count: usize, split: Option<f64>) -> Nodes {
        let mut mu = Vec::with_capacity(count);
        let mut w = Vec::with_capacity(count);
        let mut panel = |k: usize, a: f64, b: f64| {
            let (x, wx) = legendre_nodes(k);
            for (x, wx) in x.iter().zip(&wx) {
                let u = 0.5 * (x + 1.0);
                let half = 0.5 * std::f64::consts::PI * u;
                mu.push(a + (b - a) * half.sin().powi(2));
                w.push(0.5 * wx * (b - a) * 0.5 * std::f64::consts::PI * (2.0 * half).sin());
            }
        };
        match split {
            Some(c) => {
                panel(count / 2, 0.0, c);
                panel(count - count / 2, c, 1.0);
            }
            None => panel(count, 0.0, 1.0),
        }
        let mut pairs: Vec<(f64, f64)> = mu.into_iter().zip(w).collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        Nodes {
            mu: pairs.iter().map(|p| p.0).collect(),
            w: pairs.iter().map(|p| p.1).collect(),
        }
    }

    pub(super) fn len(&self) -> usize {
        self.mu.len()
    }

    /// Lagrange weights of the [`LOCAL`] nodes nearest `mu` (the first node's index and the
    /// weights): a value at `mu` is `Σ λ_l f(μ_{start + l})`. The polynomial is in
    /// `x = sqrt(1 − μ)`, in which both `μ = 1 − x²` and `sin θ = x sqrt(1 + μ)` are analytic:
    /// a Fourier mode `m` of the radiance goes like `sin^m θ` towards the normal, which no
    /// polynomial in `μ` follows beyond the last node.
    fn local(&self, mu: f64) -> (usize, [f64; LOCAL]) {
        let n = self.len();
        let at = self.mu.partition_point(|&x| x < mu);
        let start = at.saturating_sub(LOCAL / 2).min(n - LOCAL);
        let x = |m: f64| (1.0 - m).max(0.0).sqrt();
        let at = x(mu);
        let mut lambda = [1.0; LOCAL];
        for (l, weight) in lambda.iter_mut().enumerate() {
            let xl = x(self.mu[start + l]);
            for k in 0..LOCAL {
                if k != l {
                    let xk = x(self.mu[start + k]);
                    *weight *= (at - xk) / (xl - xk);
                }
            }
        }
        (start, lambda)
    }
}

/// The Fourier modes kept and the azimuth rule that finds them.
#[derive(Clone, Debug)]
pub(super) struct Modes {
    /// The highest mode.
    max: usize,
    /// The azimuths `φ_p = pπ/P` of the trapezoidal rule on `[0, π]`.
    phi: Vec<f64>,
    /// Its weights, doubled (the kernel's mirror symmetry gives `[π, 2π]`), times
    /// `cos mφ_p` and `sin mφ_p`: `[m][p]`.
    cos: Vec<Vec<f64>>,
    sin: Vec<Vec<f64>>,
}

impl Modes {
    fn new(max: usize) -> Modes {
        let intervals = (2 * max + 2).max(64);
        let h = PI / intervals as f64;
        let phi: Vec<f64> = (0..=intervals).map(|p| p as f64 * h).collect();
        let weight = |p: usize| if p == 0 || p == intervals { h } else { 2.0 * h };
        let table = |f: fn(f64) -> f64| -> Vec<Vec<f64>> {
            (0..=max)
                .map(|m| {
                    (0..=intervals)
                        .map(|p| weight(p) * f(m as f64 * phi[p]))
                        .collect()
                })
                .collect()
        };
        Modes {
            max,
            cos: table(f64::cos),
            sin: table(f64::sin),
            phi,
        }
    }

    pub(super) fn count(&self) -> usize {
        self.max + 1
    }

    /// The Fourier integrals `(Ĉ_m, Ŝ_m)`, `m = 0..=max`, of a mirror-symmetric kernel:
    /// `Ĉ` of its even elements, `Ŝ` of its odd ones (module docs), the others zero.
    pub(super) fn analyse(&self, kernel: impl Fn(f64) -> Mueller) -> Vec<(Mueller, Mueller)> {
        let samples: Vec<Mueller> = self.phi.iter().map(|&p| kernel(p)).collect();
        (0..=self.max)
            .map(|m| {
                let (mut c, mut s) = (Mueller::zeros(), Mueller::zeros());
                for ((x, &wc), &ws) in samples.iter().zip(&self.cos[m]).zip(&self.sin[m]) {
                    c += x * wc;
                    s += x * ws;
                }
                for a in 0..4 {
                    for b in 0..4 {
                        if (a < 2) == (b < 2) {
                            s[(a, b)] = 0.0;
                        } else {
                            c[(a, b)] = 0.0;
                        }
                    }
                }
                (c, s)
            })
            .collect()
    }
}

/// The block `[[Ĉ, −Ŝ], [Ŝ, Ĉ]]` of a kernel's mode (module docs) from its Fourier
/// integrals (`Ĉ` even, `Ŝ` odd elements).
#[inline]
pub(super) fn a_block(c: &Mueller, s: &Mueller) -> Mueller {
    let mut a = Mueller::zeros();
    for i in 0..4 {
        for j in 0..4 {
            a[(i, j)] = match ((i < 2), (j < 2)) {
                (true, true) | (false, false) => c[(i, j)],
                (true, false) => -s[(i, j)],
                (false, true) => s[(i, j)],
            };
        }
    }
    a
}

/// The Fourier integrals `(Ĉ, Ŝ)` of a block of [`a_block`].
#[inline]
fn integrals(a: &Mueller) -> (Mueller, Mueller) {
    let (mut c, mut s) = (Mueller::zeros(), Mueller::zeros());
    for i in 0..4 {
        for j in 0..4 {
            match ((i < 2), (j < 2)) {
                (true, true) | (false, false) => c[(i, j)] = a[(i, j)],
                (true, false) => s[(i, j)] = -a[(i, j)],
                (false, true) => s[(i, j)] = a[(i, j)],
            }
        }
    }
    (c, s)
}

/// `(2 − δ_{m0})/(2π)`: the weight of mode `m` in a Fourier series.
#[inline]
fn series_weight(m: usize) -> f64 {
    if m == 0 {
        1.0 / TAU
    } else {
        1.0 / PI
    }
}

/// Which scattering orders a solution keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orders {
    /// Every order.
    All,
    /// Single scattering (`max_order = 1`).
    Single,
    /// Every order but the first (`min_order = 2`).
    Multiple,
}

/// The medium and the interface of one model, solved in every mode: what every angle of
/// incidence shares.
#[derive(Debug)]
pub struct Transfer {
    nodes: Nodes,
    modes: Modes,
    orders: Orders,
    /// The medium's reflection `(Ĉ, Ŝ)` per mode, `[m][i n + j]` (no quadrature weights),
    /// for interpolation in the incident cosine.
    medium: Vec<Vec<(Mueller, Mueller)>>,
    /// `1 − R ρ_eff` per mode, factorized.
    solve: Vec<LU<f64, Dyn, Dyn>>,
}

/// The upwelling radiance beneath the surface for one angle of incidence: per mode, its
/// cosine and sine coefficients on the upward nodes (rows `4i + k`, Stokes `k` at node `i`)
/// for each incident Stokes component (columns).
#[derive(Debug)]
pub struct Incidence {
    theta_i: f64,
    cos: Vec<DMatrix<f64>>,
    sin: Vec<DMatrix<f64>>,
}

/// The critical cosine `sqrt(1 − 1/n²)` of the binder where the nodes are split in two
/// panels; `None` without a critical angle, or with one so close to grazing (or the normal)
/// that a panel would be too narrow to matter.
pub(super) fn critical_split(n: f64) -> Option<f64> {
    let c = (1.0 - 1.0 / (n * n)).max(0.0).sqrt();
    (n > 1.0 && c > 0.05 && c < 0.95).then_some(c)
}

/// The Gauss nodes per hemisphere and the highest Fourier mode for a phase function of
/// asymmetry `|g|`, beneath a binder with a critical angle (`split`) or without (where light
/// also enters and leaves the medium at grazing angles, and the reflection `∝ 1/(μ + μ')`
/// needs more nodes). The modes reach where `|g|^m` (the azimuthal content of
/// Henyey–Greenstein) is below about 1e-6 at the top of each bracket, two more for
/// Rayleigh's `cos 2φ`. Both are constant within brackets of `|g|` (0.35, 0.55, 0.8), so
/// that a fit's difference steps do not meet a change of resolution but at their edges.
pub(super) fn resolution(g: f64, split: bool) -> (usize, usize) {
    let nodes = |fewest: usize| if split { fewest } else { fewest.max(24) };
    if g <= 0.35 {
        (nodes(16), 14)
    } else if g <= 0.55 {
        (nodes(16), 24)
    } else if g <= 0.8 {
        (24, 40)
    } else {
        (32, 48)
    }
}

impl Transfer {
    /// Solves the medium and the interface of `rt` for the orders `orders`.
    pub(super) fn new(rt: &RadiativeTransfer, orders: Orders) -> Transfer {
        let split = critical_split(rt.n);
        let (count, max) = rt.adding_resolution();
        let nodes = Nodes::new(count, split);
        let modes = Modes::new(max);
        let n = nodes.len();
        let dim = 4 * n;
        if orders == Orders::Single {
            return Transfer {
                nodes,
                modes,
                orders,
                medium: Vec::new(),
                solve: Vec::new(),
            };
        }
        let phase = PhaseModes::new(&nodes, &modes, rt.albedo, &|k1, b1, k2, b2| {
            rt.phase_matrix(k1, b1, k2, b2)
        });
        let reflections: Vec<DMatrix<f64>> = (0..modes.count())
            .into_par_iter()
            .map(|m| medium::reflection(&nodes, &phase, m, rt.thickness, rt.substrate))
            .collect();
        let internal = rt.internal_reflection_modes(&nodes, &modes);
        let id = DMatrix::<f64>::identity(dim, dim);
        let solve = reflections
            .iter()
            .zip(&internal)
            .map(|(r, rho)| (&id - r * rho).lu())
            .collect();
        let medium = reflections
            .iter()
            .map(|r| {
                (0..n * n)
                    .map(|ij| {
                        let (i, j) = (ij / n, ij % n);
                        let block: Mueller = r.fixed_view::<4, 4>(4 * i, 4 * j).into_owned();
                        let (c, s) = integrals(&block);
                        let w = 1.0 / (nodes.mu[j] * nodes.w[j]);
                        (c * w, s * w)
                    })
                    .collect()
            })
            .collect();
        Transfer {
            nodes,
            modes,
            orders,
            medium,
            solve,
        }
    }

    /// The upwelling radiance beneath the surface for the angle of incidence `theta_i`.
    pub(super) fn incidence(&self, rt: &RadiativeTransfer, theta_i: f64) -> Incidence {
        let n = self.nodes.len();
        let count = self.modes.count();
        let entries = rt.entry_facets(theta_i);
        let source = |single: bool| -> (Vec<DMatrix<f64>>, Vec<DMatrix<f64>>) {
            let per_node: Vec<Vec<(Mueller, Mueller)>> = (0..n)
                .into_par_iter()
                .map(|a| {
                    let mut acc = vec![(Mueller::zeros(), Mueller::zeros()); count];
                    for (weight, k_t, t1) in &entries {
                        let column = if single {
                            self.single_column(rt, a, k_t.z.abs())
                        } else {
                            self.medium_column(a, k_t.z.abs())
                        };
                        let phi_t = k_t.y.atan2(k_t.x);
                        for (m, ((c, s), out)) in column.iter().zip(&mut acc).enumerate() {
                            let (sin_m, cos_m) = (m as f64 * phi_t).sin_cos();
                            out.0 += (c * cos_m - s * sin_m) * t1 * *weight;
                            out.1 += (c * sin_m + s * cos_m) * t1 * *weight;
                        }
                    }
                    acc
                })
                .collect();
            let mut cos = vec![DMatrix::zeros(4 * n, 4); count];
            let mut sin = vec![DMatrix::zeros(4 * n, 4); count];
            for (a, modes) in per_node.iter().enumerate() {
                for (m, (c, s)) in modes.iter().enumerate() {
                    cos[m].view_mut((4 * a, 0), (4, 4)).copy_from(c);
                    sin[m].view_mut((4 * a, 0), (4, 4)).copy_from(s);
                }
            }
            (cos, sin)
        };
        let (cos, sin) = match self.orders {
            Orders::Single => source(true),
            Orders::All => {
                let (c, s) = source(false);
                self.multiply(c, s)
            }
            Orders::Multiple => {
                let (c, s) = source(false);
                let (c, s) = self.multiply(c, s);
                let (c1, s1) = source(true);
                (
                    c.iter().zip(&c1).map(|(a, b)| a - b).collect(),
                    s.iter().zip(&s1).map(|(a, b)| a - b).collect(),
                )
            }
        };
        Incidence { theta_i, cos, sin }
    }

    /// `(1 − R ρ_eff)⁻¹` applied to a source given by its cosine and sine coefficients: the
    /// parity `(cos on I, Q; sin on U, V)` by the mode's matrix, the other by its `Δ`
    /// conjugate.
    fn multiply(
        &self,
        cos: Vec<DMatrix<f64>>,
        sin: Vec<DMatrix<f64>>,
    ) -> (Vec<DMatrix<f64>>, Vec<DMatrix<f64>>) {
        let n = self.nodes.len();
        let solved: Vec<(DMatrix<f64>, DMatrix<f64>)> = (0..self.modes.count())
            .into_par_iter()
            .map(|m| {
                // Columns 0..4: the parity (cos IQ, sin UV); 4..8: Δ times the other.
                let mut rhs = DMatrix::zeros(4 * n, 8);
                for row in 0..4 * n {
                    let iq = row % 4 < 2;
                    for l in 0..4 {
                        rhs[(row, l)] = if iq {
                            cos[m][(row, l)]
                        } else {
                            sin[m][(row, l)]
                        };
                        rhs[(row, 4 + l)] = if iq {
                            sin[m][(row, l)]
                        } else {
                            -cos[m][(row, l)]
                        };
                    }
                }
                let x = self.solve[m]
                    .solve(&rhs)
                    .expect("the internal multiple reflection converges");
                let mut c = DMatrix::zeros(4 * n, 4);
                let mut s = DMatrix::zeros(4 * n, 4);
                for row in 0..4 * n {
                    let iq = row % 4 < 2;
                    for l in 0..4 {
                        let (a, b) = (x[(row, l)], x[(row, 4 + l)]);
                        if iq {
                            c[(row, l)] = a;
                            s[(row, l)] = b;
                        } else {
                            c[(row, l)] = -b;
                            s[(row, l)] = a;
                        }
                    }
                }
                (c, s)
            })
            .collect();
        solved.into_iter().unzip()
    }

    /// The medium's reflection `(Ĉ_m, Ŝ_m)` from the downward cosine `mu` (azimuth 0) to the
    /// upward node `a`, every mode, interpolated between the nodes.
    fn medium_column(&self, a: usize, mu: f64) -> Vec<(Mueller, Mueller)> {
        let n = self.nodes.len();
        let (start, lambda) = self.nodes.local(mu);
        self.medium
            .iter()
            .map(|r| {
                let (mut c, mut s) = (Mueller::zeros(), Mueller::zeros());
                for (l, w) in lambda.iter().enumerate() {
                    let (cj, sj) = &r[a * n + start + l];
                    c += cj * *w;
                    s += sj * *w;
                }
                (c, s)
            })
            .collect()
    }

    /// The exact single-scattering reflection of the layer `(Ĉ_m, Ŝ_m)` from the downward
    /// cosine `mu` (azimuth 0) to the upward node `a`, with the substrate's own first-order
    /// reflection beneath a finite layer.
    fn single_column(&self, rt: &RadiativeTransfer, a: usize, mu: f64) -> Vec<(Mueller, Mueller)> {
        let mu_a = self.nodes.mu[a];
        let k_in = direction(mu, 0.0, false);
        let b_in = SpBasis::of(&k_in);
        let factor = rt.albedo * back_factor(mu_a, mu, rt.thickness);
        let mut column = self.modes.analyse(|phi| {
            let k_out = direction(mu_a, phi, true);
            rt.phase_matrix(&k_in, &b_in, &k_out, &SpBasis::of(&k_out)) * factor
        });
        if rt.thickness.is_finite() && rt.substrate > 0.0 {
            column[0].0[(0, 0)] +=
                2.0 * rt.substrate * (-rt.thickness * (1.0 / mu + 1.0 / mu_a)).exp();
        }
        column
    }

    /// The Mueller BRDF at the geometry `g` of the angle of incidence of `incidence`.
    pub(super) fn mueller(
        &self,
        rt: &RadiativeTransfer,
        incidence: &Incidence,
        g: &Geometry,
    ) -> Mueller {
        debug_assert_eq!(incidence.theta_i.to_bits(), g.theta_i.to_bits());
        let k_s = g.k_scattered(Mode::Reflection);
        let b_s = SpBasis::of(&k_s);
        let mut total = Mueller::zeros();
        for (weight, k2, t_out) in rt.exit_facets(&k_s, &b_s) {
            total += t_out * self.radiance(incidence, &k2) * weight;
        }
        if k_s.y.abs() < 1e-12 {
            // In the plane of incidence the elements coupling (I, Q) with (U, V) vanish by
            // symmetry; the facet rules leave rounding in them.
            for a in 0..2 {
                for b in 2..4 {
                    total[(a, b)] = 0.0;
                    total[(b, a)] = 0.0;
                }
            }
        }
        total / (rt.n * rt.n)
    }

    /// The upwelling radiance beneath the surface along the internal direction `k`.
    fn radiance(&self, incidence: &Incidence, k: &Vec3) -> Mueller {
        let (start, lambda) = self.nodes.local(k.z);
        let phi = k.y.atan2(k.x);
        let mut u = Mueller::zeros();
        for m in 0..self.modes.count() {
            let (sin_m, cos_m) = (m as f64 * phi).sin_cos();
            let w = series_weight(m);
            let (c, s) = (&incidence.cos[m], &incidence.sin[m]);
            for (l, lam) in lambda.iter().enumerate() {
                let row = 4 * (start + l);
                let x = lam * w;
                u += (c.fixed_view::<4, 4>(row, 0) * cos_m + s.fixed_view::<4, 4>(row, 0) * sin_m)
                    * x;
            }
        }
        u
    }
}

/// The [`Transfer`] of a model, built on first use, and the upwelling radiance of the angles
/// of incidence evaluated most recently (each computed outside the lock, [`KeyedCache`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct TransferCache {
    transfer: KeyedCache<Transfer, 1>,
    incidences: KeyedCache<Incidence, CACHED_INCIDENCES>,
}

/// Angles of incidence whose upwelling radiance [`TransferCache`] keeps.
const CACHED_INCIDENCES: usize = 16;

impl TransferCache {
    /// The solved medium and interface of `rt`.
    pub(super) fn transfer(&self, rt: &RadiativeTransfer, orders: Orders) -> Arc<Transfer> {
        self.transfer
            .get_or_compute(0, || Transfer::new(rt, orders))
    }

    /// The upwelling radiance for `theta_i`.
    pub(super) fn incidence(
        &self,
        rt: &RadiativeTransfer,
        orders: Orders,
        theta_i: f64,
    ) -> Arc<Incidence> {
        self.incidences.get_or_compute(theta_i.to_bits(), || {
            self.transfer(rt, orders).incidence(rt, theta_i)
        })
    }
}
