//! The radiative transfer of the Stokes vector beneath the binder surface (THEORY.md
//! Sec. 13): its first order against the single-scattering models, energy conservation,
//! reciprocity, retardance from total internal reflection, and determinism.

use polscat::config::parse_model;
use polscat::integrate::{self, Options};
use polscat::{Estimate, Geometry, Model, Mueller, Stokes};

mod common;
use common::{assert_within, fresnel_reflectance, reciprocal_partner};

fn model(text: &str) -> Model {
    parse_model(text, "test.toml").unwrap()
}

/// A `radiative-transfer` model with the given extra keys (one `key = value` a line).
fn rt(keys: &str) -> Model {
    model(&format!(
        "[[component]]\ntype = \"radiative-transfer\"\n{}\n",
        keys.trim()
    ))
}

fn geometry(ti: f64, ts: f64, ps: f64) -> Geometry {
    Geometry::from_degrees(ti, ts, ps).unwrap()
}

#[test]
fn first_order_beneath_a_smooth_surface_is_single_scattering() {
    // With the flight depth integrated in closed form, order 1 under a flat surface has no
    // randomness left: it equals THEORY.md Sec. 4 to rounding, whatever the path count.
    for phase in ["rayleigh-hg", "hg"] {
        let mc = rt(&format!(
            "n = 1.5\ng = 0.3\nphase = \"{phase}\"\nalbedo = 0.8\nmax_order = 1\nsamples = 64"
        ));
        let exact = model(&format!(
            "[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.3\nphase = \"{phase}\"\nalbedo = 0.8\n"
        ));
        for g in [
            geometry(60.0, 30.0, 0.0),
            geometry(60.0, 70.0, 180.0),
            geometry(10.0, 45.0, 70.0),
            geometry(45.0, 20.0, -120.0),
            geometry(80.0, 85.0, 30.0),
        ] {
            let a = mc.estimate(&g);
            let b = exact.mueller(&g);
            let scale = b.abs().max();
            assert!(
                (a.value - b).abs().max() <= 1e-12 * scale,
                "{phase} {g:?}\n{}\n{b}",
                a.value
            );
        }
    }
}

#[test]
fn first_order_beneath_a_rough_surface_is_the_single_term_of_rough_subsurface() {
    let slopes = "slopes = { distribution = \"gaussian\", rms = 0.3 }";
    let mc = rt(&format!(
        "n = 1.5\n{slopes}\ng = 0.3\nalbedo = 0.9\nmax_order = 1\nsamples = 8192"
    ));
    let single = model(&format!(
        "[[component]]\ntype = \"rough-subsurface\"\nn = 1.5\n{slopes}\ng = 0.3\nalbedo = 0.9\nreflectance = 0.0\nsamples = 8192\nseed = 5\n"
    ));
    for g in [
        geometry(60.0, 30.0, 0.0),
        geometry(60.0, 60.0, 180.0),
        geometry(30.0, 45.0, 70.0),
        geometry(70.0, 10.0, -100.0),
    ] {
        let a = mc.estimate(&g);
        let b = single.estimate(&g);
        assert_within(&a, &b, 4.5, 1e-12, &format!("{g:?}"));
        // The same physics: the estimates agree to a few per cent, not just within errors.
        let m00 = b.value[(0, 0)];
        assert!((a.value[(0, 0)] - m00).abs() < 0.03 * m00);
    }
}
/// The hemispherical integral of `m00 cos θs` for unpolarized light at each `θi` (degrees)
/// is `1 − R_F(θi)` within `tolerance`.
fn returns_all_light_not_reflected(m: &Model, thetas: &[f64], tolerance: f64, what: &str) {
    let options = Options {
        rel_tol: 2e-5,
        abs_tol: 1e-7,
        max_panels: 60,
    };
    for &theta in thetas {
        let t = theta.to_radians();
        let h = integrate::hemispherical(m, t, &Stokes::new(1.0, 0.0, 0.0, 0.0), &options).unwrap();
        let expect = 1.0 - fresnel_reflectance(t, 1.5);
        assert!(
            (h.stokes[0] - expect).abs() <= tolerance,
            "{what}, θi = {theta}°: {} vs 1 − R_F = {expect} (error estimate {})",
            h.stokes[0],
            h.error
        );
    }
}

