//! Volume scattering beneath a rough interface, by Monte Carlo (THEORY.md Sec. 9).
//!
//! Light enters the binder through one facet and leaves through another (the scattering is
//! deep compared with the facet size), so for a pair of external directions the BRDF is an
//! average over the two facets a ray meets on the way in and on the way out:
//!
//! ```text
//! F_sub = E[ T₂ (V₁ + V₂) T₁ ] / (n² c₂),
//! V₁ = ω R_out P(k_i'→k_s') R_in · c₂/(c₁ + c₂),    V₂ = ρ/π · c₂ · D/(1 − ρR),
//! ```
//!
//! the facet normals `n̂₁`, `n̂₂` drawn exactly from the projected-area densities of `k_i`
//! and `k_s` ([`crate::slope::VisibleSlopes`]), `T₁`, `T₂` the Mueller transmittances through
//! them in the global s/p bases, `c₁ = |k_i'·ẑ|`, `c₂ = k_s'·ẑ`. The `c₂` of `V₁`, `V₂`
//! cancels the `1/c₂`, so a pair contributes `T₂ [ω P/(c₁+c₂) + ρ D/(π(1−ρR))] T₁ / n²`.
//!
//! # How it is computed
//!
//! * Below the critical angle every bare Fresnel transmission amplitude is real, so each
//!   crossing is a *real* 2×2 Jones matrix scaled to carry the power transmittance
//!   (amplitudes `t·sqrt(n cos ι_t / cos ι)`), the single-scattering term is the Mueller
//!   matrix of the real product `J₂ R_out diag(1, cos θ) R_in J₁`, and the six elements that
//!   need a retardance (`m03, m13, m23, m30, m31, m32`) are exactly zero.
//! * Beneath thin films (THEORY.md Sec. 14) the film follows each facet: both crossings
//!   take the coated amplitudes, complex even for lossless films, so a coated model's
//!   crossings are complex Jones matrices and its pairs fill all sixteen elements
//!   (module `coated`); `R` of the diffuse term is the coated surface's. The facets, streams and
//!   points are the bare model's.
//! * The depolarizing terms (`ρ`, and the whole phase function for `phase = "hg"`) are the
//!   outer product of the first column of `T₂` and the first row of `T₁`.
//! * The incident side (facet, refraction, `T₁`) does not depend on the scattered direction:
//!   it is drawn once per angle of incidence ([`IncidentSide`]) and shared by every
//!   scattered direction of a scan.
//! * Randomness: the incident side of `θi` is one PCG64 stream keyed by `(seed, θi)`; the
//!   exit side of each geometry one stream keyed by `(seed, θi, θs, φs)`. A geometry is
//!   evaluated start to end on one thread, so results are bit-identical whatever the
//!   number of threads, and the same whether a geometry is evaluated alone or in a scan.
//! * Variance reduction: the integrand is nearly a sum of an incident-side and an
//!   exit-side term, which quasi-random points integrate far better than independent ones
//!   — provided the map from uniforms to facets is smooth, which rejection sampling is
//!   not. So each facet is drawn from two uniforms by the rejection-free map of
//!   [`crate::slope::SmoothVisibleSlopes`] (the slope along the ray's azimuth from
//!   a per-direction table of its marginal law, the slope across it from a universal table
//!   of its conditional law) and carries the map's importance weight, which keeps every
//!   estimate exactly unbiased. The four uniforms of a pair are one point of Sobol's
//!   sequence (dimensions 0–1 the incident facet, 2–3 the exit facet), Owen-scrambled
//!   independently in each of 16 replicates; pair `i` is point `i / 16` of replicate
//!   `i mod 16`, and consecutive pairs of a replicate share one exit facet ([`FANOUT`],
//!   [`FANOUT_HG`]): the interaction of the two facets dominates what variance remains, and
//!   the incident facets cost nothing per geometry. The standard error is that of the mean
//!   of the 16 independent replicates. The nets are complete, and the estimate best, when
//!   the pairs are 16 times a power of two. In the plane of incidence each pair is also
//!   averaged with its mirror image. The streams and points come from [`crate::sampling`].
//!   [`RoughSubsurface::with_qmc`]`(false)` gives plain independent pairs (each facet
//!   exact by rejection), with the error from their sample variance.

