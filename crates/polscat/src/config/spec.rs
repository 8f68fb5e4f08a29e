//! What a component type says about itself: its name, meaning, modes and parameters
//! ([`ComponentSpec`]), and the parameter ranges and parameter specs that several types
//! share ([`range`], [`shared`]).
//!
//! Each component type holds its spec in its own source file, next to the constructor the
//! spec builds it with; [`super::COMPONENTS`] lists them. The same spec drives validation,
//! defaults, the ranges a fit may explore and `polscat models`.

use crate::geometry::Mode;
use crate::model::Component;

use super::Params;

/// The valid interval of a numeric parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Lower end (may be `-inf`).
    pub min: f64,
    /// Whether `min` itself is excluded.
    pub min_open: bool,
    /// Upper end (may be `inf`).
    pub max: f64,
    /// Whether `max` itself is excluded.
    pub max_open: bool,
}

impl Range {
    /// The interval from `min` to `max`, each end excluded if its `open` flag is set.
    pub const fn new(min: f64, min_open: bool, max: f64, max_open: bool) -> Self {
        Range {
            min,
            min_open,
            max,
            max_open,
        }
    }

    /// Whether `x` lies in the range.
    pub fn contains(&self, x: f64) -> bool {
        let lo = if self.min_open {
            x > self.min
        } else {
            x >= self.min
        };
        let hi = if self.max_open {
            x < self.max
        } else {
            x <= self.max
        };
        lo && hi && !x.is_nan()
    }

    /// The range written as an inequality on `key`, e.g. `-1 < g < 1` or `n > 0`.
    pub fn describe(&self, key: &str) -> String {
        // Plain decimals for ordinary bounds, exponents for the magnitude guards (1e-12, 1e6).
        let num = |x: f64| {
            if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
                format!("{x:e}")
            } else {
                format!("{x}")
            }
        };
        let lo = if self.min_open { "<" } else { "≤" };
        let hi = if self.max_open { "<" } else { "≤" };
        match (self.min.is_finite(), self.max.is_finite()) {
            (true, true) => format!("{} {lo} {key} {hi} {}", num(self.min), num(self.max)),
            (true, false) => format!(
                "{key} {} {}",
                if self.min_open { ">" } else { "≥" },
                num(self.min)
            ),
            (false, true) => format!("{key} {hi} {}", num(self.max)),
            (false, false) => format!("{key} finite"),
        }
    }
}

/// The ranges of the parameters of the component types.
///
/// Physical parameters are bounded in magnitude, far beyond any paint or metal, so that
/// every accepted model evaluates without overflow (`n³`, `1/s²`, `θn/Ω`, `1/(1 − ρR)` for
/// a lossless bulk, … stay finite).
pub mod range {
    use super::Range;

    /// `[0, 1]`: albedos and reflectances.
    pub const UNIT: Range = Range::new(0.0, false, 1.0, false);
    /// Refractive indices (real part).
    pub const INDEX: Range = Range::new(1e-3, false, 1e3, false);
    /// Extinction coefficients (imaginary part of the index).
    pub const EXTINCTION: Range = Range::new(0.0, false, 1e3, false);
    /// Weights and other non-negative multipliers.
    pub const MULTIPLIER: Range = Range::new(0.0, false, 1e6, false);
    /// The shadowing angles of the Maxwell–Beard model (radians).
    pub const SHADOW_ANGLE: Range = Range::new(1e-6, false, 1e6, false);
    /// Rms slopes.
    pub const SLOPE_RMS: Range = Range::new(1e-12, false, 1e6, false);
    /// Henyey–Greenstein asymmetries.
    pub const ASYMMETRY: Range = Range::new(-1.0, true, 1.0, true);
    /// Monte Carlo samples per geometry.
    pub const SAMPLE_COUNT: Range = Range::new(1.0, false, crate::model::MAX_SAMPLES as f64, false);
    /// Seeds: whole numbers that fit in 53 bits, so they survive a float round trip.
    pub const SEED: Range = Range::new(0.0, false, 9_007_199_254_740_992.0, false);
}

/// What values a parameter takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamKind {
    /// A real number in a range.
    Number(Range),
    /// A whole number in a range.
    Integer(Range),
    /// One of a set of names.
    Choice(&'static [&'static str]),
    /// An inline table `{ distribution = "...", rms = ... }` (see [`SLOPE_PARAMS`]).
    Slopes,
    /// An array of films `[{ n = …, k = …, thickness = … }, …]`, as grown on the binder
    /// (THEORY.md Sec. 14; `n` and `k` numbers or dispersions, see [`crate::dispersion`]).
    Films,
}

