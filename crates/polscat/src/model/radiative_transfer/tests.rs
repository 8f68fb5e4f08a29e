use super::escape::*;
use super::paths::*;
use super::*;

mod flights {
    use super::*;

    /// `∫₀^L e^{−ℓ} e^{−z(ℓ)/c₂} dℓ` by the midpoint rule.
    fn brute(z0: f64, kz: f64, c2: f64, tau: f64) -> f64 {
        let l = if kz > 0.0 {
            z0 / kz
        } else if tau.is_infinite() {
            60.0
        } else {
            (tau - z0) / -kz
        };
        let m = 200_000;
        let h = l / m as f64;
        (0..m)
            .map(|i| {
                let ell = (i as f64 + 0.5) * h;
                (-ell - (z0 - ell * kz) / c2).exp() * h
            })
            .sum()
    }

    #[test]
    fn flight_escape_is_the_integral_over_the_flight() {
        for &(z0, kz, c2, tau) in &[
            (0.0, -0.6, 0.8, f64::INFINITY),
            (1.3, -0.2, 0.05, f64::INFINITY),
            (2.0, 0.3, 0.9, f64::INFINITY),
            (2.0, 0.9, 0.3, f64::INFINITY),
            (0.7, 0.5, 0.5, f64::INFINITY),
            (0.4, -0.7, 0.6, 1.5),
            (5.0, 0.05, 0.99, f64::INFINITY),
        ] {
            let (e, bottom) = flight_escape(z0, kz, c2, tau);
            let b = brute(z0, kz, c2, tau);
            assert!(
                (e - b).abs() < 1e-7 * b.max(1e-12),
                "{z0} {kz} {c2}: {e} vs {b}"
            );
            assert!(e <= (1.0 + z0) * (-z0).exp() + 1e-15);
            if tau.is_finite() {
                let l = (tau - z0) / -kz;
                assert!((bottom - (-l - tau / c2).exp()).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn first_flight_escapes_with_the_single_scattering_depth_factor() {
        // E[e^{−z/c₂}] over z ~ Exp(mean c₁) is c₂/(c₁ + c₂) (THEORY.md Sec. 13).
        let (c1, c2) = (0.7, 0.4);
        let (e, _) = flight_escape(0.0, -c1, c2, f64::INFINITY);
        assert!((e - c2 / (c1 + c2)).abs() < 1e-15);
    }
}

mod escapes {
    use super::*;
    use crate::phase::{HenyeyGreenstein, PhaseKind};

    fn model(slopes: Option<SlopeDistribution>, g: f64) -> RadiativeTransfer {
        RadiativeTransfer::new(RadiativeTransferParams {
            n: 1.5,
            slopes,
            phase: PhaseFunction {
                hg: HenyeyGreenstein::new(g).unwrap(),
                kind: PhaseKind::RayleighHg,
            },
            depolarization: 0.0,
            polarizance: 1.0,
            retardance: 0.0,
            albedo: 0.9,
            thickness: f64::INFINITY,
            substrate: 0.0,
            min_order: 1,
            max_order: None,
            samples: 64,
            seed: 1,
        })
        .unwrap()
    }

    /// `∫ x(k_s)₀₀ cos θs dΩs` of one flight's next events through the flat surface, by a
    /// fine quadrature over the exit directions.
    fn hemispherical_next_events(m: &RadiativeTransfer, f: &PolarizedFlight) -> f64 {
        let paths = Paths {
            theta_i: 0.0,
            records: vec![PathRecord {
                polarized: (0, 1),
                ..PathRecord::default()
            }],
            polarized: vec![*f],
            depolarized: Vec::new(),
        };
        let (x, wx) = legendre_nodes(200);
        let phis = 400;
        let mut total = 0.0;
        for (xi, wi) in x.iter().zip(&wx) {
            let mu = 0.5 * (xi + 1.0);
            let sin = (1.0 - mu * mu).sqrt();
            for j in 0..phis {
                let (sp, cp) = (TAU * (j as f64 + 0.5) / phis as f64).sin_cos();
                let k_s = Vec3::new(sin * cp, sin * sp, mu);
                let b_s = SpBasis::of(&k_s);
                let Some(e) = m.exit(&Vec3::z(), &k_s, &b_s) else {
                    continue;
                };
                let sum = m.path_sum(&paths, &paths.records[0], &e);
                let f00 = (e.t * sum)[(0, 0)] / (m.n * m.n * e.c2);
                total += f00 * mu * 0.5 * wi * TAU / phis as f64;
            }
        }
        total
    }

    #[test]
    fn escape_probability_is_the_hemispherical_integral_of_the_next_events() {
        for g in [0.3, 0.8, -0.5] {
            let m = model(None, g);
            let mut w = Mueller::zeros();
            w[(0, 0)] = 0.8;
            w[(1, 0)] = 0.3;
            w[(2, 0)] = -0.2;
            w[(0, 1)] = 0.1;
            for (z, k) in [
                (0.0, Vec3::new(0.3, 0.2, -0.9)),
                (0.7, Vec3::new(0.6, -0.3, 0.5)),
                (2.0, Vec3::new(-0.1, 0.9, -0.3)),
            ] {
                let k = k.normalize();
                let f = PolarizedFlight {
                    z,
                    k,
                    basis: SpBasis::of(&k),
                    w,
                };
                let brute = hemispherical_next_events(&m, &f);
                let eps = m.escape_probability(z, &k, &f.basis, &w.column(0).into_owned());
                assert!(
                    (eps - brute).abs() < 1e-5 * brute,
                    "z = {z}: {eps} vs {brute}"
                );
            }
        }
    }
}
