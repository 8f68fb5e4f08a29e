//! Polarized multiple scattering beneath the interface: the radiative transfer of the
//! Stokes vector, by Monte Carlo (THEORY.md Sec. 13).
//!
//! Light enters the binder through a facet (or the flat surface), then flies, scatters from
//! pigment with the full phase matrix, reflects internally at the binder surface (complex
//! binder → air amplitudes: retardance beyond the critical angle) or from a Lambertian
//! substrate beneath a finite layer, until it is absorbed. Every vertex sends light to each
//! requested exit direction (a next-event estimate), through an exit facet drawn from the
//! projected area the exit direction sees, as in Sec. 9. The path matrix `W` (4×4, in the
//! s/p basis of the ray) carries every Mueller element, so the estimate has all sixteen.
//!
//! # How it is computed
//!
//! * **Incident paths, shared by a scan.** For one angle of incidence, `samples` paths are
//!   traced once ([`Paths`]); each stores the *flights* (straight segments ending in a
//!   vertex of scattering order `m`) whose next events it contributes: start depth `z₀`,
//!   direction `k` and path matrix `W`, scaled as below. Every exit direction of a scan
//!   reuses them.
//! * **Next events integrated over the flight.** A flight's vertex lies at optical path
//!   length `ℓ ~ Exp(1)` along it; the next-event weight `e^{−z/c₂}` is integrated over `ℓ`
//!   in closed form ([`flight_escape`]). So the first flight gives exactly `c₂/(c₁ + c₂)`:
//!   with `max_order = 1` the estimate is §9's single-scattering term (rough) or §4 exactly
//!   (smooth). A downward flight of a finite layer reaches the substrate with probability
//!   `e^{−L}`, whose own next event (`(ρ_b/π) c₂ D` at `z = τ`) is added the same way.
//! * **Escape-weighted next events.** Summing the next events of *every* flight of a path
//!   costs a phase matrix per flight and exit direction, and its variance is large: a path
//!   that lingers under the surface in total internal reflection adds next events at every
//!   vertex while losing no weight. Instead, a flight's next events `x(k_s)` are kept only
//!   when the light leaving its vertex actually crosses the interface next, scaled by
//!   `Δ/ε`: `Δ` the intensity that crossed, `ε = ∫ x₀₀ cos θs dΩs` the flight's expected
//!   direct escape ([`RadiativeTransfer::escape_probability`], a quadrature over the
//!   internal directions). Since `E[Δ | flight] = ε`, the estimate is unbiased for every
//!   element; each path contributes a handful of flights; and the hemispherical integral of
//!   a path's estimate is the intensity that actually left it, so the white furnace holds
//!   path by path. The highest order kept (`max_order`) uses plain next events.
//! * **Polarized orders, then depolarized ones.** Up to [`POLARIZED_ORDERS`] the full `W`
//!   is carried, each new direction drawn from the intensity that the path's unpolarized
//!   column scatters into, which keeps the weights bounded
//!   ([`RadiativeTransfer::scatter_polarized`]); beyond, the light arriving at each vertex
//!   is taken as unpolarized (its intensity kept: `W → e₀ ⊗ W₀·`), so a path carries one
//!   scalar and the first row of `W` at the switch. The last scattering still polarizes
//!   (its phase matrix's first column), as do the internal reflections and the exit. What
//!   this neglects, and its measured size, is in the user documentation
//!   (`docs/src/radiative-transfer.md`).
//! * **The tail of high orders.** In a conservative half-space the chance of more than `m`
//!   scatterings falls only like `m^{−1/2}`. Paths are traced to [`TRACED_ORDERS`]
//!   scatterings (a depolarized step costs a few tens of nanoseconds). Light still inside
//!   then, when the medium is lossless (`ω = 1`, and `τ = ∞` or `ρ_b = 1`), certainly
//!   leaves; it is emitted as §5's totally diffuse bulk (a Lambertian source under the
//!   interface with the `1/(1 − R)` of repeated internal reflection), which keeps energy
//!   exactly for the smooth interface. Otherwise its weight is below `ω^M` and is dropped.
//!   Weights of depolarized paths below [`ROULETTE_WEIGHT`] go through Russian roulette.
//! * **Facets.** The entry and exit facets are drawn as in rough-subsurface: Owen-scrambled
//!   Sobol points (dimensions 0–1 entry, 2–3 exit) through the smooth weighted map of
//!   [`SmoothVisibleSlopes`], in 16 replicates whose spread gives the standard errors;
//!   every facet of an internal reflection exactly (rejection) from the projected area the
//!   upward ray sees. One exit facet serves all the flights of a path.
//! * **Randomness.** Path `i` of incidence `θi` has its own PCG64 stream keyed by
//!   `(seed, θi, i)`; the exit facets of a geometry are keyed by `(seed, θi, θs, φs)`. Paths
//!   are traced in parallel and collected in order, and a geometry is evaluated on one
//!   thread, so results are bit-identical on any number of threads.
//! * In the plane of incidence each estimate is averaged with its mirror image, which
//!   cancels the eight elements coupling `(I, Q)` with `(U, V)` (zero by symmetry).

use super::facet::facet_projections;
use super::rough_subsurface::{crossing_jones, REPLICATES};
use super::{Component, Estimate, Mechanism};
use crate::config::spec::range::UNIT;
use crate::config::spec::shared::{ALBEDO, G, N, PHASE, SEED, WEIGHT};
use crate::config::{
    ComponentSpec, Default, Dispersion, ParamError, ParamKind, ParamSpec, Params, Range,
};
use crate::geometry::{Geometry, Mode};
use crate::phase::PhaseFunction;
use crate::polar::fresnel::legendre_nodes;
use crate::polar::{
    fresnel_coefficients, internal_diffuse_reflectance, mueller_of_jones, mueller_of_real_jones,
    Complex, Jones, Mueller, RealInterface, SpBasis, Stokes, Vec3,
};
use crate::sampling::{owen_uniform, sobol_bits, stream};
use crate::slope::{normal_of_tilt, SlopeDistribution, SmoothVisibleSlopes, VisibleSlopes};
use nalgebra::{Matrix4, Vector4};
use rand::Rng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};
use std::sync::{Arc, Mutex};

/// The largest number of paths per angle of incidence a model may ask for (the flights of
/// every path are held in memory, a few kB a path).
pub const MAX_PATHS: usize = 1_000_000;

/// Scattering orders carried with the full 4×4 path matrix; beyond, the light arriving at
/// a vertex is taken as unpolarized (module docs).
pub const POLARIZED_ORDERS: u32 = 30;

/// Scattering orders traced before the remaining light is emitted as a diffuse source
/// (lossless media) or dropped (module docs).
pub const TRACED_ORDERS: u32 = 100_000;

/// Nodes of the quadrature of a flight's direct escape in the internal direction cosine,
/// for a phase function no more peaked than Henyey–Greenstein with `|g| = 0.5`; more
/// peaked ones take proportionally more ([`quadrature_scale`]).
const COSINES: usize = 10;

/// Nodes of that quadrature in the azimuth.
const AZIMUTHS: usize = 12;

/// Below this scalar weight a depolarized path survives Russian roulette with probability
/// `weight / ROULETTE_WEIGHT` at weight `ROULETTE_WEIGHT`.
pub const ROULETTE_WEIGHT: f64 = 0.02;

/// Polarized multiple scattering beneath a smooth or rough binder surface, by Monte Carlo
/// (THEORY.md Sec. 13, without the direct surface reflection, which is [`super::Facet`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RadiativeTransfer {
    n: f64,
    slopes: Option<SlopeDistribution>,
    phase: PhaseFunction,
    albedo: f64,
    thickness: f64,
    substrate: f64,
    min_order: u32,
    max_order: Option<u32>,
    samples: usize,
    seed: u64,
    polarized_orders: u32,
    traced_orders: u32,
    /// `R` of THEORY.md Sec. 5 (the tail's diffuse source).
    internal_reflectance: f64,
    escape: Arc<EscapeTable>,
    cache: PathCache,
}

