//! The half-space return against Chandrasekhar's exact solution, random walks and its
//! own conservation laws.

use super::*;
use crate::phase::HenyeyGreenstein;
use rand::{Rng, SeedableRng};
use rand_distr::Exp1;
use rand_pcg::Pcg64;

fn isotropic(_: f64) -> f64 {
    1.0 / (4.0 * PI)
}

fn hg(g: f64) -> impl Fn(f64) -> f64 {
    let p = HenyeyGreenstein::new(g).unwrap();
    move |c| p.eval(c)
}

/// Gauss–Legendre nodes and weights on `(0, top)`, on geometric panels
/// `[0, s], [s, 10s], …, [top/10, top]` that resolve functions varying on the scale of
/// their distance from 0 (a logarithm, `1/(μ + x)` for small `μ`).
fn graded_nodes(top: f64, smallest: f64, per_panel: usize) -> (Vec<f64>, Vec<f64>) {
    let (x, w) = legendre_nodes(per_panel);
    let mut edges = vec![0.0];
    let mut e = top;
    while e > smallest {
        edges.push(e);
        e /= 10.0;
    }
    edges[1..].reverse();
    let mut nodes = Vec::new();
    let mut weights = Vec::new();
    for pair in edges.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        for (&x, &w) in x.iter().zip(&w) {
            nodes.push(a + 0.5 * (b - a) * (1.0 + x));
            weights.push(0.5 * (b - a) * w);
        }
    }
    (nodes, weights)
}

/// Chandrasekhar's H-function of isotropic scattering with albedo ω, by iterating its
/// equation `H(μ) = 1/(1 − (ω/2) μ ∫₀¹ H(μ′)/(μ + μ′) dμ′)` (Radiative Transfer (1950),
/// Ch. V) on a graded grid, then evaluating the right side at any `μ`.
struct HFunction {
    omega: f64,
    x: Vec<f64>,
    w: Vec<f64>,
    h: Vec<f64>,
}

impl HFunction {
    fn new(omega: f64) -> Self {
        let (x, w) = graded_nodes(1.0, 1e-9, 24);
        let mut f = HFunction {
            omega,
            h: vec![1.0; x.len()],
            x,
            w,
        };
        for _ in 0..100_000 {
            let h: Vec<f64> = f.x.iter().map(|&m| f.at(m)).collect();
            let change = h
                .iter()
                .zip(&f.h)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            f.h = h;
            if change < 1e-15 {
                break;
            }
        }
        f
    }

    fn at(&self, mu: f64) -> f64 {
        let integral: f64 = (0..self.x.len())
            .map(|k| self.w[k] * self.h[k] / (mu + self.x[k]))
            .sum();
        1.0 / (1.0 - 0.5 * self.omega * mu * integral)
    }
}

/// H by the explicit solution of its equation (a Wiener–Hopf factorization), for
/// isotropic scattering
/// `ln H(μ) = −(μ/π) ∫₀^{π/2} ln(1 − ω θ cot θ) / (cos²θ + μ² sin²θ) dθ`.
fn h_closed_form(omega: f64, mu: f64) -> f64 {
    let (t, v) = graded_nodes(PI / 4.0, 1e-9, 24);
    let integrand = |theta: f64| {
        // 1 − θ cot θ = θ²/3 + θ⁴/45 + …, which the direct form cancels for small θ.
        let one_minus = if theta < 1e-3 {
            theta * theta / 3.0 + theta.powi(4) / 45.0
        } else {
            1.0 - theta / theta.tan()
        };
        let log = (1.0 - omega + omega * one_minus).ln();
        let (s, c) = theta.sin_cos();
        log / (c * c + mu * mu * s * s)
    };
    // [0, π/4] graded towards 0, [π/4, π/2] towards π/2.
    let integral: f64 = t
        .iter()
        .zip(&v)
        .map(|(&t, &v)| v * (integrand(t) + integrand(PI / 2.0 - t)))
        .sum();
    (-mu / PI * integral).exp()
}

/// The returned flux moments `Σᵢ R[i][j] μᵢ^k`, `k = 0, 1, 2`, of node `j`.
fn table_moments(table: &HalfSpaceReturn, j: usize) -> [f64; 3] {
    let r = table.reflection();
    let mut m = [0.0; 3];
    for (i, &mu) in table.mu.iter().enumerate() {
        m[0] += r[(i, j)];
        m[1] += r[(i, j)] * mu;
        m[2] += r[(i, j)] * mu * mu;
    }
    m
}

