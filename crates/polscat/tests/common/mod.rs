//! Shared fixtures of the property tests: one model of every reflection mechanism, the
//! proptest strategies that draw random valid models and geometries, the reciprocity and
//! realizability criteria, and an accurate quadrature.

#![allow(dead_code)]

use nalgebra::Matrix4;
use num_complex::Complex64 as C;
use polscat::model::{Diffuse, Facet, Lambertian, MaxwellBeard, SingleScatter};
use polscat::phase::{HenyeyGreenstein, PhaseFunction, PhaseKind};
use polscat::slope::{SlopeDistribution, SlopeFamily};
use polscat::{parse_model, Component, Estimate, Geometry, Mode, Model, Mueller, Weighted};
use proptest::prelude::*;

/// A named model.
pub struct Case {
    pub name: &'static str,
    pub model: Model,
}

fn case(name: &'static str, toml: &str) -> Case {
    Case {
        name,
        model: parse_model(toml, name).unwrap_or_else(|e| panic!("{name}: {e}")),
    }
}

/// One model of every reflection mechanism and parameter regime, and combinations.
pub fn reflection_cases() -> Vec<Case> {
    vec![
        case("facet-gaussian", "[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\n"),
        case("facet-exponential", "[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"exponential\", rms = 0.5 }\n"),
        case("facet-absorbing", "[[component]]\ntype = \"facet\"\nn = 1.6\nk = 0.4\nslopes = { distribution = \"exponential\", rms = 0.2 }\n"),
        case("facet-metal", "[[component]]\ntype = \"facet\"\nn = 0.18\nk = 3.4\nslopes = { distribution = \"gaussian\", rms = 0.4 }\n"),
        case("facet-below-one", "[[component]]\ntype = \"facet\"\nn = 0.7\nslopes = { distribution = \"gaussian\", rms = 0.6 }\n"),
        case("single-rayleigh-hg", "[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.5\n"),
        case("single-rayleigh-hg-backward", "[[component]]\ntype = \"single-scatter\"\nn = 1.33\ng = -0.6\nalbedo = 0.8\n"),
        case("single-hg", "[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.3\nphase = \"hg\"\n"),
        case("single-rayleigh", "[[component]]\ntype = \"single-scatter\"\nn = 1.5\nphase = \"rayleigh\"\n"),
        case("single-rayleigh-index-matched", "[[component]]\ntype = \"single-scatter\"\nn = 1.0\nphase = \"rayleigh\"\nalbedo = 0.9\n"),
        case("diffuse", "[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 0.93\n"),
        case("lambertian", "[[component]]\ntype = \"lambertian\"\nreflectance = 0.4\n"),
        case("maxwell-beard", "[[component]]\ntype = \"maxwell-beard\"\nn = 1.5\nk = 0.1\nslopes = { distribution = \"gaussian\", rms = 0.3 }\nrho_d = 0.1\nrho_v = 0.02\n"),
        case("red-paint", include_str!("../../../../examples/red-paint.toml")),
        case("white-paint", include_str!("../../../../examples/white-paint.toml")),
        case(
            "everything",
            "[[component]]\ntype = \"facet\"\nn = 1.5\nk = 0.02\nslopes = { distribution = \"exponential\", rms = 0.3 }\nweight = 0.7\n\
             [[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.2\nweight = 0.3\n\
             [[component]]\ntype = \"diffuse\"\nn = 1.4\nreflectance = 0.2\n\
             [[component]]\ntype = \"lambertian\"\nreflectance = 0.01\n\
             [[component]]\ntype = \"maxwell-beard\"\nn = 1.5\nslopes = { distribution = \"exponential\", rms = 0.2 }\nweight = 0.5\n",
        ),
    ]
}

/// One model of every transmission configuration.
pub fn transmission_cases() -> Vec<Case> {
    vec![
        case("transmission-gaussian", "mode = \"transmission\"\n[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\n"),
        case("transmission-exponential", "mode = \"transmission\"\n[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"exponential\", rms = 1.0 }\n"),
        case("transmission-below-one", "mode = \"transmission\"\n[[component]]\ntype = \"facet\"\nn = 0.75\nslopes = { distribution = \"gaussian\", rms = 0.5 }\n"),
    ]
}

/// `Q = diag(1, 1, −1, 1)`.
pub fn q() -> Mueller {
    Mueller::from_diagonal(&nalgebra::Vector4::new(1.0, 1.0, -1.0, 1.0))
}

