use super::super::{fresnel_coefficients, internal_diffuse_reflectance};
use super::*;

fn c(re: f64, im: f64) -> Complex {
    Complex::new(re, im)
}

fn film(n: Complex, thickness: f64) -> Film {
    Film { n, thickness }
}

/// Cosines from normal to grazing incidence, both ends included.
fn cosines() -> Vec<f64> {
    (0..=90)
        .map(|deg| f64::to_radians(deg as f64).cos().max(0.0))
        .chain([0.0, 1e-9, 1.0])
        .collect()
}

fn assert_close(a: Complex, b: Complex, tol: f64, what: &str) {
    assert!((a - b).norm() <= tol, "{what}: {a} vs {b}");
}

/// Transmittances `(T_s, T_p) = Re(n_t cos θ_t)/(n_i cos θ_i) |t|²`.
fn transmittances(f: &Fresnel, n_in: f64, cos_in: f64, n_out: Complex) -> (f64, f64) {
    let factor = (n_out * f.cos_iota_t).re / (n_in * cos_in);
    (factor * f.t_s.norm_sqr(), factor * f.t_p.norm_sqr())
}

fn lossless_stack() -> Vec<Film> {
    vec![
        film(c(2.1, 0.0), 0.083),
        film(c(1.38, 0.0), 0.12),
        film(c(1.9, 0.0), 0.31),
    ]
}

#[test]
fn no_films_give_the_fresnel_coefficients_from_the_air() {
    for n in [c(1.5, 0.0), c(1.1, 0.0), c(2.4, 0.05), c(0.2, 3.4)] {
        let coat = Coating::new(n, &[], 0.633).unwrap();
        for &cos in &cosines() {
            let (got, want) = (coat.from_air(cos), fresnel_coefficients(cos, n));
            let what = format!("n = {n}, cos = {cos}");
            assert_close(got.r_s, want.r_s, 1e-15, &what);
            assert_close(got.r_p, want.r_p, 1e-15, &what);
            assert_close(got.t_s, want.t_s, 1e-15, &what);
            assert_close(got.t_p, want.t_p, 1e-15, &what);
            assert_close(got.cos_iota_t, want.cos_iota_t, 1e-15, &what);
        }
    }
}

#[test]
fn no_films_give_the_fresnel_coefficients_from_the_binder_past_the_critical_angle() {
    // Sec. 1's coefficients take the relative index 1/n, rounded unless n is a power of
    // two; near the critical angle the square root amplifies that rounding, so n = 2 is
    // compared to rounding and the others to 1e-13.
    let cases = [
        (2.0, 4e-15),
        (1.25, 1e-13),
        (1.5, 1e-13),
        (1.33, 1e-13),
        (1.6, 1e-13),
    ];
    for (n, tol) in cases {
        let coat = Coating::new(c(n, 0.0), &[], 0.633).unwrap();
        for &cos in &cosines() {
            let (got, want) = (
                coat.from_binder(cos),
                fresnel_coefficients(cos, c(1.0 / n, 0.0)),
            );
            let what = format!("n = {n}, cos = {cos}");
            assert_close(got.r_s, want.r_s, tol, &what);
            assert_close(got.r_p, want.r_p, tol, &what);
            assert_close(got.t_s, want.t_s, tol, &what);
            assert_close(got.t_p, want.t_p, tol, &what);
            assert_close(got.cos_iota_t, want.cos_iota_t, tol, &what);
        }
    }
}

#[test]
fn a_lossless_stack_reflects_and_transmits_all_the_light() {
    let n = 1.5;
    let coat = Coating::new(c(n, 0.0), &lossless_stack(), 0.55).unwrap();
    for &cos in &cosines()[..90] {
        let f = coat.from_air_exact(cos);
        let (ts, tp) = transmittances(&f, 1.0, cos, c(n, 0.0));
        assert!(
            (f.r_s.norm_sqr() + ts - 1.0).abs() < 1e-14,
            "s, cos = {cos}"
        );
        assert!(
            (f.r_p.norm_sqr() + tp - 1.0).abs() < 1e-14,
            "p, cos = {cos}"
        );
        // From the binder, below the critical angle.
        let cos_in = (1.0 - (1.0 - cos * cos) / (n * n)).sqrt();
        let g = coat.from_binder(cos_in);
        let (ts, tp) = transmittances(&g, n, cos_in, c(1.0, 0.0));
        assert!(
            (g.r_s.norm_sqr() + ts - 1.0).abs() < 1e-14,
            "s inside, cos = {cos}"
        );
        assert!(
            (g.r_p.norm_sqr() + tp - 1.0).abs() < 1e-14,
            "p inside, cos = {cos}"
        );
    }
}