/// The Monte Carlo paths (1024, energy conserved path by path, to 1e-3) and the
/// adding–doubling solution (to its discretization, 3e-4) of one model.
const METHODS: [(&str, f64); 2] = [
    ("samples = 1024", 1e-3),
    ("method = \"adding-doubling\"", 3e-4),
];

#[test]
fn white_furnace_beneath_a_smooth_surface_returns_all_light_not_reflected() {
    // ω = 1, τ = ∞: every ray that enters eventually leaves.
    for (method, tolerance) in METHODS {
        let m = rt(&format!("n = 1.5\ng = 0.3\nalbedo = 1.0\n{method}"));
        returns_all_light_not_reflected(&m, &[0.0, 30.0, 60.0, 80.0], tolerance, method);
    }
}

#[test]
fn finite_layer_over_a_white_substrate_returns_all_light_not_reflected() {
    for (method, tolerance) in METHODS {
        let m = rt(&format!(
            "n = 1.5\ng = 0.3\nalbedo = 1.0\nthickness = 2.0\nsubstrate = 1.0\n{method}"
        ));
        returns_all_light_not_reflected(&m, &[0.0, 60.0], tolerance, method);
    }
}

#[test]
fn vanishing_layer_scatters_nothing() {
    let thick = rt("n = 1.5\ng = 0.3\nalbedo = 0.99\nsamples = 256");
    let thin = rt("n = 1.5\ng = 0.3\nalbedo = 0.99\nthickness = 1e-6\nsamples = 256");
    for g in [geometry(60.0, 30.0, 0.0), geometry(20.0, 50.0, 120.0)] {
        let reference = thick.estimate(&g).value[(0, 0)];
        let e = thin.estimate(&g);
        assert!(reference > 0.05);
        assert!(e.value.abs().max() < 1e-5 * reference, "{g:?}: {}", e.value);
    }
}

#[test]
fn zero_albedo_scatters_nothing() {
    for keys in [
        "",
        "max_order = 1",
        "slopes = { distribution = \"gaussian\", rms = 0.3 }",
    ] {
        let m = rt(&format!(
            "n = 1.5\ng = 0.3\nalbedo = 0.0\nsamples = 128\n{keys}"
        ));
        let e = m.estimate(&geometry(40.0, 20.0, 30.0));
        assert_eq!(e.value, Mueller::zeros(), "{keys}");
    }
}

#[test]
fn estimates_are_reciprocal_within_their_errors() {
    let m = rt(
        "n = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\ng = 0.3\nalbedo = 0.9\nsamples = 4096",
    );
    for (ti, ts, ps) in [(60.0, 30.0, 40.0), (20.0, 50.0, 130.0), (45.0, 10.0, 0.0)] {
        let a = m.estimate(&geometry(ti, ts, ps));
        let b = m.estimate(&geometry(ts, ti, -ps));
        let b = Estimate {
            value: reciprocal_partner(&b.value),
            stderr: b.stderr.transpose(),
        };
        assert_within(&a, &b, 4.5, 1e-12, &format!("({ti}, {ts}, {ps})"));
    }
}

#[test]
fn same_seed_gives_bit_identical_results_on_any_number_of_threads() {
    let m = rt(
        "n = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\ng = 0.3\nalbedo = 0.95\nsamples = 256",
    );
    let scan: Vec<Geometry> = (0..12)
        .map(|i| {
            geometry(
                if i < 6 { 30.0 } else { 60.0 },
                5.0 + 7.0 * i as f64,
                20.0 * i as f64,
            )
        })
        .collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| m.estimate_many(&scan))
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one, two);
    // A geometry alone gives the same estimate as within the scan.
    let fresh = rt(
        "n = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\ng = 0.3\nalbedo = 0.95\nsamples = 256",
    );
    assert_eq!(fresh.estimate(&scan[3]), one[3]);
}

