//! Every Mueller matrix the models produce is physically realizable: its 4×4 Hermitian
//! coherency matrix has no eigenvalue below −1e-12 × its trace (Cloude's criterion).

mod common;

use common::{min_coherency_eigenvalue_over_trace, reflection_cases, transmission_cases};
use polscat::polar::{mueller_of_jones, Complex, Jones};
use polscat::{Geometry, Mueller};
use proptest::prelude::*;

const TOLERANCE: f64 = 1e-12;

#[test]
fn coherency_criterion_accepts_jones_sums_and_rejects_unphysical_matrices() {
    // A deterministic Mueller matrix has a rank-1 coherency matrix: eigenvalues (2m00, 0, 0, 0).
    let j = Jones::new(
        Complex::new(0.3, -0.7),
        Complex::new(-0.1, 0.25),
        Complex::new(0.05, 0.4),
        Complex::new(-0.9, 0.2),
    );
    let m = mueller_of_jones(&j);
    assert!(min_coherency_eigenvalue_over_trace(&m).abs() < 1e-14);
    let c = common::coherency(&m);
    let eig = nalgebra::SymmetricEigen::new(c).eigenvalues;
    let top = eig.iter().copied().fold(f64::MIN, f64::max);
    assert!((top - 2.0 * m[(0, 0)]).abs() < 1e-13 * m[(0, 0)]);
    // The ideal depolarizer is realizable (eigenvalues all m00/2).
    let mut d = Mueller::zeros();
    d[(0, 0)] = 1.0;
    assert!((min_coherency_eigenvalue_over_trace(&d) - 0.25).abs() < 1e-15);
    // Conjugation diag(1, 1, 1, −1) and a "polarizer" that outputs more than it takes in
    // are not.
    let conj = Mueller::from_diagonal(&nalgebra::Vector4::new(1.0, 1.0, 1.0, -1.0));
    assert!(min_coherency_eigenvalue_over_trace(&conj) < -0.1);
    let mut gain = Mueller::identity();
    gain[(1, 0)] = 1.5;
    assert!(min_coherency_eigenvalue_over_trace(&gain) < -0.1);
}

const POLAR: [f64; 9] = [0.0, 3.0, 20.0, 41.8, 45.0, 60.0, 75.0, 88.0, 89.999];
const AZIMUTH: [f64; 6] = [0.0, 30.0, 90.0, 150.0, 180.0, 300.0];

#[test]
fn every_model_gives_realizable_mueller_matrices() {
    for case in reflection_cases().into_iter().chain(transmission_cases()) {
        for ti in POLAR {
            for ts in POLAR.iter().copied().chain([90.0]) {
                for ps in AZIMUTH {
                    let g = Geometry::from_degrees(ti, ts, ps).unwrap();
                    let m = case.model.mueller(&g);
                    let e = min_coherency_eigenvalue_over_trace(&m);
                    assert!(
                        e >= -TOLERANCE,
                        "{}: eigenvalue/trace {e:e} at ({ti}, {ts}, {ps}):\n{m:e}",
                        case.name
                    );
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_reflection_models_are_realizable(
        model in common::reflection_model(),
        g in common::any_geometry(),
    ) {
        let m = model.mueller(&g);
        let e = min_coherency_eigenvalue_over_trace(&m);
        prop_assert!(e >= -TOLERANCE, "eigenvalue/trace {:e} at {:?}:\n{:e}", e, g, m);
    }

    #[test]
    fn random_transmission_models_are_realizable(
        model in common::transmission_model(),
        g in common::any_geometry(),
    ) {
        let m = model.mueller(&g);
        let e = min_coherency_eigenvalue_over_trace(&m);
        prop_assert!(e >= -TOLERANCE, "eigenvalue/trace {:e} at {:?}:\n{:e}", e, g, m);
    }
}
