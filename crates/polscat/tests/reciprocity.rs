//! Helmholtz reciprocity of every reflection model: `F(θi, θs, φs) = Q F(θs, θi, −φs)ᵀ Q`
//! with `Q = diag(1, 1, −1, 1)`, to 1e-10 relative to the largest element.

mod common;

use common::{reciprocity_defect, reflection_cases};
use polscat::Geometry;
use proptest::prelude::*;

const TOLERANCE: f64 = 1e-10;

const POLAR: [f64; 10] = [0.0, 1e-6, 5.0, 20.0, 37.0, 45.0, 60.0, 75.0, 85.0, 89.5];
const AZIMUTH: [f64; 8] = [0.0, 1e-7, 30.0, 90.0, 135.0, 179.999, 180.0, 250.0];

#[test]
fn every_reflection_model_is_reciprocal_on_a_grid() {
    for case in reflection_cases() {
        let mut worst = (0.0, [0.0; 3]);
        for ti in POLAR {
            for ts in POLAR {
                for ps in AZIMUTH {
                    // At exactly θ = 0 the s/p basis is a convention (THEORY.md Sec. 1,
                    // ŝ = unit(k × x̂)), the limit of the in-plane bases only; out of the
                    // plane the two sides of the relation use unrelated bases there.
                    if (ti == 0.0 || ts == 0.0) && ps != 0.0 && ps != 180.0 {
                        continue;
                    }
                    let g = Geometry::from_degrees(ti, ts, ps).unwrap();
                    let d = reciprocity_defect(&case.model, &g);
                    // A NaN defect must be reported, so it replaces the worst too.
                    if d.is_nan() || d > worst.0 {
                        worst = (d, [ti, ts, ps]);
                    }
                }
            }
        }
        assert!(
            worst.0 <= TOLERANCE,
            "{}: reciprocity defect {:e} at (θi, θs, φs) = {:?}",
            case.name,
            worst.0,
            worst.1
        );
    }
}

#[test]
fn retro_reflection_is_reciprocal() {
    // (θ, θ, 180°) is its own reciprocal partner: F = Q Fᵀ Q there.
    for case in reflection_cases() {
        for t in POLAR {
            let g = Geometry::from_degrees(t, t, 180.0).unwrap();
            let d = reciprocity_defect(&case.model, &g);
            assert!(
                d <= TOLERANCE,
                "{}: defect {d:e} at retro θ = {t}",
                case.name
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_reflection_models_are_reciprocal(
        model in common::reflection_model(),
        g in common::geometry(),
    ) {
        let d = reciprocity_defect(&model, &g);
        prop_assert!(d <= TOLERANCE, "defect {:e} at {:?}", d, g);
    }
}
