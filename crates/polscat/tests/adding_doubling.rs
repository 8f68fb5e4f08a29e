//! The deterministic solution of the radiative transfer (`method = "adding-doubling"`):
//! against Chandrasekhar's exact Rayleigh half-space, the single-scattering models,
//! reciprocity, its own discretization, and the Monte Carlo paths where their
//! approximations vanish. (Its white furnaces are beside the paths' in
//! `radiative_transfer.rs`.)

use polscat::config::parse_model;
use polscat::model::RadiativeTransfer;
use polscat::{Component, Geometry, Model, Mueller};

mod common;
use common::{assert_within, reciprocal_partner};

fn model(text: &str) -> Model {
    parse_model(text, "test.toml").unwrap()
}

/// A `radiative-transfer` model solved by adding–doubling, with the given extra keys.
fn ad(keys: &str) -> Model {
    model(&format!(
        "[[component]]\ntype = \"radiative-transfer\"\nmethod = \"adding-doubling\"\n{}\n",
        keys.trim()
    ))
}

fn component(m: &Model) -> RadiativeTransfer {
    let Component::RadiativeTransfer(rt) = &m.components()[0].component else {
        panic!("a radiative-transfer model")
    };
    rt.clone()
}

fn geometry(ti: f64, ts: f64, ps: f64) -> Geometry {
    Geometry::from_degrees(ti, ts, ps).unwrap()
}

/// The rows `theta_i, theta_s, phi_s, m00 … m33` of a reference table.
fn table(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("theta"))
        .map(|l| l.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .collect()
}

const WHITE_PAINT: &str = "n = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.3 }\nphase = \"rayleigh-hg\"\ng = 0.3\nalbedo = 0.999";

#[test]
fn adding_doubling_reproduces_chandrasekhars_rayleigh_half_space() {
    // S. Chandrasekhar, Radiative Transfer (Oxford 1950), Ch. X: the diffuse reflection of a
    // conservative semi-infinite Rayleigh atmosphere, every order (docs/src/chandrasekhar.md;
    // the table is computed from his H-matrix and checked against his functions).
    for (file, orders) in [
        (
            include_str!("reference/rayleigh_halfspace_chandrasekhar.csv"),
            "",
        ),
        (
            include_str!("reference/rayleigh_halfspace_single_scatter.csv"),
            "max_order = 1",
        ),
    ] {
        let m = ad(&format!(
            "n = 1.0\nphase = \"rayleigh\"\nalbedo = 1.0\n{orders}"
        ));
        let rows = table(file);
        let geometries: Vec<Geometry> = rows.iter().map(|r| geometry(r[0], r[1], r[2])).collect();
        let e = m.estimate_many(&geometries);
        for (r, e) in rows.iter().zip(&e) {
            // Light that enters and leaves at grazing angles (80°, 85°) makes the reflection
            // `∝ 1/(μ + μ')` hardest to interpolate between the nodes.
            let tolerance = if r[0] >= 80.0 && r[1] >= 85.0 {
                1e-3
            } else {
                2e-4
            };
            for k in 0..16 {
                let d = (e.value[(k / 4, k % 4)] - r[3 + k]).abs() / r[3];
                assert!(
                    d < tolerance,
                    "{orders} {:?} m{}{}: {d:.1e}",
                    &r[..3],
                    k / 4,
                    k % 4
                );
            }
            assert_eq!(e.stderr, Mueller::zeros(), "deterministic");
        }
    }
}

#[test]
fn a_vanishing_layer_scatters_nothing_by_adding_doubling() {
    let m = ad("n = 1.5\ng = 0.3\nalbedo = 1.0\nthickness = 1e-6");
    let thick = ad("n = 1.5\ng = 0.3\nalbedo = 1.0\nthickness = 1.0");
    let g = geometry(60.0, 20.0, 0.0);
    let x = m.mueller(&g)[(0, 0)];
    let y = thick.mueller(&g)[(0, 0)];
    assert!(x < 2e-6 * y.max(1.0), "{x} against {y}");
}

#[test]
fn the_first_order_by_adding_doubling_is_single_scattering() {
    // Beneath a flat surface: THEORY.md Sec. 4, to the interpolation of the reflected
    // radiance in the exit cosine.
    let exact = model(
        "[[component]]\ntype = \"single-scatter\"\nn = 1.5\ng = 0.3\nphase = \"rayleigh-hg\"\nalbedo = 0.8\n",
    );
    let first = ad("n = 1.5\ng = 0.3\nalbedo = 0.8\nmax_order = 1");
    for g in [
        geometry(60.0, 30.0, 0.0),
        geometry(60.0, 70.0, 180.0),
        geometry(10.0, 45.0, 70.0),
        geometry(45.0, 20.0, -120.0),
        geometry(0.0, 0.0, 0.0),
    ] {
        let a = first.mueller(&g);
        let b = exact.mueller(&g);
        assert!((a - b).abs().max() <= 2e-4 * b[(0, 0)], "{g:?}\n{a}\n{b}");
    }
    // Beneath a rough surface: the single term of rough-subsurface, within its errors.
    let slopes = "slopes = { distribution = \"gaussian\", rms = 0.3 }";
    let single = model(&format!(
        "[[component]]\ntype = \"rough-subsurface\"\nn = 1.5\n{slopes}\ng = 0.3\nalbedo = 0.9\nreflectance = 0.0\nsamples = 16384\nseed = 5\n"
    ));
    let first = ad(&format!(
        "n = 1.5\n{slopes}\ng = 0.3\nalbedo = 0.9\nmax_order = 1"
    ));
    for g in [
        geometry(60.0, 30.0, 0.0),
        geometry(60.0, 60.0, 180.0),
        geometry(30.0, 45.0, 70.0),
    ] {
        assert_within(
            &first.estimate(&g),
            &single.estimate(&g),
            4.5,
            2e-4,
            &format!("{g:?}"),
        );
    }
}

