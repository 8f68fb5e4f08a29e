//! A fixed workload for instruction counts (`valgrind --tool=callgrind`) of the
//! `rough-subsurface` model on the CARC parameters: `θi = 60°`, the in-plane scan
//! `θs = −89° … 89°` by 1° with the given sampling and number of pairs, on one thread.
//!
//!     cargo run --release -p polscat --example mc_cost [sobol|independent] [PAIRS]

use polscat::config::parse_model;
use polscat::model::Sampling;
use polscat::{Component, Geometry};

fn main() {
    let mut args = std::env::args().skip(1);
    let sampling = match args.next().as_deref() {
        Some("independent") => Sampling::Independent,
        _ => Sampling::Sobol,
    };
    let samples: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(5000);
    let model = parse_model(
        r#"
        [[component]]
        type = "rough-subsurface"
        n = 1.5
        slopes = { distribution = "exponential", rms = 2.0 }
        g = 0.3
        reflectance = 0.05
        "#,
        "carc",
    )
    .unwrap();
    let Component::RoughSubsurface(base) = &model.components()[0].component else {
        unreachable!()
    };
    let m = base.with_samples(samples).with_sampling(sampling);
    let side = m.incident_side(60f64.to_radians());
    let mut total = 0.0;
    for ts in -89..=89 {
        let g = Geometry::from_degrees(60.0, ts as f64, 0.0).unwrap();
        total += m.estimate_with(&side, &g).value[(0, 0)];
    }
    println!("{total}");
}