#[test]
fn estimates_are_realizable() {
    // A Mueller matrix of scattering has |m_ij| ≤ m00 (within the errors).
    let m = rt("n = 1.5\nslopes = { distribution = \"exponential\", rms = 0.5 }\ng = 0.2\nalbedo = 0.99\nsamples = 1024");
    for g in [
        geometry(60.0, 70.0, 180.0),
        geometry(10.0, 40.0, 75.0),
        geometry(75.0, 85.0, 10.0),
    ] {
        let e = m.estimate(&g);
        let m00 = e.value[(0, 0)];
        assert!(m00 > 0.0);
        for r in 0..4 {
            for c in 0..4 {
                assert!(
                    e.value[(r, c)].abs() <= m00 + 4.0 * (e.stderr[(r, c)] + e.stderr[(0, 0)]),
                    "{g:?} {r}{c}\n{}",
                    e.value
                );
            }
        }
    }
}

#[test]
fn total_internal_reflection_gives_retardance_and_index_matching_none() {
    // Beyond the critical angle r_s and r_p differ in phase: linear light becomes
    // elliptical, m23 and m32 appear. With n = 1 nothing reflects inside and every matrix
    // on the path is real: the retardance elements vanish identically.
    let back = geometry(60.0, 80.0, 180.0);
    let tir = rt(
        "n = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\ng = 0.3\nalbedo = 0.999\nsamples = 8192",
    )
    .estimate(&back);
    // m23 ≈ −m32 (as in measured white diffusers): their difference, against the sum of
    // their errors (a bound whatever their correlation).
    let (d, se) = (
        tir.value[(3, 2)] - tir.value[(2, 3)],
        tir.stderr[(3, 2)] + tir.stderr[(2, 3)],
    );
    assert!(
        d > 3.0 * se && d > 2e-3 * tir.value[(0, 0)],
        "m32 − m23 = {d} ± {se}\n{}",
        tir.value
    );
    let matched = rt("n = 1.0\ng = 0.3\nalbedo = 1.0\nsamples = 512").estimate(&back);
    for (r, c) in [(0, 3), (1, 3), (2, 3), (3, 0), (3, 1), (3, 2)] {
        assert_eq!(matched.value[(r, c)], 0.0, "m{r}{c}");
    }
}

#[test]
fn orders_add_up_to_every_order() {
    let keys = "n = 1.5\ng = 0.3\nalbedo = 0.95\nsamples = 2048";
    let low = rt(&format!("{keys}\nmax_order = 3"));
    let high = rt(&format!("{keys}\nmin_order = 4"));
    let all = rt(keys);
    for g in [geometry(60.0, 20.0, 0.0), geometry(30.0, 60.0, 100.0)] {
        let (a, b) = (low.estimate(&g), high.estimate(&g));
        let sum = Estimate {
            value: a.value + b.value,
            stderr: a.stderr.zip_map(&b.stderr, f64::hypot),
        };
        assert_within(&sum, &all.estimate(&g), 4.5, 1e-12, &format!("{g:?}"));
        assert!(a.value[(0, 0)] > 0.0 && b.value[(0, 0)] > 0.0);
    }
}

#[test]
fn bad_orders_and_thickness_are_rejected_naming_the_key() {
    for (keys, key) in [
        ("max_order = 2\nmin_order = 3", "max_order"),
        ("min_order = 0", "min_order"),
        ("thickness = -1.0", "thickness"),
        ("thickness = nan", "thickness"),
        ("substrate = 1.5", "substrate"),
        ("samples = 0", "samples"),
    ] {
        let text =
            format!("[[component]]\ntype = \"radiative-transfer\"\nn = 1.5\ng = 0.3\n{keys}\n");
        let err = parse_model(&text, "bad.toml").unwrap_err().to_string();
        assert!(
            err.contains("bad.toml") && err.contains(key),
            "{keys}: {err}"
        );
    }
    // A half-space is the default and may be written out.
    assert!(parse_model(
        "[[component]]\ntype = \"radiative-transfer\"\nn = 1.5\ng = 0.3\nthickness = inf\n",
        "ok.toml"
    )
    .is_ok());
}

