//! The keys of one `[[component]]` table, read against the type's [`ComponentSpec`].

use super::spec::{
    range::SLOPE_RMS, ComponentSpec, Default, Dispersion, ParamError, ParamKind, ParamSpec,
};
use super::{quoted, SLOPE_PARAMS};
use crate::dispersion::{
    films_at, parse_films, parse_index, parse_scalar, FileContext, Spectrum, ValueError,
    DEFAULT_WAVELENGTH,
};
use crate::geometry::Mode;
use crate::phase::{HenyeyGreenstein, PhaseFunction, PhaseKind};
use crate::polar::Film;
use crate::slope::{Shadowing, SlopeDistribution, SlopeFamily};

/// The parameters of one component in a model file: its table, read against its type's
/// spec, in the model's mode. A component type's `from_params` asks it for each key; every
/// value it returns is of the right type and in the key's range, or the key's default.
#[derive(Clone, Debug)]
pub struct Params<'a> {
    table: &'a toml::Table,
    spec: &'static ComponentSpec,
    mode: Mode,
    /// The vacuum wavelength the model is evaluated at, µm.
    wavelength: f64,
    /// Where the tables the component names are found.
    files: FileContext,
}

impl From<ValueError> for ParamError {
    fn from(e: ValueError) -> Self {
        ParamError {
            key: e.key,
            message: e.message,
        }
    }
}

impl<'a> Params<'a> {
    /// The keys of `table` for a component of `spec` in a model of `mode`. Keys the spec
    /// does not name are the caller's to reject.
    /// The model is evaluated at [`DEFAULT_WAVELENGTH`] with tables relative to the current
    /// directory unless [`Params::at_wavelength`] says otherwise.
    pub fn new(table: &'a toml::Table, spec: &'static ComponentSpec, mode: Mode) -> Self {
        Params {
            table,
            spec,
            mode,
            wavelength: DEFAULT_WAVELENGTH,
            files: FileContext::default(),
        }
    }

    /// The same keys for a model evaluated at vacuum wavelength `wavelength` (µm), with the
    /// tables it names found through `files`.
    pub fn at_wavelength(self, wavelength: f64, files: FileContext) -> Self {
        Params {
            wavelength,
            files,
            ..self
        }
    }

