use super::*;

fn value(text: &str) -> toml::Value {
    let t: toml::Table = toml::from_str(&format!("x = {text}")).unwrap();
    t["x"].clone()
}

/// A fresh directory holding the given files.
fn scratch(name: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("polscat-dispersion-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (file, text) in files {
        std::fs::write(dir.join(file), text).unwrap();
    }
    dir
}

fn context(dir: &Path) -> FileContext {
    FileContext::of_model_file(&dir.join("model.toml"))
}

#[test]
fn a_sellmeier_glass_has_its_catalogue_index() {
    // Schott N-BK7: n_d = 1.5168 at the helium d line, 0.5875618 µm.
    let bk7 = value(
        "{ sellmeier = { B = [1.03961212, 0.231792344, 1.01046945], \
         C = [0.00600069867, 0.0200179144, 103.560653] } }",
    );
    let n = parse_index(&bk7, "n", None, "k", &FileContext::default()).unwrap();
    let nd = n.at(0.5875618).unwrap();
    assert!((nd.re - 1.5168).abs() < 5e-5 && nd.im == 0.0, "{nd}");
    // Normal dispersion: bluer light sees a higher index.
    assert!(n.at(0.45).unwrap().re > n.at(0.65).unwrap().re);
}

#[test]
fn cauchy_is_a_polynomial_in_inverse_square_wavelength() {
    let s = parse_scalar(
        &value("{ cauchy = [1.5, 0.004, 0.0001] }"),
        "n",
        &FileContext::default(),
    )
    .unwrap();
    let lambda: f64 = 0.6;
    let want = 1.5 + 0.004 / lambda.powi(2) + 0.0001 / lambda.powi(4);
    assert!((s.at(lambda).unwrap() - want).abs() < 1e-15);
    let a = parse_scalar(&value("{ cauchy = [1.45] }"), "n", &FileContext::default()).unwrap();
    assert_eq!(a.at(0.3).unwrap(), 1.45);
}

#[test]
fn a_table_interpolates_linearly_and_never_extrapolates() {
    let t = Table::parse("wavelength,value\n0.4,0.1\n0.5,0.3\n0.7,0.7\n", "red.csv").unwrap();
    assert_eq!(t.value(0, 0.5).unwrap(), 0.3);
    assert_eq!(t.value(0, 0.4).unwrap(), 0.1);
    assert_eq!(t.value(0, 0.7).unwrap(), 0.7);
    assert!((t.value(0, 0.45).unwrap() - 0.2).abs() < 1e-15);
    assert!((t.value(0, 0.65).unwrap() - 0.6).abs() < 1e-15);
    for outside in [0.39, 0.71, f64::NAN] {
        let e = t.value(0, outside).unwrap_err();
        assert!(
            e.contains("red.csv") && e.contains(&format!("{outside}")),
            "{e}"
        );
    }
    let one = Table::parse("wavelength,value\n0.633,0.9\n", "one.csv").unwrap();
    assert_eq!(one.value(0, 0.633).unwrap(), 0.9);
    assert!(one.value(0, 0.6331).is_err());
}

#[test]
fn malformed_tables_are_rejected_naming_the_file_and_row() {
    for (text, needle) in [
        ("lambda,n\n0.5,1.5\n", "wavelength"),
        ("wavelength\n0.5\n", "wavelength"),
        ("wavelength,n\n0.5,1.5\n0.5,1.6\n", "row 3"),
        ("wavelength,n\n0.6,1.5\n0.5,1.6\n", "row 3"),
        ("wavelength,n\n0.5,abc\n", "row 2"),
        ("wavelength,n\n0.5,1.5,2\n", "row 2"),
        ("wavelength,n\n-0.5,1.5\n", "row 2"),
        ("wavelength,n\n", "no rows"),
    ] {
        let e = Table::parse(text, "bad.csv").unwrap_err();
        assert!(e.contains("bad.csv") && e.contains(needle), "{text:?}: {e}");
    }
}

