//! Free parameters of a fit: their paths in a model file, bounds and starting values, and
//! how a vector of values is written back into the model (as a TOML table for evaluation,
//! and into the original text, comments and layout kept, for the fitted model file).

use super::FitError;
use crate::config::{self, ParamKind, Range, SLOPE_PARAMS};
use std::fmt;
use std::str::FromStr;

/// A numeric key of a component: a top-level key such as `g`, `slopes.rms`, or a
/// coefficient of a key's Cauchy dispersion such as `n.cauchy[1]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParamKey {
    /// A top-level numeric key of the component (`n`, `g`, `weight`, …).
    Key(String),
    /// The rms slope of the component's `slopes` table.
    SlopesRms,
    /// Coefficient `index` (0-based: A, B, C) of the key's `{ cauchy = [A, B, C] }`.
    Cauchy {
        /// The dispersive key (`n`, `k`).
        key: String,
        /// Which coefficient.
        index: usize,
    },
}

impl fmt::Display for ParamKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamKey::Key(k) => f.write_str(k),
            ParamKey::SlopesRms => f.write_str("slopes.rms"),
            ParamKey::Cauchy { key, index } => write!(f, "{key}.cauchy[{index}]"),
        }
    }
}

/// Which wavelengths a free parameter applies to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wavelengths {
    /// One value shared by every wavelength of the data (the default).
    #[default]
    Shared,
    /// `PATH@each`: one value per distinct wavelength of the data.
    Each,
}

/// Where a free parameter lives in a model file (CONTRACT.md, `polscat fit`):
/// `component[I].KEY` (0-based, file order), `component[I].slopes.rms`, or a bare `KEY`
/// (or `slopes.rms`) meaning that key of every component that has it, tied to one value.
/// `KEY.cauchy[J]` names coefficient `J` of a key written `{ cauchy = [...] }`, and a
/// trailing `@each` frees one value per wavelength of the data.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamPath {
    /// The component index, or `None` for a key tied across components.
    pub component: Option<usize>,
    /// The key.
    pub key: ParamKey,
    /// Whether one value serves every wavelength or each has its own.
    pub wavelengths: Wavelengths,
}

impl fmt::Display for ParamPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.component {
            Some(i) => write!(f, "component[{i}].{}", self.key)?,
            None => write!(f, "{}", self.key)?,
        }
        if self.wavelengths == Wavelengths::Each {
            f.write_str("@each")?;
        }
        Ok(())
    }
}

/// `KEY.cauchy[J]`, if `text` is one.
fn cauchy_key(text: &str) -> Option<Result<ParamKey, &'static str>> {
    let (key, rest) = text.split_once(".cauchy[")?;
    let index = rest
        .strip_suffix(']')
        .and_then(|i| i.trim().parse::<usize>().ok());
    Some(match index {
        Some(index) if index < 3 && is_key(key) => Ok(ParamKey::Cauchy {
            key: key.to_string(),
            index,
        }),
        Some(_) if is_key(key) => {
            Err("a Cauchy dispersion has coefficients [0], [1], [2] (A, B, C)")
        }
        _ => Err("expected KEY.cauchy[J], J the 0-based coefficient"),
    })
}

fn is_key(k: &str) -> bool {
    !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl FromStr for ParamPath {
    type Err = FitError;
    fn from_str(text: &str) -> Result<Self, FitError> {
        let bad = |message: &str| FitError::Path {
            path: text.to_string(),
            message: message.to_string(),
        };
        let (t, wavelengths) = match text.trim().split_once('@') {
            None => (text.trim(), Wavelengths::Shared),
            Some((t, "each")) => (t, Wavelengths::Each),
            Some(_) => {
                return Err(bad(
                    "after '@' comes 'each' (one value per wavelength of the data)",
                ))
            }
        };
        let (component, rest) = if let Some(after) = t.strip_prefix("component[") {
            let close = after
                .find(']')
                .ok_or_else(|| bad("expected component[I].KEY"))?;
            let index: usize = after[..close].trim().parse().map_err(|_| {
                bad("the component index must be a whole number ≥ 0 (0-based, file order)")
            })?;
            let rest = after[close + 1..]
                .strip_prefix('.')
                .ok_or_else(|| bad("expected component[I].KEY"))?;
            (Some(index), rest)
        } else {
            (None, t)
        };
        let key = match rest {
            "slopes.rms" => ParamKey::SlopesRms,
            "" => return Err(bad("no key after the component")),
            k if cauchy_key(k).is_some() => cauchy_key(k).expect("checked").map_err(bad)?,
            k if k.starts_with("slopes.") => {
                return Err(bad(
                    "only slopes.rms can be fitted (the distribution is a name)",
                ))
            }
            k if k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') => {
                ParamKey::Key(k.to_string())
            }
            _ => return Err(bad("expected component[I].KEY or a bare KEY")),
        };
        Ok(ParamPath {
            component,
            key,
            wavelengths,
        })
    }
}