#[test]
fn a_lossless_stack_reflects_totally_past_the_critical_angle() {
    let n = 1.5;
    let coat = Coating::new(c(n, 0.0), &lossless_stack(), 0.55).unwrap();
    for deg in [41.9, 42.0, 50.0, 70.0, 89.0, 90.0] {
        let f = coat.from_binder(f64::to_radians(deg).cos().max(0.0));
        assert!((f.r_s.norm() - 1.0).abs() < 1e-14, "s at {deg}°: {}", f.r_s);
        assert!((f.r_p.norm() - 1.0).abs() < 1e-14, "p at {deg}°: {}", f.r_p);
        assert!(f.cos_iota_t.im > 0.0 && f.cos_iota_t.re == 0.0);
    }
}

#[test]
fn transmittance_is_the_same_in_both_directions() {
    let n = 1.5;
    let absorbing = vec![film(c(2.1, 0.2), 0.05), film(c(1.38, 0.0), 0.1)];
    for films in [lossless_stack(), absorbing] {
        let coat = Coating::new(c(n, 0.0), &films, 0.5).unwrap();
        for deg in [0.0, 15.0, 40.0, 65.0, 85.0] {
            let cos = f64::to_radians(deg).cos();
            let down = coat.from_air_exact(cos);
            let cos_in = down.cos_iota_t.re;
            let up = coat.from_binder(cos_in);
            let (ds, dp) = transmittances(&down, 1.0, cos, c(n, 0.0));
            let (us, up_p) = transmittances(&up, n, cos_in, c(1.0, 0.0));
            assert!((ds - us).abs() < 1e-14, "s at {deg}°: {ds} vs {us}");
            assert!((dp - up_p).abs() < 1e-14, "p at {deg}°: {dp} vs {up_p}");
            assert!((up.cos_iota_t.re - cos).abs() < 1e-14);
        }
    }
}

#[test]
fn a_quarter_wave_layer_has_the_textbook_minimum_reflectance() {
    // R = ((n₀ n_s − n₁²)/(n₀ n_s + n₁²))² at normal incidence, n₁ d = λ/4.
    let (ns, n1, lambda) = (1.52, 1.38, 0.55);
    let coat = Coating::new(c(ns, 0.0), &[film(c(n1, 0.0), lambda / (4.0 * n1))], lambda).unwrap();
    let want = ((ns - n1 * n1) / (ns + n1 * n1)).powi(2);
    let f = coat.from_air(1.0);
    assert!(
        (f.r_s.norm_sqr() - want).abs() < 1e-15,
        "{} vs {want}",
        f.r_s.norm_sqr()
    );
    assert!((f.r_p.norm_sqr() - want).abs() < 1e-15);
    // A minimum over wavelength: the layer is a quarter wave only at λ.
    for other in [0.45, 0.5, 0.6, 0.7] {
        let g = Coating::new(c(ns, 0.0), &[film(c(n1, 0.0), lambda / (4.0 * n1))], other)
            .unwrap()
            .from_air(1.0);
        assert!(g.r_s.norm_sqr() > want, "λ = {other}");
    }
    // A half-wave layer is absent at normal incidence.
    let half = Coating::new(c(ns, 0.0), &[film(c(n1, 0.0), lambda / (2.0 * n1))], lambda)
        .unwrap()
        .from_air(1.0);
    let bare = fresnel_coefficients(1.0, c(ns, 0.0));
    assert_close(half.r_s, bare.r_s, 1e-15, "half wave");
}

#[test]
fn one_absorbing_film_matches_the_airy_summation() {
    // r = (r₀₁ + r₁₂ e^{2iδ})/(1 + r₀₁ r₁₂ e^{2iδ}), t = t₀₁ t₁₂ e^{iδ}/(1 + r₀₁ r₁₂ e^{2iδ})
    // in the admittances η, with r_p = −r and t_p = t cos θ₀/cos θ_s in Sec. 1's signs.
    let (ns, nf, d, lambda) = (c(1.5, 0.0), c(2.2, 0.35), 0.07, 0.6);
    let coat = Coating::new(ns, &[film(nf, d)], lambda).unwrap();
    for deg in [0.0, 20.0, 45.0, 70.0, 88.0] {
        let cos0 = f64::to_radians(deg).cos();
        let sigma2 = 1.0 - cos0 * cos0;
        let cos1 = (1.0 - sigma2 / (nf * nf)).sqrt();
        let coss = (1.0 - sigma2 / (ns * ns)).sqrt();
        let delta = 2.0 * PI * nf * d * cos1 / lambda;
        let phase = (Complex::new(0.0, 2.0) * delta).exp();
        let airy = |e0: Complex, e1: Complex, e2: Complex| {
            let (r01, r12) = ((e0 - e1) / (e0 + e1), (e1 - e2) / (e1 + e2));
            let (t01, t12) = (2.0 * e0 / (e0 + e1), 2.0 * e1 / (e1 + e2));
            let den = 1.0 + r01 * r12 * phase;
            (
                (r01 + r12 * phase) / den,
                t01 * t12 * (Complex::new(0.0, 1.0) * delta).exp() / den,
            )
        };
        let (rs, ts) = airy(c(cos0, 0.0), nf * cos1, ns * coss);
        let (rp, tp) = airy(c(1.0 / cos0, 0.0), nf / cos1, ns / coss);
        let f = coat.from_air_exact(cos0);
        let what = format!("{deg}°");
        assert_close(f.r_s, rs, 1e-14, &what);
        assert_close(f.t_s, ts, 1e-14, &what);
        assert_close(f.r_p, -rp, 1e-14, &what);
        assert_close(f.t_p, tp * cos0 / coss, 1e-14, &what);
    }
}

