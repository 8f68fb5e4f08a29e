//! Thin films on the Monte Carlo components (THEORY.md Secs. 9, 13 and 14): a film that
//! changes nothing leaves the estimate as it was, the coated rough surface keeps the exact
//! smooth limit of Sec. 9 with the coated closed forms, and an antireflection layer lets
//! more light through.

use polscat::{parse_model, Estimate, Geometry, Model, Mueller};

mod common;
use common::assert_within;

fn model(text: &str) -> Model {
    parse_model(text, "coated.toml").unwrap()
}

/// A rough-subsurface paint (`films` and `reflectance` as given) at 0.55 µm.
fn rough(rms: f64, reflectance: f64, films: &str, samples: usize) -> Model {
    rough_with(
        "phase = \"rayleigh-hg\"\ng = 0.3",
        rms,
        reflectance,
        films,
        samples,
    )
}

/// [`rough`] with the phase-function keys `phase`.
fn rough_with(phase: &str, rms: f64, reflectance: f64, films: &str, samples: usize) -> Model {
    model(&format!(
        r#"
        wavelength = 0.55
        [[component]]
        type = "rough-subsurface"
        n = 1.5
        slopes = {{ distribution = "gaussian", rms = {rms} }}
        {phase}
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
    let mut retardance = 0.0f64;
    for phase in [
        "phase = \"rayleigh-hg\"\ng = 0.3",
        "phase = \"hg\"\ng = 0.3",
        "phase = \"rayleigh\"",
    ] {
        let mc = rough_with(phase, 0.002, 0.4, TWO_FILMS, 4000);
        let smooth = model(&format!(
            r#"
        wavelength = 0.55
        [[component]]
        type = "single-scatter"
        n = 1.5
        {phase}
        albedo = 0.8
        {TWO_FILMS}
        [[component]]
        type = "diffuse"
        n = 1.5
        reflectance = 0.4
        {TWO_FILMS}
        "#
        ));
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
                        "{phase} {g:?} m{r}{c}: {} vs {} (se {}, m00 {m00})",
                        e.value[(r, c)],
                        exact[(r, c)],
                        e.stderr[(r, c)]
                    );
                }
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
fn a_coated_rough_subsurface_estimate_converts_to_other_bases_and_stokes_vectors_exactly() {
    // The coated pairs carry all sixteen elements: the Stokes vector of light with a
    // circular part, and the xyxy and plane bases with their errors, follow the samples.
    use polscat::{Basis, Stokes};
    let m = rough(0.4, 0.3, TWO_FILMS, 1024);
    let rows: Vec<Geometry> = [(30.0, 40.0, 60.0), (50.0, 20.0, 250.0), (60.0, 45.0, 0.0)]
        .iter()
        .map(|&(a, b, c)| Geometry::from_degrees(a, b, c).unwrap())
        .collect();
    let psps = m.estimate_many(&rows);
    let s_in = Stokes::new(1.0, 0.0, 0.6, 0.8);
    for (s, e) in m.stokes_many(&rows, &s_in, &|_| {}).iter().zip(&psps) {
        let direct = e.value * s_in;
        assert!((s.value - direct).abs().max() < 1e-14 * direct[0].abs());
        assert!(s.stderr[3] > 0.0);
    }
    let unpolarized = Stokes::new(1.0, 0.0, 0.0, 0.0);
    for basis in [Basis::Xyxy, Basis::Plane] {
        let converted = m.estimate_many_in(&rows, basis, &|_| {}).unwrap();
        let stokes = m
            .stokes_many_in(&rows, &unpolarized, basis, &|_| {})
            .unwrap();
        for ((g, p), (c, s)) in rows.iter().zip(&psps).zip(converted.iter().zip(&stokes)) {
            let change = basis.change(g, m.mode()).unwrap();
            let want = change.mueller(&p.value);
            assert!(
                largest_difference(&c.value, &want) < 1e-12 * want[(0, 0)],
                "{basis}"
            );
            for r in 0..4 {
                let (a, b) = (c.stderr[(r, 0)], s.stderr[r]);
                assert!(
                    (a - b).abs() <= 1e-9 * b.max(1e-300),
                    "{basis} row {r}: {a} {b}"
                );
            }
            let total = |x: &Mueller| x.component_mul(x).sum();
            let (t1, t0) = (total(&c.stderr), total(&p.stderr));
            assert!((t1 - t0).abs() < 1e-9 * t0, "{basis}: {t1} {t0}");
        }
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

/// A `radiative-transfer` model at 0.55 µm with the given extra keys.
fn rt(keys: &str) -> Model {
    model(&format!(
        "wavelength = 0.55\n[[component]]\ntype = \"radiative-transfer\"\n{}\n",
        keys.trim()
    ))
}

#[test]
fn white_furnace_beneath_a_lossless_coated_surface_returns_all_light_the_coating_does_not_reflect()
{
    // ω = 1, τ = ∞, smooth: every ray that enters eventually leaves, through the films.
    use polscat::integrate::{hemispherical, Options};
    use polscat::polar::{Coating, Complex, Film};
    use polscat::Stokes;
    let m = rt(
        "n = 1.5\ng = 0.3\nalbedo = 1.0\nsamples = 1024\nfilms = [{ n = 2.1, thickness = 0.08 }, { n = 1.38, thickness = 0.25 }]",
    );
    let films = [
        Film {
            n: Complex::new(2.1, 0.0),
            thickness: 0.08,
        },
        Film {
            n: Complex::new(1.38, 0.0),
            thickness: 0.25,
        },
    ];
    let coating = Coating::new(Complex::new(1.5, 0.0), &films, 0.55).unwrap();
    let options = Options {
        rel_tol: 2e-4,
        abs_tol: 1e-6,
        max_panels: 60,
    };
    let mut film_effect = 0.0f64;
    for theta in [0.0f64, 30.0, 60.0, 80.0] {
        let t = theta.to_radians();
        let h = hemispherical(&m, t, &Stokes::new(1.0, 0.0, 0.0, 0.0), &options).unwrap();
        let f = coating.from_air_exact(t.cos());
        let expect = 1.0 - 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr());
        let bare = polscat::polar::fresnel_coefficients(t.cos(), Complex::new(1.5, 0.0));
        let bare = 1.0 - 0.5 * (bare.r_s.norm_sqr() + bare.r_p.norm_sqr());
        film_effect = film_effect.max((expect - bare).abs());
        assert!(
            (h.stokes[0] - expect).abs() <= 1e-3,
            "θi = {theta}°: {} vs 1 − R = {expect} (error estimate {})",
            h.stokes[0],
            h.error
        );
    }
    // The check has teeth: the films change what enters by more than the tolerance.
    assert!(film_effect > 0.01, "{film_effect}");
}

#[test]
fn an_absorbing_film_over_a_white_half_space_returns_less_than_it_lets_in() {
    // ω = 1, τ = ∞: what enters through the film (T_in = 1 − R − A_in) all returns to the
    // surface, where the film absorbs again, on every encounter (total internal reflection
    // included): ∫ F₀₀ cos θs dΩs < T_in.
    use polscat::integrate::{hemispherical, Options};
    use polscat::polar::{Coating, Complex, Film};
    use polscat::Stokes;
    let m = rt("n = 1.5
g = 0.3
albedo = 1.0
samples = 4096
films = [{ n = 2.0, k = 0.1, thickness = 0.1 }]");
    let film = Film {
        n: Complex::new(2.0, 0.1),
        thickness: 0.1,
    };
    let coating = Coating::new(Complex::new(1.5, 0.0), &[film], 0.55).unwrap();
    let options = Options {
        rel_tol: 1e-3,
        abs_tol: 1e-5,
        max_panels: 40,
    };
    // Light meeting the surface from inside as a Lambertian flux would leave with
    // probability T_d/(1 − R_d) (hemispherical averages of T and |r|² from the binder):
    // not exact for the traced light (measured 2-3 % off with 4096 paths, whose own
    // error is about 1 %), but a scale the estimate must be near.
    let surface = polscat::polar::Interface::coated(coating.clone());
    let (mut t_d, mut r_d) = (0.0, 0.0);
    let steps = 20_000;
    for i in 0..steps {
        let theta = (i as f64 + 0.5) / steps as f64 * std::f64::consts::FRAC_PI_2;
        let w = 2.0 * theta.cos() * theta.sin() * std::f64::consts::FRAC_PI_2 / steps as f64;
        let (ts, tp) = surface.internal_transmittance(theta.cos());
        let f = surface.amplitudes(polscat::polar::Side::Binder, theta.cos());
        t_d += w * 0.5 * (ts + tp);
        r_d += w * 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr());
    }
    let leaves = t_d / (1.0 - r_d);
    for theta in [0.0f64, 60.0] {
        let t = theta.to_radians();
        let h = hemispherical(&m, t, &Stokes::new(1.0, 0.0, 0.0, 0.0), &options).unwrap();
        let f = coating.from_air_exact(t.cos());
        let cos_in = f.cos_iota_t.re;
        let t_in = 1.5 * cos_in / t.cos() * 0.5 * (f.t_s.norm_sqr() + f.t_p.norm_sqr());
        let r = 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr());
        assert!(
            1.0 - r - t_in > 0.02,
            "the film absorbs on the way in: {r} {t_in}"
        );
        let returned = h.stokes[0] / t_in;
        assert!(
            h.stokes[0] < t_in - 0.02 && (returned / leaves - 1.0).abs() < 0.06,
            "θi = {theta}°: {} returned of {t_in} let in ({returned} against {leaves})",
            h.stokes[0]
        );
    }
}

#[test]
fn first_order_beneath_a_coated_smooth_surface_is_coated_single_scattering() {
    // Order 1 under a flat surface has no randomness left (the flight depth is integrated
    // in closed form): it equals THEORY.md Sec. 4 with the coated amplitudes.
    for phase in ["rayleigh-hg", "hg"] {
        let mc = rt(&format!(
            "n = 1.5\ng = 0.3\nphase = \"{phase}\"\nalbedo = 0.8\nmax_order = 1\nsamples = 64\n{TWO_FILMS}"
        ));
        let exact = model(&format!(
            "wavelength = 0.55\n[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.3\nphase = \"{phase}\"\nalbedo = 0.8\n{TWO_FILMS}\n"
        ));
        for g in geometries() {
            let (a, b) = (mc.estimate(&g).value, exact.mueller(&g));
            assert!(
                largest_difference(&a, &b) <= 1e-10 * b.abs().max(),
                "{phase} {g:?}\n{a}\n{b}"
            );
        }
    }
}

#[test]
fn first_order_beneath_a_coated_rough_surface_is_the_single_term_of_coated_rough_subsurface() {
    let slopes = "slopes = { distribution = \"gaussian\", rms = 0.3 }";
    let mc = rt(&format!(
        "n = 1.5\n{slopes}\ng = 0.3\nalbedo = 0.9\nmax_order = 1\nsamples = 8192\n{TWO_FILMS}"
    ));
    let single = model(&format!(
        "wavelength = 0.55\n[[component]]\ntype = \"rough-subsurface\"\nn = 1.5\n{slopes}\ng = 0.3\nalbedo = 0.9\nreflectance = 0.0\nsamples = 8192\nseed = 5\n{TWO_FILMS}\n"
    ));
    for (ti, ts, ps) in [
        (60.0, 30.0, 0.0),
        (60.0, 60.0, 180.0),
        (30.0, 45.0, 70.0),
        (70.0, 10.0, -100.0),
    ] {
        let g = Geometry::from_degrees(ti, ts, ps).unwrap();
        let (a, b) = (mc.estimate(&g), single.estimate(&g));
        assert_within(&a, &b, 4.5, 1e-12, &format!("{g:?}"));
        let m00 = b.value[(0, 0)];
        assert!((a.value[(0, 0)] - m00).abs() < 0.03 * m00);
    }
}

#[test]
fn films_on_radiative_transfer_need_a_binder_index_above_one_and_name_bad_keys() {
    for (n, films, key) in [
        (1.0, "films = [{ n = 1.38, thickness = 0.1 }]", "n"),
        (1.5, "films = [{ n = 1.38 }]", "films[0].thickness"),
    ] {
        let text =
            format!("[[component]]\ntype = \"radiative-transfer\"\nn = {n}\ng = 0.3\n{films}\n");
        let e = parse_model(&text, "bad.toml").unwrap_err().to_string();
        assert!(
            e.contains(&format!("key '{key}'")) && e.contains("bad.toml"),
            "{films}: {e}"
        );
    }
}
