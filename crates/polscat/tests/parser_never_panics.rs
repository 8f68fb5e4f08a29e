//! Random and mutated model-file text never makes the parser panic: every input is either
//! a valid model or a `ConfigError`, and a model it accepts evaluates to finite numbers.
//! The mutations start from the example paints and the reference models: characters and
//! lines deleted, duplicated, swapped or replaced, values replaced by hostile tokens, keys
//! added.

use polscat::config::{ConfigError, COMPONENTS, SLOPE_PARAMS};
use polscat::{parse_model, Geometry};
use proptest::prelude::*;

const SEEDS: &[&str] = &[
    include_str!("../../../examples/white-paint.toml"),
    include_str!("../../../examples/red-paint.toml"),
    include_str!("reference/combination_red.toml"),
    include_str!("reference/diffuse_grey.toml"),
    include_str!("reference/diffuse_white.toml"),
    include_str!("reference/facet_exponential_absorbing.toml"),
    include_str!("reference/facet_gaussian.toml"),
    include_str!("reference/facet_metal.toml"),
    include_str!("reference/facet_transmission_exponential.toml"),
    include_str!("reference/facet_transmission_gaussian.toml"),
    include_str!("reference/maxwell_beard.toml"),
    include_str!("reference/single_scatter_backward.toml"),
    include_str!("reference/single_scatter_g03.toml"),
    include_str!("reference/single_scatter_unpolarized_hg.toml"),
];

const TOKENS: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1",
    "1.5",
    "0.999999999",
    "1.0000001",
    "1e-320",
    "1e300",
    "1e400",
    "nan",
    "+nan",
    "inf",
    "-inf",
    "+inf",
    "\"\"",
    "\"gaussian\"",
    "\"exponential\"",
    "\"transmission\"",
    "\"reflection\"",
    "\"facet\"",
    "\"diffuse\"",
    "\"hg\"",
    "\"rayleigh-hg\"",
    "true",
    "[]",
    "[1, 2]",
    "{}",
    "{ distribution = \"gaussian\" }",
    "{ rms = 0.1 }",
    "{ distribution = \"exponential\", rms = inf }",
    "{ distribution = 1, rms = \"x\" }",
    "1979-05-27",
    "0x10",
    "9223372036854775807",
    "-9223372036854775808",
    "'''x'''",
    "\"\\u0000\"",
    "=",
    "[[component]]",
    "[component]",
    "[",
    "\"",
];

/// Every key a model file knows, and some it does not.
fn keys() -> Vec<String> {
    let mut v: Vec<String> = COMPONENTS
        .iter()
        .flat_map(|c| c.params.iter().map(|p| p.key.to_string()))
        .chain(SLOPE_PARAMS.iter().map(|p| format!("slopes.{}", p.key)))
        .collect();
    v.extend(
        [
            "mode",
            "type",
            "component",
            "bogus",
            "slopes",
            "\"\"",
            "n.re",
        ]
        .map(String::from),
    );
    v
}

