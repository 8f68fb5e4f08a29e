//! Optical constants and colour-dependent scalars that vary with wavelength (THEORY.md
//! Sec. 14) in every component type: a dispersion evaluated at the model's wavelength is
//! the number model at that value, and a wavelength outside a table is an error naming the
//! file, the component and the key.

use polscat::config::parse_model_at;
use polscat::dispersion::Spectrum;
use polscat::{parse_model, Geometry, Model};

fn geometries() -> Vec<Geometry> {
    [
        (0.0, 10.0, 180.0),
        (30.0, 30.0, 0.0),
        (45.0, 20.0, 120.0),
        (60.0, 70.0, 60.0),
    ]
    .iter()
    .map(|&(i, s, phi)| Geometry::from_degrees(i, s, phi).unwrap())
    .collect()
}

fn assert_same(a: &Model, b: &Model, what: &str) {
    for g in geometries() {
        assert_eq!(a.mueller(&g), b.mueller(&g), "{what}: {g:?}");
    }
}

/// A model file with each component type whose index is `n` (a number or a dispersion,
/// as written) and, for the facet, extinction `k`.
fn binder_model(n: &str, k: &str) -> String {
    format!(
        "[[component]]\ntype = \"facet\"\nn = {n}\nk = {k}\n\
         slopes = {{ distribution = \"gaussian\", rms = 0.2 }}\n\
         [[component]]\ntype = \"single-scatter\"\nn = {n}\ng = 0.3\nweight = 0.2\n\
         [[component]]\ntype = \"diffuse\"\nn = {n}\nreflectance = 0.4\n\
         [[component]]\ntype = \"maxwell-beard\"\nn = {n}\nk = {k}\n\
         slopes = {{ distribution = \"exponential\", rms = 0.3 }}\nrho_d = 0.1\n"
    )
}

#[test]
fn a_cauchy_binder_scatters_at_each_wavelength_as_the_number_index_of_that_wavelength() {
    let n = Spectrum::Cauchy(vec![1.5, 0.004, 1e-4]);
    let k = Spectrum::Cauchy(vec![0.01, 0.002]);
    let dispersed = binder_model(
        "{ cauchy = [1.5, 0.004, 1e-4] }",
        "{ cauchy = [0.01, 0.002] }",
    );
    let mut seen = Vec::new();
    for lambda in [0.45, 0.7] {
        let (n, k) = (n.at(lambda).unwrap(), k.at(lambda).unwrap());
        let numbers = binder_model(&format!("{n:?}"), &format!("{k:?}"));
        let expected = parse_model(&numbers, "numbers").unwrap();
        let got = parse_model_at(&dispersed, "cauchy", Some(lambda)).unwrap();
        assert_same(&got, &expected, &format!("λ = {lambda}"));
        seen.push(got.mueller(&geometries()[1])[(0, 0)]);
    }
    // Normal dispersion: the binder reflects more in the blue.
    assert!(seen[0] > seen[1], "{seen:?}");
}

#[test]
fn a_sellmeier_binder_equals_the_number_index_it_gives() {
    let b = vec![1.03961212, 0.231792344, 1.01046945];
    let c = vec![0.00600069867, 0.0200179144, 103.560653];
    let n = Spectrum::Sellmeier {
        b: b.clone(),
        c: c.clone(),
    }
    .at(0.5876)
    .unwrap();
    assert!((n - 1.5168).abs() < 1e-4, "BK7 at the d line: {n}");
    let form = format!("{{ sellmeier = {{ B = {b:?}, C = {c:?} }} }}");
    let got = parse_model_at(&binder_model(&form, "0"), "sellmeier", Some(0.5876)).unwrap();
    let expected = parse_model(&binder_model(&format!("{n:?}"), "0"), "numbers").unwrap();
    assert_same(&got, &expected, "sellmeier");
}

/// A directory holding the named files, removed when dropped.
struct Dir(std::path::PathBuf);