mod coated;
mod crossing;
mod pairs;

use super::coated::{coated_surface, require_critical_angle};
use super::{Component, Estimate, Mechanism};
use crate::config::spec::range::UNIT;
use crate::config::spec::shared::{ALBEDO, FILMS, G, N, PHASE, SAMPLES, SEED, SLOPES, WEIGHT};
use crate::config::{ComponentSpec, Default, Dispersion, ParamError, ParamKind, ParamSpec, Params};
use crate::geometry::{Geometry, Mode};
use crate::phase::PhaseFunction;
use crate::polar::{
    internal_diffuse_reflectance, BasisChange, Film, Interface, Mueller, RealInterface, SpBasis,
    Stokes,
};
use crate::sampling::{Moments, StokesMoments, StreamKey};
use crate::slope::{SlopeDistribution, VisibleSlopes};
use coated::{CoatedCrossing, FullBlock};
pub(in crate::model) use crossing::crossing_jones;
use crossing::{Block, Crossing, BLOCK_INDEX};
use nalgebra::Matrix4;
use std::f64::consts::PI;

/// The largest number of facet pairs per geometry a model may ask for (the incident side
/// of each angle of incidence is held in memory, ~150 bytes a sample).
pub const MAX_SAMPLES: usize = 2_000_000;

/// The number of randomized replicates of the quasi-Monte Carlo estimate: fewer replicates
/// hold more points each, which the scrambled nets integrate better, but give a noisier
/// error estimate (15 degrees of freedom with 16).
pub(in crate::model) const REPLICATES: usize = 16;
// A power of two, so that the replicate of pair `i` is `i & (R − 1)`.
const _: () = assert!(REPLICATES.is_power_of_two());

/// With quasi-random points, the number of consecutive pairs of a replicate that share one
/// exit facet (each with its own incident facet, which costs nothing per geometry: the
/// incident side is drawn once per angle of incidence), for the polarized phase functions
/// (`rayleigh-hg`, `rayleigh`)
/// ([`FANOUT_HG`] for the depolarizing one). Once the points integrate each side well, most
/// of the remaining variance is the interaction of the two facets, which more pairs
/// integrate better, while the exit facet, its refraction and Jones matrix are most of the
/// cost of a pair: two pairs per exit facet give the smallest error for the time
/// (`examples/mc_efficiency.rs` compares the choices).
const FANOUT: usize = 2;

/// [`FANOUT`] for `phase = "hg"`, whose single scattering couples the two crossings only
/// through their intensities, so that sharing each exit facet pays up to four pairs.
const FANOUT_HG: usize = 4;

/// The tags of the model's random streams ([`StreamKey`]): the incident facets drawn by
/// rejection, the scrambles of the incident side's quasi-random points, the exit facets of
/// a geometry drawn by rejection, and (`SCRAMBLES + side`, derived from the side's key)
/// the replicates' Owen scrambles.
const INCIDENT_FACETS: u64 = 0x01c1_de47;
const INCIDENT_POINTS: u64 = 0x5f1f7;
const EXIT_FACETS: u64 = 0xe417;
const SCRAMBLES: u64 = 0x50b0_1000;

/// How the facets of the pairs are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// Independent pairs, each facet exact by rejection (THEORY.md Sec. 9 as written).
    Independent,
    /// Owen-scrambled Sobol points through the smooth weighted map of
    /// [`crate::slope::SmoothVisibleSlopes`]: the default (module docs).
    Sobol,
}

/// Single and totally diffuse volume scattering beneath a rough binder surface, by Monte
/// Carlo over the facets the light crosses (THEORY.md Sec. 9, without the direct facet
/// reflection, which is [`super::Facet`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RoughSubsurface {
    /// The rough binder surface, of real index; each facet is a piece of it. With films, it
    /// still refracts (the films do not change directions in the binder).
    surface: RealInterface,
    /// The surface coated with thin films, whose complex amplitudes replace the bare ones
    /// on every facet (THEORY.md Sec. 14); `None` without films.
    coated: Option<Interface>,
    slopes: SlopeDistribution,
    phase: PhaseFunction,
    albedo: f64,
    reflectance: f64,
    samples: usize,
    seed: u64,
    /// How the facets are drawn.
    sampling: Sampling,
    /// `ρ/(π(1 − ρR) n²)`, with `R` of THEORY.md Sec. 5.
    diffuse_factor: f64,
    /// `ω/n²`.
    single_factor: f64,
}