#[derive(Clone, Debug)]
enum Mutation {
    DeleteChar(usize),
    DuplicateChar(usize),
    ReplaceChar(usize, char),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    ReplaceValue(usize, usize),
    InsertLine(usize, usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let any = any::<usize>();
    prop_oneof![
        any.prop_map(Mutation::DeleteChar),
        any.prop_map(Mutation::DuplicateChar),
        (
            any,
            prop::sample::select(
                &[
                    '=', '"', '[', ']', '{', '}', ',', '.', '-', '\n', '#', '0', '9', 'e', ' ',
                    '\'', '\\', 'é'
                ][..]
            )
        )
            .prop_map(|(i, c)| Mutation::ReplaceChar(i, c)),
        any.prop_map(Mutation::DeleteLine),
        any.prop_map(Mutation::DuplicateLine),
        (any, any).prop_map(|(i, j)| Mutation::SwapLines(i, j)),
        (any, any).prop_map(|(i, t)| Mutation::ReplaceValue(i, t)),
        (any, any, any).prop_map(|(i, k, t)| Mutation::InsertLine(i, k, t)),
    ]
}

fn apply(text: &str, m: &Mutation, keys: &[String]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let nc = chars.len().max(1);
    let nl = lines.len().max(1);
    match *m {
        Mutation::DeleteChar(i) if !chars.is_empty() => {
            chars.remove(i % nc);
        }
        Mutation::DuplicateChar(i) if !chars.is_empty() => {
            let c = chars[i % nc];
            chars.insert(i % nc, c);
        }
        Mutation::ReplaceChar(i, c) if !chars.is_empty() => chars[i % nc] = c,
        Mutation::DeleteLine(i) if !lines.is_empty() => {
            lines.remove(i % nl);
            return lines.join("\n");
        }
        Mutation::DuplicateLine(i) if !lines.is_empty() => {
            let l = lines[i % nl].clone();
            lines.insert(i % nl, l);
            return lines.join("\n");
        }
        Mutation::SwapLines(i, j) if !lines.is_empty() => {
            lines.swap(i % nl, j % nl);
            return lines.join("\n");
        }
        Mutation::ReplaceValue(i, t) if !lines.is_empty() => {
            let l = &mut lines[i % nl];
            if let Some(eq) = l.find('=') {
                l.truncate(eq + 1);
                l.push(' ');
                l.push_str(TOKENS[t % TOKENS.len()]);
            }
            return lines.join("\n");
        }
        Mutation::InsertLine(i, k, t) => {
            let line = format!("{} = {}", keys[k % keys.len()], TOKENS[t % TOKENS.len()]);
            lines.insert(i % (lines.len() + 1), line);
            return lines.join("\n");
        }
        _ => {}
    }
    chars.into_iter().collect()
}

/// Parses `text`; a panic fails the property (proptest catches it), an accepted model must
/// evaluate to finite numbers, and an error must say where.
fn check(text: &str) -> Result<(), TestCaseError> {
    match parse_model(text, "fuzz.toml") {
        Ok(model) => {
            for (ti, ts, ps) in [
                (0.0, 0.0, 0.0),
                (30.0, 30.0, 0.0),
                (60.0, 10.0, 135.0),
                (89.0, 90.0, 180.0),
            ] {
                let m = model.mueller(&Geometry::from_degrees(ti, ts, ps).unwrap());
                prop_assert!(
                    m.iter().all(|x| x.is_finite()),
                    "accepted model gives non-finite values at ({}, {}, {}):\n{}\n{:?}",
                    ti,
                    ts,
                    ps,
                    text,
                    model
                );
            }
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(
                msg.starts_with("fuzz.toml: "),
                "error does not name the file: {}",
                msg
            );
            if let ConfigError::Invalid { key, .. } = &e {
                prop_assert!(
                    msg.contains(&format!("key '{key}'")),
                    "error does not name the key: {}",
                    msg
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_model_files_never_panic_the_parser(
        seed in 0..SEEDS.len(),
        mutations in prop::collection::vec(mutation(), 1..6),
    ) {
        let keys = keys();
        let mut text = SEEDS[seed].to_string();
        for m in &mutations {
            text = apply(&text, m, &keys);
        }
        check(&text)?;
    }

    #[test]
    fn random_text_never_panics_the_parser(text in "\\PC{0,200}") {
        check(&text)?;
    }

    #[test]
    fn random_toml_like_text_never_panics_the_parser(
        text in "(mode = \"(reflection|transmission|x)\"\n)?(\\[\\[component\\]\\]\n(type = \"(facet|single-scatter|diffuse|lambertian|maxwell-beard|x)\"\n)?([a-z_]{1,11} = (-?[0-9]{1,3}(\\.[0-9]{0,4})?|\"[a-z-]{0,12}\"|inf|nan|\\{ ?distribution = \"(gaussian|exponential)\", rms = -?[0-9.]{1,4} ?\\})\n){0,6}){0,3}"
    ) {
        check(&text)?;
    }
}

#[test]
fn every_seed_is_a_valid_model() {
    for (i, s) in SEEDS.iter().enumerate() {
        assert!(parse_model(s, "seed").is_ok(), "seed {i}");
    }
}

#[test]
fn non_finite_parameters_are_rejected_with_the_key() {
    for (text, key) in [
        ("[[component]]\ntype = \"facet\"\nn = inf\nslopes = { distribution = \"gaussian\", rms = 0.1 }\n", "n"),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\nk = inf\nslopes = { distribution = \"gaussian\", rms = 0.1 }\n", "k"),
        ("[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = inf }\n", "slopes.rms"),
        ("[[component]]\ntype = \"facet\"\nn = nan\nslopes = { distribution = \"gaussian\", rms = 0.1 }\n", "n"),
        ("[[component]]\ntype = \"lambertian\"\nreflectance = 0.5\nweight = inf\n", "weight"),
        ("[[component]]\ntype = \"maxwell-beard\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.1 }\nrho_v = inf\n", "rho_v"),
        ("[[component]]\ntype = \"maxwell-beard\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.1 }\nomega = inf\n", "omega"),
    ] {
        let e = parse_model(text, "m.toml").unwrap_err();
        match &e {
            ConfigError::Invalid { key: k, .. } => assert_eq!(k, key, "{e}"),
            other => panic!("{other}"),
        }
    }
}