/// A free parameter as asked for: `PATH`, `PATH=LO:HI`, `PATH=LO:` or `PATH=:HI` (an empty
/// end keeps the key's own limit).
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSpec {
    /// Which parameter.
    pub path: ParamPath,
    /// Lower bound, if given.
    pub lower: Option<f64>,
    /// Upper bound, if given.
    pub upper: Option<f64>,
}

impl FromStr for FreeSpec {
    type Err = FitError;
    fn from_str(text: &str) -> Result<Self, FitError> {
        let (path_text, bounds) = match text.split_once('=') {
            Some((p, b)) => (p, Some(b)),
            None => (text, None),
        };
        let path: ParamPath = path_text.parse()?;
        let bad = |message: String| FitError::Bound {
            path: path.to_string(),
            message,
        };
        let (lower, upper) = match bounds {
            None => (None, None),
            Some(b) => {
                let (lo, hi) = b
                    .split_once(':')
                    .ok_or_else(|| bad(format!("bounds '{b}': expected LO:HI")))?;
                let num = |s: &str, which: &str| -> Result<Option<f64>, FitError> {
                    let s = s.trim();
                    if s.is_empty() {
                        return Ok(None);
                    }
                    match s.parse::<f64>() {
                        Ok(x) if x.is_finite() => Ok(Some(x)),
                        _ => Err(bad(format!("{which} bound '{s}' is not a finite number"))),
                    }
                };
                (num(lo, "lower")?, num(hi, "upper")?)
            }
        };
        if let (Some(lo), Some(hi)) = (lower, upper) {
            if lo >= hi {
                return Err(bad(format!(
                    "lower bound {lo} is not below upper bound {hi}"
                )));
            }
        }
        Ok(FreeSpec { path, lower, upper })
    }
}

/// One resolved free parameter: the model-file keys it sets, its box and starting value.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeParameter {
    /// The path as it will be reported (`component[1].g`, `n`).
    pub path: String,
    /// Every (component index, key) the value is written to (several when tied).
    pub targets: Vec<(usize, ParamKey)>,
    /// The key's valid range (from the component spec table).
    pub range: Range,
    /// Lower end of the search box (closed).
    pub lower: f64,
    /// Upper end of the search box (closed; may be `inf`).
    pub upper: f64,
    /// The starting value, from the model file (or the key's default), inside the box.
    pub start: f64,
    /// The one wavelength (µm) whose model the value is written into, for a parameter of
    /// `PATH@each`; `None`: every wavelength's.
    pub wavelength: Option<f64>,
}

