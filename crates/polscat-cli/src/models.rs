//! `polscat models`: every component type, described by the same table that validates
//! model files.

use crate::output::Format;
use polscat::config::{ComponentSpec, Default, ParamKind, ParamSpec, COMPONENTS, SLOPE_PARAMS};

/// Arguments of `polscat models`.
#[derive(clap::Args, Debug)]
pub struct ModelsArgs {
    /// Output format: readable text (csv) or JSON for programs.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
}

fn values(p: &ParamSpec) -> String {
    match p.kind {
        ParamKind::Number(r) => r.describe(p.key),
        ParamKind::Integer(r) => format!("whole number, {}", r.describe(p.key)),
        ParamKind::Choice(c) => c
            .iter()
            .map(|s| format!("\"{s}\""))
            .collect::<Vec<_>>()
            .join(" | "),
        ParamKind::Slopes => "table { distribution, rms }".into(),
    }
}

fn default(p: &ParamSpec) -> String {
    match p.default {
        Default::Required => "required".into(),
        Default::Number(x) => format!("{x}"),
        Default::Name(s) => format!("\"{s}\""),
    }
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).expect("strings serialize")
}

fn param_json(p: &ParamSpec) -> String {
    format!(
        "{{\"key\": {}, \"doc\": {}, \"unit\": {}, \"values\": {}, \"default\": {}}}",
        json_str(p.key),
        json_str(p.doc),
        json_str(p.unit),
        json_str(&values(p)),
        json_str(&default(p))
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

pub fn run(a: ModelsArgs) -> anyhow::Result<()> {
    if a.format == Format::Json {
        let list: Vec<String> = COMPONENTS.iter().map(component_json).collect();
        let slopes: Vec<String> = SLOPE_PARAMS.iter().map(param_json).collect();
        println!(
            "{{\"components\": [\n{}\n], \"slopes\": [{}]}}",
            list.join(",\n"),
            slopes.join(", ")
        );
        return Ok(());
    }
    println!("Component types of a model file ([[component]] tables, `type = \"...\"`).");
    println!("A model file may set mode = \"reflection\" (default) or \"transmission\".\n");
    for c in COMPONENTS {
        let modes: Vec<&str> = c.modes.iter().map(|m| m.name()).collect();
        println!(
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
            println!(
                "  {:<12} {}{unit}\n  {:<12} values: {}; default: {}",
                p.key,
                p.doc,
                "",
                values(p),
                default(p)
            );
        }
        println!();
    }
    println!("slopes = {{ distribution, rms }}");
    for p in SLOPE_PARAMS {
        println!(
            "  {:<12} {}\n  {:<12} values: {}; default: {}",
            p.key,
            p.doc,
            "",
            values(p),
            default(p)
        );
    }
    Ok(())
}
