//! Mueller-matrix scattering models and their incoherent sums.
//!
//! A [`Model`] is a validated, immutable value: built once (from a model file by
//! [`crate::config`], or directly), then evaluated as a pure function of the [`Geometry`]
//! with `&self`, so it can be shared across threads. Each mechanism is a [`Component`], a
//! closed set of variants dispatched by `match`; each variant's type implements
//! [`Mechanism`]: its model-file spec, its validated constructor and its evaluation.

pub mod coated;
mod facet;
mod lambertian;
mod maxwell_beard;
mod radiative_transfer;
mod rough_subsurface;
mod subsurface;

pub use facet::Facet;
pub use lambertian::Lambertian;
pub use maxwell_beard::MaxwellBeard;
pub use radiative_transfer::{
    flight_escape, Incidence, Method, Paths, RadiativeTransfer, RadiativeTransferParams,
    FACET_NODES, MAX_PATHS, POLARIZED_ORDERS, TRACED_ORDERS,
};
pub use rough_subsurface::{
    IncidentSide, RoughSubsurface, RoughSubsurfaceParams, Sampling, MAX_SAMPLES,
};
pub use subsurface::{Diffuse, SingleScatter};

use crate::config::{ComponentSpec, ParamError, Params};
use crate::geometry::{Geometry, Mode};
use crate::polar::{Basis, BasisChange, BasisRowError, Mueller, Stokes};
use rayon::prelude::*;

/// An estimate of a Mueller-matrix BRDF with the standard error of each element (zero for
/// closed-form models).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The Mueller-matrix BRDF or BTDF (sr⁻¹).
    pub value: Mueller,
    /// The standard error of each element (sr⁻¹).
    pub stderr: Mueller,
}

impl Estimate {
    /// An exact value.
    pub fn exact(value: Mueller) -> Self {
        Estimate {
            value,
            stderr: Mueller::zeros(),
        }
    }

    /// The scattered Stokes vector `F·S` for incident light `s_in` (THEORY.md Sec. 2), with
    /// its standard error, the elements of `F` taken as independent:
    /// `se_r = sqrt(Σ_c (se_rc · s_c)²)`.
    pub fn stokes(&self, s_in: &Stokes) -> (Stokes, Stokes) {
        let s = self.value * s_in;
        let var = self.stderr.component_mul(&self.stderr) * s_in.component_mul(s_in);
        (s, var.map(f64::sqrt))
    }

    /// [`Estimate::stokes`] as a [`StokesEstimate`], whose covariance is then diagonal (the
    /// elements of `F` taken as independent). Monte Carlo models give the full covariance
    /// through [`Model::stokes_many`].
    pub fn stokes_estimate(&self, s_in: &Stokes) -> StokesEstimate {
        let (value, stderr) = self.stokes(s_in);
        StokesEstimate {
            value,
            stderr,
            covariance: Mueller::from_diagonal(&stderr.component_mul(&stderr)),
        }
    }
}

/// What every component type is: a model-file spec, a constructor from the validated
/// keys of a model file, and a Mueller-matrix BRDF (or BTDF) evaluated with `&self`.
///
/// Adding a component type: its file in `model/` with the type, its `SPEC` (a
/// [`ComponentSpec`] whose `build` calls [`Mechanism::from_params`]) and this impl; a
/// variant of [`Component`] and its line in `dispatch!` (model/mod.rs); its `SPEC` in
/// [`crate::config::COMPONENTS`].
pub trait Mechanism: Sized {
    /// The type's model-file name, meaning, modes and parameters.
    const SPEC: ComponentSpec;

    /// The component of a model file's keys, read against [`Mechanism::SPEC`] (in the
    /// order of the spec, so that the first bad key is the one reported).
    ///
    /// # Errors
    /// [`ParamError`] naming the key that is missing, of the wrong type, out of range or
    /// not allowed in the model's mode.
    fn from_params(params: &Params<'_>) -> Result<Self, ParamError>;

    /// The Mueller-matrix BRDF or BTDF (sr⁻¹) at one geometry in a supported mode: the
    /// exact value, or for a Monte Carlo component the value of its estimate.
    fn evaluate(&self, g: &Geometry, mode: Mode) -> Mueller;

    /// [`Mechanism::evaluate`] with the standard error of each element (zero for
    /// closed-form components).
    #[inline(always)]
    fn estimate_in(&self, g: &Geometry, mode: Mode) -> Estimate {
        Estimate::exact(self.evaluate(g, mode))
    }

    /// Whether the component is a Monte Carlo estimate (so evaluation may take a while and
    /// carries standard errors).
    fn is_monte_carlo(&self) -> bool {
        false
    }

    /// [`Mechanism::SPEC`], as a reference that lives as long as the program.
    fn spec(&self) -> &'static ComponentSpec {
        const { &Self::SPEC }
    }
}

