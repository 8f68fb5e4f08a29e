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
//!   is taken as unpolarized (its intensity kept: `W → e₀ ⊗ r`), so a path carries one
//!   scalar and a row `r` fixed at the switch. `r` is `W₀₀` times the entry's
//!   diattenuation (the first row of `T₁` over its `m00`): how much light enters depends
//!   on the incident polarization for good, while what the polarized orders add to the
//!   row — a memory of the light's polarization inside — is what those orders lose, the
//!   reciprocal image of taking the arriving light as unpolarized (and, measured, as small
//!   an effect; keeping `W₀·` instead adds its random memory to the variance of the
//!   incident-polarization columns). The last scattering still polarizes (its phase
//!   matrix's first column), as do the internal reflections and the exit. What this
//!   neglects, and its measured size, is in the user documentation
//!   (`docs/src/radiative-transfer.md`).
//! * **Depolarized steps** draw their direction without an s/p basis (unpolarized light
//!   scatters alike in any frame about the ray) and find the basis again only at the
//!   interface and for the flights they store.
//! * **Deep excursions.** Nothing beneath a plane deep in a half-space ([`deep_depth`]:
//!   12 mean free paths, or 5 transport mean free paths when deeper) reaches the interface
//!   directly but with probability below `e^{−12}`, yet a walk in depth alone at `ω ≈ 1`
//!   spends most of its scatterings there. Each excursion beneath the plane is therefore one
//!   draw from the return of a homogeneous half-space (scalar transport, azimuth-averaged,
//!   by adding–doubling on Gauss nodes: [`HalfSpaceReturn`]): the light that crossed the
//!   plane downward with direction cosine `μ` comes back up across it with the probability
//!   `A(μ)` (its weight is multiplied by it; `A = 1` when `ω = 1`) and a direction cosine
//!   drawn from the half-space's reflection, then flies on from the plane. Its scatterings
//!   beneath the plane are not counted as orders. What it neglects: the light that would
//!   meet the interface straight from beneath the plane (dropped, below `e^{−12}` of what
//!   reaches the plane), and the quadrature of the doubling.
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
//! * **Films.** Beneath thin films (THEORY.md Sec. 14) the entrance and the exits take the
//!   coated transmission amplitudes and every internal reflection the coated binder-side
//!   `r_s`, `r_p`; what crosses at an encounter is what the coated `t` carries (an absorbing
//!   film keeps the rest of `1 − |r|²`), in the escape weights, the escape quadrature and
//!   the tail alike ([`RadiativeTransfer::with_films`]).
//! * In the plane of incidence each estimate is averaged with its mirror image, which
//!   cancels the eight elements coupling `(I, Q)` with `(U, V)` (zero by symmetry).

use super::coated::{coated_surface, require_critical_angle};
use super::facet::{facet_jones, facet_projections};
use super::rough_subsurface::{crossing_jones, REPLICATES};
use super::{Component, Estimate, Mechanism};
use crate::config::spec::range::UNIT;
use crate::config::spec::shared::{ALBEDO, FILMS, G, N, PHASE, SEED, WEIGHT};
use crate::config::{
    ComponentSpec, Default, Dispersion, ParamError, ParamKind, ParamSpec, Params, Range,
};
use crate::geometry::{Geometry, Mode};
use crate::phase::PhaseFunction;
use crate::polar::fresnel::legendre_nodes;
use crate::polar::{
    fresnel_coefficients, internal_diffuse_reflectance, mueller_of_jones, mueller_of_real_jones,
    Complex, Film, Fresnel, Interface, Jones, Mueller, RealInterface, RealJones, Side, SpBasis,
    Stokes, Vec3,
};
use crate::sampling::stream;
use crate::slope::{normal_of_tilt, FacetDrawer, SlopeDistribution, VisibleSlopes};
use nalgebra::{Matrix4, Vector4};
use rand::Rng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};
use std::sync::Arc;

mod adding;
mod cache;
mod escape;
mod halfspace;
mod next_event;
mod paths;
#[cfg(test)]
mod tests;

use adding::TransferCache;
pub use adding::{Incidence, FACET_NODES};
use cache::KeyedCache;
pub use escape::flight_escape;
use escape::{escape_table, EscapeTable};
use halfspace::HalfSpaceReturn;
use next_event::Facets;
pub use paths::Paths;

/// The largest number of paths per angle of incidence a model may ask for (the flights of
/// every path are held in memory, a few kB a path).
pub const MAX_PATHS: usize = 1_000_000;

/// Scattering orders carried with the full 4×4 path matrix; beyond, the light arriving at
/// a vertex is taken as unpolarized (module docs).
pub const POLARIZED_ORDERS: u32 = 30;

