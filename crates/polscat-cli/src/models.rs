//! `polscat models`: every component type, described by the same table that validates
//! model files.

use crate::io::write_stdout;
use polscat::config::{
    ComponentSpec, Default, Dispersion, ParamKind, ParamSpec, COMPONENTS, SLOPE_PARAMS,
};

/// Output format of `polscat models`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelsFormat {
    /// Readable text.
    Text,
    /// One row per parameter: type,modes,key,unit,values,default,doc (the slope-table keys
    /// under type "slopes").
    Csv,
    /// A JSON object of components and slope-table keys, for programs.
    Json,
}

/// Arguments of `polscat models`.
#[derive(clap::Args, Debug)]
pub struct ModelsArgs {
    /// Output format.
    #[arg(long, value_enum, default_value = "text")]
    pub format: ModelsFormat,
}

fn values(p: &ParamSpec) -> String {
    match p.kind {
        ParamKind::Number(r) => match p.dispersion.forms() {
            Some(forms) => format!(
                "{}, at the model's wavelength; a number or a dispersion: {forms}",
                r.describe(p.key)
            ),
            None => r.describe(p.key),
        },
        ParamKind::Integer(r) => format!("whole number, {}", r.describe(p.key)),
        ParamKind::Choice(c) => c
            .iter()
            .map(|s| format!("\"{s}\""))
            .collect::<Vec<_>>()
            .join(" | "),
        ParamKind::Slopes => "table { distribution, rms }".into(),
        ParamKind::Films => "array of tables { n, k, thickness }".into(),
    }
}

fn default(p: &ParamSpec) -> String {
    match p.default {
        Default::Required => "required".into(),
        Default::Number(x) => format!("{x}"),
        Default::Name(s) => format!("\"{s}\""),
        Default::Empty => "none".into(),
    }
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).expect("strings serialize")
}

/// The kind of wavelength dependence a key accepts, for programs (`null`: a number only).
fn dispersion_json(p: &ParamSpec) -> &'static str {
    match p.dispersion {
        Dispersion::None => "null",
        Dispersion::Index => "\"index\"",
        Dispersion::Extinction => "\"extinction\"",
        Dispersion::Scalar => "\"scalar\"",
    }
}

fn param_json(p: &ParamSpec) -> String {
    format!(
        "{{\"key\": {}, \"doc\": {}, \"unit\": {}, \"values\": {}, \"default\": {}, \"dispersion\": {}}}",
        json_str(p.key),
        json_str(p.doc),
        json_str(p.unit),
        json_str(&values(p)),
        json_str(&default(p)),
        dispersion_json(p)
    )
}

fn component_json(c: &ComponentSpec) -> String {
    let params: Vec<String> = c.params.iter().map(param_json).collect();
    let modes: Vec<String> = c.modes.iter().map(|m| json_str(m.name())).collect();
    format!(
        "  {{\"type\": {}, \"doc\": {}, \"modes\": [{}], \"params\": [{}]}}",
        json_str(c.type_name),
        json_str(c.doc),
        modes.join(", "),
        params.join(", ")
    )
}

/// Appends one formatted line to a `String`.
macro_rules! push_line {
    ($out:ident, $($arg:tt)*) => {{
        $out.push_str(&format!($($arg)*));
        $out.push('\n');
    }};
}

/// The listing as CSV: a header, then one record per parameter of every component type,
/// then the keys of the slope table.
fn csv_listing() -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["type", "modes", "key", "unit", "values", "default", "doc"])?;
    let mut record = |type_name: &str, modes: &str, p: &ParamSpec| {
        w.write_record([
            type_name,
            modes,
            p.key,
            p.unit,
            &values(p),
            &default(p),
            p.doc,
        ])
    };
    for c in COMPONENTS {
        let modes: Vec<&str> = c.modes.iter().map(|m| m.name()).collect();
        for p in c.params {
            record(c.type_name, &modes.join(" "), p)?;
        }
    }
    for p in SLOPE_PARAMS {
        record("slopes", "", p)?;
    }
    Ok(w.into_inner()?)
}

pub fn run(a: ModelsArgs) -> anyhow::Result<()> {
    // Built in memory and written at once, so a closed pipe is an error to report, not a
    // panic of `println!`.
    let mut out = String::new();
    if a.format == ModelsFormat::Csv {
        return write_stdout(&csv_listing()?);
    }
    if a.format == ModelsFormat::Json {
        let list: Vec<String> = COMPONENTS.iter().map(component_json).collect();
        let slopes: Vec<String> = SLOPE_PARAMS.iter().map(param_json).collect();
        push_line!(
            out,
            "{{\"components\": [\n{}\n], \"slopes\": [{}]}}",
            list.join(",\n"),
            slopes.join(", ")
        );
        return write_stdout(out.as_bytes());
    }
    push_line!(
        out,
        "Component types of a model file ([[component]] tables, `type = \"...\"`)."
    );
    push_line!(
        out,
        "A model file may set mode = \"reflection\" (default) or \"transmission\", and\nwavelength = UM (vacuum wavelength, default 0.633); keys listed with \"a dispersion\"\nare evaluated at that wavelength.\n"
    );
    for c in COMPONENTS {
        let modes: Vec<&str> = c.modes.iter().map(|m| m.name()).collect();
        push_line!(
            out,
            "{}\n  {}\n  modes: {}",
            c.type_name,
            c.doc,
            modes.join(", ")
        );
        for p in c.params {
            let unit = if p.unit.is_empty() {
                String::new()
            } else {
                format!(" [{}]", p.unit)
            };
            push_line!(
                out,
                "  {:<12} {}{unit}\n  {:<12} values: {}; default: {}",
                p.key,
                p.doc,
                "",
                values(p),
                default(p)
            );
        }
        out.push('\n');
    }
    push_line!(out, "slopes = {{ distribution, rms }}");
    for p in SLOPE_PARAMS {
        push_line!(
            out,
            "  {:<12} {}\n  {:<12} values: {}; default: {}",
            p.key,
            p.doc,
            "",
            values(p),
            default(p)
        );
    }
    write_stdout(out.as_bytes())
}