/// One scattering mechanism.
#[derive(Clone, Debug, PartialEq)]
pub enum Component {
    /// Facet reflection or transmission by the rough exposed surface.
    Facet(Facet),
    /// Single volume scattering beneath a smooth surface.
    SingleScatter(SingleScatter),
    /// Totally diffuse volume scattering beneath a smooth surface.
    Diffuse(Diffuse),
    /// Ideal depolarizing Lambertian reflector.
    Lambertian(Lambertian),
    /// The Maxwell–Beard engineering model.
    MaxwellBeard(MaxwellBeard),
    /// Volume scattering beneath the rough surface, by Monte Carlo (THEORY.md Sec. 9).
    RoughSubsurface(RoughSubsurface),
    /// Polarized multiple scattering beneath the surface, by Monte Carlo (THEORY.md
    /// Sec. 13).
    RadiativeTransfer(RadiativeTransfer),
}

/// `dispatch!(component, c => expr)`: `expr` with `c` bound to the [`Mechanism`] inside a
/// [`Component`], whatever its variant.
macro_rules! dispatch {
    ($component:expr, $c:ident => $body:expr) => {
        match $component {
            Component::Facet($c) => $body,
            Component::SingleScatter($c) => $body,
            Component::Diffuse($c) => $body,
            Component::Lambertian($c) => $body,
            Component::MaxwellBeard($c) => $body,
            Component::RoughSubsurface($c) => $body,
            Component::RadiativeTransfer($c) => $body,
        }
    };
}

impl Component {
    /// The spec of the component's type.
    pub fn spec(&self) -> &'static ComponentSpec {
        dispatch!(self, c => c.spec())
    }

    /// The model-file type name.
    pub fn type_name(&self) -> &'static str {
        self.spec().type_name
    }

    /// Whether the component can be evaluated in `mode`.
    pub fn supports(&self, mode: Mode) -> bool {
        self.spec().supports(mode)
    }

    /// Whether the component is a Monte Carlo estimate.
    pub fn is_monte_carlo(&self) -> bool {
        dispatch!(self, c => c.is_monte_carlo())
    }

    /// Whether the geometries of one angle of incidence share work of this component
    /// ([`Component::prepare`]): the Monte Carlo components, and radiative transfer by
    /// adding–doubling.
    pub fn shares_work(&self) -> bool {
        self.is_monte_carlo() || matches!(self, Component::RadiativeTransfer(_))
    }

    /// The Mueller matrix (sr⁻¹) at one geometry in a supported mode: the exact value, or
    /// for a Monte Carlo component its estimate.
    #[inline]
    pub fn mueller(&self, g: &Geometry, mode: Mode) -> Mueller {
        dispatch!(self, c => c.evaluate(g, mode))
    }

    /// The estimate at one geometry in a supported mode.
    // Always inlined, so that the zero standard errors of the closed-form components cost
    // nothing where only the value is used (`Model::mueller`).
    #[inline(always)]
    pub fn estimate(&self, g: &Geometry, mode: Mode) -> Estimate {
        dispatch!(self, c => c.estimate_in(g, mode))
    }

    /// The work of a Monte Carlo component that every geometry of one angle of incidence
    /// shares (its incident side), `None` for closed-form components.
    pub fn prepare(&self, theta_i: f64) -> Option<Prepared> {
        match self {
            Component::RoughSubsurface(r) => Some(Prepared::Facets(r.incident_side(theta_i))),
            Component::RadiativeTransfer(r) => Some(match r.method() {
                Method::MonteCarlo => Prepared::Paths(r.paths(theta_i)),
                Method::AddingDoubling => Prepared::Transfer(r.incidence(theta_i)),
            }),
            _ => None,
        }
    }

    /// The estimate at one geometry using the shared work `prepared` for its angle of
    /// incidence, if that work is of this component's kind.
    pub fn estimate_with(&self, prepared: Option<&Prepared>, g: &Geometry, mode: Mode) -> Estimate {
        match (self, prepared) {
            (Component::RoughSubsurface(r), Some(Prepared::Facets(side))) => {
                r.estimate_with(side, g)
            }
            (Component::RadiativeTransfer(r), Some(Prepared::Paths(paths))) => {
                r.estimate_with(paths, g)
            }
            (Component::RadiativeTransfer(r), Some(Prepared::Transfer(incidence))) => {
                r.estimate_with_incidence(incidence, g)
            }
            _ => self.estimate(g, mode),
        }
    }

    /// The scattered Stokes vector for incident `s_in` and the covariance of its estimate,
    /// using the shared work `prepared` as [`Component::estimate_with`]. A Monte Carlo
    /// component with its prepared work takes the error over its per-sample Stokes
    /// vectors; otherwise the elements are taken as independent (exact for closed-form
    /// components, whose covariance is zero).
    pub fn stokes_with(
        &self,
        prepared: Option<&Prepared>,
        g: &Geometry,
        mode: Mode,
        s_in: &Stokes,
    ) -> (Stokes, Mueller) {
        match (self, prepared) {
            (Component::RoughSubsurface(r), Some(Prepared::Facets(side))) => {
                r.stokes_with(side, g, s_in)
            }
            (Component::RadiativeTransfer(r), Some(Prepared::Paths(paths))) => {
                r.stokes_with(paths, g, s_in)
            }
            _ => {
                let e = self.estimate(g, mode).stokes_estimate(s_in);
                (e.value, e.covariance)
            }
        }
    }
}

