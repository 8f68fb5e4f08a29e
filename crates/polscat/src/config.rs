//! The model-file schema (TOML), validated on load.
//!
//! A model file has an optional top-level `mode` (`"reflection"`, the default, or
//! `"transmission"`) and one or more `[[component]]` tables, each with a `type` and the
//! parameters of that type. Every component type and its parameters are described by a
//! [`ComponentSpec`] in [`COMPONENTS`]: the same table drives validation, defaults, the
//! ranges a fit may explore, and `polscat models`, so they cannot drift apart.
//!
//! Errors name the file, the component (index and type) and the key, with the valid range.

use crate::dispersion::{parse_wavelength, FileContext, DEFAULT_WAVELENGTH};
use crate::geometry::Mode;
use crate::model::{
    Diffuse, Facet, Lambertian, MaxwellBeard, Mechanism, Model, ModelError, RadiativeTransfer,
    RoughSubsurface, SingleScatter, Weighted,
};
use std::fmt;
use std::path::Path;

mod reader;
pub mod spec;

pub use reader::Params;
pub use spec::{
    ComponentSpec, Default, Dispersion, ParamError, ParamKind, ParamSpec, Range, SLOPE_PARAMS,
};

/// Every component type a model file may use, in the order `polscat models` lists them:
/// the registry. Each type's spec lives in its own source file (`model/*.rs`) beside the
/// constructor it builds the type with.
pub const COMPONENTS: &[ComponentSpec] = &[
    Facet::SPEC,
    SingleScatter::SPEC,
    Diffuse::SPEC,
    Lambertian::SPEC,
    MaxwellBeard::SPEC,
    RoughSubsurface::SPEC,
    RadiativeTransfer::SPEC,
];

/// The spec of a component type name.
pub fn component_spec(type_name: &str) -> Option<&'static ComponentSpec> {
    COMPONENTS.iter().find(|c| c.type_name == type_name)
}

/// Where in a model file a problem is.
#[derive(Clone, Debug, PartialEq)]
pub enum Location {
    /// A top-level key.
    Top,
    /// A key of component `index` (of `type_name`, if known).
    Component {
        /// 0-based index in file order.
        index: usize,
        /// Its type, once known.
        type_name: Option<String>,
    },
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Top => write!(f, "top level"),
            Location::Component {
                index,
                type_name: Some(t),
            } => write!(f, "component[{index}] ({t})"),
            Location::Component {
                index,
                type_name: None,
            } => write!(f, "component[{index}]"),
        }
    }
}

/// The error of reading a model file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{origin}: cannot read the model file: {message}")]
    Read {
        /// File name.
        origin: String,
        /// The system's reason.
        message: String,
    },
    /// Not TOML.
    #[error("{origin}: not valid TOML: {message}")]
    Syntax {
        /// File name.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A key is missing, unknown, of the wrong type or out of range.
    #[error("{origin}: {location}: key '{key}': {message}")]
    Invalid {
        /// File name.
        origin: String,
        /// Component or top level.
        location: Location,
        /// The offending key (dotted for `slopes.rms`).
        key: String,
        /// What is wrong and what is valid.
        message: String,
    },
}

/// Reads and validates a model file.
///
/// # Errors
/// [`ConfigError`] naming the file, component and key.
pub fn load_model(path: &Path) -> Result<Model, ConfigError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
        origin: origin.clone(),
        message: e.to_string(),
    })?;
    parse_model(&text, &origin)
}

/// Parses and validates model-file text; `origin` names it in errors.
///
/// # Errors
/// [`ConfigError`] naming the origin, component and key.
///
/// # Examples
/// ```
/// let m = polscat::config::parse_model(
///     "[[component]]\ntype = \"lambertian\"\nreflectance = 0.5\n", "inline").unwrap();
/// assert_eq!(m.components().len(), 1);
/// let err = polscat::config::parse_model(
///     "[[component]]\ntype = \"lambertian\"\nreflectance = 1.5\n", "inline").unwrap_err();
/// assert!(err.to_string().contains("reflectance"));
/// ```
pub fn parse_model(text: &str, origin: &str) -> Result<Model, ConfigError> {
    parse_model_at(text, origin, None)
}