#[test]
fn orders_by_adding_doubling_add_up() {
    let all = ad(WHITE_PAINT);
    let first = ad(&format!("{WHITE_PAINT}\nmax_order = 1"));
    let rest = ad(&format!("{WHITE_PAINT}\nmin_order = 2"));
    for g in [geometry(60.0, 0.0, 0.0), geometry(60.0, 45.0, 135.0)] {
        let sum = first.mueller(&g) + rest.mueller(&g);
        let total = all.mueller(&g);
        assert!((sum - total).abs().max() <= 1e-12 * total[(0, 0)], "{g:?}");
    }
}

#[test]
fn adding_doubling_is_reciprocal() {
    // Beneath a flat surface to the interpolation between the nodes (of the medium's
    // reflection in its incident cosine on the way in, of the radiance in its cosine on the
    // way out). Beneath a rough one the model itself is reciprocal only to the shadowing it
    // leaves out: a ray meets facets in proportion to the area it sees, normalized by
    // `cos θ (1 + Λ(θ))` (THEORY.md Sec. 9), not by `cos θ` — about 0.2 % here, whatever the
    // facet rules (8 × 8 to 32 × 32 nodes move it by 1e-4).
    for (keys, tolerance) in [
        ("n = 1.5\ng = 0.3\nalbedo = 0.999", 1e-6),
        (WHITE_PAINT, 3e-3),
    ] {
        let m = ad(keys);
        for (a, b, phi) in [(60.0, 0.0, 0.0), (60.0, 30.0, 180.0), (70.0, 20.0, 45.0)] {
            let forward = m.mueller(&geometry(a, b, phi));
            let back = m.mueller(&geometry(b, a, -phi));
            let d = (forward - reciprocal_partner(&back)).abs().max() / forward[(0, 0)];
            assert!(d <= tolerance, "{keys}: {a}° → {b}°, φ {phi}°: {d:.1e}");
        }
    }
}

#[test]
fn adding_doubling_converges_with_its_nodes_and_modes() {
    // The default resolution against one with half as many nodes again and twice the modes.
    let m = ad(WHITE_PAINT);
    let fine = component(&m).with_resolution(24, 30);
    for g in [
        geometry(60.0, 0.0, 0.0),
        geometry(60.0, 70.0, 180.0),
        geometry(60.0, 45.0, 90.0),
    ] {
        let a = m.mueller(&g);
        let b = Component::RadiativeTransfer(fine.clone())
            .estimate(&g, polscat::geometry::Mode::Reflection)
            .value;
        let d = (a - b).abs().max() / b[(0, 0)];
        assert!(d <= 1.5e-3, "{g:?}: {d:.1e}");
    }
}

#[test]
fn adding_doubling_agrees_with_the_monte_carlo_paths_in_an_absorbing_paint() {
    // At ω = 0.9 the light leaves within a few tens of orders: none of the Monte Carlo
    // approximations of high orders matters, and the two solutions of the same transfer
    // must agree within the paths' errors.
    for surface in ["", "slopes = { distribution = \"gaussian\", rms = 0.3 }"] {
        let keys = format!("n = 1.5\n{surface}\ng = 0.3\nalbedo = 0.9");
        let mc = model(&format!(
            "[[component]]\ntype = \"radiative-transfer\"\n{keys}\nsamples = 32768\nseed = 7\n"
        ));
        let det = ad(&keys);
        for g in [
            geometry(60.0, 0.0, 0.0),
            geometry(60.0, 60.0, 180.0),
            geometry(45.0, 30.0, 60.0),
        ] {
            assert_within(
                &det.estimate(&g),
                &mc.estimate(&g),
                4.5,
                2e-4,
                &format!("{surface} {g:?}"),
            );
        }
    }
}

#[test]
fn adding_doubling_refuses_orders_it_does_not_separate_naming_the_key() {
    for (keys, key) in [
        ("min_order = 3", "min_order"),
        ("max_order = 4", "max_order"),
    ] {
        let e = parse_model(
            &format!("[[component]]\ntype = \"radiative-transfer\"\nn = 1.5\ng = 0.3\nmethod = \"adding-doubling\"\n{keys}\n"),
            "orders.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(key) && e.contains("monte-carlo"), "{e}");
    }
}

#[test]
fn a_film_of_the_binders_own_index_changes_nothing_by_adding_doubling() {
    // The coated amplitudes (THEORY.md Sec. 14) on exactly the bare surface's physics, at
    // the entry, the exits and every internal reflection; an antireflecting film lets more
    // light in and out.
    let bare = ad(WHITE_PAINT);
    let matched = ad(&format!(
        "{WHITE_PAINT}\nfilms = [{{ n = 1.5, thickness = 0.1 }}]"
    ));
    let antireflecting = ad(&format!(
        "{WHITE_PAINT}\nfilms = [{{ n = 1.22, thickness = 0.13 }}]"
    ));
    for g in [geometry(60.0, 0.0, 0.0), geometry(30.0, 50.0, 135.0)] {
        let (a, b) = (bare.mueller(&g), matched.mueller(&g));
        assert!((a - b).abs().max() <= 1e-9 * a[(0, 0)], "{g:?}\n{a}\n{b}");
        assert!(antireflecting.mueller(&g)[(0, 0)] > a[(0, 0)], "{g:?}");
    }
}
