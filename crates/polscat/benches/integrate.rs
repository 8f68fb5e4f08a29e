//! Cost of a directional–hemispherical integral (`polscat integrate`) for a smooth
//! integrand (white paint), for the narrow peaks of a nearly smooth facet surface, and for
//! the Monte Carlo model of `examples/carc.toml` (facets plus volume scattering beneath the
//! rough surface), with 1000 facet pairs per geometry instead of its 5000.

use criterion::{criterion_group, criterion_main, Criterion};
use polscat::integrate::{hemispherical, Options};
use polscat::{parse_model, Stokes};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let unpolarized = Stokes::new(1.0, 0.0, 0.0, 0.0);
    let cases = [
        (
            "white paint (diffuse)",
            "[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 0.93\n",
        ),
        (
            "facet reflection rms 0.01",
            "[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.01 }\n",
        ),
        (
            "facet transmission rms 0.01",
            "mode = \"transmission\"\n[[component]]\ntype = \"facet\"\nn = 1.5\nslopes = { distribution = \"gaussian\", rms = 0.01 }\n",
        ),
    ];
    let carc = include_str!("../../../examples/carc.toml");
    assert!(
        carc.contains("samples = 5000"),
        "examples/carc.toml changed"
    );
    let carc = carc.replace("samples = 5000", "samples = 1000");
    let cases = cases
        .into_iter()
        .map(|(name, text)| (name, text.to_string()))
        .chain(std::iter::once(("carc (Monte Carlo, 1000 samples)", carc)));
    let mut g = c.benchmark_group("hemispherical at 60 deg");
    g.sample_size(10);
    for (name, text) in cases {
        let model = parse_model(&text, name).unwrap();
        g.bench_function(name, |b| {
            b.iter(|| {
                hemispherical(
                    black_box(&model),
                    60f64.to_radians(),
                    &unpolarized,
                    &Options::default(),
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