/// Brute-force random walks in the half-space `z > 0` (optical depth), entering at
/// `z = 0` with direction cosine `mu_in` downward, with analog absorption: the means
/// and standard errors of `1`, `μ_out` and `μ_out²` over the walks, each counted as 0
/// for a walk that is absorbed.
fn random_walk_moments(
    g: f64,
    albedo: f64,
    mu_in: f64,
    walks: usize,
    seed: u64,
) -> [(f64, f64); 3] {
    let phase = HenyeyGreenstein::new(g).unwrap();
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut sum = [0.0; 3];
    let mut sum2 = [0.0; 3];
    for _ in 0..walks {
        let mut z = 0.0;
        // Direction cosine, positive downward.
        let mut c = mu_in;
        let returned = loop {
            let ell: f64 = rng.sample(Exp1);
            z += ell * c;
            if z <= 0.0 {
                break Some(-c);
            }
            if rng.gen::<f64>() >= albedo {
                break None;
            }
            let cos_t = phase.sample_cos_theta(rng.gen());
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let phi = 2.0 * PI * rng.gen::<f64>();
            c = (c * cos_t + sin_t * (1.0 - c * c).max(0.0).sqrt() * phi.cos()).clamp(-1.0, 1.0);
        };
        if let Some(mu) = returned {
            for (k, x) in [1.0, mu, mu * mu].into_iter().enumerate() {
                sum[k] += x;
                sum2[k] += x * x;
            }
        }
    }
    let n = walks as f64;
    std::array::from_fn(|k| {
        let mean = sum[k] / n;
        (mean, ((sum2[k] / n - mean * mean) / (n - 1.0)).sqrt())
    })
}

/// Compares the table's returned moments at node `j` with random walks, within `k`
/// standard errors.
fn assert_matches_random_walks(g: f64, albedo: f64, nodes: usize, j: usize, walks: usize, k: f64) {
    let table = HalfSpaceReturn::new(hg(g), albedo, nodes);
    let mu_in = table.mu[j];
    let expected = table_moments(&table, j);
    let walked = random_walk_moments(g, albedo, mu_in, walks, 0x5eed + j as u64);
    for (m, (&e, &(mean, se))) in expected.iter().zip(&walked).enumerate() {
        println!(
            "g {g} ω {albedo} μ_in {mu_in:.4} moment {m}: table {e:.6}, walks {mean:.6} ± {se:.6} ({:+.2}σ)",
            (mean - e) / se
        );
        assert!(
            (mean - e).abs() < k * se,
            "g {g}, μ_in {mu_in}: moment {m} of the return is {e} in the table, {mean} ± {se} by random walks"
        );
    }
}

#[test]
fn conservative_half_space_returns_every_photon() {
    // Henyey–Greenstein with g = 0 is isotropic scattering.
    for g in [0.0, 0.3, 0.7, 0.9, -0.7] {
        for nodes in [16, 32] {
            // The computed reflection's column sums, which the table then takes as 1.
            let (mu, w) = hemisphere_nodes(nodes);
            let (a, c) = generators(hg(g), 1.0, &mu, &w);
            let r = double_to_half_space(&a, &c, 1.0, &mu, THIN_LAYER, true);
            for j in 0..nodes {
                let returned = r.column(j).sum();
                assert!(
                    (returned - 1.0).abs() < 1e-12,
                    "g {g}, {nodes} nodes, stream {j}: returns {returned}"
                );
            }
            let table = HalfSpaceReturn::new(hg(g), 1.0, nodes);
            for mu_in in [1e-4, 0.01, 0.1, 0.25, 0.5, 0.77, 0.9, 0.999, 1.0] {
                let albedo = table.albedo_of(mu_in);
                assert!(
                    (albedo - 1.0).abs() < 1e-15,
                    "μ_in {mu_in}: albedo {albedo}"
                );
                let (_, weight) = table.sample(mu_in, 0.3, 0.6);
                assert_eq!(weight, albedo);
            }
        }
    }
}