/// The incident side of one angle of incidence: the crossings of `samples` incident rays,
/// drawn once and shared by every scattered direction (THEORY.md Sec. 9 steps 1–2).
#[derive(Clone, Debug)]
pub struct IncidentSide {
    theta_i: f64,
    crossings: Crossings,
}

/// The incident crossings of an [`IncidentSide`], `None` where the refracted ray points up
/// (the pair contributes nothing): real Jones matrices through the bare surface, complex
/// ones through a coated surface.
#[derive(Clone, Debug)]
enum Crossings {
    Bare(Vec<Option<Crossing>>),
    Coated(Vec<Option<CoatedCrossing>>),
}

impl IncidentSide {
    /// The angle of incidence (radians) it was drawn for.
    pub fn theta_i(&self) -> f64 {
        self.theta_i
    }

    /// The number of pairs (incident rays, lost ones included).
    fn len(&self) -> usize {
        match &self.crossings {
            Crossings::Bare(c) => c.len(),
            Crossings::Coated(c) => c.len(),
        }
    }
}

/// Where each entry of a [`FullBlock`] sits in the Mueller matrix: row by row.
const FULL_INDEX: [(usize, usize); 16] = {
    let mut index = [(0, 0); 16];
    let mut k = 0;
    while k < 16 {
        index[k] = (k / 4, k % 4);
        k += 1;
    }
    index
};

/// The estimate whose mean and standard error of entry `k` belong at `index[k]`.
fn estimate_of<const K: usize>(
    mean: &[f64; K],
    se: &[f64; K],
    index: &[(usize, usize); K],
) -> Estimate {
    let mut value = Mueller::zeros();
    let mut stderr = Mueller::zeros();
    for (k, &(r, c)) in index.iter().enumerate() {
        value[(r, c)] = mean[k];
        stderr[(r, c)] = se[k];
    }
    Estimate { value, stderr }
}

/// The parameters of a [`RoughSubsurface`] (THEORY.md Sec. 9), named as in the model file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughSubsurfaceParams {
    /// The binder index `n` (real).
    pub n: f64,
    /// The slope distribution of the surface.
    pub slopes: SlopeDistribution,
    /// The pigment phase function.
    pub phase: PhaseFunction,
    /// The single-scattering albedo `ω ∈ [0, 1]`.
    pub albedo: f64,
    /// The reflectance `ρ ∈ [0, 1]` of the multiply scattering bulk.
    pub reflectance: f64,
    /// Facet pairs per geometry, `1..=`[`MAX_SAMPLES`].
    pub samples: usize,
    /// The random seed (below 2⁵³).
    pub seed: u64,
    /// How the facets are drawn.
    pub sampling: Sampling,
}

impl Mechanism for RoughSubsurface {
    const SPEC: ComponentSpec = ComponentSpec {
        type_name: "rough-subsurface",
        doc: "Monte Carlo single + diffuse volume scattering beneath the rough surface, light crossing it at two different facets (THEORY Sec. 9); add a facet component for the direct reflection",
        modes: &[Mode::Reflection],
        params: &[
            N,
            SLOPES,
            G,
            PHASE,
            ALBEDO,
            ParamSpec::new("reflectance", "reflectance rho of the multiply scattering bulk", "", ParamKind::Number(UNIT), Default::Required).dispersive(Dispersion::Scalar),
            SAMPLES.with_doc("facet-normal pairs per geometry"),
            SEED,
            ParamSpec::new("sampling", "\"quasi-random\": Owen-scrambled Sobol points in 16 replicates, most precise at 16 times a power of two samples (from 64 samples on; fewer are independent pairs); \"independent\": independent pairs, as in the paper", "", ParamKind::Choice(&["quasi-random", "independent"]), Default::Name("quasi-random")),
            FILMS,
            WEIGHT,
        ],
        build: |p| Ok(Component::RoughSubsurface(RoughSubsurface::from_params(p)?)),
    };