impl Dir {
    fn with(name: &str, files: &[(&str, &str)]) -> Dir {
        let dir = std::env::temp_dir().join(format!("polscat-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (file, text) in files {
            std::fs::write(dir.join(file), text).unwrap();
        }
        Dir(dir)
    }

    fn origin(&self) -> String {
        self.0.join("paint.toml").display().to_string()
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const ALBEDO: &[(f64, f64)] = &[(0.4, 0.35), (0.55, 0.8), (0.7, 0.97)];

/// Every colour-dependent scalar of every type: `value` as written for each.
fn scalar_model(value: &str) -> String {
    format!(
        "[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.3\nalbedo = {value}\n\
         [[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = {value}\n\
         [[component]]\ntype = \"lambertian\"\nreflectance = {value}\nweight = 0.5\n\
         [[component]]\ntype = \"rough-subsurface\"\nn = 1.5\ng = 0.3\nalbedo = {value}\n\
         reflectance = {value}\nslopes = {{ distribution = \"gaussian\", rms = 0.3 }}\nsamples = 64\n\
         [[component]]\ntype = \"radiative-transfer\"\nn = 1.5\ng = 0.3\nalbedo = {value}\n\
         thickness = 2\nsubstrate = {value}\nsamples = 16\n"
    )
}

#[test]
fn a_table_dispersed_albedo_reproduces_the_constant_model_at_each_table_node() {
    let csv: String = std::iter::once("wavelength,value\n".to_string())
        .chain(ALBEDO.iter().map(|(w, a)| format!("{w},{a}\n")))
        .collect();
    let dir = Dir::with("albedo", &[("albedo.csv", &csv)]);
    let dispersed = scalar_model("{ table = \"albedo.csv\" }");
    for &(lambda, albedo) in ALBEDO {
        let got = parse_model_at(&dispersed, &dir.origin(), Some(lambda)).unwrap();
        let expected = parse_model(&scalar_model(&format!("{albedo:?}")), "numbers").unwrap();
        assert_same(&got, &expected, &format!("λ = {lambda}"));
    }
    // Between nodes, the linear interpolation of the table.
    let between = parse_model_at(&dispersed, &dir.origin(), Some(0.625)).unwrap();
    let expected = parse_model(&scalar_model(&format!("{:?}", 0.5 * (0.8 + 0.97))), "mid").unwrap();
    assert_same(&between, &expected, "λ = 0.625");
}

#[test]
fn an_index_table_with_a_k_column_gives_the_facet_its_extinction() {
    let dir = Dir::with(
        "nk",
        &[("metal.csv", "wavelength,n,k\n0.4,1.7,0.5\n0.8,1.9,0.3\n")],
    );
    let table = "[[component]]\ntype = \"facet\"\nn = { table = \"metal.csv\" }\n\
                 slopes = { distribution = \"gaussian\", rms = 0.2 }\n";
    let got = parse_model_at(table, &dir.origin(), Some(0.8)).unwrap();
    let numbers = "[[component]]\ntype = \"facet\"\nn = 1.9\nk = 0.3\n\
                   slopes = { distribution = \"gaussian\", rms = 0.2 }\n";
    assert_same(&got, &parse_model(numbers, "numbers").unwrap(), "n, k");
    let twice = table.replace("n = {", "k = 0.1\nn = {");
    let e = parse_model_at(&twice, &dir.origin(), Some(0.8))
        .unwrap_err()
        .to_string();
    assert!(e.contains("key 'k'") && e.contains("metal.csv"), "{e}");
}

#[test]
fn a_wavelength_outside_a_table_is_an_error_naming_the_file_component_and_key() {
    let dir = Dir::with(
        "range",
        &[
            ("binder.csv", "wavelength,n\n0.4,1.52\n0.7,1.50\n"),
            ("grey.csv", "wavelength,value\n0.4,0.2\n0.7,0.3\n"),
        ],
    );
    let model = "[[component]]\ntype = \"facet\"\nn = 1.5\n\
                 slopes = { distribution = \"gaussian\", rms = 0.2 }\n\
                 [[component]]\ntype = \"diffuse\"\nn = { table = \"binder.csv\" }\n\
                 reflectance = { table = \"grey.csv\" }\n";
    assert!(parse_model_at(model, &dir.origin(), Some(0.55)).is_ok());
    let e = parse_model_at(model, &dir.origin(), Some(0.9))
        .unwrap_err()
        .to_string();
    for needle in [
        "paint.toml",
        "component[1] (diffuse)",
        "key 'n'",
        "binder.csv",
        "0.9",
    ] {
        assert!(e.contains(needle), "{needle}: {e}");
    }
    let e = parse_model_at(
        &model.replace("{ table = \"binder.csv\" }", "1.5"),
        &dir.origin(),
        Some(0.3),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("key 'reflectance'") && e.contains("grey.csv"),
        "{e}"
    );
}

#[test]
fn a_dispersion_outside_the_key_range_is_an_error_naming_the_wavelength() {
    let dir = Dir::with(
        "bright",
        &[("bright.csv", "wavelength,value\n0.4,0.9\n0.7,1.2\n")],
    );
    let model = "[[component]]\ntype = \"lambertian\"\nreflectance = { table = \"bright.csv\" }\n";
    assert!(parse_model_at(model, &dir.origin(), Some(0.4)).is_ok());
    let e = parse_model_at(model, &dir.origin(), Some(0.7))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("key 'reflectance'") && e.contains("0.7 µm") && e.contains("bright.csv"),
        "{e}"
    );
}

#[test]
fn keys_that_do_not_vary_with_wavelength_refuse_a_dispersion() {
    let model = "[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = { cauchy = [0.3] }\n";
    let e = parse_model(model, "g.toml").unwrap_err().to_string();
    assert!(
        e.contains("key 'g'") && e.contains("expected a number"),
        "{e}"
    );
}