#[test]
fn tables_of_few_streams_keep_energy() {
    for nodes in 1..=3 {
        let (mu, w) = hemisphere_nodes(nodes);
        let (a, c) = generators(hg(0.4), 1.0, &mu, &w);
        let white = double_to_half_space(&a, &c, 1.0, &mu, THIN_LAYER, true);
        for j in 0..nodes {
            assert!((white.column(j).sum() - 1.0).abs() < 1e-12, "{nodes} nodes");
        }
        let grey = HalfSpaceReturn::new(hg(0.4), 0.9, nodes);
        for mu_in in [0.05, 0.3, 0.6, 1.0] {
            let a = grey.albedo_of(mu_in);
            assert!(
                a > 0.0 && a < 1.0,
                "{nodes} nodes, μ_in {mu_in}: albedo {a}"
            );
            let (mu_out, weight) = grey.sample(mu_in, 0.7, 0.2);
            assert_eq!(weight, a);
            assert!(grey.mu.contains(&mu_out));
        }
    }
}

#[test]
fn black_medium_returns_nothing() {
    let table = HalfSpaceReturn::new(hg(0.5), 0.0, 8);
    for mu_in in [0.01, 0.5, 1.0] {
        assert_eq!(table.albedo_of(mu_in), 0.0);
        let (mu_out, weight) = table.sample(mu_in, 0.5, 0.5);
        assert_eq!(weight, 0.0);
        assert!(mu_out > 0.0 && mu_out < 1.0);
    }
}

#[test]
fn h_function_by_iteration_matches_its_closed_form_and_chandrasekhars_table() {
    for omega in [0.9, 0.99, 0.999] {
        let h = HFunction::new(omega);
        for mu in [0.001, 0.01, 0.1, 0.5, 1.0] {
            let closed = h_closed_form(omega, mu);
            assert!(
                (h.at(mu) - closed).abs() < 1e-12,
                "ω {omega}, μ {mu}: {} vs {closed}",
                h.at(mu)
            );
        }
        // The zeroth moment: ∫₀¹ H dμ = (2/ω)(1 − √(1 − ω)) (Chandrasekhar (1950), Ch. V).
        let alpha0: f64 = (0..h.x.len()).map(|k| h.w[k] * h.h[k]).sum();
        let exact = 2.0 / omega * (1.0 - (1.0 - omega).sqrt());
        assert!(
            (alpha0 - exact).abs() < 1e-12,
            "ω {omega}: ∫H = {alpha0}, not {exact}"
        );
    }
    // Conservative scattering, Chandrasekhar's (1950) table of H: H(0.5) = 2.0128,
    // H(1) = 2.9078.
    assert!((h_closed_form(1.0, 0.5) - 2.0128).abs() < 1e-4);
    assert!((h_closed_form(1.0, 1.0) - 2.9078).abs() < 1e-4);
}

#[test]
fn isotropic_albedo_is_chandrasekhars_plane_albedo() {
    // At the nodes the table is the discrete-ordinate solution; between them the cubic
    // in √μ follows H, whose slope is infinite at 0 (H − 1 grows like −μ ln μ).
    let nodes = 32;
    for omega in [0.9, 0.99, 0.999] {
        let table = HalfSpaceReturn::new(isotropic, omega, nodes);
        let h = HFunction::new(omega);
        let plane_albedo = |mu: f64| 1.0 - h.at(mu) * (1.0 - omega).sqrt();
        let between = table.mu.windows(2).map(|p| 0.5 * (p[0] + p[1]));
        for mu in table.mu.iter().copied().chain(between) {
            let (a, exact) = (table.albedo_of(mu), plane_albedo(mu));
            assert!(
                (a - exact).abs() < 1e-5,
                "ω {omega}, μ_in {mu}: albedo {a}, Chandrasekhar {exact}"
            );
        }
    }
}