    /// The mode of the model the component is part of.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The value of `key` as written in the model file, if it is there, for a component
    /// type that gives a key a meaning beyond its spec (a name standing for "absent").
    pub fn value(&self, key: &str) -> Option<&'a toml::Value> {
        self.table.get(key)
    }

    /// The vacuum wavelength the model is evaluated at, µm.
    pub fn wavelength(&self) -> f64 {
        self.wavelength
    }

    /// The films of the `films` key at the model's wavelength (none when it is absent).
    ///
    /// # Errors
    /// [`ParamError`] naming `films`, `films[i]` or `films[i].KEY` (and the file of a
    /// table).
    pub fn films(&self) -> Result<Vec<Film>, ParamError> {
        let spec = self.spec("films");
        debug_assert_eq!(spec.kind, ParamKind::Films);
        match self.table.get(spec.key) {
            None => Ok(Vec::new()),
            Some(v) => {
                let specs = parse_films(v, spec.key, &self.files)?;
                Ok(films_at(&specs, spec.key, self.wavelength)?)
            }
        }
    }

    /// The shadowing function of the `shadowing` key.
    ///
    /// # Errors
    /// [`ParamError`] when it is not one of the choices.
    pub fn shadowing(&self) -> Result<Shadowing, ParamError> {
        let name = self.name("shadowing")?;
        Ok(Shadowing::from_name(name).expect("shadowing validated against its choices"))
    }

    /// An error about `key`, for a check a component type makes itself.
    pub fn error(&self, key: &str, message: String) -> ParamError {
        ParamError {
            key: key.to_string(),
            message,
        }
    }

    fn spec(&self, key: &str) -> &'static ParamSpec {
        self.spec.param(key).unwrap_or_else(|| {
            panic!(
                "a {} component asks only for keys of its spec, not {key}",
                self.spec.type_name
            )
        })
    }

    /// The numeric parameter `key` (a number, or a whole number for
    /// [`ParamKind::Integer`]), or its default. A key whose spec is dispersive
    /// ([`Dispersion`]) may also be a function of wavelength; it is evaluated at the
    /// model's wavelength.
    ///
    /// # Errors
    /// [`ParamError`] when it is missing and required, not a number, or out of range (at
    /// the model's wavelength), or when the wavelength lies outside its table (naming the
    /// file).
    pub fn number(&self, key: &str) -> Result<f64, ParamError> {
        let spec = self.spec(key);
        let (ParamKind::Number(range) | ParamKind::Integer(range)) = spec.kind else {
            panic!("{key} is not numeric in the spec")
        };
        if let Some(spectrum) = self.spectrum(spec)? {
            let x = spectrum.value_at(key, self.wavelength)?;
            return spec.check(x).map_err(|e| ParamError {
                message: format!(
                    "{} at the wavelength {} µm of {spectrum}",
                    e.message, self.wavelength
                ),
                ..e
            });
        }
        let x = match (self.table.get(key), spec.default) {
            (None, Default::Number(d)) => return Ok(d),
            (None, _) => {
                return Err(self.error(
                    key,
                    format!("missing (required; valid: {})", range.describe(key)),
                ))
            }
            (Some(toml::Value::Float(x)), _) if matches!(spec.kind, ParamKind::Number(_)) => *x,
            (Some(toml::Value::Integer(i)), _) => *i as f64,
            (Some(v), _) => {
                let what = if matches!(spec.kind, ParamKind::Integer(_)) {
                    "a whole number"
                } else {
                    "a number"
                };
                return Err(self.error(key, format!("expected {what}, got {} ({v})", v.type_str())));
            }
        };
        spec.check(x)
    }

    /// The function of wavelength a dispersive key is given as, when it is not a plain
    /// number: its own form, or for an extinction coefficient `k` left out, the `k` column
    /// of the table of `n`.
    fn spectrum(&self, spec: &ParamSpec) -> Result<Option<Spectrum>, ValueError> {
        let value = self.table.get(spec.key);
        let is_form = |v: Option<&toml::Value>| matches!(v, Some(toml::Value::Table(_)));
        match spec.dispersion {
            Dispersion::None => Ok(None),
            Dispersion::Index if is_form(value) => {
                let v = value.expect("a form is a value");
                Ok(Some(parse_index(v, spec.key, None, "k", &self.files)?.n))
            }
            Dispersion::Scalar if is_form(value) => {
                let v = value.expect("a form is a value");
                Ok(Some(parse_scalar(v, spec.key, &self.files)?))
            }
            Dispersion::Extinction => {
                let n = self.table.get("n");
                match (n, value) {
                    (Some(n), _) if is_form(Some(n)) => {
                        let index = parse_index(n, "n", value, spec.key, &self.files)?;
                        Ok((value.is_some() || !index.k.is_constant()).then_some(index.k))
                    }
                    (_, Some(v)) if is_form(value) => {
                        Ok(Some(parse_scalar(v, spec.key, &self.files)?))
                    }
                    _ => Ok(None),
                }
            }
            Dispersion::Index | Dispersion::Scalar => Ok(None),
        }
    }

    /// The name parameter `key` (one of its spec's choices), or its default.
    ///
    /// # Errors
    /// [`ParamError`] when it is missing and required, or not one of the choices.
    pub fn name(&self, key: &str) -> Result<&'a str, ParamError> {
        let spec = self.spec(key);
        let ParamKind::Choice(choices) = spec.kind else {
            panic!("{key} is not a choice in the spec")
        };
        match (self.table.get(key), spec.default) {
            (None, Default::Name(d)) => Ok(d),
            (None, _) => Err(self.error(
                key,
                format!("missing (required; one of {})", quoted(choices)),
            )),
            (Some(toml::Value::String(s)), _) if choices.contains(&s.as_str()) => Ok(s),
            (Some(v), _) => {
                Err(self.error(key, format!("got {v}; expected one of {}", quoted(choices))))
            }
        }
    }

    /// The slope distribution of the `slopes` table ([`SLOPE_PARAMS`]).
    ///
    /// # Errors
    /// [`ParamError`] naming `slopes` or `slopes.KEY`.
    pub fn slopes(&self) -> Result<SlopeDistribution, ParamError> {
        let t = match self.table.get("slopes") {
            None => return Err(self.error("slopes", "missing (required): slopes = { distribution = \"gaussian\" | \"exponential\", rms = ... }".into())),
            Some(toml::Value::Table(t)) => t,
            Some(v) => return Err(self.error("slopes", format!("expected a table {{ distribution, rms }}, got {}", v.type_str()))),
        };
        for k in t.keys() {
            if !SLOPE_PARAMS.iter().any(|p| p.key == k) {
                return Err(self.error(
                    &format!("slopes.{k}"),
                    "unknown key; slopes has 'distribution' and 'rms'".into(),
                ));
            }
        }
        let family = match t.get("distribution") {
            None => return Err(self.error("slopes.distribution", "missing (required; one of \"gaussian\", \"exponential\")".into())),
            Some(toml::Value::String(s)) => SlopeFamily::from_name(s).ok_or_else(|| self.error("slopes.distribution", format!("unknown distribution \"{s}\"; expected one of \"gaussian\", \"exponential\"")))?,
            Some(v) => return Err(self.error("slopes.distribution", format!("expected a string, got {}", v.type_str()))),
        };
        let rms = match t.get("rms") {
            None => {
                return Err(self.error(
                    "slopes.rms",
                    format!("missing (required; valid: {})", SLOPE_RMS.describe("rms")),
                ))
            }
            Some(toml::Value::Float(x)) => *x,
            Some(toml::Value::Integer(i)) => *i as f64,
            Some(v) => {
                return Err(self.error(
                    "slopes.rms",
                    format!("expected a number, got {}", v.type_str()),
                ))
            }
        };
        let out_of_range = || {
            self.error(
                "slopes.rms",
                format!(
                    "value {rms} is out of range; valid: {}",
                    SLOPE_RMS.describe("rms")
                ),
            )
        };
        if !SLOPE_RMS.contains(rms) {
            return Err(out_of_range());
        }
        SlopeDistribution::new(family, rms).map_err(|_| out_of_range())
    }

    /// The phase function of the keys `g` and `phase`. True Rayleigh scattering
    /// (`phase = "rayleigh"`) has no asymmetry parameter, so a `g` beside it is an error
    /// rather than silently ignored.
    ///
    /// # Errors
    /// [`ParamError`] naming `g` or `phase`.
    pub fn phase(&self) -> Result<PhaseFunction, ParamError> {
        if self.table.get("phase").and_then(|v| v.as_str()) == Some(PhaseKind::Rayleigh.name()) {
            if self.table.contains_key("g") {
                return Err(self.error(
                    "g",
                    "not allowed with phase = \"rayleigh\": true Rayleigh scattering has no asymmetry parameter (THEORY Sec. 3); remove g, or use phase = \"rayleigh-hg\" for Rayleigh polarization with a Henyey-Greenstein intensity".into(),
                ));
            }
            return Ok(PhaseFunction::rayleigh());
        }
        let hg = HenyeyGreenstein::new(self.number("g")?).expect("g validated against its range");
        let kind =
            PhaseKind::from_name(self.name("phase")?).expect("phase validated against its choices");
        Ok(PhaseFunction { hg, kind })
    }
}