#[test]
fn a_fully_depolarizing_pigment_is_the_depolarizing_hg_phase() {
    // depolarization = 1 leaves only m00 of the phase matrix: the depolarizing HG of
    // THEORY.md Sec. 3. The paths are drawn alike (the same intensity), so the two agree to
    // rounding, far inside their errors; the interface still polarizes both.
    let keys = "n = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.2 }\ng = 0.4\nalbedo = 0.95\nsamples = 512";
    let mixed = rt(&format!(
        "{keys}\nphase = \"rayleigh-hg\"\ndepolarization = 1"
    ));
    let hg = rt(&format!("{keys}\nphase = \"hg\""));
    for g in [geometry(30.0, 10.0, 0.0), geometry(60.0, 45.0, 120.0)] {
        let (a, b) = (mixed.estimate(&g), hg.estimate(&g));
        assert!(
            (a.value - b.value).amax() < 1e-9 * a.value[(0, 0)],
            "{}\n{}",
            a.value,
            b.value
        );
    }
}

#[test]
fn depolarizing_pigment_keeps_less_polarization_in_multiply_scattered_light() {
    // Orders 2 and above of an index-matched Rayleigh-HG half-space keep m11/m00 well above
    // zero; scaling every element of each scattering but m00 by 1 − d shrinks it.
    let g = geometry(45.0, 30.0, 0.0);
    let m11 = |d: f64| {
        let m = rt(&format!(
            "n = 1.0\nphase = \"rayleigh-hg\"\ng = 0.3\nalbedo = 1\nmin_order = 2\nsamples = 8192\ndepolarization = {d}"
        ));
        let e = m.estimate(&g);
        (
            e.value[(1, 1)] / e.value[(0, 0)],
            e.stderr[(1, 1)] / e.value[(0, 0)],
        )
    };
    let (full, se_full) = m11(0.0);
    let (half, se_half) = m11(0.5);
    assert!(full > 5.0 * se_full, "m11/m00 {full} ± {se_full}");
    assert!(
        half < full - 4.0 * se_full.hypot(se_half) && half > 0.0,
        "d = 0: {full} ± {se_full}; d = 0.5: {half} ± {se_half}"
    );
}

/// The pigment phase matrix of a model with the given extra keys (`n = 1`, rayleigh-hg).
fn pigment(keys: &str) -> polscat::model::RadiativeTransfer {
    pigment_model(&format!(
        "n = 1.0\nphase = \"rayleigh-hg\"\ng = 0.4\n{keys}"
    ))
}

/// A direction of polar angle `theta` (degrees) in the x–z plane.
fn in_xz(theta: f64) -> polscat::polar::Vec3 {
    let t = theta.to_radians();
    polscat::polar::Vec3::new(t.sin(), 0.0, t.cos())
}

#[test]
fn pigment_phase_matrix_is_physically_realizable() {
    // Depolarization, polarizance and retardance keep every scattering a sum of
    // deterministic Mueller matrices (coherency eigenvalues ≥ 0), for every combination,
    // over directions spread on the sphere.
    let dirs: Vec<_> = (0..40)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / 40.0;
            let phi = 2.399963 * i as f64;
            let r = (1.0 - z * z).sqrt();
            polscat::polar::Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect();
    for d in [0.0, 0.35, 1.0] {
        for pol in [0.0, 0.4, 1.0] {
            for delta in [0.0, 40.0, -120.0, 180.0] {
                let p = pigment(&format!(
                    "depolarization = {d}\npolarizance = {pol}\nretardance = {delta}"
                ));
                for (i, k1) in dirs.iter().enumerate() {
                    for k2 in dirs.iter().skip(i % 7).step_by(7) {
                        let m = p.pigment_phase_matrix(k1, k2);
                        let e = common::min_coherency_eigenvalue_over_trace(&m);
                        assert!(e > -1e-12, "d {d} π {pol} δ {delta}: {e}\n{m}");
                    }
                }
            }
        }
    }
}