#[test]
fn isotropic_returned_flux_is_chandrasekhars_reflection() {
    // The flux returned per unit μ from incidence μ₀ is 2πμ R(μ, μ₀) with
    // R = (ω/4π) H(μ)H(μ₀)/(μ + μ₀) per unit incident flux: stream i's share of it is
    // wᵢ (ω/2) μᵢ H(μᵢ) H(μ₀)/(μᵢ + μ₀).
    let nodes = 32;
    let (_, w) = hemisphere_nodes(nodes);
    for omega in [0.9, 0.999] {
        let table = HalfSpaceReturn::new(isotropic, omega, nodes);
        let r = table.reflection();
        let h = HFunction::new(omega);
        for (j, &mu0) in table.mu.iter().enumerate() {
            for (i, &mu) in table.mu.iter().enumerate() {
                let exact = w[i] * 0.5 * omega * mu * h.at(mu) * h.at(mu0) / (mu + mu0);
                let rel = (r[(i, j)] - exact) / exact;
                assert!(
                    rel.abs() < 1e-4,
                    "ω {omega}, μ₀ {mu0}, μ {mu}: {} vs {exact}",
                    r[(i, j)]
                );
            }
        }
    }
}

#[test]
fn reflection_is_reciprocal() {
    // Helmholtz: R(μ, μ₀) per unit incident flux is symmetric, so R[i][j]/(wᵢ μᵢ) is.
    let nodes = 24;
    let (_, w) = hemisphere_nodes(nodes);
    for (g, omega) in [(0.0, 0.95), (0.3, 0.999), (0.5, 1.0)] {
        let table = HalfSpaceReturn::new(hg(g), omega, nodes);
        let r = table.reflection();
        let mu = &table.mu;
        for i in 0..nodes {
            for j in 0..i {
                let x = r[(i, j)] / (w[i] * mu[i]);
                let y = r[(j, i)] / (w[j] * mu[j]);
                assert!(
                    ((x - y) / x).abs() < 1e-11,
                    "g {g}, ω {omega}, ({i}, {j}): {x} vs {y}"
                );
            }
        }
    }
}

#[test]
fn hg_return_matches_random_walks() {
    // Two incidences, 2·10⁵ walks each: standard errors ~1e-3 of the albedo.
    let nodes = 32;
    assert_matches_random_walks(0.3, 0.999, nodes, 8, 200_000, 4.0);
    assert_matches_random_walks(0.3, 0.999, nodes, 27, 200_000, 4.0);
}

#[test]
#[ignore = "long: 4·10⁶ walks at each of six incidences"]
fn hg_return_matches_random_walks_long() {
    let nodes = 32;
    for g in [0.3, 0.7, 0.9] {
        for j in [8, 27] {
            assert_matches_random_walks(g, 0.999, nodes, j, 4_000_000, 4.0);
        }
    }
}

#[test]
fn draws_carry_the_albedo_and_follow_the_table() {
    let table = HalfSpaceReturn::new(hg(0.5), 0.99, 16);
    let n = table.mu.len();
    let r = table.reflection();
    let draws = 1_000_000;
    let mut rng = Pcg64::seed_from_u64(17);
    // Between nodes 5 and 6, at a third of the way; and below the first node.
    for (mu_in, k, lambda) in [
        (
            table.mu[5] + (table.mu[6] - table.mu[5]) / 3.0,
            5,
            2.0 / 3.0,
        ),
        (0.5 * table.mu[0], 0, 1.0),
    ] {
        let weight = table.albedo_of(mu_in);
        let mut counts = vec![0usize; n];
        for _ in 0..draws {
            let (mu_out, w) = table.sample(mu_in, rng.gen(), rng.gen());
            assert_eq!(w, weight);
            counts[table.mu.iter().position(|&m| m == mu_out).unwrap()] += 1;
        }
        let mix = |i: usize| {
            if lambda == 1.0 {
                r[(i, k)]
            } else {
                lambda * r[(i, k)] + (1.0 - lambda) * r[(i, k + 1)]
            }
        };
        let total: f64 = (0..n).map(mix).sum();
        let chi2 = |p: &dyn Fn(usize) -> f64| -> f64 {
            (0..n)
                .map(|i| {
                    let e = draws as f64 * p(i);
                    (counts[i] as f64 - e).powi(2) / e
                })
                .sum()
        };
        // 15 degrees of freedom: mean 15, standard deviation 5.5.
        let fits = chi2(&|i| mix(i) / total);
        assert!(fits < 45.0, "μ_in {mu_in}: χ² {fits}");
        if lambda < 1.0 {
            // The test can fail: the next node's column alone is far off.
            let a_next: f64 = (0..n).map(|i| r[(i, k + 1)]).sum();
            let wrong = chi2(&|i| r[(i, k + 1)] / a_next);
            assert!(wrong > 200.0, "χ² of the wrong column {wrong}");
        }
    }
}