/// The nodes of the quadrature over upward internal directions of a flight's direct
/// escape ([`RadiativeTransfer::escape_probability`]), with the interface's transmittance.
#[derive(Clone, Debug, PartialEq)]
struct EscapeTable {
    nodes: Vec<EscapeNode>,
    /// `2π ∫ (c′/π) e^{−τ/c′} τ₀(c′) dc′`: what leaves directly after a substrate vertex.
    substrate_escape: f64,
}

#[derive(Clone, Debug, PartialEq)]
struct EscapeNode {
    /// The internal direction cosine `c′`.
    c: f64,
    /// The quadrature weight in `c′`.
    weight: f64,
    /// The first row `(τ₀, τ₁)` of the interface's power transmittance for internal light
    /// of direction cosine `c′` in its s/p basis (the `U`, `V` entries vanish by symmetry).
    tau: [f64; 2],
    /// The directions and bases at the azimuths.
    ring: Vec<(Vec3, SpBasis)>,
}

/// A flight while its path is traced: where it starts, its direction, and the light it
/// carries (the path matrix, or for a depolarized path the intensity `s`).
#[derive(Clone, Copy, Debug)]
struct Flight {
    z: f64,
    k: Vec3,
    basis: SpBasis,
    w: Option<Mueller>,
    s: f64,
    #[allow(dead_code)]
    order: u32,
}

/// The paths of the angles of incidence traced most recently. Paths are a pure function of
/// the model and `θi`, so the cache changes no result; it spares a scan evaluated in
/// several batches (an integral refined round by round) tracing the same paths again. A
/// clone starts empty, so a model changed through a `with_…` method never sees the paths
/// of the original.
#[derive(Default)]
struct PathCache(Mutex<Vec<(u64, Arc<Paths>)>>);

/// Angles of incidence whose paths [`PathCache`] holds.
const CACHED_ANGLES: usize = 6;

impl Clone for PathCache {
    fn clone(&self) -> Self {
        PathCache::default()
    }
}

impl PartialEq for PathCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for PathCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PathCache")
    }
}

/// A flight carrying the full path matrix.
#[derive(Clone, Copy, Debug)]
struct PolarizedFlight {
    z: f64,
    k: Vec3,
    basis: SpBasis,
    w: Mueller,
}

/// A flight of a depolarized path: its path matrix is `s · e₀ ⊗ row` (row of the path).
#[derive(Clone, Copy, Debug)]
struct DepolarizedFlight {
    z: f64,
    k: Vec3,
    basis: SpBasis,
    s: f64,
}

/// The flights of one path, as index ranges into [`Paths`]' lists.
#[derive(Clone, Copy, Debug, Default)]
struct PathRecord {
    polarized: (u32, u32),
    depolarized: (u32, u32),
    /// The first row of `W` when the path was depolarized.
    row: [f64; 4],
    /// The weight (times `row`) still inside after the last traced order, emitted as a
    /// diffuse source.
    tail: f64,
}

/// The incident side of one angle of incidence: the flights of `samples` paths, traced
/// once and shared by every exit direction (THEORY.md Sec. 13, "A path").
#[derive(Clone, Debug)]
pub struct Paths {
    theta_i: f64,
    records: Vec<PathRecord>,
    polarized: Vec<PolarizedFlight>,
    depolarized: Vec<DepolarizedFlight>,
}

impl Paths {
    /// The angle of incidence (radians) the paths were traced for.
    pub fn theta_i(&self) -> f64 {
        self.theta_i
    }

    /// The number of paths.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether there are no paths.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Stored flights: (with the full path matrix, depolarized).
    pub fn flights(&self) -> (usize, usize) {
        (self.polarized.len(), self.depolarized.len())
    }

    /// The mean weight (incident intensity fraction) still inside after the last traced
    /// order, per path, for unpolarized incident light: what the diffuse tail emits.
    pub fn tail_weight(&self) -> f64 {
        self.records.iter().map(|r| r.tail * r.row[0]).sum::<f64>()
            / self.records.len().max(1) as f64
    }
}

/// One path's flights while it is traced.
#[derive(Default)]
struct Traced {
    polarized: Vec<PolarizedFlight>,
    depolarized: Vec<DepolarizedFlight>,
    row: [f64; 4],
    tail: f64,
}

/// `(1 − e^{−x})/x`, 1 at `x = 0`, for `x ≥ 0`.
#[inline]
fn phi(x: f64) -> f64 {
    if x < 1e-8 {
        1.0 - 0.5 * x
    } else {
        -(-x).exp_m1() / x
    }
}

/// The next-event weight of a flight, integrated over where along it the vertex lies:
/// `E = ∫₀^L e^{−ℓ} e^{−z(ℓ)/c₂} dℓ` for a flight from depth `z0` with direction cosine
/// `kz` (`z(ℓ) = z0 − ℓ kz`), ending at the interface (`kz > 0`, `L = z0/kz`) or at the
/// bottom of a layer of optical thickness `tau` (`kz < 0`, `L = (tau − z0)/|kz|`, infinite
/// for a half-space), and the probability `e^{−L}` that a downward flight reaches the
/// bottom times the substrate vertex's `e^{−τ/c₂}`.
///
/// Downward, `E = e^{−z0/c₂} L φ(aL)` with `a = 1 + |kz|/c₂`, `φ(x) = (1 − e^{−x})/x`
/// (`e^{−z0/c₂}/a` for `L = ∞`); upward, `E = L e^{−L min(1, r)} φ(|1 − r| L)`,
/// `r = kz/c₂`, a form with no overflow or cancellation whichever of `kz`, `c₂` is
/// larger. Both are at most `(1 + z0) e^{−z0}`: along the flight the integrand is at most
/// `min(e^{−ℓ}, e^{−z0})`, since `ℓ + z/c₂ ≥ ℓ kz + z = z0`.
#[inline]
pub fn flight_escape(z0: f64, kz: f64, c2: f64, tau: f64) -> (f64, f64) {
    if kz > 0.0 {
        if z0 <= 0.0 {
            return (0.0, 0.0);
        }
        let l = z0 / kz;
        let r = kz / c2;
        (l * (-l * r.min(1.0)).exp() * phi((1.0 - r).abs() * l), 0.0)
    } else {
        let c = -kz;
        let a = 1.0 + c / c2;
        let top = (-z0 / c2).exp();
        if tau.is_infinite() {
            return (top / a, 0.0);
        }
        let l = (tau - z0).max(0.0) / c;
        if l.is_infinite() {
            return (top / a, 0.0);
        }
        (top * l * phi(a * l), (-l - tau / c2).exp())
    }
}

/// The per-replicate randomization of one side's Sobol points (dimensions `dim`, `dim + 1`).
struct Scramble {
    dim: usize,
    seeds: Vec<[u32; 2]>,
}

impl Scramble {
    fn new(key: &[u64], dim: usize) -> Self {
        let mut rng = stream(key);
        Scramble {
            dim,
            seeds: (0..REPLICATES).map(|_| [rng.gen(), rng.gen()]).collect(),
        }
    }

    /// The uniforms of path `index`: point `index / R` under replicate `index mod R`'s scramble.
    #[inline]
    fn point(&self, index: usize) -> [f64; 2] {
        let (rep, q) = (index % REPLICATES, (index / REPLICATES) as u32);
        let s = self.seeds[rep];
        [
            owen_uniform(sobol_bits(q, self.dim).reverse_bits(), s[0]),
            owen_uniform(sobol_bits(q, self.dim + 1).reverse_bits(), s[1]),
        ]
    }
}