#[test]
fn retardance_turns_m22_into_m23_in_the_scattering_plane() {
    // Both rays in the x–z plane: their s/p bases are the scattering plane's, where the
    // phase δ₀ sin θ between the two amplitudes gives m22 = m33 = a cos δ and
    // m23 = −m32 = ±a sin δ with a the m22 without retardance; the first row and column
    // do not change; polarizance scales the first row and column but m00.
    let k1 = in_xz(180.0 - 20.0);
    let plain = pigment("");
    let delta0 = 50f64;
    let retarding = pigment(&format!("retardance = {delta0}"));
    let weak = pigment(&format!("retardance = {delta0}\npolarizance = 0.3"));
    for theta in [30.0, 75.0, 120.0, 165.0] {
        let k2 = in_xz(180.0 - 20.0 + theta);
        let (a, b, c) = (
            plain.pigment_phase_matrix(&k1, &k2),
            retarding.pigment_phase_matrix(&k1, &k2),
            weak.pigment_phase_matrix(&k1, &k2),
        );
        let delta = delta0.to_radians() * theta.to_radians().sin();
        let tol = 1e-12 * a[(0, 0)];
        for j in 0..4 {
            assert!((b[(0, j)] - a[(0, j)]).abs() < tol && (b[(j, 0)] - a[(j, 0)]).abs() < tol);
        }
        assert!((b[(1, 1)] - a[(1, 1)]).abs() < tol);
        assert!(
            (b[(2, 2)] - a[(2, 2)] * delta.cos()).abs() < tol,
            "θ {theta}\n{a}\n{b}"
        );
        assert!((b[(3, 3)] - a[(3, 3)] * delta.cos()).abs() < tol);
        assert!((b[(2, 3)].abs() - (a[(2, 2)] * delta.sin()).abs()).abs() < tol);
        assert!((b[(2, 3)] + b[(3, 2)]).abs() < tol);
        assert!(
            b[(2, 3)].abs() > 0.05 * a[(0, 0)],
            "θ {theta}: {}",
            b[(2, 3)]
        );
        for j in 1..4 {
            assert!((c[(0, j)] - 0.3 * b[(0, j)]).abs() < tol);
            assert!((c[(j, 0)] - 0.3 * b[(j, 0)]).abs() < tol);
        }
        assert!((c.fixed_view::<3, 3>(1, 1) - b.fixed_view::<3, 3>(1, 1)).amax() < tol);
    }
}

#[test]
fn retarding_grains_make_circular_polarization_without_total_internal_reflection() {
    // Index-matched, nothing reflects inside and a Rayleigh-HG pigment gives m23 = m32 = 0
    // identically (total_internal_reflection_gives_retardance_and_index_matching_none);
    // retarding grains give m23 = −m32 of their own, far outside the errors.
    let m = rt(
        "n = 1.0\nphase = \"rayleigh-hg\"\ng = 0.3\nalbedo = 1\nretardance = 60\nsamples = 4096",
    );
    let e = m.estimate(&geometry(45.0, 60.0, 0.0));
    let (m23, m32) = (e.value[(2, 3)], e.value[(3, 2)]);
    let (s23, s32) = (e.stderr[(2, 3)], e.stderr[(3, 2)]);
    assert!(
        m23.abs() > 8.0 * s23 && m32.abs() > 8.0 * s32,
        "{m23} ± {s23}, {m32} ± {s32}"
    );
    assert!(
        (m23 + m32).abs() < 4.0 * s23.hypot(s32),
        "{m23} ± {s23}, {m32} ± {s32}"
    );
}