#[test]
fn an_absorbing_film_gives_finite_coefficients_and_absorbs() {
    let n = 1.5;
    let films = [film(c(0.2, 3.4), 0.02), film(c(1.38, 0.0), 0.1)];
    let coat = Coating::new(c(n, 0.0), &films, 0.633).unwrap();
    assert!(!coat.is_lossless());
    for &cos in &cosines() {
        for f in [coat.from_air(cos), coat.from_binder(cos)] {
            for v in [f.r_s, f.r_p, f.t_s, f.t_p, f.cos_iota_t] {
                assert!(v.re.is_finite() && v.im.is_finite(), "cos = {cos}: {f:?}");
            }
            assert!(f.r_s.norm() <= 1.0 && f.r_p.norm() <= 1.0);
        }
        if cos > 0.05 {
            let f = coat.from_air(cos);
            let (ts, tp) = transmittances(&f, 1.0, cos, c(n, 0.0));
            assert!(f.r_s.norm_sqr() + ts < 1.0 - 1e-6, "s absorbs, cos = {cos}");
            assert!(f.r_p.norm_sqr() + tp < 1.0 - 1e-6, "p absorbs, cos = {cos}");
        }
    }
    // Past the critical angle the metal frustrates total reflection.
    let f = coat.from_binder(f64::to_radians(60.0).cos());
    assert!(f.r_s.norm() < 1.0 - 1e-6 && f.r_p.norm() < 1.0 - 1e-6);
}

#[test]
fn an_opaque_metal_film_reflects_as_the_bulk_metal_and_transmits_nothing() {
    let metal = c(0.2, 3.4);
    for thickness in [50.0, 1e3, 1e9] {
        let coat = Coating::new(c(1.5, 0.0), &[film(metal, thickness)], 0.633).unwrap();
        for &cos in &cosines() {
            let (f, bulk) = (coat.from_air(cos), fresnel_coefficients(cos, metal));
            let what = format!("d = {thickness}, cos = {cos}");
            assert_close(f.r_s, bulk.r_s, 1e-14, &what);
            assert_close(f.r_p, bulk.r_p, 1e-14, &what);
            assert!(f.t_s.norm() < 1e-100 && f.t_p.norm() < 1e-100, "{what}");
            let g = coat.from_binder(cos);
            assert!(g.r_s.norm().is_finite() && g.t_s.norm() < 1e-100, "{what}");
        }
    }
    // Just below and above the switch to the scaled matrices the values agree.
    let at = |d: f64| {
        Coating::new(c(1.5, 0.0), &[film(metal, d)], 0.633)
            .unwrap()
            .from_air(1.0)
    };
    let d_switch = OPAQUE * 0.633 / (2.0 * PI * metal.im);
    let (below, above) = (at(d_switch * (1.0 - 1e-12)), at(d_switch * (1.0 + 1e-12)));
    assert_close(below.r_s, above.r_s, 1e-14, "r at the switch");
    assert!((below.t_s - above.t_s).norm() < 1e-9 * below.t_s.norm());
}