/// Whether a numeric parameter may be given as a function of the vacuum wavelength
/// (THEORY.md Sec. 14; the forms of [`crate::dispersion`]), evaluated at the model's
/// wavelength when the model is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dispersion {
    /// A number only.
    None,
    /// The real part `n` of a refractive index: a number, `{ table }` (columns
    /// `wavelength,n` or `wavelength,n,k`), `{ cauchy }` or `{ sellmeier }`.
    Index,
    /// The extinction coefficient `k` beside the key `n`: a number or a dispersion of its
    /// own, or, when absent, the `k` column of `n`'s table.
    Extinction,
    /// A colour-dependent scalar (a reflectance or an albedo): a number or
    /// `{ table }` with columns `wavelength,value`.
    Scalar,
}

impl Dispersion {
    /// The forms a key of this kind accepts besides a number, as `polscat models` lists
    /// them (`None` for a number only).
    pub fn forms(self) -> Option<&'static str> {
        match self {
            Dispersion::None => None,
            Dispersion::Index => Some(
                "{ table = \"f.csv\" } (wavelength,n or wavelength,n,k), { cauchy = [A, B, C] }, { sellmeier = { B = [...], C = [...] } }",
            ),
            Dispersion::Extinction => Some(
                "{ table = \"f.csv\" } (wavelength,value), { cauchy = [...] }, { sellmeier = {...} }; absent: the k column of n's table",
            ),
            Dispersion::Scalar => Some("{ table = \"f.csv\" } (wavelength,value)"),
        }
    }
}

/// The default of a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Default {
    /// The key must be given.
    Required,
    /// A numeric default.
    Number(f64),
    /// A name default.
    Name(&'static str),
    /// Absent means none (an empty list of films).
    Empty,
}

/// One parameter of a component type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSpec {
    /// The key in the model file.
    pub key: &'static str,
    /// What it means.
    pub doc: &'static str,
    /// Its unit (empty if dimensionless).
    pub unit: &'static str,
    /// Its values.
    pub kind: ParamKind,
    /// Its default.
    pub default: Default,
    /// Whether it may vary with wavelength.
    pub dispersion: Dispersion,
}

impl ParamSpec {
    /// A parameter spec (a `const fn`, for the spec tables).
    pub const fn new(
        key: &'static str,
        doc: &'static str,
        unit: &'static str,
        kind: ParamKind,
        default: Default,
    ) -> Self {
        ParamSpec {
            key,
            doc,
            unit,
            kind,
            default,
            dispersion: Dispersion::None,
        }
    }

    /// The same parameter accepting the wavelength-dependent forms of `dispersion`.
    pub const fn dispersive(self, dispersion: Dispersion) -> Self {
        ParamSpec { dispersion, ..self }
    }

    /// The same parameter under another description (a shared spec reused with the
    /// meaning it has for one component type).
    pub const fn with_doc(self, doc: &'static str) -> Self {
        ParamSpec { doc, ..self }
    }

    /// Checks a value of a numeric parameter against its range.
    ///
    /// # Errors
    /// [`ParamError`] naming the key, when `x` is not finite or out of range.
    ///
    /// # Panics
    /// When the parameter is not numeric (a spec table that disagrees with its caller).
    pub fn check(&self, x: f64) -> Result<f64, ParamError> {
        let (ParamKind::Number(range) | ParamKind::Integer(range)) = self.kind else {
            panic!("{} is not numeric in its spec", self.key)
        };
        let error = |what: &str| ParamError {
            key: self.key.to_string(),
            message: format!("value {x} {what}; valid: {}", range.describe(self.key)),
        };
        if !x.is_finite() {
            return Err(error("is not a finite number"));
        }
        if !range.contains(x) {
            return Err(error("is out of range"));
        }
        Ok(x)
    }
}

/// A parameter with a bad value: the key (dotted for `slopes.rms`) and what is wrong and
/// what is valid. The model-file reader adds the file and the component.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key '{key}': {message}")]
pub struct ParamError {
    /// The key.
    pub key: String,
    /// What is wrong and what is valid.
    pub message: String,
}

/// One component type: its name, meaning, the modes it supports, its parameters, and the
/// constructor that builds it from validated parameters.
#[derive(Clone, Copy, Debug)]
pub struct ComponentSpec {
    /// The `type` name.
    pub type_name: &'static str,
    /// What it models, with its THEORY.md section.
    pub doc: &'static str,
    /// The modes it can be evaluated in.
    pub modes: &'static [Mode],
    /// Its parameters (besides `type`).
    pub params: &'static [ParamSpec],
    /// Builds the component from a model file's keys, read against this spec.
    pub build: fn(&Params<'_>) -> Result<Component, ParamError>,
}

impl ComponentSpec {
    /// The spec of a parameter key.
    pub fn param(&self, key: &str) -> Option<&'static ParamSpec> {
        self.params.iter().find(|p| p.key == key)
    }