/// [`parse_model`] at the vacuum wavelength `wavelength` (µm) instead of the file's own
/// (`None`: the file's; see [`model_from_table_at`]).
///
/// # Errors
/// [`ConfigError`] naming the origin, component and key.
pub fn parse_model_at(
    text: &str,
    origin: &str,
    wavelength: Option<f64>,
) -> Result<Model, ConfigError> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ConfigError::Syntax {
            origin: origin.to_string(),
            message: e.message().to_string() + &line_of(text, e.span()),
        })?;
    model_from_table_at(&table, origin, wavelength)
}

/// [`load_model`] at the vacuum wavelength `wavelength` (µm) instead of the file's own
/// (`None`: the file's).
///
/// # Errors
/// [`ConfigError`] naming the file, component and key.
pub fn load_model_at(path: &Path, wavelength: Option<f64>) -> Result<Model, ConfigError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
        origin: origin.clone(),
        message: e.to_string(),
    })?;
    parse_model_at(&text, &origin, wavelength)
}

/// A model file kept as its validated table, to be built at any wavelength: the model of
/// each distinct wavelength of a geometry or data file's `wavelength` column is built
/// from it once.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSource {
    table: toml::Table,
    origin: String,
    wavelength: Option<f64>,
}

impl ModelSource {
    /// Reads a model file and validates it at its own wavelength.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file, component and key.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            origin: origin.clone(),
            message: e.to_string(),
        })?;
        Self::parse(&text, &origin)
    }

    /// Parses model-file text (`origin` names it in errors, and its directory holds the
    /// tables it names) and validates it at its own wavelength.
    ///
    /// # Errors
    /// [`ConfigError`] naming the origin, component and key.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ConfigError::Syntax {
                    origin: origin.to_string(),
                    message: e.message().to_string() + &line_of(text, e.span()),
                })?;
        Self::from_table(table, origin)
    }

    /// A parsed model table (as a model file holds), validated at its own wavelength.
    ///
    /// # Errors
    /// [`ConfigError`] naming the origin, component and key.
    pub fn from_table(table: toml::Table, origin: &str) -> Result<Self, ConfigError> {
        model_from_table(&table, origin)?;
        Ok(ModelSource {
            table,
            origin: origin.to_string(),
            wavelength: None,
        })
    }

    /// The same model evaluated at `wavelength` (µm) instead of the file's own, where a
    /// row does not give one (`None`: the file's), validated there.
    ///
    /// # Errors
    /// [`ConfigError`] for a wavelength out of range or outside a table the model names.
    pub fn with_wavelength(mut self, wavelength: Option<f64>) -> Result<Self, ConfigError> {
        self.wavelength = wavelength;
        if wavelength.is_some() {
            self.model()?;
        }
        Ok(self)
    }

    /// The name of the model file in errors.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The model at its wavelength ([`ModelSource::with_wavelength`], or the file's).
    ///
    /// # Errors
    /// [`ConfigError`] (none in practice: the source was validated there).
    pub fn model(&self) -> Result<Model, ConfigError> {
        self.model_at(None)
    }

    /// The model at the vacuum wavelength of a row (µm; `None`: the source's own).
    ///
    /// # Errors
    /// [`ConfigError`] for a wavelength out of range or outside a table the model names
    /// (naming the file, the component and the key).
    pub fn model_at(&self, wavelength: Option<f64>) -> Result<Model, ConfigError> {
        model_from_table_at(&self.table, &self.origin, wavelength.or(self.wavelength))
    }
}

fn line_of(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(s) => format!(
            " (line {})",
            text[..s.start.min(text.len())].matches('\n').count() + 1
        ),
        None => String::new(),
    }
}

/// Builds a validated model from a parsed TOML table (as a model file holds), at the
/// file's `wavelength`.
///
/// # Errors
/// [`ConfigError`] naming the origin, component and key.
pub fn model_from_table(table: &toml::Table, origin: &str) -> Result<Model, ConfigError> {
    model_from_table_at(table, origin, None)
}

