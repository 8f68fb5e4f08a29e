//! Writes a synthetic measured scan of a model file to stdout (measured-data CSV): brdf
//! with 5% log-normal noise, eta with 0.5° and dop with 0.01 Gaussian noise, incident
//! light at 45°, θi = 60°, θs = −85° … 85° in 1° steps.
//!
//! ```sh
//! cargo run -p polscat --example synthetic_scan -- examples/red-paint.toml 2026 > scan.csv
//! ```

#[path = "../tests/support/synthetic.rs"]
mod synthetic;

use rand::SeedableRng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(path), Some(seed)) = (args.get(1), args.get(2)) else {
        return Err("usage: synthetic_scan MODEL.toml SEED".into());
    };
    let seed: u64 = seed.parse()?;
    let model = polscat::load_model(std::path::Path::new(path))?;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let data = synthetic::scan_data(
        &model,
        60.0,
        &synthetic::scan(-85.0, 85.0, 1.0),
        synthetic::NOISE,
        &mut rng,
    );
    let name = std::path::Path::new(path)
        .file_name()
        .map_or(path.clone(), |n| n.to_string_lossy().into_owned());
    let comment = format!(
        "synthetic, not measured: {name} at theta_i = 60 deg, 45 deg incident light, with 5% log-normal brdf noise, 0.5 deg eta and 0.01 dop Gaussian noise (Pcg64 seed {seed}; cargo run -p polscat --example synthetic_scan -- {name} {seed})"
    );
    print!("{}", synthetic::to_csv(&data, &[&comment]));
    Ok(())
}