/// The azimuthal memory below which a depolarized path is traced in depth alone: from the
/// order `m` where `|g|^m` falls below it (and no sooner than [`POLARIZED_ORDERS`]), a
/// path between two meetings with the interface carries only its depth, direction cosine
/// and weight, and its direction's azimuth is drawn afresh, uniformly, where the interface
/// needs it. The azimuth of the light's direction relative to the plane of incidence is
/// forgotten like the first Legendre moment of the phase function, `g^m`.
pub const AZIMUTH_MEMORY: f64 = 1e-8;

/// The first order traced in depth alone for a phase function of asymmetry `g`.
fn azimuth_orders(phase: &PhaseFunction) -> u32 {
    let g = phase.hg.g().abs();
    let memory = if g > 0.0 {
        (AZIMUTH_MEMORY.ln() / g.ln()).ceil().min(1e9) as u32
    } else {
        0
    };
    memory.max(POLARIZED_ORDERS)
}

/// Scattering orders traced before the remaining light is emitted as a diffuse source
/// (lossless media) or dropped (module docs).
pub const TRACED_ORDERS: u32 = 100_000;

/// Below this scalar weight a depolarized path survives Russian roulette with probability
/// `weight / ROULETTE_WEIGHT` at weight `ROULETTE_WEIGHT`.
pub const ROULETTE_WEIGHT: f64 = 0.02;

/// Polarized multiple scattering beneath a smooth or rough binder surface, by Monte Carlo
/// (THEORY.md Sec. 13, without the direct surface reflection, which is [`super::Facet`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RadiativeTransfer {
    n: f64,
    /// The surface coated with thin films, whose complex amplitudes replace the bare ones
    /// at the entrance, the exits and every internal reflection (THEORY.md Sec. 14); `None`
    /// without films.
    coated: Option<Interface>,
    slopes: Option<SlopeDistribution>,
    phase: PhaseFunction,
    /// The fraction `d` of each scattering's light that the pigment depolarizes.
    depolarization: f64,
    /// The factor `π` on the pigment's polarizance and diattenuation.
    polarizance: f64,
    /// The pigment's largest retardance `δ₀` (radians), at 90° scattering.
    retardance: f64,
    albedo: f64,
    thickness: f64,
    substrate: f64,
    min_order: u32,
    max_order: Option<u32>,
    samples: usize,
    seed: u64,
    polarized_orders: u32,
    /// The order from which depolarized paths are traced in depth alone ([`AZIMUTH_MEMORY`]).
    azimuth_orders: u32,
    traced_orders: u32,
    /// `R` of THEORY.md Sec. 5 (the tail's diffuse source).
    internal_reflectance: f64,
    escape: Arc<EscapeTable>,
    /// The return of a half-space beneath the deep plane, for walks in depth alone; `None`
    /// for a finite layer, or when switched off to measure what it neglects.
    deep: Option<Arc<DeepReturn>>,
    cache: PathCache,
    method: Method,
    transfer: TransferCache,
    /// Hemisphere nodes and highest Fourier mode of the adding–doubling solution (`None`:
    /// chosen from the phase function).
    resolution: Option<(usize, usize)>,
}

/// How a [`RadiativeTransfer`] is solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Light paths traced by Monte Carlo, with standard errors.
    MonteCarlo,
    /// Vector adding–doubling in azimuthal Fourier modes: deterministic, every order, or
    /// the first alone, or every order but the first.
    AddingDoubling,
}

impl Method {
    /// The name of the method in a model file.
    pub fn name(&self) -> &'static str {
        match self {
            Method::MonteCarlo => "monte-carlo",
            Method::AddingDoubling => "adding-doubling",
        }
    }
}

/// The excursions of depolarized walks beneath a plane deep in a half-space, as one draw
/// each from the half-space's return (module docs, "Deep excursions").
#[derive(Debug, PartialEq)]
struct DeepReturn {
    /// The optical depth of the plane.
    depth: f64,
    table: HalfSpaceReturn,
}

/// Gauss nodes per hemisphere of the half-space return's adding–doubling.
pub const DEEP_RETURN_NODES: usize = 32;

/// The depth (extinction mean free paths) of the plane beneath which walks in depth alone
/// take the half-space's return: 12, or 5 transport mean free paths `5/(1 − |g|)` when that
/// is deeper. Light from beneath it meets the interface directly with probability below
/// `e^{−12}` ≈ 6e-6, which is what the return neglects.
fn deep_depth(phase: &PhaseFunction) -> f64 {
    (5.0 / (1.0 - phase.hg.g().abs())).max(12.0)
}

