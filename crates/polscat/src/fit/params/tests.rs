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
    resolve(&table(), "red.toml", &specs?, &[0.633]).map(|(p, _)| p)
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
    let p = free("component[1].g component[2].weight component[2].reflectance=0.01:0.5").unwrap();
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
    let text =
        format!("{RED}\n[[component]]\ntype = \"single-scatter\"\nn = 1.5\nphase = \"rayleigh\"\n");
    let table: toml::Table = text.parse().unwrap();
    crate::config::model_from_table(&table, "red").unwrap();
    let spec = |t: &str| vec![t.parse::<FreeSpec>().unwrap()];
    let (p, _) = resolve(&table, "red.toml", &spec("g"), &[0.633]).unwrap();
    assert_eq!(p[0].targets.iter().map(|t| t.0).collect::<Vec<_>>(), [1]);
    let e = resolve(&table, "red.toml", &spec("component[3].g"), &[0.633])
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
        let e = resolve(&table, "red", &[path.parse().unwrap()], &[0.633])
            .unwrap_err()
            .to_string();
        assert!(e.contains("component[1].n is a dispersion"), "{path}: {e}");
    }
    assert!(resolve(
        &table,
        "red",
        &["component[0].n".parse().unwrap()],
        &[0.633]
    )
    .is_ok());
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

const DISPERSIVE: &str = r#"wavelength = 0.5
[[component]]
type = "facet"
n = { cauchy = [1.45, 0.004] }   # binder
slopes = { distribution = "gaussian", rms = 0.05 }

[[component]]
type = "lambertian"
reflectance = 0.5
"#;

fn dispersive(text: &str, wavelengths: &[f64]) -> Result<Vec<FreeParameter>, FitError> {
    let table: toml::Table = DISPERSIVE.parse().unwrap();
    let specs: Result<Vec<FreeSpec>, _> = text.split(' ').map(str::parse).collect();
    resolve(&table, "d.toml", &specs?, wavelengths).map(|(p, _)| p)
}

#[test]
fn a_cauchy_coefficient_is_a_free_parameter_of_every_wavelength() {
    let p = dispersive("n.cauchy[0] component[0].n.cauchy[1]=-0.1:0.1", &[0.5, 0.6]).unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(p[0].path, "n.cauchy[0]");
    assert_eq!((p[0].start, p[1].start), (1.45, 0.004));
    assert_eq!((p[1].lower, p[1].upper), (-0.1, 0.1));
    assert!(p.iter().all(|q| q.wavelength.is_none()));
    let table: toml::Table = DISPERSIVE.parse().unwrap();
    let t = apply(&table, &p, &[1.5, 0.01], Some(0.6));
    let n = &t["component"][0]["n"]["cauchy"];
    assert_eq!((n[0].as_float(), n[1].as_float()), (Some(1.5), Some(0.01)));
    let out = edit_model_text(DISPERSIVE, &p, &[1.5, 0.01]).unwrap();
    assert!(
        out.contains("n = { cauchy = [1.5, 0.01] }   # binder"),
        "{out}"
    );
    crate::config::parse_model(&out, "fitted").unwrap();
}

#[test]
fn a_key_freed_at_each_wavelength_is_one_parameter_per_wavelength() {
    let p = dispersive("reflectance@each slopes.rms", &[0.45, 0.6]).unwrap();
    let paths: Vec<&str> = p.iter().map(|q| q.path.as_str()).collect();
    assert_eq!(paths, ["reflectance@0.45", "reflectance@0.6", "slopes.rms"]);
    assert_eq!(
        p.iter().map(|q| q.wavelength).collect::<Vec<_>>(),
        [Some(0.45), Some(0.6), None]
    );
    // Each wavelength's model gets its own value, and the shared ones.
    let table: toml::Table = DISPERSIVE.parse().unwrap();
    for (lambda, rho) in [(0.45, 0.2), (0.6, 0.7)] {
        let t = apply(&table, &p, &[0.2, 0.7, 0.1], Some(lambda));
        assert_eq!(t["component"][1]["reflectance"].as_float(), Some(rho));
        assert_eq!(t["component"][0]["slopes"]["rms"].as_float(), Some(0.1));
    }
    // The fitted file holds the values as a table over the data's wavelengths.
    let out = edit_model_text(DISPERSIVE, &p, &[0.2, 0.7, 0.1]).unwrap();
    assert!(
        out.contains("reflectance = { table = [[0.45, 0.2], [0.6, 0.7]] }"),
        "{out}"
    );
    let fitted: toml::Table = out.parse().unwrap();
    let rho = crate::dispersion::parse_scalar(
        &fitted["component"][1]["reflectance"],
        "reflectance",
        &crate::dispersion::FileContext::default(),
    )
    .unwrap();
    assert_eq!((rho.at(0.45).unwrap(), rho.at(0.6).unwrap()), (0.2, 0.7));
    // A table-valued key starts, at each wavelength, from its value there.
    let table: toml::Table = out.parse().unwrap();
    let spec = vec!["reflectance@each".parse::<FreeSpec>().unwrap()];
    let (p, _) = resolve(&table, "d.toml", &spec, &[0.45, 0.5, 0.6]).unwrap();
    let starts: Vec<f64> = p.iter().map(|q| q.start).collect();
    let between = 0.2 + (0.5 - 0.45) / (0.6 - 0.45) * (0.7 - 0.2);
    assert_eq!((starts[0], starts[2]), (0.2, 0.7));
    assert!((starts[1] - between).abs() < 1e-12, "{starts:?}");
}

#[test]
fn a_key_freed_at_each_wavelength_of_data_at_one_is_written_as_a_number() {
    let p = dispersive("reflectance@each", &[0.5]).unwrap();
    assert_eq!(p[0].path, "reflectance@0.5");
    let out = edit_model_text(DISPERSIVE, &p, &[0.3]).unwrap();
    assert!(out.contains("reflectance = 0.3\n"), "{out}");
}

#[test]
fn per_wavelength_and_coefficient_paths_are_checked() {
    for (text, needle) in [
        ("n.cauchy[0]@each", "without @each"),
        ("n.cauchy[3]", "[0], [1], [2]"),
        ("n.cauchy[x]", "KEY.cauchy[J]"),
        ("reflectance@0.5", "'each'"),
        ("reflectance@each component[1].reflectance", "already free"),
        ("n", "is a dispersion"),
        ("reflectance.cauchy[0]", "no number"),
    ] {
        let e = dispersive(text, &[0.5]).unwrap_err().to_string();
        assert!(e.contains(needle), "{text}: {e}");
    }
}