/// How the facets of one side are drawn.
enum Facets {
    /// The flat surface.
    Smooth,
    /// Exactly, by rejection, from the side's stream.
    Independent(VisibleSlopes),
    /// Quasi-random points through the smooth weighted map.
    Sobol(Box<SmoothVisibleSlopes>, Scramble),
}

impl Facets {
    /// The facet normal of path `index` and its importance weight.
    #[inline]
    fn draw(&self, index: usize, rng: &mut Pcg64) -> (Vec3, f64) {
        match self {
            Facets::Smooth => (Vec3::z(), 1.0),
            Facets::Independent(v) => (normal_of_tilt(v.sample(|| rng.gen::<f64>())), 1.0),
            Facets::Sobol(smooth, scramble) => {
                let (tilt, w) = smooth.sample(scramble.point(index));
                (normal_of_tilt(tilt), w)
            }
        }
    }
}

/// An exit crossing: the internal direction that leaves along `k_s`, its basis, the Mueller
/// transmittance binder → air between the global s/p bases, and `c₂`.
struct Exit {
    k: Vec3,
    basis: SpBasis,
    t: Mueller,
    c2: f64,
}

/// The quadrature nodes of a flight's direct escape for binder index `n` under a smooth
/// (`slopes = None`) or rough surface, over a layer of optical thickness `tau`.
fn escape_table(
    n: f64,
    slopes: Option<SlopeDistribution>,
    tau: f64,
    phase: &PhaseFunction,
) -> EscapeTable {
    let scale = quadrature_scale(phase);
    let cosines = (COSINES as f64 * scale).ceil() as usize;
    let azimuths = (AZIMUTHS as f64 * scale).ceil() as usize;
    let (x, wx) = legendre_nodes(cosines);
    let mut nodes = Vec::with_capacity(cosines);
    for (xi, wi) in x.iter().zip(&wx) {
        let u = 0.5 * (xi + 1.0);
        let (c, weight) = match slopes {
            // The air-side cosine μ: c′ = sqrt(1 − (1 − μ²)/n²), dc′ = μ dμ/(n² c′); the
            // transmittance vanishes beyond the critical angle (μ = 0).
            None if n > 1.0 => {
                let c = (1.0 - (1.0 - u * u) / (n * n)).sqrt();
                (c, 0.5 * wi * u / (n * n * c))
            }
            _ => (u, 0.5 * wi),
        };
        let tau_row = match slopes {
            None => {
                let f = fresnel_coefficients(c, Complex::new(1.0 / n, 0.0));
                let (rs, rp) = (f.r_s.norm_sqr(), f.r_p.norm_sqr());
                [1.0 - 0.5 * (rs + rp), -0.5 * (rs - rp)]
            }
            Some(s) => rough_transmittance(n, s, c),
        };
        let sin = (1.0 - c * c).max(0.0).sqrt();
        let ring = (0..azimuths)
            .map(|j| {
                let phi = TAU * j as f64 / azimuths as f64;
                let (sp, cp) = phi.sin_cos();
                let kp = Vec3::new(sin * cp, sin * sp, c);
                (kp, SpBasis::of(&kp))
            })
            .collect();
        nodes.push(EscapeNode {
            c,
            weight,
            tau: tau_row,
            ring,
        });
    }
    let substrate_escape = if tau.is_finite() {
        nodes
            .iter()
            .map(|nd| nd.weight * nd.c / PI * (-tau / nd.c).exp() * nd.tau[0])
            .sum::<f64>()
            * TAU
    } else {
        0.0
    };
    EscapeTable {
        nodes,
        substrate_escape,
    }
}

/// How many times [`COSINES`] and [`AZIMUTHS`] the escape quadrature of `phase` takes: the
/// width of a Henyey–Greenstein peak scales like `1 − |g|`; measured, the base nodes
/// integrate `|g| ≤ 0.5` to 1e-7 and this scaling `g = 0.8` likewise.
fn quadrature_scale(phase: &PhaseFunction) -> f64 {
    (0.5 / (1.0 - phase.hg.g().abs())).max(1.0)
}

/// The first row `(τ₀, τ₁)` of the power transmittance of the rough interface for internal
/// light of direction cosine `c` (in its s/p basis), averaged over the facets that light
/// meets (projected-area density, as the traced paths draw them), by quadrature in polar
/// coordinates of the tilt: Gauss–Legendre in the slope, the trapezoidal rule in its azimuth.
fn rough_transmittance(n: f64, slopes: SlopeDistribution, c: f64) -> [f64; 2] {
    let sin = (1.0 - c * c).max(0.0).sqrt();
    let k = Vec3::new(sin, 0.0, c);
    let b = SpBasis::of(&k);
    let visible = VisibleSlopes::exiting(slopes, &k);
    let z = visible.normalization();
    if z <= 0.0 {
        return [0.0, 0.0];
    }
    let s = slopes.rms();
    let extent = match slopes.family() {
        crate::slope::SlopeFamily::Gaussian => 7.0 * s,
        crate::slope::SlopeFamily::Exponential => 18.0 * s,
    };
    let (x, wx) = legendre_nodes(64);
    let alphas = 96;
    let mut acc = [0.0; 2];
    for (xi, wi) in x.iter().zip(&wx) {
        let zeta = 0.5 * extent * (xi + 1.0);
        let radial = slopes.density(zeta) * zeta * 0.5 * extent * wi;
        for j in 0..alphas {
            let (sa, ca) = (TAU * (j as f64 + 0.5) / alphas as f64).sin_cos();
            let tilt = [zeta * ca, zeta * sa];
            let facing = visible.projected_cosine(tilt);
            if facing <= 0.0 {
                continue;
            }
            let normal = normal_of_tilt(tilt);
            let cos_i = k.dot(&normal).clamp(0.0, 1.0);
            let f = fresnel_coefficients(cos_i, Complex::new(1.0 / n, 0.0));
            let (rs, rp) = (f.r_s.norm_sqr(), f.r_p.norm_sqr());
            // The facet's s direction against the ray's: the Q of the global basis is
            // Q cos 2ψ + U sin 2ψ in the local one.
            let cross = k.cross(&normal);
            let len = cross.norm();
            let cos2 = if len > 1e-12 {
                let sl = cross / len;
                let (cp, sp) = (sl.dot(&b.s), sl.dot(&b.p));
                cp * cp - sp * sp
            } else {
                1.0
            };
            let w = radial * facing * TAU / alphas as f64;
            acc[0] += w * (1.0 - 0.5 * (rs + rp));
            acc[1] += w * (-0.5 * (rs - rp) * cos2);
        }
    }
    [acc[0] / z, acc[1] / z]
}

/// Russian roulette on a depolarized path's weight: `false` when the path ends.
#[inline]
fn roulette(s: &mut f64, rng: &mut Pcg64) -> bool {
    if *s >= ROULETTE_WEIGHT {
        return true;
    }
    if rng.gen::<f64>() * ROULETTE_WEIGHT < *s {
        *s = ROULETTE_WEIGHT;
        true
    } else {
        false
    }
}

/// The parameters of a [`RadiativeTransfer`] (THEORY.md Sec. 13), named as in the model
/// file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiativeTransferParams {
    /// The binder index `n` (real).
    pub n: f64,
    /// The slope distribution of the surface; `None` for a smooth surface.
    pub slopes: Option<SlopeDistribution>,
    /// The pigment phase function.
    pub phase: PhaseFunction,
    /// The single-scattering albedo `ω ∈ [0, 1]`.
    pub albedo: f64,
    /// The optical thickness `τ > 0` of the pigmented layer (`f64::INFINITY`: a half-space).
    pub thickness: f64,
    /// The reflectance `ρ_b ∈ [0, 1]` of the Lambertian substrate beneath a finite layer.
    pub substrate: f64,
    /// The lowest scattering order kept (`≥ 1`).
    pub min_order: u32,
    /// The highest scattering order kept; `None`: every order.
    pub max_order: Option<u32>,
    /// Light paths per angle of incidence, `1..=`[`MAX_PATHS`].
    pub samples: usize,
    /// The random seed (below 2⁵³).
    pub seed: u64,
}