#[test]
fn azimuthal_kernel_converges_for_peaked_phase_functions() {
    // Against a fixed, fine midpoint rule in φ.
    let (mu, _) = hemisphere_nodes(32);
    let points = 16384;
    let cos_phi: Vec<f64> = (0..points)
        .map(|k| ((k as f64 + 0.5) * PI / points as f64).cos())
        .collect();
    for g in [0.3, 0.9, -0.9, 0.98] {
        let density = hg(g);
        let (same, other) = azimuthal_kernel(&density, &mu);
        for j in 0..mu.len() {
            for i in 0..mu.len() {
                let a = mu[i] * mu[j];
                let b = ((1.0 - mu[i] * mu[i]) * (1.0 - mu[j] * mu[j])).sqrt();
                for (sign, kernel) in [(1.0, &same), (-1.0, &other)] {
                    let fine = cos_phi
                        .iter()
                        .map(|&c| density((sign * a + b * c).clamp(-1.0, 1.0)))
                        .sum::<f64>()
                        / points as f64;
                    let got = kernel[(i, j)];
                    assert!(
                        ((got - fine) / fine).abs() < 1e-12,
                        "g {g}, ({i}, {j}, {sign}): {got} vs {fine}"
                    );
                }
            }
        }
    }
}

#[test]
fn extrapolation_in_thickness_is_the_semi_infinite_limit() {
    // For ω = 1, the extrapolated reflection against doubling until R stops changing.
    let nodes = 32;
    let (mu, w) = hemisphere_nodes(nodes);
    for g in [0.0, 0.5, 0.9, -0.7] {
        let (a, c) = generators(hg(g), 1.0, &mu, &w);
        let doubled = double_to_half_space(&a, &c, 1.0, &mu, THIN_LAYER, false);
        let extrapolated = double_to_half_space(&a, &c, 1.0, &mu, THIN_LAYER, true);
        let d = largest_column_change(&extrapolated, &doubled);
        assert!(d < 3e-13, "g {g}: the extrapolation is off by {d}");
        let deficit = (0..nodes)
            .map(|j| (1.0 - extrapolated.column(j).sum()).abs())
            .fold(0.0, f64::max);
        assert!(deficit < 1e-13, "g {g}: column sums off 1 by {deficit}");
    }
}

#[test]
fn initial_layer_is_thin_enough() {
    // Thinner initial layers change the half-space's reflection only in rounding.
    let nodes = 32;
    let (mu, w) = hemisphere_nodes(nodes);
    for (g, omega) in [(0.9, 1.0), (0.3, 0.999)] {
        let (a, c) = generators(hg(g), omega, &mu, &w);
        let used = double_to_half_space(&a, &c, omega, &mu, THIN_LAYER, omega == 1.0);
        let thinner = double_to_half_space(&a, &c, omega, &mu, THIN_LAYER / 256.0, omega == 1.0);
        let d = (&used - &thinner).abs().max();
        assert!(d < 1e-12, "g {g}, ω {omega}: R moves by {d}");
    }
}

#[test]
fn table_builds_the_same_as_the_generators_used_here() {
    let nodes = 16;
    let (mu, w) = hemisphere_nodes(nodes);
    let (a, c) = generators(hg(0.6), 0.97, &mu, &w);
    let direct = double_to_half_space(&a, &c, 0.97, &mu, THIN_LAYER, false);
    let table = HalfSpaceReturn::new(hg(0.6), 0.97, nodes);
    assert!((&direct - table.reflection()).abs().max() < 1e-15);
}

#[test]
#[ignore = "timing; run with --release --ignored --nocapture"]
fn build_time() {
    for nodes in [16, 24, 32] {
        for g in [0.3, 0.7] {
            for omega in [1.0, 0.999] {
                // The fastest of 20 builds: the machine may be shared.
                let each = (0..20)
                    .map(|_| {
                        let start = std::time::Instant::now();
                        std::hint::black_box(HalfSpaceReturn::new(hg(g), omega, nodes));
                        start.elapsed()
                    })
                    .min()
                    .unwrap();
                println!("nodes {nodes}, g {g}, ω {omega}: {each:?}");
            }
        }
    }
}