/// The deep return of a half-space of the given phase function and albedo.
fn deep_return(phase: &PhaseFunction, albedo: f64, thickness: f64) -> Option<Arc<DeepReturn>> {
    if thickness.is_finite() {
        return None;
    }
    Some(Arc::new(DeepReturn {
        depth: deep_depth(phase),
        table: HalfSpaceReturn::new(|c| phase.density(c), albedo, DEEP_RETURN_NODES),
    }))
}

/// The paths of the angles of incidence traced most recently. Paths are a pure function of
/// the model and `θi`; keeping them spares a scan evaluated in several batches (an integral
/// refined round by round) tracing the same paths again.
type PathCache = KeyedCache<Paths, CACHED_ANGLES>;

/// Angles of incidence whose paths [`PathCache`] holds.
const CACHED_ANGLES: usize = 6;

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
    /// The fraction `d ∈ [0, 1]` of each scattering's light that the pigment depolarizes:
    /// the phase matrix is `(1 − d) P + d p e₀e₀ᵀ` (`p` its `m00`); 0 for THEORY's `P`.
    pub depolarization: f64,
    /// The factor `π ∈ [0, 1]` on the pigment's polarizance and diattenuation (the first
    /// row and column of the phase matrix but `m00`); 1 for THEORY's `P`.
    pub polarizance: f64,
    /// The pigment's retardance `δ₀` (radians, `|δ₀| ≤ π`): the in-plane amplitude
    /// scattered through `θ` carries the phase `δ₀ sin θ` relative to the perpendicular one
    /// ([`PhaseFunction::mueller_retarding`]); 0 for THEORY's `P`.
    pub retardance: f64,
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