/// Optical thicknesses: positive, `inf` for a half-space.
const THICKNESS: Range = Range::new(0.0, true, f64::INFINITY, false);
/// Scattering orders.
const ORDER: Range = Range::new(1.0, false, 1e9, false);
/// Light paths per angle of incidence.
const PATH_COUNT: Range = Range::new(1.0, false, MAX_PATHS as f64, false);

impl Mechanism for RadiativeTransfer {
    const SPEC: ComponentSpec = ComponentSpec {
        type_name: "radiative-transfer",
        doc: "Monte Carlo radiative transfer of the Stokes vector beneath a smooth or rough surface: every scattering order with the full phase matrix, internal reflections with retardance beyond the critical angle, optional finite layer over a Lambertian substrate (THEORY Sec. 13); add a facet component for the direct reflection",
        modes: &[Mode::Reflection],
        params: &[
            N,
            ParamSpec::new("slopes", "slope distribution of the exposed surface: { distribution, rms }, or \"smooth\" (the default) for a smooth surface", "", ParamKind::Slopes, Default::Name("smooth")),
            G,
            PHASE,
            ALBEDO,
            ParamSpec::new("thickness", "optical thickness tau of the pigmented layer, in extinction mean free paths (inf: a half-space)", "", ParamKind::Number(THICKNESS), Default::Number(f64::INFINITY)),
            ParamSpec::new("substrate", "reflectance rho_b of the Lambertian substrate beneath a finite layer", "", ParamKind::Number(UNIT), Default::Number(0.0)).dispersive(Dispersion::Scalar),
            ParamSpec::new("min_order", "lowest scattering order kept (a substrate reflection counts as one)", "", ParamKind::Integer(ORDER), Default::Number(1.0)),
            ParamSpec::new("max_order", "highest scattering order kept, or \"all\" (the default)", "", ParamKind::Integer(ORDER), Default::Name("all")),
            ParamSpec::new("samples", "light paths per angle of incidence, shared by every scattered direction", "", ParamKind::Integer(PATH_COUNT), Default::Number(4096.0)),
            SEED,
            WEIGHT,
        ],
        build: |p| Ok(Component::RadiativeTransfer(RadiativeTransfer::from_params(p)?)),
    };

    fn from_params(p: &Params<'_>) -> Result<Self, ParamError> {
        let n = p.number("n")?;
        let slopes = match p.value("slopes") {
            None => None,
            Some(toml::Value::String(s)) if s == "smooth" => None,
            Some(_) => Some(p.slopes()?),
        };
        let phase = p.phase()?;
        let albedo = p.number("albedo")?;
        // `inf` (a half-space) is the one non-finite value accepted.
        let thickness = match p.value("thickness") {
            Some(toml::Value::Float(x)) if *x == f64::INFINITY => f64::INFINITY,
            _ => p.number("thickness")?,
        };
        let substrate = p.number("substrate")?;
        let min_order = p.number("min_order")? as u32;
        let max_order = match p.value("max_order") {
            None => None,
            Some(toml::Value::String(s)) if s == "all" => None,
            Some(_) => Some(p.number("max_order")? as u32),
        };
        if let Some(max) = max_order {
            if max < min_order {
                return Err(p.error(
                    "max_order",
                    format!("value {max} is below min_order = {min_order}"),
                ));
            }
        }
        RadiativeTransfer::new(RadiativeTransferParams {
            n,
            slopes,
            phase,
            albedo,
            thickness,
            substrate,
            min_order,
            max_order,
            samples: p.number("samples")? as usize,
            seed: p.number("seed")? as u64,
        })
    }

    #[inline]
    fn evaluate(&self, g: &Geometry, _: Mode) -> Mueller {
        self.estimate(g).value
    }

    #[inline]
    fn estimate_in(&self, g: &Geometry, _: Mode) -> Estimate {
        self.estimate(g)
    }

    fn is_monte_carlo(&self) -> bool {
        true
    }
}

impl RadiativeTransfer {
    /// The model of THEORY.md Sec. 13: a binder of real index `n` with the given surface
    /// slopes (`None`: smooth), pigment phase function, single-scattering albedo
    /// `ω ∈ [0, 1]`, optical thickness `τ > 0` (`f64::INFINITY` for a half-space) over a
    /// Lambertian substrate of reflectance `ρ_b ∈ [0, 1]`, the scattering orders kept
    /// (`min_order ≥ 1` to `max_order`, all when `None`), `samples` paths per angle of
    /// incidence and a random `seed`, each in the range of [`RadiativeTransfer::SPEC`].
    ///
    /// # Errors
    /// [`ParamError`] naming the parameter that is out of range.
    pub fn new(params: RadiativeTransferParams) -> Result<Self, ParamError> {
        let spec = Self::SPEC;
        let RadiativeTransferParams {
            n,
            slopes,
            phase,
            albedo,
            thickness,
            substrate,
            min_order,
            max_order,
            samples,
            seed,
        } = params;
        let n = spec.check("n", n)?;
        let albedo = spec.check("albedo", albedo)?;
        if thickness.is_nan() || thickness <= 0.0 {
            return Err(ParamError {
                key: "thickness".into(),
                message: format!(
                    "value {thickness} is out of range; valid: {}",
                    THICKNESS.describe("thickness")
                ),
            });
        }
        let substrate = spec.check("substrate", substrate)?;
        spec.check("min_order", f64::from(min_order))?;
        if let Some(max) = max_order {
            spec.check("max_order", f64::from(max))?;
        }
        spec.check("samples", samples as f64)?;
        spec.check("seed", seed as f64)?;
        Ok(RadiativeTransfer {
            n,
            slopes,
            phase,
            albedo,
            thickness,
            substrate,
            min_order,
            max_order,
            samples,
            seed,
            polarized_orders: POLARIZED_ORDERS,
            traced_orders: TRACED_ORDERS,
            internal_reflectance: internal_diffuse_reflectance(n),
            escape: Arc::new(escape_table(n, slopes, thickness, &phase)),
            cache: PathCache::default(),
        })
    }

    /// The binder index.
    pub fn index(&self) -> f64 {
        self.n
    }

    /// Paths per angle of incidence.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The random seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The same model with another seed.
    pub fn with_seed(&self, seed: u64) -> Self {
        RadiativeTransfer {
            seed,
            ..self.clone()
        }
    }

    /// The same model with another number of paths.
    pub fn with_samples(&self, samples: usize) -> Self {
        RadiativeTransfer {
            samples: samples.clamp(1, MAX_PATHS),
            ..self.clone()
        }
    }

    /// The same model with another number of orders carried fully polarized (default
    /// [`POLARIZED_ORDERS`]), for measuring what the depolarized high orders neglect.
    pub fn with_polarized_orders(&self, orders: u32) -> Self {
        RadiativeTransfer {
            polarized_orders: orders,
            ..self.clone()
        }
    }

    /// The same model traced to another number of orders before the tail treatment
    /// (default [`TRACED_ORDERS`]), for measuring what the tail treatment neglects.
    pub fn with_traced_orders(&self, orders: u32) -> Self {
        RadiativeTransfer {
            traced_orders: orders.max(1),
            ..self.clone()
        }
    }

    /// The number of randomized replicates (16, or fewer paths).
    pub fn replicates(&self) -> usize {
        REPLICATES.min(self.samples)
    }