#[test]
fn the_tabulated_coefficients_from_the_air_are_the_exact_ones_to_the_tolerance() {
    let stacks: Vec<(Complex, Vec<Film>)> = vec![
        (c(1.5, 0.0), vec![film(c(1.38, 0.0), 0.1)]),
        (c(1.5, 0.0), lossless_stack()),
        (
            c(1.5, 0.0),
            vec![film(c(2.1, 0.2), 0.05), film(c(1.38, 0.0), 2.0)],
        ),
        (c(0.2, 3.4), vec![film(c(1.6, 0.0), 0.3)]),
        (c(1.0, 0.0), vec![film(c(1.38, 0.0), 0.1)]),
        (c(1.5, 0.0), vec![film(c(0.2, 3.4), 0.02)]),
    ];
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for (binder, films) in stacks {
        let coat = Coating::new(binder, &films, 0.55).unwrap();
        assert!(coat.table.is_some(), "{binder} {films:?}");
        let probes = (0..20_000)
            .map(|_| uniform())
            .chain([0.0, 1e-300, 1e-9, 0.5, 1.0]);
        for cos in probes {
            let (got, want) = (coat.from_air(cos), coat.from_air_exact(cos));
            for (a, b) in [
                (got.r_s, want.r_s),
                (got.r_p, want.r_p),
                (got.t_s, want.t_s),
                (got.t_p, want.t_p),
            ] {
                assert!((a - b).norm() < TABLE_TOLERANCE, "cos = {cos}: {a} vs {b}");
            }
            assert_eq!(got.cos_iota_t, want.cos_iota_t);
        }
    }
    // A stack many wavelengths thick is evaluated directly; so is a binder below 1.
    let thick = Coating::new(c(1.5, 0.0), &[film(c(1.38, 0.0), 200.0)], 0.5).unwrap();
    assert!(thick.table.is_none());
    assert_eq!(thick.from_air(0.3), thick.from_air_exact(0.3));
    let low = Coating::new(c(0.8, 0.0), &[film(c(1.38, 0.0), 0.1)], 0.5).unwrap();
    assert!(low.table.is_none());
}

#[test]
fn a_film_at_its_own_critical_angle_stays_finite() {
    // σ = n₀ sin θ₀ = n_film makes cos θ_film = 0 (δ = 0, η_p infinite); the
    // coefficients are continuous there.
    let n = 1.6;
    let nf = 1.2;
    let coat = Coating::new(c(n, 0.0), &[film(c(nf, 0.0), 0.2)], 0.5).unwrap();
    let at = |sin: f64| coat.from_binder((1.0 - sin * sin).sqrt());
    let (exact, near) = (at(nf / n), at(nf / n * (1.0 - 1e-9)));
    assert_close(exact.r_s, near.r_s, 1e-6, "s");
    assert_close(exact.r_p, near.r_p, 1e-6, "p");
}

#[test]
fn the_coated_internal_reflectance_without_films_is_the_bare_one() {
    for n in [1.2, 1.5, 2.0] {
        let coat = Coating::new(c(n, 0.0), &[], 0.633).unwrap();
        let (got, want) = (
            coat.internal_diffuse_reflectance(),
            internal_diffuse_reflectance(n),
        );
        assert!((got - want).abs() < 1e-15, "n = {n}: {got} vs {want}");
    }
}

#[test]
fn the_coated_internal_reflectance_agrees_with_brute_force() {
    // A dense midpoint sum over the internal angle θ', split at the critical angle.
    let n: f64 = 1.5;
    let stacks = [
        lossless_stack(),
        vec![film(c(2.1, 0.2), 0.05), film(c(1.38, 0.0), 0.4)],
    ];
    for films in stacks {
        let coat = Coating::new(c(n, 0.0), &films, 0.55).unwrap();
        let tc = (1.0 / n).asin();
        let mut sum = 0.0;
        for (lo, hi) in [(0.0, tc), (tc, std::f64::consts::FRAC_PI_2)] {
            let m = 200_000;
            let h = (hi - lo) / m as f64;
            for i in 0..m {
                let t = lo + (i as f64 + 0.5) * h;
                let f = coat.from_binder(t.cos());
                sum += 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr()) * (2.0 * t).sin() * h;
            }
        }
        let got = coat.internal_diffuse_reflectance();
        assert!((got - sum).abs() < 1e-8, "{got} vs {sum}");
    }
}

#[test]
fn unphysical_films_are_rejected() {
    let n = c(1.5, 0.0);
    assert!(Coating::new(n, &[], 0.0).is_err());
    assert!(Coating::new(n, &[], f64::NAN).is_err());
    assert!(Coating::new(c(1.5, -0.1), &[], 0.5).is_err());
    assert_eq!(
        Coating::new(n, &[film(c(1.4, 0.0), 0.1), film(c(1.4, -1.0), 0.1)], 0.5),
        Err(CoatingError::FilmIndex {
            index: 1,
            n: c(1.4, -1.0)
        })
    );
    assert_eq!(
        Coating::new(n, &[film(c(1.4, 0.0), -0.1)], 0.5),
        Err(CoatingError::FilmThickness {
            index: 0,
            thickness: -0.1
        })
    );
}
