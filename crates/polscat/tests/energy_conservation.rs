//! A non-absorbing white paint loses no light: with `ρ = 1` the specular Fresnel reflectance
//! of the smooth binder surface plus the hemispherical integral of the totally diffuse
//! `F00 cos θs` is 1 at every angle of incidence (THEORY.md Sec. 5).

mod common;

use common::integrate;
use polscat::polar::{fresnel_coefficients, Complex};
use polscat::{parse_model, Geometry, Model};
use std::f64::consts::{FRAC_PI_2, PI};

fn white_paint(n: f64) -> Model {
    parse_model(
        &format!("[[component]]\ntype = \"diffuse\"\nn = {n}\nreflectance = 1.0\n"),
        "lossless-white",
    )
    .unwrap()
}

/// `∫ F00(θi; θs, φs) cos θs dΩs` over the upper hemisphere by Gauss–Legendre quadrature in
/// θs (4 panels of 32 nodes) and φs (32 nodes).
fn hemispherical_reflectance(model: &Model, theta_i: f64) -> f64 {
    integrate(
        |ps| {
            integrate(
                |ts| {
                    let g = Geometry {
                        theta_i,
                        theta_s: ts,
                        phi_s: ps,
                    };
                    model.mueller(&g)[(0, 0)] * ts.cos() * ts.sin()
                },
                0.0,
                FRAC_PI_2,
                32,
                4,
            )
        },
        0.0,
        2.0 * PI,
        32,
        1,
    )
}

#[test]
fn lossless_white_paint_conserves_energy_at_every_incidence() {
    for n in [1.5, 1.2, 1.33, 2.0, 3.0] {
        let model = white_paint(n);
        for deg in (0..90).map(f64::from).chain([89.9, 89.999]) {
            let theta_i = deg.to_radians();
            let f = fresnel_coefficients(theta_i.cos(), Complex::new(n, 0.0));
            let specular = 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr());
            let diffuse = hemispherical_reflectance(&model, theta_i);
            let total = specular + diffuse;
            assert!(
                (total - 1.0).abs() <= 1e-12,
                "n = {n}, θi = {deg}°: specular {specular} + diffuse {diffuse} = 1 + {:e}",
                total - 1.0
            );
        }
    }
}

#[test]
fn absorbing_white_paint_reflects_less_than_it_receives() {
    let model = parse_model(
        "[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 0.93\n",
        "white",
    )
    .unwrap();
    for deg in [0.0, 30.0, 60.0, 85.0] {
        let theta_i = f64::to_radians(deg);
        let f = fresnel_coefficients(theta_i.cos(), Complex::new(1.5, 0.0));
        let specular = 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr());
        let total = specular + hemispherical_reflectance(&model, theta_i);
        assert!(total < 1.0 - 1e-3 && total > 0.5, "θi = {deg}°: {total}");
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, ..Default::default() })]

    #[test]
    fn lossless_white_paint_conserves_energy_for_every_index(n in 1.0001..4.0f64, deg in 0.0..89.99f64) {
        let model = white_paint(n);
        let theta_i = deg.to_radians();
        let f = fresnel_coefficients(theta_i.cos(), Complex::new(n, 0.0));
        let total = 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr()) + hemispherical_reflectance(&model, theta_i);
        proptest::prop_assert!((total - 1.0).abs() <= 1e-12, "n = {}, θi = {}°: 1 + {:e}", n, deg, total - 1.0);
    }
}