/// The numeric range of `key` for a component of `type_name`, or why it cannot be fitted.
fn key_range(type_name: &str, key: &ParamKey) -> Result<Range, String> {
    let spec = config::component_spec(type_name)
        .ok_or_else(|| format!("unknown component type \"{type_name}\""))?;
    if let ParamKey::Cauchy { key: k, index } = key {
        let own = key_range(type_name, &ParamKey::Key(k.clone()))?;
        // A is the value at long wavelengths, in the key's range; B and C (µm², µm⁴) only
        // finite: the model built at each wavelength checks the key's value there.
        return Ok(if *index == 0 {
            own
        } else {
            Range::new(-1e6, false, 1e6, false)
        });
    }
    let kind = match key {
        ParamKey::SlopesRms => {
            if spec.param("slopes").is_none() {
                return Err(format!("a {type_name} component has no slopes"));
            }
            SLOPE_PARAMS
                .iter()
                .find(|p| p.key == "rms")
                .expect("slopes has rms")
                .kind
        }
        ParamKey::Cauchy { .. } => unreachable!("handled above"),
        ParamKey::Key(k) => match spec.param(k) {
            Some(p) => p.kind,
            None => {
                let numeric: Vec<&str> = spec
                    .params
                    .iter()
                    .filter(|p| matches!(p.kind, ParamKind::Number(_)))
                    .map(|p| p.key)
                    .chain(spec.param("slopes").map(|_| "slopes.rms"))
                    .collect();
                return Err(format!(
                    "a {type_name} component has no key '{k}'; its fittable keys are: {}",
                    numeric.join(", ")
                ));
            }
        },
    };
    match kind {
        ParamKind::Number(r) => Ok(r),
        ParamKind::Integer(_) => Err(format!(
            "'{key}' of a {type_name} component is a whole number and cannot be fitted"
        )),
        ParamKind::Choice(_) => Err(format!(
            "'{key}' of a {type_name} component is a name and cannot be fitted"
        )),
        ParamKind::Slopes => Err(format!(
            "'{key}' of a {type_name} component is a table; fit slopes.rms"
        )),
        ParamKind::Films => Err(format!(
            "'{key}' of a {type_name} component is a list of films and cannot be fitted"
        )),
    }
}

/// Whether `key` is an asymmetry `g` that the component does not have because its phase
/// function is true Rayleigh scattering (`phase = "rayleigh"`, which takes no `g`).
fn rayleigh_without_g(component: &toml::Table, key: &ParamKey) -> bool {
    matches!(key, ParamKey::Key(k) if k == "g")
        && component.get("phase").and_then(|v| v.as_str()) == Some("rayleigh")
}

/// The closed search box of a range: an open end is moved inwards by a relative 1e-9 so
/// that every point of the box is a valid model.
fn closed_box(range: &Range) -> (f64, f64) {
    let nudge = |x: f64| 1e-9 * x.abs().max(1.0);
    let lo = if range.min_open {
        range.min + nudge(range.min)
    } else {
        range.min
    };
    let hi = if range.max_open {
        range.max - nudge(range.max)
    } else {
        range.max
    };
    (lo, hi)
}

fn component_tables(table: &toml::Table) -> Vec<&toml::Table> {
    match table.get("component") {
        Some(toml::Value::Array(a)) => a.iter().filter_map(|v| v.as_table()).collect(),
        _ => Vec::new(),
    }
}

/// The current value of `key` in a component table, or the key's default.
fn current_value(component: &toml::Table, type_name: &str, key: &ParamKey) -> Option<f64> {
    let as_f64 = |v: &toml::Value| match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    match key {
        ParamKey::SlopesRms => component
            .get("slopes")
            .and_then(|s| s.get("rms"))
            .and_then(as_f64),
        ParamKey::Cauchy { key: k, index } => component
            .get(k)
            .and_then(|v| v.get("cauchy"))
            .and_then(|c| c.get(*index))
            .and_then(as_f64),
        ParamKey::Key(k) => match component.get(k) {
            Some(v) => as_f64(v),
            None => match config::component_spec(type_name)?.param(k)?.default {
                config::Default::Number(d) => Some(d),
                _ => None,
            },
        },
    }
}

/// The value of a key at wavelength `lambda` (µm) when the file gives it as a dispersion
/// or table (`None` if it is not one, or cannot be evaluated there).
fn value_at(
    component: &toml::Table,
    key: &ParamKey,
    lambda: f64,
    files: &crate::dispersion::FileContext,
) -> Option<f64> {
    let ParamKey::Key(k) = key else { return None };
    let v = component.get(k)?;
    crate::dispersion::parse_scalar(v, k, files)
        .ok()?
        .at(lambda)
        .ok()
}