/// [`model_from_table`] at the vacuum wavelength `wavelength` (µm) instead of the file's
/// own (`None`: the file's `wavelength`, default [`DEFAULT_WAVELENGTH`]). Tables the file
/// names are read relative to the directory of `origin`.
///
/// # Errors
/// [`ConfigError`] naming the origin, component and key; a wavelength outside a table
/// names the table's file.
pub fn model_from_table_at(
    table: &toml::Table,
    origin: &str,
    wavelength: Option<f64>,
) -> Result<Model, ConfigError> {
    let top_err = |key: &str, message: String| ConfigError::Invalid {
        origin: origin.to_string(),
        location: Location::Top,
        key: key.to_string(),
        message,
    };
    for key in table.keys() {
        if key != "mode" && key != "component" && key != "wavelength" {
            return Err(top_err(
                key,
                "unknown key; a model file has 'mode', 'wavelength' and [[component]] tables"
                    .into(),
            ));
        }
    }
    let wavelength = match (wavelength, table.get("wavelength")) {
        (Some(w), _) => parse_wavelength(&toml::Value::Float(w), "wavelength")
            .map_err(|e| top_err(&e.key, e.message))?,
        (None, Some(v)) => {
            parse_wavelength(v, "wavelength").map_err(|e| top_err(&e.key, e.message))?
        }
        (None, None) => DEFAULT_WAVELENGTH,
    };
    let files = FileContext::of_model_file(Path::new(origin));
    let mode = match table.get("mode") {
        None => Mode::Reflection,
        Some(toml::Value::String(s)) => Mode::from_name(s).ok_or_else(|| {
            top_err(
                "mode",
                format!("unknown mode \"{s}\"; expected \"reflection\" or \"transmission\""),
            )
        })?,
        Some(v) => {
            return Err(top_err(
                "mode",
                format!(
                    "expected a string (\"reflection\" or \"transmission\"), got {}",
                    v.type_str()
                ),
            ))
        }
    };
    let list = match table.get("component") {
        None => {
            return Err(top_err(
                "component",
                "missing: a model needs at least one [[component]] table".into(),
            ))
        }
        Some(toml::Value::Array(a)) => a,
        Some(v) => {
            return Err(top_err(
                "component",
                format!(
                    "expected an array of [[component]] tables, got {}",
                    v.type_str()
                ),
            ))
        }
    };
    if list.is_empty() {
        return Err(top_err(
            "component",
            "a model needs at least one [[component]] table".into(),
        ));
    }
    let mut components = Vec::with_capacity(list.len());
    for (index, value) in list.iter().enumerate() {
        let toml::Value::Table(t) = value else {
            return Err(ConfigError::Invalid {
                origin: origin.to_string(),
                location: Location::Component {
                    index,
                    type_name: None,
                },
                key: "component".into(),
                message: format!("expected a table, got {}", value.type_str()),
            });
        };
        components.push(read_component(t, index, mode, origin, wavelength, &files)?);
    }
    Model::new(mode, components).map_err(|e| match e {
        ModelError::UnsupportedMode {
            index,
            type_name,
            mode,
        } => ConfigError::Invalid {
            origin: origin.to_string(),
            location: Location::Component {
                index,
                type_name: Some(type_name.into()),
            },
            key: "type".into(),
            message: format!(
                "does not support mode = \"{mode}\" (only {} components scatter in {mode})",
                quoted(
                    &COMPONENTS
                        .iter()
                        .filter(|c| c.supports(mode))
                        .map(|c| c.type_name)
                        .collect::<Vec<_>>()
                )
            ),
        },
        ModelError::Empty => top_err(
            "component",
            "a model needs at least one [[component]] table".into(),
        ),
    })
}

