//! Thin films on the Monte Carlo components (THEORY.md Secs. 9, 13 and 14): a film that
//! changes nothing leaves the estimate as it was, the coated rough surface keeps the exact
//! smooth limit of Sec. 9 with the coated closed forms, and an antireflection layer lets
//! more light through.

use polscat::{parse_model, Estimate, Geometry, Model, Mueller};

fn model(text: &str) -> Model {
    parse_model(text, "coated.toml").unwrap()
}

/// A rough-subsurface paint (`films` and `reflectance` as given) at 0.55 µm.
fn rough(rms: f64, reflectance: f64, films: &str, samples: usize) -> Model {
    model(&format!(
        r#"
        wavelength = 0.55
        [[component]]
        type = "rough-subsurface"
        n = 1.5
        slopes = {{ distribution = "gaussian", rms = {rms} }}
        g = 0.3
        albedo = 0.8
        reflectance = {reflectance}
        samples = {samples}
        {films}
        "#
    ))
}

fn geometries() -> Vec<Geometry> {
    [
        (60.0, -70.0, 0.0),
        (60.0, -30.0, 0.0),
        (60.0, 0.5, 0.0),
        (60.0, 45.0, 0.0),
        (60.0, 80.0, 0.0),
        (20.0, 40.0, 60.0),
        (45.0, 30.0, 135.0),
        (75.0, 60.0, -100.0),
    ]
    .into_iter()
    .map(|(ti, ts, ps)| Geometry::from_degrees(ti, ts, ps).unwrap())
    .collect()
}

const TWO_FILMS: &str =
    "films = [{ n = 2.1, k = 0.01, thickness = 0.08 }, { n = 1.38, thickness = 0.25 }]";

fn largest_difference(a: &Mueller, b: &Mueller) -> f64 {
    (a - b).abs().max()
}

#[test]
fn a_film_of_no_thickness_or_of_the_binders_own_index_leaves_the_rough_subsurface_estimate_unchanged(
) {
    let bare = rough(0.4, 0.3, "", 1024);
    for films in [
        "films = [{ n = 2.1, k = 0.3, thickness = 0.0 }]",
        "films = [{ n = 1.5, thickness = 0.37 }]",
    ] {
        let coated = rough(0.4, 0.3, films, 1024);
        for g in geometries() {
            let (a, b): (Estimate, Estimate) = (coated.estimate(&g), bare.estimate(&g));
            let m00 = b.value[(0, 0)];
            // The same facets are drawn; only the amplitudes' arithmetic differs.
            assert!(
                largest_difference(&a.value, &b.value) < 1e-10 * m00,
                "{films} {g:?}:\n{}\n{}",
                a.value,
                b.value
            );
            assert!(largest_difference(&a.stderr, &b.stderr) < 1e-10 * m00);
        }
    }
}

#[test]
fn a_coated_nearly_smooth_rough_surface_equals_coated_single_scatter_plus_diffuse() {
    // THEORY.md Sec. 9 step 5: the smooth limit is exact; at rms 0.002 every element agrees
    // to 1e-4 of m00, up to the Monte Carlo error — the retardance elements the films
    // bring included.
    let mc = rough(0.002, 0.4, TWO_FILMS, 4000);
    let smooth = model(&format!(
        r#"
        wavelength = 0.55
        [[component]]
        type = "single-scatter"
        n = 1.5
        g = 0.3
        albedo = 0.8
        {TWO_FILMS}
        [[component]]
        type = "diffuse"
        n = 1.5
        reflectance = 0.4
        {TWO_FILMS}
        "#
    ));
    let mut retardance = 0.0f64;
    for g in geometries() {
        let e = mc.estimate(&g);
        let exact = smooth.mueller(&g);
        let m00 = exact[(0, 0)];
        retardance = retardance.max(exact[(2, 3)].abs() / m00);
        for r in 0..4 {
            for c in 0..4 {
                let d = (e.value[(r, c)] - exact[(r, c)]).abs();
                assert!(
                    d < 1e-4 * m00 + 5.0 * e.stderr[(r, c)],
                    "{g:?} m{r}{c}: {} vs {} (se {}, m00 {m00})",
                    e.value[(r, c)],
                    exact[(r, c)],
                    e.stderr[(r, c)]
                );
            }
        }
    }
    // The check has teeth: the films do retard.
    assert!(retardance > 1e-3, "{retardance}");
}

#[test]
fn a_quarter_wave_antireflection_layer_raises_the_single_scattering_through_a_rough_surface() {
    // ρ = 0: single scattering alone. n_f = 1.38 at λ/(4 n_f) reflects 1.4 % at normal
    // incidence where the bare binder reflects 4 %, on the way in and again on the way out.
    let films = "films = [{ n = 1.38, thickness = 0.0996 }]";
    let (bare, coated) = (rough(0.3, 0.0, "", 4096), rough(0.3, 0.0, films, 4096));
    for (ti, ts, ps) in [(0.0, 10.0, 0.0), (20.0, 30.0, 180.0), (30.0, 20.0, 90.0)] {
        let g = Geometry::from_degrees(ti, ts, ps).unwrap();
        let (a, b) = (coated.estimate(&g), bare.estimate(&g));
        let gain = a.value[(0, 0)] / b.value[(0, 0)];
        // Two crossings near normal incidence: (0.986 / 0.96)² ≈ 1.055.
        assert!(
            gain > 1.04 && gain < 1.07,
            "{ti} {ts} {ps}: gain {gain} ({} ± {} vs {} ± {})",
            a.value[(0, 0)],
            a.stderr[(0, 0)],
            b.value[(0, 0)],
            b.stderr[(0, 0)]
        );
    }
}

#[test]
fn films_on_a_rough_subsurface_need_a_binder_index_above_one_and_name_bad_keys() {
    let text = |n: f64, films: &str| {
        format!(
            "[[component]]\ntype = \"rough-subsurface\"\nn = {n}\n\
             slopes = {{ distribution = \"gaussian\", rms = 0.3 }}\ng = 0.3\nreflectance = 0.1\n{films}\n"
        )
    };
    for (n, films, key) in [
        (1.0, "films = [{ n = 1.38, thickness = 0.1 }]", "n"),
        (1.5, "films = [{ n = 1.38 }]", "films[0].thickness"),
        (
            1.5,
            "films = [{ n = 1.38, k = -1, thickness = 0.1 }]",
            "films[0].k",
        ),
    ] {
        let e = parse_model(&text(n, films), "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("key '{key}'")) && e.contains("bad.toml"),
            "{films}: {e}"
        );
    }
    assert!(parse_model(&text(1.0, ""), "bare.toml").is_ok());
}