#[test]
fn an_index_table_gives_n_and_k_relative_to_the_model_file() {
    let dir = scratch(
        "index",
        &[
            (
                "metal.csv",
                "wavelength,n,k\n# a comment line\n0.4,0.2,2.0\n0.8,0.4,5.0\n",
            ),
            ("binder.csv", "wavelength,n\n0.4,1.52\n0.8,1.50\n"),
            ("k.csv", "wavelength,value\n0.4,0.0\n0.8,0.02\n"),
        ],
    );
    let files = context(&dir);
    let metal = parse_index(&value("{ table = \"metal.csv\" }"), "n", None, "k", &files).unwrap();
    let z = metal.at(0.6).unwrap();
    assert!(
        (z.re - 0.3).abs() < 1e-15 && (z.im - 3.5).abs() < 1e-15,
        "{z}"
    );
    let binder = parse_index(
        &value("{ table = \"binder.csv\" }"),
        "n",
        Some(&value("{ table = \"k.csv\" }")),
        "k",
        &files,
    )
    .unwrap();
    let z = binder.at(0.6).unwrap();
    assert!(
        (z.re - 1.51).abs() < 1e-15 && (z.im - 0.01).abs() < 1e-15,
        "{z}"
    );
    // k twice: in the table and as a key.
    let e = parse_index(
        &value("{ table = \"metal.csv\" }"),
        "n",
        Some(&value("0.1")),
        "k",
        &files,
    )
    .unwrap_err();
    assert_eq!(e.key, "k");
    assert!(e.message.contains("metal.csv"), "{e}");
    // Outside the table: the error names the file.
    let e = binder.n.value_at("n", 0.9).unwrap_err();
    assert!(e.to_string().contains("binder.csv") && e.key == "n", "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_value_forms_are_errors_naming_the_key() {
    let dir = scratch("forms", &[("two.csv", "wavelength,n,k\n0.5,1.5,0\n")]);
    let files = context(&dir);
    for (text, needle) in [
        ("\"1.5\"", "expected"),
        ("{ cauchy = [1.5], table = \"x.csv\" }", "exactly one"),
        ("{ lorentz = [1] }", "unknown form"),
        ("{ cauchy = [1, 2, 3, 4] }", "1 to 3"),
        ("{ cauchy = [] }", "1 to 3"),
        ("{ cauchy = 1.5 }", "array"),
        ("{ sellmeier = { B = [1.0], C = [0.1, 0.2] } }", "as many"),
        ("{ sellmeier = { B = [1.0] } }", "needs C"),
        ("{ sellmeier = { B = [1.0], C = [-0.1] } }", "≥ 0"),
        (
            "{ sellmeier = { B = [1.0], C = [0.1], D = [1] } }",
            "only B and C",
        ),
        ("{ table = \"missing.csv\" }", "missing.csv"),
        ("{ table = \"two.csv\" }", "wavelength,value"),
        ("{ table = 3 }", "CSV file"),
    ] {
        let e = parse_scalar(&value(text), "reflectance", &files).unwrap_err();
        assert_eq!(e.key, "reflectance", "{text}");
        assert!(e.message.contains(needle), "{text}: {e}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_sellmeier_resonance_is_an_error_at_that_wavelength() {
    let s = parse_scalar(
        &value("{ sellmeier = { B = [-2.0], C = [0.01] } }"),
        "n",
        &FileContext::default(),
    )
    .unwrap();
    let e = s.value_at("n", 0.5).unwrap_err();
    assert!(e.key == "n" && e.message.contains("0.5"), "{e}");
}

#[test]
fn films_are_read_as_grown_on_the_binder_with_errors_naming_the_film() {
    let files = FileContext::default();
    let films = parse_films(
        &value("[{ n = 1.38, thickness = 0.1 }, { n = { cauchy = [2.0, 0.01] }, k = 0.01, thickness = 0.08 }]"),
        "films",
        &files,
    )
    .unwrap();
    assert_eq!(films.len(), 2);
    let at = films_at(&films, "films", 0.5).unwrap();
    assert_eq!(
        at[0],
        Film {
            n: Complex::new(1.38, 0.0),
            thickness: 0.1
        }
    );
    assert!((at[1].n - Complex::new(2.04, 0.01)).norm() < 1e-15 && at[1].thickness == 0.08);
    for (text, key) in [
        ("{ n = 1.38 }", "films"),
        ("[1.38]", "films[0]"),
        (
            "[{ n = 1.38, thickness = 0.1 }, { n = 1.4 }]",
            "films[1].thickness",
        ),
        ("[{ thickness = 0.1 }]", "films[0].n"),
        ("[{ n = 1.38, thickness = -0.1 }]", "films[0].thickness"),
        (
            "[{ n = 1.38, thickness = 0.1, rough = 1 }]",
            "films[0].rough",
        ),
        ("[{ n = \"glass\", thickness = 0.1 }]", "films[0].n"),
        (
            "[{ n = 1.38, k = { cauchy = [1, 2, 3, 4] }, thickness = 0.1 }]",
            "films[0].k",
        ),
    ] {
        let e = parse_films(&value(text), "films", &files).unwrap_err();
        assert_eq!(e.key, key, "{text}: {e}");
    }
    let absorbing_gain = parse_films(
        &value("[{ n = 1.38, k = { cauchy = [-0.1] }, thickness = 0.1 }]"),
        "films",
        &files,
    )
    .unwrap();
    assert_eq!(
        films_at(&absorbing_gain, "films", 0.5).unwrap_err().key,
        "films[0].k"
    );
}

#[test]
fn the_wavelength_must_be_a_positive_number_of_micrometres() {
    assert_eq!(
        parse_wavelength(&value("0.633"), "wavelength").unwrap(),
        0.633
    );
    assert_eq!(parse_wavelength(&value("1"), "wavelength").unwrap(), 1.0);
    for bad in ["0", "-0.5", "nan", "\"red\"", "1e9"] {
        let e = parse_wavelength(&value(bad), "wavelength").unwrap_err();
        assert_eq!(e.key, "wavelength", "{bad}");
    }
}

#[test]
fn an_inline_table_is_the_same_as_its_file() {
    let dir = scratch(
        "inline",
        &[(
            "albedo.csv",
            "wavelength,value\n0.4,0.2\n0.6,0.8\n0.7,0.9\n",
        )],
    );
    let files = context(&dir);
    let from_file = parse_scalar(&value("{ table = \"albedo.csv\" }"), "albedo", &files).unwrap();
    let inline = parse_scalar(
        &value("{ table = [[0.4, 0.2], [0.6, 0.8], [0.7, 0.9]] }"),
        "albedo",
        &FileContext::default(),
    )
    .unwrap();
    for l in [0.4, 0.45, 0.6, 0.65, 0.7] {
        assert_eq!(inline.at(l).unwrap(), from_file.at(l).unwrap(), "{l}");
    }
    // No extrapolation, and the error names the key's table.
    let e = inline.value_at("albedo", 0.8).unwrap_err();
    assert!(e.message.contains("inline table of albedo"), "{e}");
    // An index: [λ, n] or [λ, n, k].
    let (n, k) = parse_index(
        &value("{ table = [[0.5, 1.5, 0.01], [0.6, 1.48, 0.0]] }"),
        "n",
        None,
        "k",
        &FileContext::default(),
    )
    .map(|i| (i.n, i.k))
    .unwrap();
    assert_eq!((n.at(0.55).unwrap(), k.at(0.5).unwrap()), (1.49, 0.01));
}

#[test]
fn malformed_inline_tables_name_the_key_and_row() {
    let files = FileContext::default();
    for (text, needle) in [
        ("{ table = [[0.5, 0.1], [0.4, 0.2]] }", "row 2"),
        ("{ table = [[0.5, 0.1], [0.6]] }", "row 2"),
        ("{ table = [[0.5, 0.1, 0.3]] }", "[wavelength, value]"),
        ("{ table = [[0.5, \"a\"]] }", "row 1"),
        ("{ table = [] }", "no rows"),
        ("{ table = 3 }", "list its rows"),
    ] {
        let e = parse_scalar(&value(text), "albedo", &files).unwrap_err();
        assert_eq!(e.key, "albedo", "{text}");
        assert!(e.message.contains(needle), "{text}: {e}");
    }
}