    /// Whether the light left after the traced orders certainly escapes (a lossless medium),
    /// so that the tail is emitted rather than dropped.
    fn lossless(&self) -> bool {
        self.albedo == 1.0 && (self.thickness.is_infinite() || self.substrate == 1.0)
    }

    fn uses_qmc(&self) -> bool {
        self.slopes.is_some() && self.samples >= 4 * REPLICATES
    }

    /// The facet drawer of one side (`exit = false`: entry facets seen by `k`, travelling
    /// down; `true`: exit facets seen by `k` leaving), keyed by `key`.
    fn facets(&self, k: &Vec3, exit: bool, key: &[u64]) -> Facets {
        let Some(slopes) = self.slopes else {
            return Facets::Smooth;
        };
        let visible = if exit {
            VisibleSlopes::exiting(slopes, k)
        } else {
            VisibleSlopes::incident(slopes, k)
        };
        if !self.uses_qmc() {
            return Facets::Independent(visible);
        }
        let mut words = key.to_vec();
        words.push(0x50b0_1000 + exit as u64);
        Facets::Sobol(
            Box::new(SmoothVisibleSlopes::new(visible)),
            Scramble::new(&words, if exit { 2 } else { 0 }),
        )
    }

    /// The paths of angle of incidence `theta_i` (radians): traced, or taken from the
    /// cache of the angles traced most recently.
    pub fn paths(&self, theta_i: f64) -> Arc<Paths> {
        let bits = theta_i.to_bits();
        if let Some((_, p)) = self
            .cache
            .0
            .lock()
            .expect("no panics while the cache is held")
            .iter()
            .find(|(b, _)| *b == bits)
        {
            return Arc::clone(p);
        }
        let paths = Arc::new(self.trace_paths(theta_i));
        let mut cache = self
            .cache
            .0
            .lock()
            .expect("no panics while the cache is held");
        if !cache.iter().any(|(b, _)| *b == bits) {
            if cache.len() == CACHED_ANGLES {
                cache.remove(0);
            }
            cache.push((bits, Arc::clone(&paths)));
        }
        paths
    }

    /// Traces the paths of angle of incidence `theta_i` (radians), in parallel, in order.
    pub fn trace_paths(&self, theta_i: f64) -> Paths {
        let k_i = Geometry {
            theta_i,
            theta_s: 0.0,
            phi_s: 0.0,
        }
        .k_incident();
        let b_i = SpBasis::of(&k_i);
        let facets = self.facets(&k_i, false, &[self.seed, 0x5f1f7, theta_i.to_bits()]);
        let traced: Vec<Traced> = (0..self.samples)
            .into_par_iter()
            .with_min_len(16)
            .map(|i| self.trace(i, theta_i, &k_i, &b_i, &facets))
            .collect();
        let mut paths = Paths {
            theta_i,
            records: Vec::with_capacity(traced.len()),
            polarized: Vec::new(),
            depolarized: Vec::new(),
        };
        for t in traced {
            let p0 = paths.polarized.len() as u32;
            paths.polarized.extend_from_slice(&t.polarized);
            let d0 = paths.depolarized.len() as u32;
            paths.depolarized.extend_from_slice(&t.depolarized);
            paths.records.push(PathRecord {
                polarized: (p0, paths.polarized.len() as u32),
                depolarized: (d0, paths.depolarized.len() as u32),
                row: t.row,
                tail: t.tail,
            });
        }
        paths
    }

    /// Whether the vertex of order `m` is kept.
    #[inline]
    fn keeps(&self, m: u32) -> bool {
        m >= self.min_order && self.max_order.map_or(true, |x| m <= x)
    }