    fn from_params(p: &Params<'_>) -> Result<Self, ParamError> {
        RoughSubsurface::new(RoughSubsurfaceParams {
            n: p.number("n")?,
            slopes: p.slopes()?,
            phase: p.phase()?,
            albedo: p.number("albedo")?,
            reflectance: p.number("reflectance")?,
            samples: p.number("samples")? as usize,
            seed: p.number("seed")? as u64,
            sampling: match p.name("sampling")? {
                "independent" => Sampling::Independent,
                _ => Sampling::Sobol,
            },
        })?
        .with_films(&p.films()?, p.wavelength())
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

impl RoughSubsurface {
    /// The Monte Carlo model of THEORY.md Sec. 9 for a binder of real index `n` with the
    /// given surface slopes, pigment phase function and single-scattering albedo `ω`, a
    /// multiply scattering bulk of reflectance `ρ`, `samples` facet pairs per geometry and
    /// a random `seed`, each in the range of [`RoughSubsurface::SPEC`].
    ///
    /// # Errors
    /// [`ParamError`] naming the parameter that is out of range.
    pub fn new(params: RoughSubsurfaceParams) -> Result<Self, ParamError> {
        let spec = Self::SPEC;
        let RoughSubsurfaceParams {
            n,
            slopes,
            phase,
            albedo,
            reflectance,
            samples,
            seed,
            sampling,
        } = params;
        let n = spec.check("n", n)?;
        let albedo = spec.check("albedo", albedo)?;
        let reflectance = spec.check("reflectance", reflectance)?;
        spec.check("samples", samples as f64)?;
        spec.check("seed", seed as f64)?;
        let r = internal_diffuse_reflectance(n);
        Ok(RoughSubsurface {
            surface: RealInterface::new(n),
            coated: None,
            slopes,
            phase,
            albedo,
            reflectance,
            samples,
            seed,
            sampling,
            diffuse_factor: reflectance / (PI * (1.0 - reflectance * r) * n * n),
            single_factor: albedo / (n * n),
        })
    }

    /// The same model beneath the surface coated with `films` (listed as grown on the
    /// binder) at vacuum wavelength `wavelength` (µm), THEORY.md Sec. 14: every facet
    /// carries the films, so both crossings take the coated amplitudes, and the internal
    /// reflectance `R` of the diffuse bulk is that of the coated surface. Without films, the
    /// bare model.
    ///
    /// # Errors
    /// [`ParamError`] naming `films` for a non-physical film or wavelength, or `n` when
    /// the binder index is not above 1 (the coated `R` needs a critical angle).
    pub fn with_films(self, films: &[Film], wavelength: f64) -> Result<Self, ParamError> {
        let n = self.surface.n();
        if films.is_empty() && self.coated.is_none() {
            return Ok(self);
        }
        if films.is_empty() {
            let r = internal_diffuse_reflectance(n);
            return Ok(RoughSubsurface {
                coated: None,
                diffuse_factor: self.reflectance / (PI * (1.0 - self.reflectance * r) * n * n),
                ..self
            });
        }
        require_critical_angle(n)?;
        let coated = coated_surface(n, films, wavelength)?.expect("films are given");
        let r = coated.internal_diffuse_reflectance();
        Ok(RoughSubsurface {
            coated: Some(coated),
            diffuse_factor: self.reflectance / (PI * (1.0 - self.reflectance * r) * n * n),
            ..self
        })
    }

    /// The binder index.
    pub fn index(&self) -> f64 {
        self.surface.n()
    }

    /// The surface coated with films, if it is.
    pub fn coated(&self) -> Option<&Interface> {
        self.coated.as_ref()
    }

    /// The slope distribution of the surface.
    pub fn slopes(&self) -> &SlopeDistribution {
        &self.slopes
    }

    /// Facet pairs per geometry.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The random seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The same model with another seed (for independent replicates).
    pub fn with_seed(&self, seed: u64) -> Self {
        RoughSubsurface {
            seed,
            ..self.clone()
        }
    }

    /// The same model with independent pairs (`qmc = false`) or scrambled Sobol points
    /// through the smooth facet map (`qmc = true`, the default).
    pub fn with_qmc(&self, qmc: bool) -> Self {
        self.with_sampling(if qmc {
            Sampling::Sobol
        } else {
            Sampling::Independent
        })
    }

    /// The same model with another way of drawing the facets.
    pub fn with_sampling(&self, sampling: Sampling) -> Self {
        RoughSubsurface {
            sampling,
            ..self.clone()
        }
    }

    /// The same model with another number of pairs per geometry.
    pub fn with_samples(&self, samples: usize) -> Self {
        RoughSubsurface {
            samples: samples.clamp(1, MAX_SAMPLES),
            ..self.clone()
        }
    }

    /// Draws the incident side for angle of incidence `theta_i` (radians): one facet seen by
    /// `k_i` per pair, the refracted ray and its transmittance (THEORY.md Sec. 9, steps 1–2).
    pub fn incident_side(&self, theta_i: f64) -> IncidentSide {
        let k_i = Geometry {
            theta_i,
            theta_s: 0.0,
            phi_s: 0.0,
        }
        .k_incident();
        let b_i = SpBasis::of(&k_i);
        let visible = VisibleSlopes::incident(self.slopes, &k_i);
        let mut rng = StreamKey::incidence(self.seed, INCIDENT_FACETS, theta_i).stream();
        let key = StreamKey::incidence(self.seed, INCIDENT_POINTS, theta_i);
        let drawer = self.drawer(&visible, &key, 0);
        let tilts = (0..self.samples).map(|index| drawer.draw(index, &mut rng));
        let crossings = match &self.coated {
            None => Crossings::Bare(
                tilts
                    .map(|(tilt, weight)| {
                        Crossing::entering(&self.surface, tilt, weight, &k_i, &b_i)
                    })
                    .collect(),
            ),
            Some(coated) => Crossings::Coated(
                tilts
                    .map(|(tilt, weight)| {
                        CoatedCrossing::entering(&self.surface, coated, tilt, weight, &k_i, &b_i)
                    })
                    .collect(),
            ),
        };
        IncidentSide { theta_i, crossings }
    }

    /// The number of independent replicates the pairs are split into: pair `i` belongs to
    /// replicate `i mod R`.
    pub fn replicates(&self) -> usize {
        if self.uses_qmc() {
            REPLICATES
        } else {
            1
        }
    }

    /// Whether the quasi-random sampling is in effect: asked for, and with at least four
    /// pairs per replicate (below that, independent pairs, whose error needs no replicates).
    pub fn uses_qmc(&self) -> bool {
        self.sampling != Sampling::Independent && self.samples >= 4 * REPLICATES
    }

    /// The estimate at one geometry using a precomputed incident side for `g.theta_i`
    /// (see [`RoughSubsurface::incident_side`]): the mean over the pairs and the standard
    /// error of every element (zero for the six elements that are exactly zero).
    pub fn estimate_with(&self, side: &IncidentSide, g: &Geometry) -> Estimate {
        match side.crossings {
            Crossings::Bare(_) => {
                let (mean, se) = self.moments(side, g, |b| *b);
                estimate_of(&mean, &se, &BLOCK_INDEX)
            }
            Crossings::Coated(_) => {
                let (mean, se) = self.coated_moments(side, g, |b| *b);
                estimate_of(&mean, &se, &FULL_INDEX)
            }
        }
    }

    /// [`RoughSubsurface::estimate_with`] written in another polarization basis
    /// (THEORY.md Sec. 12): each pair's Mueller matrix is converted, `A F B`, before the
    /// mean and the standard errors are taken, so the errors account for the correlation
    /// of the elements that the change mixes. The change acts on `(I, Q, U)` and on `V`
    /// apart, so the six zero elements stay exactly zero.
    pub fn estimate_with_change(
        &self,
        side: &IncidentSide,
        g: &Geometry,
        change: &BasisChange,
    ) -> Estimate {
        if change.is_identity() {
            return self.estimate_with(side, g);
        }
        // A = 1 ⊕ A_QU ⊕ a_VV and B likewise (the Mueller matrices of real orthogonal
        // Jones matrices), so per pair only the Q, U rows and columns and m33 change.
        let (a, b) = (change.scattered_mueller(), change.incident_mueller());
        if let Crossings::Coated(_) = side.crossings {
            let (mean, se) = self.coated_moments(side, g, |m| {
                let f = a * Mueller::from_row_slice(m) * b;
                std::array::from_fn(|k| f[(k / 4, k % 4)])
            });
            return estimate_of(&mean, &se, &FULL_INDEX);
        }
        let a_qu = a.fixed_view::<2, 2>(1, 1).into_owned();
        let b_qu = b.fixed_view::<2, 2>(1, 1).into_owned();
        let vv = a[(3, 3)] * b[(3, 3)];
        let (mean, se) = self.moments(side, g, |m| {
            let row = nalgebra::RowVector2::new(m[1], m[2]) * b_qu;
            let col = a_qu * nalgebra::Vector2::new(m[3], m[6]);
            let qu = a_qu * nalgebra::Matrix2::new(m[4], m[5], m[7], m[8]) * b_qu;
            [
                m[0],
                row[0],
                row[1],
                col[0],
                qu[(0, 0)],
                qu[(0, 1)],
                col[1],
                qu[(1, 0)],
                qu[(1, 1)],
                vv * m[9],
            ]
        });
        estimate_of(&mean, &se, &BLOCK_INDEX)
    }

    /// The estimate at one geometry (draws the incident side itself).
    pub fn estimate(&self, g: &Geometry) -> Estimate {
        self.estimate_with(&self.incident_side(g.theta_i), g)
    }

    /// The scattered Stokes vector `F S` for incident Stokes `s_in` at one geometry and the
    /// covariance matrix of its estimate, taken over the per-pair Stokes vectors (or the
    /// replicate means) — so the correlations between the Mueller elements a component
    /// combines, and between the components, are accounted for. The standard errors are
    /// the square roots of its diagonal.
    pub fn stokes_with(
        &self,
        side: &IncidentSide,
        g: &Geometry,
        s_in: &Stokes,
    ) -> (Stokes, Matrix4<f64>) {
        let stokes = |b: &Block| {
            Stokes::new(
                b[0] * s_in[0] + b[1] * s_in[1] + b[2] * s_in[2],
                b[3] * s_in[0] + b[4] * s_in[1] + b[5] * s_in[2],
                b[6] * s_in[0] + b[7] * s_in[1] + b[8] * s_in[2],
                b[9] * s_in[3],
            )
        };
        let mut moments = StokesMoments::new(self.replicates());
        match side.crossings {
            Crossings::Bare(_) => {
                self.for_each_pair(side, g, |index, b| moments.add(index, &stokes(b)))
            }
            Crossings::Coated(_) => self.for_each_coated_pair(side, g, |index, m| {
                moments.add(index, &(Mueller::from_row_slice(m) * s_in))
            }),
        }
        moments.mean_and_covariance(side.len())
    }

    /// The mean of `f(pair)` over the pairs of a geometry and its standard error: from the
    /// per-pair spread when pairs are independent, from the spread of the replicate means
    /// when they are randomized quasi-Monte Carlo.
    fn moments<const K: usize>(
        &self,
        side: &IncidentSide,
        g: &Geometry,
        f: impl Fn(&Block) -> [f64; K],
    ) -> ([f64; K], [f64; K]) {
        let mut moments = Moments::<K>::new(self.replicates());
        self.for_each_pair(side, g, |index, b| moments.add(index, &f(b)));
        moments.mean_and_stderr(side.len())
    }

    /// [`RoughSubsurface::moments`] of a coated model, over the sixteen elements of each
    /// pair.
    fn coated_moments<const K: usize>(
        &self,
        side: &IncidentSide,
        g: &Geometry,
        f: impl Fn(&FullBlock) -> [f64; K],
    ) -> ([f64; K], [f64; K]) {
        let mut moments = Moments::<K>::new(self.replicates());
        self.for_each_coated_pair(side, g, |index, b| moments.add(index, &f(b)));
        moments.mean_and_stderr(side.len())
    }
}