pub(crate) fn quoted(choices: &[&str]) -> String {
    choices
        .iter()
        .map(|c| format!("\"{c}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

fn read_component(
    t: &toml::Table,
    index: usize,
    mode: Mode,
    origin: &str,
    wavelength: f64,
    files: &FileContext,
) -> Result<Weighted, ConfigError> {
    let bare = Location::Component {
        index,
        type_name: None,
    };
    let invalid = |key: &str, message: String| ConfigError::Invalid {
        origin: origin.to_string(),
        location: bare.clone(),
        key: key.into(),
        message,
    };
    let names = || quoted(&COMPONENTS.iter().map(|c| c.type_name).collect::<Vec<_>>());
    let type_name = match t.get("type") {
        None => {
            return Err(invalid(
                "type",
                format!("missing (required; one of {})", names()),
            ))
        }
        Some(toml::Value::String(s)) => s.as_str(),
        Some(v) => {
            return Err(invalid(
                "type",
                format!("expected a string, got {}", v.type_str()),
            ))
        }
    };
    let spec = component_spec(type_name).ok_or_else(|| {
        invalid(
            "type",
            format!(
                "unknown component type \"{type_name}\"; expected one of {}",
                names()
            ),
        )
    })?;
    let location = Location::Component {
        index,
        type_name: Some(type_name.into()),
    };
    let in_component = |e: ParamError| ConfigError::Invalid {
        origin: origin.to_string(),
        location: location.clone(),
        key: e.key,
        message: e.message,
    };
    for key in t.keys() {
        if key != "type" && spec.param(key).is_none() {
            let known = spec
                .params
                .iter()
                .map(|p| p.key)
                .collect::<Vec<_>>()
                .join(", ");
            return Err(in_component(ParamError {
                key: key.clone(),
                message: format!("unknown key for a {type_name} component; its keys are: {known}"),
            }));
        }
    }
    let params = Params::new(t, spec, mode).at_wavelength(wavelength, files.clone());
    let component = (spec.build)(&params).map_err(in_component)?;
    Ok(Weighted {
        weight: params.number("weight").map_err(in_component)?,
        component,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Geometry;

    /// A value the spec accepts for a required key: the middle of a bounded range, just
    /// above a lower bound, the first choice.
    fn typical(p: &ParamSpec) -> String {
        let number = |r: &Range| match (r.min.is_finite(), r.max.is_finite()) {
            (true, true) => 0.5 * (r.min + r.max),
            (true, false) => r.min + 1.0,
            (false, true) => r.max - 1.0,
            (false, false) => 0.0,
        };
        match p.kind {
            ParamKind::Number(r) => format!("{:?}", number(&r)),
            ParamKind::Integer(r) => format!("{}", number(&r).round()),
            ParamKind::Choice(c) => format!("\"{}\"", c[0]),
            ParamKind::Films => "[{ n = 1.38, thickness = 0.1 }]".into(),
            ParamKind::Slopes => {
                let ParamKind::Number(rms) = SLOPE_PARAMS[1].kind else {
                    unreachable!("rms is a number")
                };
                format!(
                    "{{ distribution = \"gaussian\", rms = {:?} }}",
                    number(&rms)
                )
            }
        }
    }

    /// The default of a key written out in a model file.
    fn written(p: &ParamSpec) -> Option<String> {
        match (p.default, p.kind) {
            (Default::Required, _) => None,
            (Default::Number(x), ParamKind::Integer(_)) => Some(format!("{x}")),
            (Default::Number(x), _) => Some(format!("{x:?}")),
            (Default::Name(s), _) => Some(format!("\"{s}\"")),
            (Default::Empty, _) => Some("[]".into()),
        }
    }

    #[test]
    fn every_spec_builds_from_its_defaults_and_accepts_them_written_out() {
        let g = Geometry::from_degrees(40.0, 20.0, 30.0).unwrap();
        for spec in COMPONENTS {
            for &mode in spec.modes {
                for explicit in [false, true] {
                    let mut text = format!(
                        "mode = \"{mode}\"\n[[component]]\ntype = \"{}\"\n",
                        spec.type_name
                    );
                    for p in spec.params {
                        let value = match (p.default, explicit) {
                            (Default::Required, _) => Some(typical(p)),
                            (_, true) => written(p),
                            (_, false) => None,
                        };
                        if let Some(v) = value {
                            text += &format!("{} = {v}\n", p.key);
                        }
                    }
                    let model = parse_model(&text, "defaults")
                        .unwrap_or_else(|e| panic!("{}: {e}\n{text}", spec.type_name));
                    let [w] = model.components() else {
                        panic!("one component")
                    };
                    assert_eq!(w.component.type_name(), spec.type_name);
                    assert!(w.component.supports(mode));
                    let m = model.mueller(&g);
                    assert!(m.iter().all(|x| x.is_finite()), "{text}\n{m}");
                }
            }
        }
    }

    #[test]
    fn registry_names_each_type_once_with_its_own_spec() {
        for (i, spec) in COMPONENTS.iter().enumerate() {
            assert!(
                COMPONENTS[..i]
                    .iter()
                    .all(|c| c.type_name != spec.type_name),
                "{} registered twice",
                spec.type_name
            );
            assert!(spec.param("weight").is_some(), "{}", spec.type_name);
        }
    }

    #[test]
    fn constructors_reject_what_the_reader_rejects() {
        use crate::model::{Diffuse, Lambertian};
        let e = Lambertian::new(1.5).unwrap_err();
        assert_eq!(e.key, "reflectance");
        let text = "[[component]]\ntype = \"lambertian\"\nreflectance = 1.5\n";
        let ConfigError::Invalid { key, message, .. } = parse_model(text, "x").unwrap_err() else {
            panic!("invalid")
        };
        assert_eq!((key, message), (e.key, e.message));
        assert!(Diffuse::new(f64::NAN, 0.5).is_err());
        assert!(Diffuse::new(1.5, 0.5).is_ok());
    }
}