    /// Reflects the upward internal ray `k` at the interface (a facet drawn from the projected
    /// area it sees): the reflected direction, its basis, and the Mueller matrix of the
    /// internal reflection between the global bases (`None` when only `m00` is needed, which
    /// is returned beside it).
    #[inline]
    fn reflect(
        &self,
        k: &Vec3,
        basis: &SpBasis,
        polarized: bool,
        rng: &mut Pcg64,
    ) -> (Vec3, SpBasis, Option<Mueller>, f64) {
        let normal = match self.slopes {
            None => Vec3::z(),
            Some(s) => normal_of_tilt(VisibleSlopes::exiting(s, k).sample(|| rng.gen::<f64>())),
        };
        let cos_i = k.dot(&normal).clamp(0.0, 1.0);
        let k_r = (k - normal * (2.0 * cos_i)).normalize();
        let b_r = SpBasis::of(&k_r);
        // Binder → air: relative index 1/n; beyond the critical angle |r| = 1 with a phase.
        let f = fresnel_coefficients(cos_i, Complex::new(1.0 / self.n, 0.0));
        let r00 = 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr());
        if !polarized {
            return (k_r, b_r, None, r00);
        }
        let (a, b) = facet_projections(k, basis, &k_r, &b_r, &normal);
        let m = if f.r_s.im == 0.0 && f.r_p.im == 0.0 {
            mueller_of_real_jones(&(a * f.r_s.re + b * f.r_p.re))
        } else {
            let j: Jones =
                a.map(|x| Complex::new(x, 0.0)) * f.r_s + b.map(|x| Complex::new(x, 0.0)) * f.r_p;
            mueller_of_jones(&j)
        };
        (k_r, b_r, Some(m), r00)
    }

    /// A direction scattered from `k` (basis `basis`) with `cos θ` drawn from the phase
    /// function's `m00`, and that `cos θ`.
    #[inline]
    fn scatter(&self, k: &Vec3, basis: &SpBasis, rng: &mut Pcg64) -> (Vec3, f64) {
        let cos_t = self.phase.sample_cos_theta(rng.gen::<f64>());
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let (sin_p, cos_p) = (TAU * rng.gen::<f64>()).sin_cos();
        let k_new = (k * cos_t + (basis.s * cos_p + basis.p * sin_p) * sin_t).normalize();
        (k_new, cos_t)
    }

    /// A direction scattered from `k` drawn from the intensity that the light of the
    /// path's first column `W₀ = W[:, 0]` (unpolarized incident light) scatters into,
    /// `q(k') = [P(k → k') W₀]₀ / W₀₀`, with its basis, `P(k → k')` and `q`. Then
    /// `W ← ω P W / q` keeps `W₀₀ → ω W₀₀` exactly, and since `W` stays a realizable
    /// Mueller matrix times a positive number, `|W_ij| ≤ W₀₀`: the weights cannot grow with
    /// the order, as they do when directions follow `m00` alone (THEORY.md Sec. 13).
    ///
    /// `cos θ` is drawn from `m00` (the azimuth-average of `q`), the azimuth by rejection
    /// under the envelope `m00 (1 + |s|)`, `s` the polarized part of `W₀ / W₀₀`
    /// (`|[P s]₀ − m00| ≤ m00 |s|` for a realizable phase matrix): at least half the
    /// proposals are accepted. `∫ P₀ⱼ dΩ' = 0` for `j ≥ 1` (a phase matrix of randomly
    /// oriented particles), so `q` is normalized.
    #[inline]
    fn scatter_polarized(
        &self,
        k: &Vec3,
        basis: &SpBasis,
        w: &Mueller,
        rng: &mut Pcg64,
    ) -> (Vec3, SpBasis, Mueller, f64) {
        let w00 = w[(0, 0)];
        let stokes = if w00 > 0.0 {
            Vector4::new(1.0, w[(1, 0)] / w00, w[(2, 0)] / w00, w[(3, 0)] / w00)
        } else {
            Vector4::new(1.0, 0.0, 0.0, 0.0)
        };
        let polarized = (stokes[1] * stokes[1] + stokes[2] * stokes[2] + stokes[3] * stokes[3])
            .sqrt()
            .min(1.0);
        loop {
            let (k_new, cos_t) = self.scatter(k, basis, rng);
            let b_new = SpBasis::of(&k_new);
            let p = self.phase.mueller(k, basis, &k_new, &b_new);
            let m00 = self.phase.density(cos_t);
            let q = (p.row(0) * stokes)[0];
            if rng.gen::<f64>() * m00 * (1.0 + polarized) <= q {
                return (k_new, b_new, p, q.max(1e-300));
            }
        }
    }

    /// Traces path `index` (THEORY.md Sec. 13, "A path"), storing the flights whose next
    /// events it contributes: each flight whose vertex is followed by light crossing the
    /// interface, weighted by the crossing's share, and every flight of order `max_order`
    /// (module docs, "Escape-weighted next events").
    fn trace(
        &self,
        index: usize,
        theta_i: f64,
        k_i: &Vec3,
        b_i: &SpBasis,
        facets: &Facets,
    ) -> Traced {
        let mut out = Traced::default();
        let mut rng = stream(&[self.seed, 0x7a7e, theta_i.to_bits(), index as u64]);
        let (normal, weight) = facets.draw(index, &mut rng);
        if weight == 0.0 {
            return out;
        }
        let n = self.n;
        let cos_i = (-k_i.dot(&normal)).clamp(0.0, 1.0);
        let surface = RealInterface::new(n);
        let (k_t, cos_t) = surface.refract(k_i, &normal, cos_i);
        if k_t.z >= 0.0 {
            return out;
        }
        let mut k = k_t.normalize();
        let mut basis = SpBasis::of(&k);
        let (a_s, a_p) = surface.power_transmission(cos_i, cos_t);
        let t1 = mueller_of_real_jones(&crossing_jones(k_i, b_i, &k, &basis, &normal, a_s, a_p));
        // The path matrix of the light travelling now, until the first vertex of order
        // above `polarized_orders` depolarizes it; from then on the light arriving at a
        // vertex has the intensity `s` (times the path's row) and the light leaving one the
        // Stokes vector `leaving`.
        let mut w = t1 * weight;
        let mut depolarized = false;
        let mut s = 0.0;
        let mut leaving = Vector4::<f64>::zeros();
        // For a depolarized path: the scattering that `leaving` is still to be computed from
        // (direction before it, its basis, cos θ), needed only if the light meets the
        // interface before the next vertex.
        let mut scattered: Option<(Vec3, SpBasis, f64)> = None;
        let mut z = 0.0;
        // The order of the vertex the current flight ends in.
        let mut m: u32 = 1;
        let tau = self.thickness;
        let last = self.max_order.unwrap_or(u32::MAX).min(self.traced_orders);
        let emits_tail = self.max_order.is_none() && self.lossless();
        // The flight whose vertex came last, while the light it sent on has not yet met
        // the interface or another vertex.
        let mut pending: Option<Flight> = None;
        loop {
            if m > last && !emits_tail {
                return out;
            }
            let flight = Flight {
                z,
                k,
                basis,
                w: if depolarized { None } else { Some(w) },
                s,
                order: m,
            };
            if m <= last && self.max_order == Some(m) && self.keeps(m) {
                self.store(&mut out, &flight, 1.0);
            }
            let ell = -(-rng.gen::<f64>()).ln_1p();
            let substrate = if k.z < 0.0 {
                let c = -k.z;
                if tau.is_finite() && z + ell * c >= tau {
                    z = tau;
                    true
                } else {
                    z += ell * c;
                    false
                }
            } else if ell * k.z >= z {
                // The interface from inside: the part transmitted leaves (counted by the
                // next events of the flight before); the reflected part flies on from z = 0.
                z = 0.0;
                let mut bounces = 0;
                while k.z > 0.0 {
                    if bounces == 64 {
                        return out;
                    }
                    let (k_r, b_r, mr, _) = self.reflect(&k, &basis, true, &mut rng);
                    let mr = mr.expect("asked for the full matrix");
                    let transmitted;
                    if let Some((k0, b0, cos_t)) = scattered.take() {
                        let p = self.phase.mueller(&k0, &b0, &k, &basis);
                        leaving = p.column(0) * (s / self.phase.density(cos_t));
                    }
                    if depolarized {
                        let after = mr * leaving;
                        transmitted = leaving[0] - after[0];
                        leaving = after;
                    } else {
                        let after = mr * w;
                        transmitted = w[(0, 0)] - after[(0, 0)];
                        w = after;
                    }
                    if let Some(p) = pending.take() {
                        // The first crossing after a vertex: what the flight's next events
                        // estimate in expectation (THEORY.md Sec. 13 step 2).
                        self.resolve(&mut out, &p, transmitted);
                    }
                    k = k_r;
                    basis = b_r;
                    bounces += 1;
                }
                if depolarized {
                    s = leaving[0];
                    if !roulette(&mut s, &mut rng) {
                        return out;
                    }
                    leaving *= s / leaving[0].max(1e-300);
                }
                continue;
            } else {
                z -= ell * k.z;
                false
            };
            // A vertex of order m: the light the pending flight sent on did not leave.
            pending = None;
            if !depolarized && m > self.polarized_orders {
                // The light arriving at a vertex of order above polarized_orders is taken as
                // unpolarized (module docs).
                out.row = [w[(0, 0)], w[(0, 1)], w[(0, 2)], w[(0, 3)]];
                if out.row[0] <= 0.0 {
                    return out;
                }
                depolarized = true;
                s = 1.0;
            }
            let arriving = Flight {
                w: if depolarized { None } else { Some(w) },
                s,
                ..flight
            };
            if m > last {
                // Light about to interact at an order beyond the traced ones: in a lossless
                // medium all of it eventually leaves (module docs).
                if depolarized {
                    out.tail = s;
                } else {
                    out.row = [w[(0, 0)], w[(0, 1)], w[(0, 2)], w[(0, 3)]];
                    out.tail = 1.0;
                }
                return out;
            }
            if self.max_order != Some(m) && self.keeps(m) {
                pending = Some(arriving);
            }
            if substrate {
                // A depolarizing Lambertian vertex of its own.
                if self.substrate == 0.0 {
                    return out;
                }
                if depolarized {
                    s *= self.substrate;
                    if !roulette(&mut s, &mut rng) {
                        return out;
                    }
                    leaving = Vector4::new(s, 0.0, 0.0, 0.0);
                    scattered = None;
                } else {
                    for col in 0..4 {
                        w[(0, col)] *= self.substrate;
                        for row in 1..4 {
                            w[(row, col)] = 0.0;
                        }
                    }
                }
                let u: f64 = rng.gen();
                let (cos_up, sin_up) = (u.sqrt(), (1.0 - u).sqrt());
                let (sp, cp) = (TAU * rng.gen::<f64>()).sin_cos();
                k = Vec3::new(sin_up * cp, sin_up * sp, cos_up);
                basis = SpBasis::of(&k);
                m += 1;
                continue;
            }
            // Scatter at the vertex of order m.
            if depolarized {
                let (k_new, cos_t) = self.scatter(&k, &basis, &mut rng);
                let b_new = SpBasis::of(&k_new);
                s *= self.albedo;
                if !roulette(&mut s, &mut rng) {
                    return out;
                }
                scattered = Some((k, basis, cos_t));
                k = k_new;
                basis = b_new;
            } else {
                let (k_new, b_new, p, density) = self.scatter_polarized(&k, &basis, &w, &mut rng);
                w = p * w * (self.albedo / density);
                k = k_new;
                basis = b_new;
            }
            m += 1;
        }
    }

    /// Stores a flight's next events scaled by `factor`.
    fn store(&self, out: &mut Traced, f: &Flight, factor: f64) {
        match f.w {
            Some(w) => out.polarized.push(PolarizedFlight {
                z: f.z,
                k: f.k,
                basis: f.basis,
                w: w * factor,
            }),
            None => out.depolarized.push(DepolarizedFlight {
                z: f.z,
                k: f.k,
                basis: f.basis,
                s: f.s * factor,
            }),
        }
    }

    /// Stores the flight `f` whose vertex was followed by `transmitted` (of the light for
    /// unpolarized incidence, or of the path's row) crossing the interface, weighted by
    /// `transmitted / ε`, `ε` the flight's expected direct escape.
    fn resolve(&self, out: &mut Traced, f: &Flight, transmitted: f64) {
        if transmitted <= 0.0 {
            return;
        }
        let arriving = match f.w {
            Some(w) => w.column(0).into_owned(),
            None => Vector4::new(f.s, 0.0, 0.0, 0.0),
        };
        let escape = self.escape_probability(f.z, &f.k, &f.basis, &arriving);
        if escape > 0.0 {
            self.store(out, f, transmitted / escape);
        }
    }

    fn escape_table(&self) -> &EscapeTable {
        &self.escape
    }

    /// The expected intensity that leaves directly after the vertex of a flight from depth
    /// `z0` along `k` whose arriving light (for unpolarized incidence) has Stokes vector
    /// `arriving`: `ω ∫ E(z0, k_z, c′) [τ(c′) P(k → k′) arriving]₀ dΩ′` over upward
    /// internal directions `k′`, plus the substrate's `e^{−L} ρ_b arriving₀ ∫ (c′/π) e^{−τ/c′}
    /// τ₀(c′) dΩ′`; `τ(c′)` is the first row of the interface's transmittance for internal
    /// light of direction cosine `c′` (THEORY.md Sec. 13 step 2, integrated over the exit
    /// directions). By quadrature: Gauss–Legendre in `c′` (in the air-side cosine for the
    /// flat surface, whose transmittance vanishes beyond the critical angle) and the
    /// trapezoidal rule, exact for periodic integrands, in the azimuth.
    fn escape_probability(
        &self,
        z0: f64,
        k: &Vec3,
        basis: &SpBasis,
        arriving: &Vector4<f64>,
    ) -> f64 {
        let table = self.escape_table();
        let mut total = 0.0;
        for node in &table.nodes {
            let (escape, _) = flight_escape(z0, k.z, node.c, self.thickness);
            if escape <= 0.0 {
                continue;
            }
            let mut ring = 0.0;
            for &(kp, bp) in &node.ring {
                let p = self.phase.mueller(k, basis, &kp, &bp);
                let out = p * arriving;
                ring += node.tau[0] * out[0] + node.tau[1] * out[1];
            }
            total += node.weight * escape * ring;
        }
        total *= self.albedo * TAU / table.nodes[0].ring.len() as f64;
        if self.thickness.is_finite() && k.z < 0.0 && self.substrate > 0.0 {
            let l = (self.thickness - z0).max(0.0) / -k.z;
            total += (-l).exp() * self.substrate * arriving[0] * table.substrate_escape;
        }
        total
    }
    /// The exit crossing through the facet `normal` for the scattered direction `k_s`
    /// (THEORY.md Sec. 9 step 3); `None` when its internal direction points down.
    #[inline]
    fn exit(&self, normal: &Vec3, k_s: &Vec3, b_s: &SpBasis) -> Option<Exit> {
        let n = self.n;
        let cos_a = k_s.dot(normal).clamp(0.0, 1.0);
        let surface = RealInterface::new(n);
        let (back, cos_b) = surface.refract(&-k_s, normal, cos_a);
        if back.z >= 0.0 {
            return None;
        }
        let k = -back.normalize();
        let basis = SpBasis::of(&k);
        let (a_s, a_p) = surface.power_transmission(cos_a, cos_b);
        let t = mueller_of_real_jones(&crossing_jones(&k, &basis, k_s, b_s, normal, a_s, a_p));
        Some(Exit {
            k,
            basis,
            t,
            c2: k.z,
        })
    }

    /// `Σ` over the flights of one path of their next events towards the exit `e`, before
    /// the exit transmittance and the `1/(n² c₂)` (THEORY.md Sec. 13 step 2).
    #[inline]
    fn path_sum(&self, paths: &Paths, record: &PathRecord, e: &Exit) -> Mueller {
        let c2 = e.c2;
        let tau = self.thickness;
        let lambert = self.substrate / PI * c2;
        let mut sum = Mueller::zeros();
        for f in &paths.polarized[record.polarized.0 as usize..record.polarized.1 as usize] {
            let (escape, bottom) = flight_escape(f.z, f.k.z, c2, tau);
            if escape > 0.0 {
                let p = self.phase.mueller(&f.k, &f.basis, &e.k, &e.basis);
                sum += p * f.w * (self.albedo * escape);
            }
            if bottom > 0.0 && lambert > 0.0 {
                let x = lambert * bottom;
                for col in 0..4 {
                    sum[(0, col)] += x * f.w[(0, col)];
                }
            }
        }
        let (d0, d1) = record.depolarized;
        if d1 > d0 || record.tail > 0.0 {
            let mut column = Vector4::<f64>::zeros();
            for f in &paths.depolarized[d0 as usize..d1 as usize] {
                let (escape, bottom) = flight_escape(f.z, f.k.z, c2, tau);
                if escape > 0.0 {
                    let p = self.phase.mueller(&f.k, &f.basis, &e.k, &e.basis);
                    column += p.column(0) * (f.s * self.albedo * escape);
                }
                if bottom > 0.0 {
                    column[0] += f.s * lambert * bottom;
                }
            }
            // The tail: a Lambertian source under the interface, (1/π) c₂ D/(1 − R).
            column[0] += record.tail * c2 / (PI * (1.0 - self.internal_reflectance));
            let row = Vector4::from(record.row);
            sum += column * row.transpose();
        }
        sum
    }

    /// The per-replicate sums of the per-path estimates at one geometry.
    fn replicate_sums(&self, paths: &Paths, g: &Geometry) -> Vec<Mueller> {
        debug_assert_eq!(paths.theta_i.to_bits(), g.theta_i.to_bits());
        let r = self.replicates();
        let mut sums = vec![Mueller::zeros(); r];
        let k_s = g.k_scattered(Mode::Reflection);
        let b_s = SpBasis::of(&k_s);
        let key = [
            self.seed,
            0xe417,
            g.theta_i.to_bits(),
            g.theta_s.to_bits(),
            g.phi_s.to_bits(),
        ];
        let scale = 1.0 / (self.n * self.n);
        match self.slopes {
            None => {
                // One exit crossing for every path: sum first, transmit once.
                if let Some(e) = self.exit(&Vec3::z(), &k_s, &b_s) {
                    for (i, rec) in paths.records.iter().enumerate() {
                        sums[i % r] += self.path_sum(paths, rec, &e);
                    }
                    let factor = scale / e.c2;
                    for s in &mut sums {
                        *s = e.t * *s * factor;
                    }
                }
            }
            Some(_) => {
                let facets = self.facets(&k_s, true, &key);
                let mut rng = stream(&key);
                for (i, rec) in paths.records.iter().enumerate() {
                    let (normal, weight) = facets.draw(i, &mut rng);
                    if weight == 0.0
                        || (rec.polarized.1 == rec.polarized.0
                            && rec.depolarized.1 == rec.depolarized.0
                            && rec.tail == 0.0)
                    {
                        continue;
                    }
                    if let Some(e) = self.exit(&normal, &k_s, &b_s) {
                        let sum = self.path_sum(paths, rec, &e);
                        sums[i % r] += e.t * sum * (weight * scale / e.c2);
                    }
                }
            }
        }
        // sin φs is ~1e-16, not 0, at φs = 180° in radians.
        if k_s.y.abs() < 1e-12 {
            // The mirror image y → −y of a path is as likely as the path: averaging the two
            // cancels the elements coupling (I, Q) with (U, V), zero in the plane.
            for s in &mut sums {
                for a in 0..2 {
                    for b in 2..4 {
                        s[(a, b)] = 0.0;
                        s[(b, a)] = 0.0;
                    }
                }
            }
        }
        sums
    }

    /// The estimate at one geometry from the paths traced for `g.theta_i`: the mean over the
    /// paths and the standard error of every element (from the spread of the replicates).
    pub fn estimate_with(&self, paths: &Paths, g: &Geometry) -> Estimate {
        let sums = self.replicate_sums(paths, g);
        let n = paths.records.len();
        let r = sums.len();
        let total: Mueller = sums.iter().sum();
        let value = total / n as f64;
        let mut var = Mueller::zeros();
        if r > 1 {
            for (j, s) in sums.iter().enumerate() {
                let c = ((n - j).div_ceil(r)) as f64;
                let d = (s / c - value) * (c / n as f64);
                var += d.component_mul(&d);
            }
            var *= r as f64 / (r - 1) as f64;
        }
        Estimate {
            value,
            stderr: var.map(f64::sqrt),
        }
    }

    /// The estimate at one geometry (traces the paths itself).
    pub fn estimate(&self, g: &Geometry) -> Estimate {
        self.estimate_with(&self.paths(g.theta_i), g)
    }

    /// The scattered Stokes vector `F S` for incident Stokes `s_in` and the covariance of its
    /// estimate, from the spread of the replicates' Stokes vectors.
    pub fn stokes_with(
        &self,
        paths: &Paths,
        g: &Geometry,
        s_in: &Stokes,
    ) -> (Stokes, Matrix4<f64>) {
        let sums = self.replicate_sums(paths, g);
        let n = paths.records.len();
        let r = sums.len();
        let total: Mueller = sums.iter().sum();
        let mean = total * s_in / n as f64;
        let mut cov = Matrix4::<f64>::zeros();
        if r > 1 {
            for (j, s) in sums.iter().enumerate() {
                let c = ((n - j).div_ceil(r)) as f64;
                let d = (s * s_in / c - mean) * (c / n as f64);
                cov += d * d.transpose();
            }
            cov *= r as f64 / (r - 1) as f64;
        }
        (mean, cov)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `∫₀^L e^{−ℓ} e^{−z(ℓ)/c₂} dℓ` by the midpoint rule.
    fn brute(z0: f64, kz: f64, c2: f64, tau: f64) -> f64 {
        let l = if kz > 0.0 {
            z0 / kz
        } else if tau.is_infinite() {
            60.0
        } else {
            (tau - z0) / -kz
        };
        let m = 200_000;
        let h = l / m as f64;
        (0..m)
            .map(|i| {
                let ell = (i as f64 + 0.5) * h;
                (-ell - (z0 - ell * kz) / c2).exp() * h
            })
            .sum()
    }

    #[test]
    fn flight_escape_is_the_integral_over_the_flight() {
        for &(z0, kz, c2, tau) in &[
            (0.0, -0.6, 0.8, f64::INFINITY),
            (1.3, -0.2, 0.05, f64::INFINITY),
            (2.0, 0.3, 0.9, f64::INFINITY),
            (2.0, 0.9, 0.3, f64::INFINITY),
            (0.7, 0.5, 0.5, f64::INFINITY),
            (0.4, -0.7, 0.6, 1.5),
            (5.0, 0.05, 0.99, f64::INFINITY),
        ] {
            let (e, bottom) = flight_escape(z0, kz, c2, tau);
            let b = brute(z0, kz, c2, tau);
            assert!(
                (e - b).abs() < 1e-7 * b.max(1e-12),
                "{z0} {kz} {c2}: {e} vs {b}"
            );
            assert!(e <= (1.0 + z0) * (-z0).exp() + 1e-15);
            if tau.is_finite() {
                let l = (tau - z0) / -kz;
                assert!((bottom - (-l - tau / c2).exp()).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn first_flight_escapes_with_the_single_scattering_depth_factor() {
        // E[e^{−z/c₂}] over z ~ Exp(mean c₁) is c₂/(c₁ + c₂) (THEORY.md Sec. 13).
        let (c1, c2) = (0.7, 0.4);
        let (e, _) = flight_escape(0.0, -c1, c2, f64::INFINITY);
        assert!((e - c2 / (c1 + c2)).abs() < 1e-15);
    }
}

#[cfg(test)]
mod escape_tests {
    use super::*;
    use crate::phase::{HenyeyGreenstein, PhaseKind};

    fn model(slopes: Option<SlopeDistribution>, g: f64) -> RadiativeTransfer {
        RadiativeTransfer::new(RadiativeTransferParams {
            n: 1.5,
            slopes,
            phase: PhaseFunction {
                hg: HenyeyGreenstein::new(g).unwrap(),
                kind: PhaseKind::RayleighHg,
            },
            albedo: 0.9,
            thickness: f64::INFINITY,
            substrate: 0.0,
            min_order: 1,
            max_order: None,
            samples: 64,
            seed: 1,
        })
        .unwrap()
    }

    /// `∫ x(k_s)₀₀ cos θs dΩs` of one flight's next events through the flat surface, by a
    /// fine quadrature over the exit directions.
    fn hemispherical_next_events(m: &RadiativeTransfer, f: &PolarizedFlight) -> f64 {
        let paths = Paths {
            theta_i: 0.0,
            records: vec![PathRecord {
                polarized: (0, 1),
                ..PathRecord::default()
            }],
            polarized: vec![*f],
            depolarized: Vec::new(),
        };
        let (x, wx) = legendre_nodes(200);
        let phis = 400;
        let mut total = 0.0;
        for (xi, wi) in x.iter().zip(&wx) {
            let mu = 0.5 * (xi + 1.0);
            let sin = (1.0 - mu * mu).sqrt();
            for j in 0..phis {
                let (sp, cp) = (TAU * (j as f64 + 0.5) / phis as f64).sin_cos();
                let k_s = Vec3::new(sin * cp, sin * sp, mu);
                let b_s = SpBasis::of(&k_s);
                let Some(e) = m.exit(&Vec3::z(), &k_s, &b_s) else {
                    continue;
                };
                let sum = m.path_sum(&paths, &paths.records[0], &e);
                let f00 = (e.t * sum)[(0, 0)] / (m.n * m.n * e.c2);
                total += f00 * mu * 0.5 * wi * TAU / phis as f64;
            }
        }
        total
    }

    #[test]
    fn escape_probability_is_the_hemispherical_integral_of_the_next_events() {
        for g in [0.3, 0.8, -0.5] {
            let m = model(None, g);
            let mut w = Mueller::zeros();
            w[(0, 0)] = 0.8;
            w[(1, 0)] = 0.3;
            w[(2, 0)] = -0.2;
            w[(0, 1)] = 0.1;
            for (z, k) in [
                (0.0, Vec3::new(0.3, 0.2, -0.9)),
                (0.7, Vec3::new(0.6, -0.3, 0.5)),
                (2.0, Vec3::new(-0.1, 0.9, -0.3)),
            ] {
                let k = k.normalize();
                let f = PolarizedFlight {
                    z,
                    k,
                    basis: SpBasis::of(&k),
                    w,
                };
                let brute = hemispherical_next_events(&m, &f);
                let eps = m.escape_probability(z, &k, &f.basis, &w.column(0).into_owned());
                assert!(
                    (eps - brute).abs() < 1e-5 * brute,
                    "z = {z}: {eps} vs {brute}"
                );
            }
        }
    }
}