/// Retardances (degrees).
const RETARDANCE: Range = Range::new(-180.0, false, 180.0, false);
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
            ParamSpec::new("depolarization", "fraction d of each scattering's light that the pigment depolarizes: the phase matrix becomes (1 - d) P + d m00 (every element but m00 scaled by 1 - d); 0, the default, is the phase matrix of THEORY Sec. 3. Real grains larger than the wavelength polarize and keep polarization less than Rayleigh-Gans scatterers", "", ParamKind::Number(UNIT), Default::Number(0.0)),
            ParamSpec::new("polarizance", "factor on the pigment's polarizance and diattenuation (the phase matrix's first row and column but m00), after depolarization; 1, the default, is THEORY Sec. 3. Below 1 a scattering polarizes unpolarized light less than it keeps polarized light polarized", "", ParamKind::Number(UNIT), Default::Number(1.0)),
            ParamSpec::new("retardance", "the pigment's retardance delta0: the amplitude scattered in the scattering plane through the angle theta is delayed by the phase delta0 sin(theta) relative to the perpendicular one, turning linear into circular polarization (m23 = -m32 in the scattering plane); 0, the default, is THEORY Sec. 3", "deg", ParamKind::Number(RETARDANCE), Default::Number(0.0)),
            ALBEDO,
            ParamSpec::new("thickness", "optical thickness tau of the pigmented layer, in extinction mean free paths (inf: a half-space)", "", ParamKind::Number(THICKNESS), Default::Number(f64::INFINITY)),
            ParamSpec::new("substrate", "reflectance rho_b of the Lambertian substrate beneath a finite layer", "", ParamKind::Number(UNIT), Default::Number(0.0)).dispersive(Dispersion::Scalar),
            ParamSpec::new("min_order", "lowest scattering order kept (a substrate reflection counts as one)", "", ParamKind::Integer(ORDER), Default::Number(1.0)),
            ParamSpec::new("max_order", "highest scattering order kept, or \"all\" (the default)", "", ParamKind::Integer(ORDER), Default::Name("all")),
            ParamSpec::new("samples", "light paths per angle of incidence, shared by every scattered direction", "", ParamKind::Integer(PATH_COUNT), Default::Number(4096.0)),
            SEED,
            ParamSpec::new("method", "how the transfer is solved: \"monte-carlo\" (light paths, with standard errors; any orders) or \"adding-doubling\" (deterministic vector adding-doubling in azimuthal Fourier modes: every order, max_order = 1 or min_order = 2; samples and seed unused)", "", ParamKind::Choice(&["monte-carlo", "adding-doubling"]), Default::Name("monte-carlo")),
            FILMS,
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
        let depolarization = p.number("depolarization")?;
        let polarizance = p.number("polarizance")?;
        let retardance = p.number("retardance")?.to_radians();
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
            depolarization,
            polarizance,
            retardance,
            albedo,
            thickness,
            substrate,
            min_order,
            max_order,
            samples: p.number("samples")? as usize,
            seed: p.number("seed")? as u64,
        })?
        .with_films(&p.films()?, p.wavelength())?
        .with_method(match p.name("method")? {
            "adding-doubling" => Method::AddingDoubling,
            _ => Method::MonteCarlo,
        })
    }

    #[inline]
    fn evaluate(&self, g: &Geometry, mode: Mode) -> Mueller {
        self.estimate_in(g, mode).value
    }

    #[inline]
    fn estimate_in(&self, g: &Geometry, _: Mode) -> Estimate {
        match self.method {
            Method::MonteCarlo => self.estimate(g),
            Method::AddingDoubling => self.transfer_estimate(g),
        }
    }

    fn is_monte_carlo(&self) -> bool {
        self.method == Method::MonteCarlo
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
            depolarization,
            polarizance,
            retardance,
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
        let depolarization = spec.check("depolarization", depolarization)?;
        let polarizance = spec.check("polarizance", polarizance)?;
        let retardance = spec
            .check("retardance", retardance.to_degrees())?
            .to_radians();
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
            coated: None,
            slopes,
            phase,
            depolarization,
            polarizance,
            retardance,
            albedo,
            thickness,
            substrate,
            min_order,
            max_order,
            samples,
            seed,
            polarized_orders: POLARIZED_ORDERS,
            azimuth_orders: azimuth_orders(&phase),
            traced_orders: TRACED_ORDERS,
            internal_reflectance: internal_diffuse_reflectance(n),
            escape: Arc::new(escape_table(n, None, slopes, thickness, &phase)),
            deep: deep_return(&phase, albedo, thickness),
            cache: PathCache::default(),
            method: Method::MonteCarlo,
            transfer: TransferCache::default(),
            resolution: None,
        })
    }

    /// The same model beneath the surface coated with `films` (listed as grown on the
    /// binder) at vacuum wavelength `wavelength` (µm), THEORY.md Sec. 14: the films follow
    /// every facet, so the entrance, the exits and the internal reflections (binder → air
    /// amplitudes from the binder side, complex and retarding) take the coated amplitudes,
    /// and the diffuse tail the coated internal reflectance. Without films, the bare model.
    ///
    /// # Errors
    /// [`ParamError`] naming `films` for a non-physical film or wavelength, or `n` when
    /// the binder index is not above 1 (the coated internal reflectance needs a critical
    /// angle).
    pub fn with_films(self, films: &[Film], wavelength: f64) -> Result<Self, ParamError> {
        let n = self.n;
        if films.is_empty() && self.coated.is_none() {
            return Ok(self);
        }
        if films.is_empty() {
            return Ok(RadiativeTransfer {
                internal_reflectance: internal_diffuse_reflectance(n),
                escape: Arc::new(escape_table(
                    n,
                    None,
                    self.slopes,
                    self.thickness,
                    &self.phase,
                )),
                coated: None,
                cache: PathCache::default(),
                transfer: TransferCache::default(),
                ..self
            });
        }
        require_critical_angle(n)?;
        let coated = coated_surface(n, films, wavelength)?.expect("films are given");
        Ok(RadiativeTransfer {
            internal_reflectance: coated.internal_diffuse_reflectance(),
            escape: Arc::new(escape_table(
                n,
                Some(&coated),
                self.slopes,
                self.thickness,
                &self.phase,
            )),
            coated: Some(coated),
            cache: PathCache::default(),
            transfer: TransferCache::default(),
            ..self
        })
    }

    /// The pigment's phase matrix (sr⁻¹) from `k₁` to `k₂` between their s/p bases:
    /// THEORY.md Sec. 3's `P`, with the retardance `δ₀ sin θ` between its two amplitudes,
    /// the fraction `d` of each scattering depolarized (every element but `m00` scaled by
    /// `1 − d`), and the polarizance and diattenuation (the first row and column but
    /// `m00`) scaled by `π` besides. The first row and column commute with rotations of the
    /// bases' polarization, so `π` acts alike in the scattering plane and between the s/p
    /// bases; the result stays a physically realizable Mueller matrix for every
    /// `d, π ∈ [0, 1]` and `δ₀` (test `pigment_phase_matrix_is_physically_realizable`).
    #[inline]
    fn phase_matrix(&self, k1: &Vec3, b1: &SpBasis, k2: &Vec3, b2: &SpBasis) -> Mueller {
        let mut p = self
            .phase
            .mueller_retarding(k1, b1, k2, b2, self.retardance);
        if self.depolarization > 0.0 {
            let m00 = p[(0, 0)];
            p *= 1.0 - self.depolarization;
            p[(0, 0)] = m00;
        }
        if self.polarizance < 1.0 {
            for j in 1..4 {
                p[(0, j)] *= self.polarizance;
                p[(j, 0)] *= self.polarizance;
            }
        }
        p
    }

    /// The first column of [`RadiativeTransfer::phase_matrix`]: what unpolarized light
    /// scatters into (the retardance does not reach it).
    #[inline]
    fn phase_column(&self, k1: &Vec3, b1: &SpBasis, k2: &Vec3, b2: &SpBasis) -> Vector4<f64> {
        let mut p = self.phase.first_column(k1, b1, k2, b2);
        let keep = (1.0 - self.depolarization) * self.polarizance;
        if keep < 1.0 {
            p[1] *= keep;
            p[2] *= keep;
        }
        p
    }

    /// The pigment's phase matrix (sr⁻¹) from the internal direction `k1` to `k2`, between
    /// their s/p bases, with this model's depolarization, polarizance and retardance.
    pub fn pigment_phase_matrix(&self, k1: &Vec3, k2: &Vec3) -> Mueller {
        self.phase_matrix(k1, &SpBasis::of(k1), k2, &SpBasis::of(k2))
    }

    /// The binder index.
    pub fn index(&self) -> f64 {
        self.n
    }

    /// The surface coated with films, if it is.
    pub fn coated(&self) -> Option<&Interface> {
        self.coated.as_ref()
    }

    /// The Mueller transmittance of a crossing of the surface between the global s/p bases
    /// of `k1` (basis `b1`) and `k2` (`b2`), in the direction light travels, through the
    /// facet `normal` met at local cosines `cos_air` and `cos_binder` (THEORY.md Sec. 9
    /// steps 2–3): real amplitudes for the bare surface, the coated complex ones with films.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(super) fn crossing(
        &self,
        k1: &Vec3,
        b1: &SpBasis,
        k2: &Vec3,
        b2: &SpBasis,
        normal: &Vec3,
        cos_air: f64,
        cos_binder: f64,
    ) -> Mueller {
        match &self.coated {
            None => {
                let (a_s, a_p) = RealInterface::new(self.n).power_transmission(cos_air, cos_binder);
                mueller_of_real_jones(&crossing_jones(k1, b1, k2, b2, normal, a_s, a_p))
            }
            Some(coated) => {
                let (a_s, a_p) = coated.power_transmission(cos_air, cos_binder);
                mueller_of_jones(&facet_jones(k1, b1, k2, b2, normal, a_s, a_p))
            }
        }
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

    /// The same model with depolarized paths traced in three dimensions up to another
    /// order (default: where the azimuthal memory falls below [`AZIMUTH_MEMORY`]), for
    /// measuring what tracing them in depth alone neglects; `u32::MAX`: never in depth
    /// alone.
    pub fn with_azimuth_orders(&self, orders: u32) -> Self {
        RadiativeTransfer {
            azimuth_orders: orders,
            ..self.clone()
        }
    }

    /// The same model with the excursions of its walks beneath the deep plane traced step
    /// by step (`false`) rather than drawn from the half-space's return (the default), for
    /// measuring what the return neglects.
    pub fn with_deep_return(&self, on: bool) -> Self {
        RadiativeTransfer {
            deep: if on {
                deep_return(&self.phase, self.albedo, self.thickness)
            } else {
                None
            },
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

    /// Whether the light left after the traced orders certainly escapes (a lossless medium
    /// beneath a surface whose films absorb nothing), so that the tail is emitted rather
    /// than dropped.
    fn lossless(&self) -> bool {
        self.albedo == 1.0
            && (self.thickness.is_infinite() || self.substrate == 1.0)
            && self.coated.as_ref().map_or(true, |c| match c {
                Interface::Coated(coating) => coating.is_lossless(),
                Interface::Bare { k, .. } => *k == 0.0,
            })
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
            return Facets::Rough(FacetDrawer::independent(visible));
        }
        let mut words = key.to_vec();
        words.push(0x50b0_1000 + exit as u64);
        let points = self.samples.div_ceil(REPLICATES);
        Facets::Rough(FacetDrawer::sobol(
            visible,
            if exit { 2 } else { 0 },
            REPLICATES,
            points,
            &mut stream(&words),
        ))
    }

    /// The paths of angle of incidence `theta_i` (radians): traced, or taken from the
    /// cache of the angles traced most recently.
    pub fn paths(&self, theta_i: f64) -> Arc<Paths> {
        self.cache
            .get_or_compute(theta_i.to_bits(), || self.trace_paths(theta_i))
    }
}