/// Why `key` of component `index` cannot be fitted as one value shared by every
/// wavelength when the model file gives it as a function of wavelength (it can be freed per
/// wavelength, `@each`, or through a Cauchy coefficient).
fn dispersion_of(
    component: &toml::Table,
    index: usize,
    key: &ParamKey,
    wavelengths: Wavelengths,
) -> Option<String> {
    match (key, wavelengths) {
        (ParamKey::Key(k), Wavelengths::Shared) => match component.get(k) {
            Some(v @ toml::Value::Table(_)) => Some(format!(
                "component[{index}].{k} is a dispersion ({v}), a function of wavelength; only a key given as a number can be fitted as one value (free it per wavelength with {k}@each, or a Cauchy coefficient as {k}.cauchy[J])"
            )),
            _ => None,
        },
        _ => None,
    }
}

/// Resolves the free parameters against a model table (already validated by
/// [`config::model_from_table`]) for a data set at the distinct `wavelengths` (µm; its
/// rows' or the model's one): finds the keys each path names, checks bounds against the
/// keys' ranges, and takes starting values from the table (for `PATH@each`, the file's
/// value at each wavelength when it is a table or dispersion); a `PATH@each` becomes one
/// parameter per wavelength, reported as `PATH@λ`. Tables are found relative to the
/// directory of `origin`. Returns notes (e.g. a tied key whose components start from
/// different values) beside the parameters.
///
/// # Errors
/// [`FitError::Path`] for a path naming no parameter (or one named twice),
/// [`FitError::Bound`] for a bound outside the key's valid range.
pub fn resolve(
    table: &toml::Table,
    origin: &str,
    specs: &[FreeSpec],
    wavelengths: &[f64],
) -> Result<(Vec<FreeParameter>, Vec<String>), FitError> {
    let files = crate::dispersion::FileContext::of_model_file(std::path::Path::new(origin));
    let components = component_tables(table);
    fn type_of(c: &toml::Table) -> &str {
        c.get("type").and_then(|t| t.as_str()).unwrap_or("")
    }
    let mut params: Vec<FreeParameter> = Vec::with_capacity(specs.len());
    let mut notes = Vec::new();
    for spec in specs {
        let path = spec.path.to_string();
        let bad_path = |message: String| FitError::Path {
            path: path.clone(),
            message,
        };
        let mut targets = Vec::new();
        let mut range = None;
        let mut starts = Vec::new();
        match spec.path.component {
            Some(i) => {
                let c = components.get(i).ok_or_else(|| {
                    bad_path(format!(
                        "the model has {} component(s), component[0] … component[{}]",
                        components.len(),
                        components.len().saturating_sub(1)
                    ))
                })?;
                if rayleigh_without_g(c, &spec.path.key) {
                    return Err(bad_path(format!(
                        "component[{i}] has phase = \"rayleigh\", which has no asymmetry g"
                    )));
                }
                let r = key_range(type_of(c), &spec.path.key)
                    .map_err(|m| bad_path(format!("component[{i}]: {m}")))?;
                if let Some(m) = dispersion_of(c, i, &spec.path.key, spec.path.wavelengths) {
                    return Err(bad_path(m));
                }
                range = Some(r);
                targets.push((i, spec.path.key.clone()));
                starts.extend(current_value(c, type_of(c), &spec.path.key));
            }
            None => {
                for (i, c) in components.iter().enumerate() {
                    if rayleigh_without_g(c, &spec.path.key) {
                        continue;
                    }
                    if let Ok(r) = key_range(type_of(c), &spec.path.key) {
                        if let Some(m) = dispersion_of(c, i, &spec.path.key, spec.path.wavelengths)
                        {
                            return Err(bad_path(m));
                        }
                        if range.is_some_and(|known: Range| known != r) {
                            return Err(bad_path(format!(
                                "the key has different ranges in different components; free component[{i}].{} separately",
                                spec.path.key
                            )));
                        }
                        range = Some(r);
                        targets.push((i, spec.path.key.clone()));
                        starts.extend(current_value(c, type_of(c), &spec.path.key));
                    }
                }
                if targets.is_empty() {
                    return Err(bad_path(
                        "no component of the model has this numeric key".into(),
                    ));
                }
            }
        }
        let range = range.expect("set with the first target");
        for p in &params {
            if let Some(t) = targets.iter().find(|t| p.targets.contains(t)) {
                return Err(bad_path(format!(
                    "component[{}].{} is already free through '{}'",
                    t.0, t.1, p.path
                )));
            }
        }
        let (key_lo, key_hi) = closed_box(&range);
        let key_name = spec.path.key.to_string();
        let check = |b: f64, which: &str| -> Result<f64, FitError> {
            if range.contains(b) {
                Ok(b.clamp(key_lo, key_hi))
            } else {
                Err(FitError::Bound {
                    path: path.clone(),
                    message: format!(
                        "{which} bound {b} is outside the key's valid range {}",
                        range.describe(&key_name)
                    ),
                })
            }
        };
        let lower = spec.lower.map_or(Ok(key_lo), |b| check(b, "lower"))?;
        let upper = spec.upper.map_or(Ok(key_hi), |b| check(b, "upper"))?;
        if lower >= upper {
            return Err(FitError::Bound {
                path: path.clone(),
                message: format!("the box [{lower}, {upper}] is empty"),
            });
        }
        if spec.path.wavelengths == Wavelengths::Each
            && matches!(spec.path.key, ParamKey::Cauchy { .. })
        {
            return Err(bad_path(
                "a dispersion's coefficient serves every wavelength; free it without @each".into(),
            ));
        }
        let lambdas: Vec<Option<f64>> = match spec.path.wavelengths {
            Wavelengths::Shared => vec![None],
            Wavelengths::Each => wavelengths.iter().map(|&w| Some(w)).collect(),
        };
        let base = spec.path.to_string();
        let base = base.strip_suffix("@each").unwrap_or(&base);
        for lambda in lambdas {
            let path = match lambda {
                Some(w) => format!("{base}@{w}"),
                None => path.clone(),
            };
            // A key written as a table or dispersion starts, per wavelength, from its value
            // there.
            let here: Vec<f64> = match lambda {
                Some(w) if starts.len() < targets.len() => targets
                    .iter()
                    .filter_map(|(i, key)| {
                        let c = components[*i];
                        current_value(c, type_of(c), key).or_else(|| value_at(c, key, w, &files))
                    })
                    .collect(),
                _ => starts.clone(),
            };
            let first = *here.first().ok_or_else(|| FitError::Path {
                path: path.clone(),
                message: "the model file has no number for it (a table or dispersion can \
                          be freed per wavelength, with @each)"
                    .into(),
            })?;
            if here.iter().any(|&s| s != first) {
                notes.push(format!(
                    "{path}: the tied components start from different values ({}); the fit starts all from {first}",
                    here.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")
                ));
            }
            let start = first.clamp(lower, upper);
            if start != first {
                notes.push(format!(
                    "{path}: the starting value {first} is outside the bounds [{lower}, {upper}]; the fit starts from {start}"
                ));
            }
            params.push(FreeParameter {
                path,
                targets: targets.clone(),
                range,
                lower,
                upper,
                start,
                wavelength: lambda,
            });
        }
    }
    Ok((params, notes))
}

