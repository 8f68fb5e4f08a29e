//! Free parameters of a fit: their paths in a model file, bounds and starting values, and
//! how a vector of values is written back into the model (as a TOML table for evaluation,
//! and into the original text, comments and layout kept, for the fitted model file).

use super::FitError;
use crate::config::{self, ParamKind, Range, SLOPE_PARAMS};
use std::fmt;
use std::str::FromStr;

/// A numeric key of a component: a top-level key such as `g`, or `slopes.rms`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParamKey {
    /// A top-level numeric key of the component (`n`, `g`, `weight`, …).
    Key(String),
    /// The rms slope of the component's `slopes` table.
    SlopesRms,
}

impl fmt::Display for ParamKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamKey::Key(k) => f.write_str(k),
            ParamKey::SlopesRms => f.write_str("slopes.rms"),
        }
    }
}

/// Where a free parameter lives in a model file (CONTRACT.md, `polscat fit`):
/// `component[I].KEY` (0-based, file order), `component[I].slopes.rms`, or a bare `KEY`
/// (or `slopes.rms`) meaning that key of every component that has it, tied to one value.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamPath {
    /// The component index, or `None` for a key tied across components.
    pub component: Option<usize>,
    /// The key.
    pub key: ParamKey,
}

impl fmt::Display for ParamPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.component {
            Some(i) => write!(f, "component[{i}].{}", self.key),
            None => write!(f, "{}", self.key),
        }
    }
}