/// The work a Monte Carlo component shares between the geometries of one angle of
/// incidence.
#[derive(Clone, Debug)]
pub enum Prepared {
    /// The incident facets of `rough-subsurface`.
    Facets(IncidentSide),
    /// The incident paths of `radiative-transfer`.
    Paths(std::sync::Arc<Paths>),
    /// The upwelling radiance of `radiative-transfer` solved by adding–doubling.
    Transfer(std::sync::Arc<Incidence>),
}

/// A component with its incoherent weight.
#[derive(Clone, Debug, PartialEq)]
pub struct Weighted {
    /// Multiplier `w ≥ 0`.
    pub weight: f64,
    /// The mechanism.
    pub component: Component,
}

/// The error of assembling a model from components.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// No components.
    #[error("a model needs at least one component")]
    Empty,
    /// A component that cannot be evaluated in the model's mode.
    #[error("component[{index}] ({type_name}) does not support mode = \"{mode}\"")]
    UnsupportedMode {
        /// 0-based index.
        index: usize,
        /// Component type.
        type_name: &'static str,
        /// The model's mode.
        mode: Mode,
    },
}

/// An incoherent, weighted sum of components in one mode: `F = Σ w_k F_k`
/// (THEORY.md Sec. 10).
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    mode: Mode,
    components: Vec<Weighted>,
}