/// Whether a parameter's value goes into the model built at `lambda` (µm; `None`: a
/// model at one wavelength, which takes every parameter).
fn applies_at(p: &FreeParameter, lambda: Option<f64>) -> bool {
    match (p.wavelength, lambda) {
        (Some(w), Some(l)) => same_wavelength(w, l),
        _ => true,
    }
}

/// Whether two wavelengths (µm) are the same one of a data file (to 1e-9 relative).
pub fn same_wavelength(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// Writes parameter values into a copy of the model table for the model built at
/// wavelength `lambda` (µm): the shared parameters and those of that wavelength
/// (`None`: every parameter, for a fit at one wavelength).
pub fn apply(
    table: &toml::Table,
    params: &[FreeParameter],
    values: &[f64],
    lambda: Option<f64>,
) -> toml::Table {
    let mut t = table.clone();
    if let Some(toml::Value::Array(list)) = t.get_mut("component") {
        for (p, &x) in params.iter().zip(values) {
            if !applies_at(p, lambda) {
                continue;
            }
            for (i, key) in &p.targets {
                let Some(toml::Value::Table(c)) = list.get_mut(*i) else {
                    continue;
                };
                match key {
                    ParamKey::Key(k) => {
                        c.insert(k.clone(), toml::Value::Float(x));
                    }
                    ParamKey::SlopesRms => {
                        if let Some(toml::Value::Table(s)) = c.get_mut("slopes") {
                            s.insert("rms".into(), toml::Value::Float(x));
                        }
                    }
                    ParamKey::Cauchy { key, index } => {
                        let slot = c
                            .get_mut(key)
                            .and_then(|v| v.get_mut("cauchy"))
                            .and_then(|a| a.get_mut(*index));
                        if let Some(v) = slot {
                            *v = toml::Value::Float(x);
                        }
                    }
                }
            }
        }
    }
    t
}

/// A value rounded to 10 significant digits, so that a fitted file reads `0.4987634121`
/// rather than carrying digits far below any standard error.
fn tidy(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.9e}").parse().unwrap_or(x)
}