impl FromStr for ParamPath {
    type Err = FitError;
    fn from_str(text: &str) -> Result<Self, FitError> {
        let t = text.trim();
        let bad = |message: &str| FitError::Path {
            path: text.to_string(),
            message: message.to_string(),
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
        Ok(ParamPath { component, key })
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
}

/// The numeric range of `key` for a component of `type_name`, or why it cannot be fitted.
fn key_range(type_name: &str, key: &ParamKey) -> Result<Range, String> {
    let spec = config::component_spec(type_name)
        .ok_or_else(|| format!("unknown component type \"{type_name}\""))?;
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
        ParamKey::Key(k) => match component.get(k) {
            Some(v) => as_f64(v),
            None => match config::component_spec(type_name)?.param(k)?.default {
                config::Default::Number(d) => Some(d),
                _ => None,
            },
        },
    }
}

/// Why `key` of component `index` cannot be fitted when the model file gives it as a
/// function of wavelength (a fit varies one number).
fn dispersion_of(component: &toml::Table, index: usize, key: &ParamKey) -> Option<String> {
    match key {
        ParamKey::Key(k) => match component.get(k) {
            Some(v @ toml::Value::Table(_)) => Some(format!(
                "component[{index}].{k} is a dispersion ({v}), a function of wavelength; only a key given as a number can be fitted"
            )),
            _ => None,
        },
        ParamKey::SlopesRms => None,
    }
}

/// Resolves the free parameters against a model table (already validated by
/// [`config::model_from_table`]): finds the keys each path names, checks bounds against
/// the keys' ranges, and takes starting values from the table. Returns notes (e.g. a tied
/// key whose components start from different values) beside the parameters.
///
/// # Errors
/// [`FitError::Path`] for a path naming no parameter (or one named twice),
/// [`FitError::Bound`] for a bound outside the key's valid range.
pub fn resolve(
    table: &toml::Table,
    specs: &[FreeSpec],
) -> Result<(Vec<FreeParameter>, Vec<String>), FitError> {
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
                if let Some(m) = dispersion_of(c, i, &spec.path.key) {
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
                        if let Some(m) = dispersion_of(c, i, &spec.path.key) {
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
        let first = *starts
            .first()
            .ok_or_else(|| bad_path("the model file has no value for it".into()))?;
        if starts.iter().any(|&s| s != first) {
            notes.push(format!(
                "{path}: the tied components start from different values ({}); the fit starts all from {first}",
                starts.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")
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
            targets,
            range,
            lower,
            upper,
            start,
        });
    }
    Ok((params, notes))
}

/// Writes parameter values into a copy of the model table.
pub fn apply(table: &toml::Table, params: &[FreeParameter], values: &[f64]) -> toml::Table {
    let mut t = table.clone();
    if let Some(toml::Value::Array(list)) = t.get_mut("component") {
        for (p, &x) in params.iter().zip(values) {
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
/// `weight`, is added to its component).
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
    for (p, &x) in params.iter().zip(values) {
        let x = tidy(x);
        for (i, key) in &p.targets {
            let missing = || FitError::Edit {
                message: format!("component[{i}] is not in the model text"),
            };
            let component = doc
                .get_mut("component")
                .and_then(|c| c.get_mut(*i))
                .ok_or_else(missing)?;
            let slot = match key {
                ParamKey::Key(k) => &mut component[k.as_str()],
                ParamKey::SlopesRms => &mut component["slopes"]["rms"],
            };
            match slot.as_value_mut() {
                Some(v) => {
                    let decor = v.decor().clone();
                    *v = toml_edit::Value::from(x);
                    *v.decor_mut() = decor;
                }
                None => *slot = toml_edit::value(x),
            }
        }
    }
    Ok(doc.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: &str = r#"# red paint
mode = "reflection"

[[component]]
type = "facet"
n = 1.5
slopes = { distribution = "gaussian", rms = 0.05 }   # binder surface

[[component]]
type = "single-scatter"
n = 1.5
g = 0.5              # forward-peaked
weight = 0.2

[[component]]
type = "diffuse"
n = 1.5
reflectance = 0.05
"#;

    fn table() -> toml::Table {
        RED.parse().unwrap()
    }

    fn free(text: &str) -> Result<Vec<FreeParameter>, FitError> {
        let specs: Result<Vec<FreeSpec>, _> = text.split(' ').map(str::parse).collect();
        resolve(&table(), &specs?).map(|(p, _)| p)
    }

    #[test]
    fn a_bare_key_ties_every_component_that_has_it() {
        let p = free("n slopes.rms").unwrap();
        assert_eq!(
            p[0].targets.iter().map(|t| t.0).collect::<Vec<_>>(),
            [0, 1, 2]
        );
        assert_eq!(p[1].targets, vec![(0, ParamKey::SlopesRms)]);
        assert_eq!(p[1].start, 0.05);
    }

    #[test]
    fn bounds_default_to_the_range_of_the_key() {
        let p =
            free("component[1].g component[2].weight component[2].reflectance=0.01:0.5").unwrap();
        assert!(p[0].lower > -1.0 && p[0].lower < -0.999_999 && p[0].upper < 1.0);
        let weight = crate::config::component_spec("diffuse")
            .unwrap()
            .param("weight")
            .unwrap();
        let crate::config::ParamKind::Number(range) = weight.kind else {
            panic!("weight is a number")
        };
        assert_eq!(
            (p[1].lower, p[1].upper, p[1].start),
            (range.min, range.max, 1.0)
        );
        assert_eq!((p[2].lower, p[2].upper), (0.01, 0.5));
    }

    #[test]
    fn paths_that_name_no_parameter_are_refused_with_the_reason() {
        for (text, needle) in [
            ("component[7].g", "3 component(s)"),
            ("component[0].g", "no key 'g'"),
            ("component[1].phase", "is a name"),
            ("component[0].slopes.distribution", "only slopes.rms"),
            ("albedo_x", "no component"),
            ("component[x].g", "whole number"),
            ("n component[0].n", "already free"),
        ] {
            let e = free(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn rayleigh_phase_has_no_asymmetry_to_fit() {
        // A bare g ties only the components that have one; naming the g of a true Rayleigh
        // component is refused with the reason.
        let text = format!(
            "{RED}\n[[component]]\ntype = \"single-scatter\"\nn = 1.5\nphase = \"rayleigh\"\n"
        );
        let table: toml::Table = text.parse().unwrap();
        crate::config::model_from_table(&table, "red").unwrap();
        let spec = |t: &str| vec![t.parse::<FreeSpec>().unwrap()];
        let (p, _) = resolve(&table, &spec("g")).unwrap();
        assert_eq!(p[0].targets.iter().map(|t| t.0).collect::<Vec<_>>(), [1]);
        let e = resolve(&table, &spec("component[3].g"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("rayleigh") && e.contains("component[3]"), "{e}");
    }

    #[test]
    fn a_key_given_as_a_dispersion_is_not_fitted() {
        let text = RED.replacen(
            "n = 1.5\ng = 0.5",
            "n = { cauchy = [1.5, 0.004] }\ng = 0.5",
            1,
        );
        let table: toml::Table = text.parse().unwrap();
        crate::config::model_from_table(&table, "red").unwrap();
        for path in ["component[1].n", "n"] {
            let e = resolve(&table, &[path.parse().unwrap()])
                .unwrap_err()
                .to_string();
            assert!(e.contains("component[1].n is a dispersion"), "{path}: {e}");
        }
        assert!(resolve(&table, &["component[0].n".parse().unwrap()]).is_ok());
    }

    #[test]
    fn bounds_outside_the_valid_range_are_refused() {
        for (text, needle) in [
            ("component[1].g=-2:0.5", "-1 < g < 1"),
            ("component[2].reflectance=0:1.5", "outside"),
            ("component[1].g=0.5:0.1", "not below"),
            ("component[1].g=a:1", "not a finite number"),
        ] {
            let e = free(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn the_fitted_file_keeps_comments_and_layout() {
        let p = free("slopes.rms component[1].g component[2].weight").unwrap();
        let out = edit_model_text(RED, &p, &[0.0712345678912345, 0.61, 0.8]).unwrap();
        assert!(
            out.contains("rms = 0.07123456789 }   # binder surface"),
            "{out}"
        );
        assert!(
            out.contains("g = 0.61              # forward-peaked"),
            "{out}"
        );
        assert!(out.starts_with("# red paint\nmode"));
        let back = crate::config::parse_model(&out, "fitted").unwrap();
        assert_eq!(back.components()[2].weight, 0.8);
        // Only the fitted values changed.
        let changed = RED.lines().zip(out.lines()).filter(|(a, b)| a != b).count();
        assert_eq!(changed, 2);
        assert_eq!(out.lines().count(), RED.lines().count() + 1);
    }
}
