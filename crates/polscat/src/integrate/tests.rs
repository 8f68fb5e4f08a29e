use super::*;
use crate::config::parse_model;
use crate::polar::{fresnel_coefficients, Complex};

fn unpolarized() -> Stokes {
    Stokes::new(1.0, 0.0, 0.0, 0.0)
}

fn fresnel_reflectance(theta_i: f64, n: f64) -> f64 {
    let f = fresnel_coefficients(theta_i.cos(), Complex::new(n, 0.0));
    0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr())
}

#[test]
fn gauss_kronrod_is_exact_for_polynomials_of_degree_22() {
    let f = |x: f64| Sample {
        value: Stokes::new(23.0 * x.powi(22), 0.0, 0.0, 0.0),
        quad_err: 0.0,
        carried_err: 0.0,
        evaluations: 1,
    };
    let x = nodes(0.0, 1.0);
    let p = panel(0.0, 1.0, &x.map(f));
    assert!((p.result.value[0] - 1.0).abs() < 1e-14);
}

#[test]
fn noisy_integrand_stops_at_its_noise_level_and_reports_it() {
    // x² on [0, 1] with a deterministic "Monte Carlo" error of ±1e-4 at every point,
    // each reported as its standard error.
    let f = |x: f64| {
        let wobble = ((x * 1e4).sin() * 43758.545).fract();
        Sample {
            value: Stokes::new(x * x + 1e-4 * wobble, 0.0, 0.0, 0.0),
            quad_err: 0.0,
            carried_err: 1e-4,
            evaluations: 1,
        }
    };
    let r = adaptive(&[0.0, 1.0], &Options::default(), |x| {
        x.iter().map(|&x| f(x)).collect()
    });
    assert!(r.evaluations < 15 * 50, "{} evaluations", r.evaluations);
    let error = r.quad_err + r.carried_err;
    assert!((r.value[0] - 1.0 / 3.0).abs() <= error, "{r:?}");
    assert!(error < 1e-3);
}

#[test]
fn white_paint_reflects_all_but_the_specular_fresnel_reflectance() {
    let model = parse_model(
        "[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 1.0\n",
        "white.toml",
    )
    .unwrap();
    for deg in [0.0, 20.0, 45.0, 60.0, 80.0] {
        let ti = f64::to_radians(deg);
        let r = hemispherical(&model, ti, &unpolarized(), &Options::default()).unwrap();
        let expected = 1.0 - fresnel_reflectance(ti, 1.5);
        assert!(
            (r.stokes[0] - expected).abs() < 1e-9,
            "θi = {deg}: {} vs {expected}",
            r.stokes[0]
        );
        assert!(r.error < 1e-9, "θi = {deg}: error {}", r.error);
    }
}

#[test]
fn lambertian_reflector_reflects_its_reflectance() {
    let model = parse_model(
        "[[component]]\ntype = \"lambertian\"\nreflectance = 0.37\n",
        "l.toml",
    )
    .unwrap();
    let r = hemispherical(
        &model,
        0.3,
        &Stokes::new(1.0, 0.0, 1.0, 0.0),
        &Options::default(),
    )
    .unwrap();
    assert!((r.stokes[0] - 0.37).abs() < 1e-12);
    assert!(r.stokes.fixed_rows::<3>(1).norm() < 1e-15);
}

fn facet(mode: &str, rms: f64) -> Model {
    parse_model(
        &format!(
            "mode = \"{mode}\"\n[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = {{ distribution = \"gaussian\", rms = {rms} }}\n"
        ),
        "facet.toml",
    )
    .unwrap()
}

#[test]
fn narrow_facets_reflect_and_transmit_the_fresnel_fractions() {
    let (r_model, t_model) = (facet("reflection", 0.01), facet("transmission", 0.01));
    for deg in [20.0, 45.0] {
        let ti = f64::to_radians(deg);
        let opts = Options::default();
        let r = hemispherical(&r_model, ti, &unpolarized(), &opts).unwrap();
        let t = hemispherical(&t_model, ti, &unpolarized(), &opts).unwrap();
        let rf = fresnel_reflectance(ti, 1.5);
        // Facets tilted by ~0.01 rad change R by O(rms²).
        assert!(
            (r.stokes[0] - rf).abs() < 1e-3 * rf,
            "R {} vs {rf}",
            r.stokes[0]
        );
        assert!(
            (t.stokes[0] - (1.0 - rf)).abs() < 1e-3,
            "T {} vs {}",
            t.stokes[0],
            1.0 - rf
        );
        let sum = r.stokes[0] + t.stokes[0];
        assert!(
            (sum - 1.0).abs() <= r.error + t.error + 1e-12,
            "θi = {deg}: R + T = {sum}, errors {} {}",
            r.error,
            t.error
        );
        assert!(r.error + t.error < 1e-6);
    }
}