/// The model-file text with the parameters set to `values`, every comment, blank line and
/// the layout of the original kept (a key absent from the file, such as a default
/// `weight`, is added to its component). A key freed per wavelength (`PATH@each`) becomes
/// the inline table `{ table = [[λ, value], …] }` of its fitted values, linearly
/// interpolated between the data's wavelengths (the fitted number, for data at one
/// wavelength).
///
/// # Errors
/// [`FitError::Edit`] when the text is not TOML or lacks a component the parameters name.
pub fn edit_model_text(
    text: &str,
    params: &[FreeParameter],
    values: &[f64],
) -> Result<String, FitError> {
    let mut doc: toml_edit::DocumentMut =
        text.parse()
            .map_err(|e: toml_edit::TomlError| FitError::Edit {
                message: e.to_string(),
            })?;
    // The per-wavelength values of each (component, key), in wavelength order.
    let mut spectra: Vec<(Target, Vec<(f64, f64)>)> = Vec::new();
    for (p, &x) in params.iter().zip(values) {
        let x = tidy(x);
        for (i, key) in &p.targets {
            if let Some(w) = p.wavelength {
                let target = (*i, key.clone());
                match spectra.iter_mut().find(|(t, _)| *t == target) {
                    Some((_, nodes)) => nodes.push((w, x)),
                    None => spectra.push((target, vec![(w, x)])),
                }
                continue;
            }
            set_value(&mut doc, *i, key, toml_edit::Value::from(x))?;
        }
    }
    for ((i, key), mut nodes) in spectra {
        if let [(_, x)] = nodes[..] {
            // Data at one wavelength: the ordinary fit's number.
            set_value(&mut doc, i, &key, toml_edit::Value::from(x))?;
            continue;
        }
        nodes.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut rows = toml_edit::Array::new();
        for (w, x) in nodes {
            let mut row = toml_edit::Array::new();
            row.push(w);
            row.push(x);
            rows.push(row);
        }
        let mut form = toml_edit::InlineTable::new();
        form.insert("table", toml_edit::Value::Array(rows));
        set_value(&mut doc, i, &key, toml_edit::Value::InlineTable(form))?;
    }
    Ok(doc.to_string())
}

/// A key of one component: its index and the key.
type Target = (usize, ParamKey);

/// Sets `key` of component `i` in the document to `value`, keeping the old value's
/// comments and spacing.
fn set_value(
    doc: &mut toml_edit::DocumentMut,
    i: usize,
    key: &ParamKey,
    value: toml_edit::Value,
) -> Result<(), FitError> {
    let missing = || FitError::Edit {
        message: format!("component[{i}] is not in the model text"),
    };
    let component = doc
        .get_mut("component")
        .and_then(|c| c.get_mut(i))
        .ok_or_else(missing)?;
    let slot = match key {
        ParamKey::Key(k) => &mut component[k.as_str()],
        ParamKey::SlopesRms => &mut component["slopes"]["rms"],
        ParamKey::Cauchy { key, index } => component
            .get_mut(key.as_str())
            .and_then(|v| v.get_mut("cauchy"))
            .and_then(|a| a.get_mut(*index))
            .ok_or_else(|| FitError::Edit {
                message: format!("component[{i}].{key} has no cauchy coefficient [{index}]"),
            })?,
    };
    match slot.as_value_mut() {
        Some(v) => {
            let decor = v.decor().clone();
            *v = value;
            *v.decor_mut() = decor;
        }
        None => *slot = toml_edit::Item::Value(value),
    }
    Ok(())
}

#[cfg(test)]
mod tests;