/// The reciprocity defect `max |F(g) − Q F(g')ᵀ Q| / max(max|F(g)|, max|F(g')|)` with
/// `g' = (θs, θi, −φs)`; 0 when both are below `1e-290` (zero, or so far in the tail of a
/// narrow slope distribution that the values are near-subnormal, without relative precision).
pub fn reciprocity_defect(model: &Model, g: &Geometry) -> f64 {
    let f = model.mueller(g);
    let r = model.mueller(&g.reciprocal());
    let partner = q() * r.transpose() * q();
    let scale = f.abs().max().max(r.abs().max());
    if scale < 1e-290 {
        return 0.0;
    }
    (f - partner).abs().max() / scale
}

/// The 4×4 Hermitian coherency matrix of a Mueller matrix in this crate's convention
/// `M = A (J ⊗ J*) A⁻¹`: `N = A⁻¹ M A` is `Σ J ⊗ J*` for a sum of Jones matrices, and its
/// reshuffle `C[(i,k),(j,l)] = N[(i,j),(k,l)] = Σ J_ik J*_jl` is `Σ vec(J) vec(J)†`, positive
/// semi-definite exactly when `M` is a (weighted) sum of deterministic Mueller matrices.
pub fn coherency(m: &Mueller) -> Matrix4<C> {
    let (o, z, i) = (C::new(1.0, 0.0), C::new(0.0, 0.0), C::i());
    let a = Matrix4::new(o, z, z, o, o, z, z, -o, z, o, o, z, z, i, -i, z);
    let a_inv = a.try_inverse().expect("A is invertible");
    let n = a_inv * m.map(|x| C::new(x, 0.0)) * a;
    let mut c = Matrix4::<C>::zeros();
    for (i1, j1, k1, l1) in (0..16).map(|t| (t >> 3 & 1, t >> 2 & 1, t >> 1 & 1, t & 1)) {
        c[(2 * i1 + k1, 2 * j1 + l1)] = n[(2 * i1 + j1, 2 * k1 + l1)];
    }
    c
}

/// The smallest coherency eigenvalue divided by the trace (the trace is `2 m00`); 0 for the
/// zero matrix. Physically realizable ⇔ this is ≥ 0 (to rounding). The criterion is
/// scale-free, so `M` is first scaled to a largest element of 1 (a BRDF far in the tail of
/// a narrow slope distribution can be 1e-300). Matrices whose elements are all below
/// `1e-290` are taken as 0: there the elements are (near-)subnormal, carry only a few
/// significant bits, and a relative criterion has no meaning.
pub fn min_coherency_eigenvalue_over_trace(m: &Mueller) -> f64 {
    let top = m.abs().max();
    if top < 1e-290 {
        return 0.0;
    }
    let c = coherency(&(m / top));
    let trace: f64 = (0..4).map(|k| c[(k, k)].re).sum();
    let eig = nalgebra::SymmetricEigen::new(c).eigenvalues;
    eig.iter().copied().fold(f64::INFINITY, f64::min) / trace
}

/// Gauss–Legendre nodes and weights on `[−1, 1]` by Newton iteration on the three-term
/// recurrence.
pub fn gauss_legendre_rule(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                // Newton converges quadratically: once a step is below 1e-15 the next
                // one is at rounding level.
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// `∫_a^b f` by `panels` panels of the `n`-point Gauss–Legendre rule.
pub fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize, panels: usize) -> f64 {
    let rule = gauss_legendre_rule(n);
    let h = (b - a) / panels as f64;
    let mut total = 0.0;
    for p in 0..panels {
        let mid = a + h * (p as f64 + 0.5);
        total += rule
            .iter()
            .map(|(x, w)| w * f(mid + 0.5 * h * x))
            .sum::<f64>()
            * 0.5
            * h;
    }
    total
}

/// A valid geometry (degrees) with both angles below 89.9°, so its reciprocal is valid too.
pub fn geometry() -> impl Strategy<Value = Geometry> {
    (0.0..89.9f64, 0.0..89.9f64, -360.0..360.0f64)
        .prop_map(|(ti, ts, ps)| Geometry::from_degrees(ti, ts, ps).expect("in the domain"))
}

/// Any valid geometry (degrees), up to grazing incidence and θs = 90°.
pub fn any_geometry() -> impl Strategy<Value = Geometry> {
    (0.0..90.0f64, 0.0..=90.0f64, -360.0..360.0f64)
        .prop_map(|(ti, ts, ps)| Geometry::from_degrees(ti, ts, ps).expect("in the domain"))
}

fn slopes() -> impl Strategy<Value = SlopeDistribution> {
    (
        prop_oneof![Just(SlopeFamily::Gaussian), Just(SlopeFamily::Exponential)],
        -4.0..1.0f64,
    )
        .prop_map(|(f, log_rms)| SlopeDistribution::new(f, 10f64.powf(log_rms)).unwrap())
}