#[test]
fn pigment_without_polarizance_leaves_unpolarized_light_unpolarized_when_index_matched() {
    // With π = 0 no scattering polarizes unpolarized light nor depends on the incident
    // polarization, and at n = 1 neither does the surface: m01 = m10 = 0 identically,
    // while polarized light keeps part of its polarization (m11 > 0).
    let m = rt(
        "n = 1.0\nphase = \"rayleigh-hg\"\ng = 0.3\nalbedo = 1\npolarizance = 0\nsamples = 2048",
    );
    let e = m.estimate(&geometry(45.0, 30.0, 0.0));
    // (To rounding: the crossings at n = 1 are the identity within 1e-16.)
    assert!(
        e.value[(0, 1)].abs() < 1e-15 * e.value[(0, 0)],
        "{}",
        e.value
    );
    assert!(
        e.value[(1, 0)].abs() < 1e-15 * e.value[(0, 0)],
        "{}",
        e.value
    );
    assert!(e.value[(1, 1)] > 5.0 * e.stderr[(1, 1)], "{}", e.value);
}

#[test]
fn deep_return_of_the_half_space_matches_tracing_the_excursions() {
    // Beneath the deep plane the walk takes one draw from the half-space's return instead
    // of tracing its excursion; the estimates agree within their errors, lossless and
    // absorbing, flat and rough (the paths coincide until their first deep crossing).
    for keys in [
        "n = 1.5\ng = 0.3\nalbedo = 1\nsamples = 2048",
        "n = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\ng = 0.7\nalbedo = 0.999\nsamples = 2048",
    ] {
        let m = pigment_model(keys);
        let traced = m.with_deep_return(false);
        for g in [geometry(60.0, 0.0, 0.0), geometry(60.0, 70.0, 180.0), geometry(20.0, 45.0, 90.0)] {
            let (a, b) = (m.estimate(&g), traced.estimate(&g));
            for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1), (2, 2), (3, 3)] {
                let se = a.stderr[(i, j)].hypot(b.stderr[(i, j)]);
                assert!(
                    (a.value[(i, j)] - b.value[(i, j)]).abs() < 4.0 * se,
                    "{keys} {g:?} m{i}{j}: {} vs {} ± {se}",
                    a.value[(i, j)],
                    b.value[(i, j)]
                );
            }
        }
    }
}

/// The `radiative-transfer` component of a model with the given keys.
fn pigment_model(keys: &str) -> polscat::model::RadiativeTransfer {
    match &rt(keys).components()[0].component {
        polscat::Component::RadiativeTransfer(r) => r.clone(),
        _ => unreachable!(),
    }
}

#[test]
fn multiply_scattered_light_is_as_polarized_as_an_independent_tracer_measured() {
    // THEORY.md Sec. 13: with an independent polarized path tracer (θi = 60°, unpolarized
    // light, n = 1, ω = 1, rayleigh-hg g = 0), the multiply scattered light alone has
    // m10/m00 of +0.09 to +0.13 near θs = 0…30° and −0.08 in backscatter, where the
    // depolarized bulk has 0.
    let m =
        rt("n = 1.0\nphase = \"rayleigh-hg\"\ng = 0.0\nalbedo = 1\nmin_order = 2\nsamples = 4096");
    let ratio = |ts: f64, ps: f64| {
        let e = m.estimate(&geometry(60.0, ts, ps));
        (
            e.value[(1, 0)] / e.value[(0, 0)],
            e.stderr[(1, 0)] / e.value[(0, 0)],
        )
    };
    for ts in [0.0, 10.0, 20.0, 30.0] {
        let (r, se) = ratio(ts, 0.0);
        assert!(
            r > 0.09 - 4.0 * se && r < 0.13 + 4.0 * se,
            "θs {ts}: {r} ± {se}"
        );
    }
    for ts in [70.0, 80.0] {
        let (r, se) = ratio(ts, 180.0);
        assert!((r + 0.08).abs() < 0.015 + 4.0 * se, "θs −{ts}: {r} ± {se}");
    }
}
