//! Mueller-matrix scattering models and their incoherent sums.
//!
//! A [`Model`] is a validated, immutable value: built once (from a model file by
//! [`crate::config`], or directly), then evaluated as a pure function of the [`Geometry`]
//! with `&self`, so it can be shared across threads. Each mechanism is a [`Component`], a
//! closed set of variants dispatched by `match`.

mod facet;
mod maxwell_beard;
mod subsurface;

pub use facet::Facet;
pub use maxwell_beard::MaxwellBeard;
pub use subsurface::{Diffuse, SingleScatter};

use crate::geometry::{Geometry, Mode};
use crate::polar::{Mueller, Stokes};
use rayon::prelude::*;
use std::f64::consts::PI;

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
}

/// An ideal depolarizing Lambertian reflector: `F = ρ/π · D`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lambertian {
    reflectance: f64,
}

impl Lambertian {
    /// Reflectance `ρ ∈ [0, 1]`.
    pub fn new(reflectance: f64) -> Self {
        Lambertian { reflectance }
    }

    /// The BRDF (sr⁻¹).
    pub fn mueller(&self) -> Mueller {
        let mut m = Mueller::zeros();
        m[(0, 0)] = self.reflectance / PI;
        m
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
}

impl Component {
    /// The model-file type name.
    pub fn type_name(&self) -> &'static str {
        match self {
            Component::Facet(_) => "facet",
            Component::SingleScatter(_) => "single-scatter",
            Component::Diffuse(_) => "diffuse",
            Component::Lambertian(_) => "lambertian",
            Component::MaxwellBeard(_) => "maxwell-beard",
        }
    }

    /// Whether the component can be evaluated in `mode`.
    pub fn supports(&self, mode: Mode) -> bool {
        match self {
            Component::Facet(_) => true,
            _ => mode == Mode::Reflection,
        }
    }

    /// The estimate at one geometry in a supported mode.
    // Always inlined, so that the zero standard errors of the closed-form components cost
    // nothing where only the value is used (`Model::mueller`).
    #[inline(always)]
    pub fn estimate(&self, g: &Geometry, mode: Mode) -> Estimate {
        Estimate::exact(match self {
            Component::Facet(f) => f.mueller(g, mode),
            Component::SingleScatter(s) => s.mueller(g),
            Component::Diffuse(d) => d.mueller(g),
            Component::Lambertian(l) => l.mueller(),
            Component::MaxwellBeard(m) => m.mueller(g),
        })
    }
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
        let mut var = Mueller::zeros();
        for w in &self.components {
            let e = w.component.estimate(g, self.mode);
            value += e.value * w.weight;
            var += e.stderr.component_mul(&e.stderr) * (w.weight * w.weight);
        }
        Estimate {
            value,
            stderr: var.map(f64::sqrt),
        }
    }

    /// The Mueller-matrix BRDF (or BTDF) at one geometry.
    pub fn mueller(&self, g: &Geometry) -> Mueller {
        self.estimate(g).value
    }

    /// Estimates at many geometries, in parallel over all cores, in input order.
    pub fn estimate_many(&self, geometries: &[Geometry]) -> Vec<Estimate> {
        geometries
            .par_iter()
            .with_min_len(256)
            .map(|g| self.estimate(g))
            .collect()
    }
}