/// The paper's CARC paint (facets plus Monte Carlo volume scattering beneath the same
/// rough surface), with `samples` facet pairs per geometry.
fn carc(samples: usize) -> Model {
    parse_model(
        &format!(
            "[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = {{ distribution = \"exponential\", rms = 2.0 }}\n\
             [[component]]\ntype = \"rough-subsurface\"\nn = 1.5\nslopes = {{ distribution = \"exponential\", rms = 2.0 }}\n\
             g = 0.3\nphase = \"rayleigh-hg\"\nalbedo = 1.0\nreflectance = 0.05\nsamples = {samples}\nseed = 1\n"
        ),
        "carc.toml",
    )
    .unwrap()
}

#[test]
fn batched_monte_carlo_integral_equals_the_point_by_point_one() {
    // Sharing the incident side across a batch changes no number: each geometry's
    // estimate is the one `Model::estimate` draws for itself.
    let model = carc(64);
    let opts = Options::default();
    for s_in in [unpolarized(), Stokes::new(1.0, 0.0, 1.0, 0.0)] {
        let batched = hemispherical(&model, 1.0, &s_in, &opts).unwrap();
        let pointwise = integrate_with(&model, 1.0, &s_in, &opts, Batches::PerNode, |gs| {
            gs.iter().map(|g| model.estimate(g)).collect()
        })
        .unwrap();
        assert_eq!(batched, pointwise);
        assert!(batched.error > 0.0 && batched.evaluations > 15 * 15);
    }
}

#[test]
fn progress_counts_every_model_evaluation() {
    let model = carc(16);
    let count = std::sync::atomic::AtomicUsize::new(0);
    let tick = |k: usize| {
        count.fetch_add(k, std::sync::atomic::Ordering::Relaxed);
    };
    let r = hemispherical_with_progress(&model, 0.5, &unpolarized(), &Options::default(), &tick)
        .unwrap();
    // Nodes at θs = 0 have zero weight and are counted without evaluating the model.
    let zero_weight = r.evaluations - count.into_inner();
    assert!(zero_weight < r.evaluations / 100, "{r:?}, {zero_weight}");
}

#[test]
fn nearly_smooth_monte_carlo_subsurface_budget_equals_the_closed_form_one() {
    // THEORY.md Sec. 9: beneath a nearly smooth surface the Monte Carlo model is single
    // scattering plus the diffuse bulk under a smooth interface; so are their budgets.
    let mc = parse_model(
        "[[component]]\ntype = \"rough-subsurface\"\nn = 1.5\n\
         slopes = { distribution = \"exponential\", rms = 0.001 }\n\
         g = 0.3\nphase = \"rayleigh-hg\"\nalbedo = 0.8\nreflectance = 0.4\nsamples = 500\n",
        "rough.toml",
    )
    .unwrap();
    let smooth = parse_model(
        "[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.3\nphase = \"rayleigh-hg\"\nalbedo = 0.8\n\
         [[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 0.4\n",
        "smooth.toml",
    )
    .unwrap();
    let opts = Options::default();
    for deg in [0.0, 60.0] {
        let ti = f64::to_radians(deg);
        let s_in = Stokes::new(1.0, 1.0, 0.0, 0.0);
        let r = hemispherical(&mc, ti, &s_in, &opts).unwrap();
        let exact = hemispherical(&smooth, ti, &s_in, &opts).unwrap();
        assert!(
            exact.error < 1e-9 && r.error < 1e-2 * exact.stokes[0],
            "{r:?}"
        );
        // rms 0.001 shifts values by about 1e-4 of themselves (the pointwise test); the
        // Monte Carlo part of the error is a standard error: allow three.
        let d = (r.stokes[0] - exact.stokes[0]).abs();
        assert!(
            d <= 3.0 * r.error + exact.error + 1e-4 * exact.stokes[0],
            "θi = {deg}: {} vs {} (error {})",
            r.stokes[0],
            exact.stokes[0],
            r.error
        );
    }
}

#[test]
fn out_of_range_incidence_is_an_error() {
    let m = facet("reflection", 0.1);
    let e = hemispherical(&m, 2.0, &unpolarized(), &Options::default());
    assert!(matches!(e, Err(IntegrateError::Incidence(_))));
}