impl Model {
    /// A model of the given components, each checked to support `mode`.
    ///
    /// # Errors
    /// [`ModelError`] when there is no component or one does not support the mode.
    pub fn new(mode: Mode, components: Vec<Weighted>) -> Result<Self, ModelError> {
        if components.is_empty() {
            return Err(ModelError::Empty);
        }
        for (index, w) in components.iter().enumerate() {
            if !w.component.supports(mode) {
                return Err(ModelError::UnsupportedMode {
                    index,
                    type_name: w.component.type_name(),
                    mode,
                });
            }
        }
        Ok(Model { mode, components })
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The weighted components.
    pub fn components(&self) -> &[Weighted] {
        &self.components
    }

    /// The Mueller-matrix BRDF (or BTDF) at one geometry, with standard errors that add in
    /// quadrature across components.
    pub fn estimate(&self, g: &Geometry) -> Estimate {
        let mut value = Mueller::zeros();
        // Closed-form components are exact; the variance (and its 16 square roots) is
        // only formed once a component reports a non-zero standard error.
        let mut var: Option<Mueller> = None;
        for w in &self.components {
            let e = w.component.estimate(g, self.mode);
            value += e.value * w.weight;
            if e.stderr != Mueller::zeros() {
                *var.get_or_insert_with(Mueller::zeros) +=
                    e.stderr.component_mul(&e.stderr) * (w.weight * w.weight);
            }
        }
        Estimate {
            value,
            stderr: var.map_or_else(Mueller::zeros, |v| v.map(f64::sqrt)),
        }
    }

    /// The Mueller-matrix BRDF (or BTDF) at one geometry.
    #[inline]
    pub fn mueller(&self, g: &Geometry) -> Mueller {
        match self.components.as_slice() {
            [one] => {
                let mut m = one.component.mueller(g, self.mode);
                // A single component usually has weight 1; scaling in place lets the
                // component write straight into the result.
                if one.weight != 1.0 {
                    m *= one.weight;
                }
                m
            }
            _ => self.estimate(g).value,
        }
    }

    /// Estimates at many geometries, in parallel over all cores, in input order.
    pub fn estimate_many(&self, geometries: &[Geometry]) -> Vec<Estimate> {
        self.estimate_many_with_progress(geometries, &|_| {})
    }

    /// Whether any component is a Monte Carlo estimate (so evaluation may take a while and
    /// carries standard errors).
    pub fn is_monte_carlo(&self) -> bool {
        self.components.iter().any(|w| w.component.is_monte_carlo())
    }

    /// Whether any component shares work between the geometries of one angle of incidence
    /// ([`Component::shares_work`]).
    pub fn shares_work(&self) -> bool {
        self.components.iter().any(|w| w.component.shares_work())
    }

    /// [`Model::estimate_many`], calling `progress(k)` each time `k` more geometries are
    /// done (from any thread; the counts add up to `geometries.len()`), for a front end's
    /// progress display.
    ///
    /// Work shared by a scan is done once: the incident side of each Monte Carlo
    /// component is drawn once per distinct angle of incidence. Results do not depend on
    /// the number of threads.
    pub fn estimate_many_with_progress(
        &self,
        geometries: &[Geometry],
        progress: &(dyn Fn(usize) + Sync),
    ) -> Vec<Estimate> {
        if !self.shares_work() {
            let out = geometries
                .par_iter()
                .with_min_len(256)
                .map(|g| self.estimate(g))
                .collect();
            progress(geometries.len());
            return out;
        }
        let none = BasisChange::identity();
        self.map_prepared(geometries, |_, g, prepared| {
            let e = self.estimate_prepared(g, prepared, &none);
            progress(1);
            e
        })
    }

    /// [`Model::estimate_many_with_progress`] written in the polarization basis `basis`
    /// (THEORY.md Sec. 12). Monte Carlo components convert each sample before taking the
    /// standard errors ([`RoughSubsurface::estimate_with_change`]), so their errors are
    /// exact; closed-form components have none. For [`Basis::Psps`] the result is that of
    /// [`Model::estimate_many_with_progress`] bit for bit.
    ///
    /// # Errors
    /// The first geometry at which `basis` is undefined, before anything is evaluated.
    pub fn estimate_many_in(
        &self,
        geometries: &[Geometry],
        basis: Basis,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Vec<Estimate>, BasisRowError> {
        if basis == Basis::Psps {
            return Ok(self.estimate_many_with_progress(geometries, progress));
        }
        let changes = basis.changes(geometries, self.mode)?;
        Ok(self.estimate_many_changed(geometries, &changes, progress))
    }

    /// The estimate at each geometry in the basis of the change given for it (one per
    /// geometry, as [`Basis::change`] makes them; rows of a data file may each have their
    /// own basis). Exact errors as in [`Model::estimate_many_in`]; where every change is
    /// the identity, the result is that of [`Model::estimate_many_with_progress`].
    ///
    /// # Panics
    /// If `changes` and `geometries` differ in length.
    pub fn estimate_many_changed(
        &self,
        geometries: &[Geometry],
        changes: &[BasisChange],
        progress: &(dyn Fn(usize) + Sync),
    ) -> Vec<Estimate> {
        assert_eq!(geometries.len(), changes.len(), "one change per geometry");
        if changes.iter().all(BasisChange::is_identity) {
            return self.estimate_many_with_progress(geometries, progress);
        }
        if !self.shares_work() {
            let out = geometries
                .par_iter()
                .zip(changes)
                .with_min_len(256)
                .map(|(g, change)| change.estimate(&self.estimate(g)))
                .collect();
            progress(geometries.len());
            return out;
        }
        self.map_prepared(geometries, |i, g, prepared| {
            let e = self.estimate_prepared(g, prepared, &changes[i]);
            progress(1);
            e
        })
    }

    /// Evaluates `f(index, geometry, prepared)` at every geometry, in parallel, in input
    /// order, with the incident sides of the Monte Carlo components drawn for its angle of
    /// incidence. Geometries are taken in groups of at most [`THETA_GROUP`] distinct angles of incidence, so memory
    /// stays bounded for geometry files with many of them.
    fn map_prepared<T: Send>(
        &self,
        geometries: &[Geometry],
        f: impl Fn(usize, &Geometry, &Batch) -> T + Sync,
    ) -> Vec<T> {
        let mut order: Vec<usize> = (0..geometries.len()).collect();
        order.sort_by_key(|&i| geometries[i].theta_i.to_bits());
        let mut out: Vec<Option<T>> = (0..geometries.len()).map(|_| None).collect();
        let mut start = 0;
        while start < order.len() {
            // Extend the group until it holds THETA_GROUP distinct angles of incidence.
            let mut end = start;
            let mut distinct = 0;
            let mut last = None;
            while end < order.len() {
                let bits = geometries[order[end]].theta_i.to_bits();
                if last != Some(bits) {
                    if distinct == THETA_GROUP {
                        break;
                    }
                    distinct += 1;
                    last = Some(bits);
                }
                end += 1;
            }
            let group: Vec<Geometry> = order[start..end].iter().map(|&i| geometries[i]).collect();
            let prepared = self.prepare(&group);
            let results: Vec<T> = order[start..end]
                .par_iter()
                .zip(&group)
                .with_max_len(1)
                .map(|(&i, g)| f(i, g, &prepared))
                .collect();
            for (&i, r) in order[start..end].iter().zip(results) {
                out[i] = Some(r);
            }
            start = end;
        }
        out.into_iter()
            .map(|r| r.expect("every geometry is in one group"))
            .collect()
    }

    /// The scattered Stokes vectors `F S_in` at many geometries, in input order, with the
    /// standard error of each Stokes component and their covariance. For Monte Carlo components the error is
    /// taken over the per-pair Stokes vectors, so it accounts for the correlation of the
    /// Mueller elements that a component combines (which adding the elements' errors in
    /// quadrature would not). `progress` as in [`Model::estimate_many_with_progress`].
    pub fn stokes_many(
        &self,
        geometries: &[Geometry],
        s_in: &Stokes,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Vec<StokesEstimate> {
        self.stokes_each(geometries, |_| *s_in, progress)
    }

    /// [`Model::stokes_many`] in the polarization basis `basis` (THEORY.md Sec. 12): the
    /// incident state `s_in` is given in `basis`, and the scattered Stokes vectors and their
    /// covariances are written in it (exactly: `S' = A S`, `Σ' = A Σ Aᵀ`). For
    /// [`Basis::Psps`] the result is that of [`Model::stokes_many`] bit for bit.
    ///
    /// # Errors
    /// The first geometry at which `basis` is undefined, before anything is evaluated.
    pub fn stokes_many_in(
        &self,
        geometries: &[Geometry],
        s_in: &Stokes,
        basis: Basis,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Vec<StokesEstimate>, BasisRowError> {
        if basis == Basis::Psps {
            return Ok(self.stokes_many(geometries, s_in, progress));
        }
        let changes = basis.changes(geometries, self.mode)?;
        let out = self.stokes_each(geometries, |i| changes[i].incident_stokes(s_in), progress);
        Ok(out
            .iter()
            .zip(&changes)
            .map(|(e, change)| change.stokes_estimate(e))
            .collect())
    }

    /// [`Model::stokes_many`] with the incident state `s_in(index)` of each geometry.
    fn stokes_each(
        &self,
        geometries: &[Geometry],
        s_in: impl Fn(usize) -> Stokes + Sync,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Vec<StokesEstimate> {
        let mc = self.shares_work();
        let stokes_at = |g: &Geometry, prepared: &Batch, s_in: &Stokes| {
            let mut value = Stokes::zeros();
            let mut covariance = Mueller::zeros();
            for (index, w) in self.components.iter().enumerate() {
                let (s, cov) =
                    w.component
                        .stokes_with(prepared.side(index, g.theta_i), g, self.mode, s_in);
                value += s * w.weight;
                // Components draw from independent streams: covariances add.
                covariance += cov * (w.weight * w.weight);
            }
            StokesEstimate {
                value,
                stderr: covariance.diagonal().map(|v| v.max(0.0).sqrt()),
                covariance,
            }
        };
        if mc {
            return self.map_prepared(geometries, |i, g, prepared| {
                let s = stokes_at(g, prepared, &s_in(i));
                progress(1);
                s
            });
        }
        let none = Batch { sides: Vec::new() };
        let out = geometries
            .par_iter()
            .enumerate()
            .with_min_len(256)
            .map(|(i, g)| stokes_at(g, &none, &s_in(i)))
            .collect();
        progress(geometries.len());
        out
    }

    /// Draws, for every Monte Carlo component, the incident side of each distinct angle of
    /// incidence among `geometries`.
    fn prepare(&self, geometries: &[Geometry]) -> Batch {
        let mut thetas: Vec<u64> = geometries.iter().map(|g| g.theta_i.to_bits()).collect();
        thetas.sort_unstable();
        thetas.dedup();
        let sides = self
            .components
            .iter()
            .map(|w| {
                if !w.component.shares_work() {
                    return Vec::new();
                }
                thetas
                    .par_iter()
                    .filter_map(|&t| Some((t, w.component.prepare(f64::from_bits(t))?)))
                    .collect()
            })
            .collect();
        Batch { sides }
    }

    /// The estimate at `g` in the basis of `change`, with the shared work `prepared`.
    fn estimate_prepared(&self, g: &Geometry, prepared: &Batch, change: &BasisChange) -> Estimate {
        let mut value = Mueller::zeros();
        let mut var = Mueller::zeros();
        for (index, w) in self.components.iter().enumerate() {
            let side = prepared.side(index, g.theta_i);
            let e = match (&w.component, side) {
                // Each pair converted before the spread is taken: exact errors.
                (Component::RoughSubsurface(r), Some(Prepared::Facets(side))) => {
                    r.estimate_with_change(side, g, change)
                }
                (c, side) if change.is_identity() => c.estimate_with(side, g, self.mode),
                (c, side) => change.estimate(&c.estimate_with(side, g, self.mode)),
            };
            value += e.value * w.weight;
            var += e.stderr.component_mul(&e.stderr) * (w.weight * w.weight);
        }
        Estimate {
            value,
            stderr: var.map(f64::sqrt),
        }
    }
}

/// The largest number of distinct angles of incidence whose Monte Carlo incident sides
/// are held in memory at once.
pub const THETA_GROUP: usize = 32;

/// A scattered Stokes vector with the standard error of each component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StokesEstimate {
    /// `F S_in` (Stokes radiance per unit incident irradiance, sr⁻¹).
    pub value: Stokes,
    /// The standard error of each component (sr⁻¹).
    pub stderr: Stokes,
    /// The covariance matrix of the estimate of `(I, Q, U, V)` (sr⁻²); zero for
    /// closed-form models. [`crate::PolarizationParameters::stderr_with_covariance`] turns
    /// it into errors of the polarization parameters.
    pub covariance: Mueller,
}

/// The shared work of the Monte Carlo components drawn once for a batch of geometries: per
/// component, sorted by the bits of `θi`.
struct Batch {
    sides: Vec<Vec<(u64, Prepared)>>,
}

impl Batch {
    fn side(&self, component: usize, theta_i: f64) -> Option<&Prepared> {
        let list = self.sides.get(component)?;
        let bits = theta_i.to_bits();
        list.binary_search_by_key(&bits, |(t, _)| *t)
            .ok()
            .map(|i| &list[i].1)
    }
}