    /// Checks a value of the numeric parameter `key` against its range ([`ParamSpec::check`]).
    ///
    /// # Errors
    /// [`ParamError`] naming the key, when `x` is not finite or out of range.
    ///
    /// # Panics
    /// When the type has no numeric parameter `key`.
    pub fn check(&self, key: &str, x: f64) -> Result<f64, ParamError> {
        self.param(key)
            .unwrap_or_else(|| panic!("{} has no parameter {key}", self.type_name))
            .check(x)
    }

    /// Whether the type can be evaluated in `mode`.
    pub fn supports(&self, mode: Mode) -> bool {
        self.modes.contains(&mode)
    }
}

/// The parameter specs several component types share. A type may reuse one under its own
/// description with [`ParamSpec::with_doc`].
pub mod shared {
    use super::range::{
        ASYMMETRY, EXTINCTION, INDEX, MULTIPLIER, SAMPLE_COUNT, SEED as SEEDS, UNIT,
    };
    use super::{Default, Dispersion, ParamKind, ParamSpec};

    /// `weight`: the multiplier of the component in the incoherent sum (every type).
    pub const WEIGHT: ParamSpec = ParamSpec::new(
        "weight",
        "multiplier of this component in the incoherent sum",
        "",
        ParamKind::Number(MULTIPLIER),
        Default::Number(1.0),
    );
    /// `n`: the real refractive index of the binder.
    pub const N: ParamSpec = ParamSpec::new(
        "n",
        "refractive index of the binder (real)",
        "",
        ParamKind::Number(INDEX),
        Default::Required,
    )
    .dispersive(Dispersion::Index);
    /// `k`: the extinction coefficient beside `n`.
    pub const K: ParamSpec = ParamSpec::new(
        "k",
        "extinction coefficient",
        "",
        ParamKind::Number(EXTINCTION),
        Default::Number(0.0),
    )
    .dispersive(Dispersion::Extinction);
    /// `slopes`: the slope distribution of the exposed surface.
    pub const SLOPES: ParamSpec = ParamSpec::new(
        "slopes",
        "slope distribution of the exposed surface: { distribution, rms }",
        "",
        ParamKind::Slopes,
        Default::Required,
    );
    /// `phase`: how pigment scattering treats polarization.
    pub const PHASE: ParamSpec = ParamSpec::new(
        "phase",
        "pigment phase function: \"rayleigh-hg\" (polarized, the paper's Eq. 7), \"hg\" (depolarizing) or \"rayleigh\" (true Rayleigh scattering, 3(1 + cos²θ)/(16π), no g)",
        "",
        ParamKind::Choice(&["rayleigh-hg", "hg", "rayleigh"]),
        Default::Name("rayleigh-hg"),
    );
    /// `g`: the Henyey–Greenstein asymmetry of pigment scattering.
    pub const G: ParamSpec = ParamSpec::new(
        "g",
        "Henyey-Greenstein asymmetry <cos θ> of pigment scattering (required with phase = \"rayleigh-hg\" or \"hg\"; not allowed with \"rayleigh\")",
        "",
        ParamKind::Number(ASYMMETRY),
        Default::Required,
    );
    /// `albedo`: the single-scattering albedo of the pigment.
    pub const ALBEDO: ParamSpec = ParamSpec::new(
        "albedo",
        "single-scattering albedo of the pigment",
        "",
        ParamKind::Number(UNIT),
        Default::Number(1.0),
    )
    .dispersive(Dispersion::Scalar);
    /// `films`: thin films on the binder (THEORY.md Sec. 14).
    pub const FILMS: ParamSpec = ParamSpec::new(
        "films",
        "thin films on the binder, listed as grown on it (the first touches the binder, the last faces the air): [{ n, k, thickness }, ...], thickness in um, n and k numbers or dispersions (THEORY Sec. 14)",
        "",
        ParamKind::Films,
        Default::Empty,
    );
    /// `samples`: Monte Carlo samples per geometry.
    pub const SAMPLES: ParamSpec = ParamSpec::new(
        "samples",
        "Monte Carlo samples per geometry",
        "",
        ParamKind::Integer(SAMPLE_COUNT),
        Default::Number(5000.0),
    );
    /// `seed`: the random seed of a Monte Carlo component.
    pub const SEED: ParamSpec = ParamSpec::new(
        "seed",
        "random seed; the same seed gives the same result on any number of threads",
        "",
        ParamKind::Integer(SEEDS),
        Default::Number(1.0),
    );
}

/// The keys of the `slopes` table.
pub const SLOPE_PARAMS: &[ParamSpec] = &[
    ParamSpec::new(
        "distribution",
        "slope distribution family",
        "",
        ParamKind::Choice(&["gaussian", "exponential"]),
        Default::Required,
    ),
    ParamSpec::new(
        "rms",
        "rms slope sqrt(<tan² θn>)",
        "",
        ParamKind::Number(range::SLOPE_RMS),
        Default::Required,
    ),
];