fn index() -> impl Strategy<Value = f64> {
    prop_oneof![0.2..1.0f64, 1.0..3.0f64]
}

fn asymmetry() -> impl Strategy<Value = f64> {
    prop_oneof![
        -0.999999..0.999999f64,
        Just(0.999999),
        Just(-0.999999),
        Just(0.0)
    ]
}

/// A random valid component of any reflection type.
pub fn reflection_component() -> impl Strategy<Value = Component> {
    prop_oneof![
        (index(), prop_oneof![Just(0.0), 0.0..5.0f64], slopes())
            .prop_map(|(n, k, s)| Component::Facet(Facet::new(n, k, s).unwrap())),
        (
            index(),
            asymmetry(),
            prop_oneof![
                Just(PhaseKind::Hg),
                Just(PhaseKind::RayleighHg),
                Just(PhaseKind::Rayleigh)
            ],
            0.0..=1.0f64
        )
            .prop_map(|(n, g, kind, albedo)| {
                let phase = if kind == PhaseKind::Rayleigh {
                    PhaseFunction::rayleigh()
                } else {
                    PhaseFunction {
                        hg: HenyeyGreenstein::new(g).unwrap(),
                        kind,
                    }
                };
                Component::SingleScatter(SingleScatter::new(n, phase, albedo).unwrap())
            }),
        (index(), 0.0..=1.0f64)
            .prop_map(|(n, rho)| Component::Diffuse(Diffuse::new(n, rho).unwrap())),
        (0.0..=1.0f64).prop_map(|rho| Component::Lambertian(Lambertian::new(rho).unwrap())),
        (
            index(),
            0.0..2.0f64,
            slopes(),
            0.01..3.0f64,
            0.01..3.0f64,
            0.0..=1.0f64,
            0.0..1.0f64
        )
            .prop_map(|(n, k, s, omega, tau, rho_d, rho_v)| {
                Component::MaxwellBeard(
                    MaxwellBeard::new(Facet::new(n, k, s).unwrap(), omega, tau, rho_d, rho_v)
                        .unwrap(),
                )
            }),
    ]
}

/// A random valid reflection model of one to three weighted components.
pub fn reflection_model() -> impl Strategy<Value = Model> {
    prop::collection::vec((reflection_component(), 0.0..3.0f64), 1..=3).prop_map(|v| {
        let components = v
            .into_iter()
            .map(|(component, weight)| Weighted { weight, component })
            .collect();
        Model::new(Mode::Reflection, components).expect("reflection components")
    })
}

/// A random valid transmission model (facet, real index).
pub fn transmission_model() -> impl Strategy<Value = Model> {
    (index(), slopes()).prop_map(|(n, s)| {
        let w = Weighted {
            weight: 1.0,
            component: Component::Facet(Facet::new(n, 0.0, s).unwrap()),
        };
        Model::new(Mode::Transmission, vec![w]).expect("facet transmits")
    })
}

/// `Q Fᵀ Q`, `Q = diag(1, 1, −1, 1)`: the reciprocal partner of THEORY.md Sec. 1, what
/// reciprocity makes of the Mueller matrix of the reverse path.
pub fn reciprocal_partner(m: &Mueller) -> Mueller {
    let q = Mueller::from_diagonal(&nalgebra::Vector4::new(1.0, 1.0, -1.0, 1.0));
    q * m.transpose() * q
}

/// The unpolarized specular Fresnel reflectance of the air → binder surface of index `n`
/// at the angle of incidence `theta_i` (radians).
pub fn fresnel_reflectance(theta_i: f64, n: f64) -> f64 {
    let f =
        polscat::polar::fresnel_coefficients(theta_i.cos(), polscat::polar::Complex::new(n, 0.0));
    0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr())
}

/// Two Monte Carlo estimates agree: `|a − b| ≤ k sqrt(σa² + σb²) + floor` for every element.
pub fn assert_within(a: &Estimate, b: &Estimate, k: f64, floor: f64, what: &str) {
    for r in 0..4 {
        for c in 0..4 {
            let d = (a.value[(r, c)] - b.value[(r, c)]).abs();
            let se = a.stderr[(r, c)].hypot(b.stderr[(r, c)]);
            assert!(
                d <= k * se + floor,
                "{what}: m{r}{c}: {} vs {} (difference {d:.3e}, combined error {se:.3e})\n{}\n{}",
                a.value[(r, c)],
                b.value[(r, c)],
                a.value,
                b.value
            );
        }
    }
}
