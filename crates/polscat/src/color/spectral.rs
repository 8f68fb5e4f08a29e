//! The colour of a model's scattered light at each geometry: the model built at every
//! wavelength of the colour grid, its BRDF for the incident light evaluated there through
//! the library's evaluation plan ([`crate::eval`]), and the spectra integrated to XYZ.

use super::{ColorWeights, Lab, Srgb, Step, Xyz};
use crate::config::{model_from_table_at, ConfigError};
use crate::data::GeometryRow;
use crate::eval::{EvalPlan, EvalRequest, Geometries, Output, PlanError, Value};
use crate::model::Model;
use crate::polar::Polarization;

/// A model file's model at each wavelength of a colour grid: its dispersive constants and
/// tables evaluated there (THEORY.md Sec. 14), each model built once and reused for every
/// geometry. Monte Carlo components keep the file's `seed` at every wavelength.
#[derive(Clone, Debug)]
pub struct SpectralModel {
    weights: ColorWeights,
    models: Vec<Model>,
}

impl SpectralModel {
    /// The model of the parsed model-file `table` (named `origin`, whose directory holds
    /// the tables it names) at each wavelength of the D65 / CIE 1931 grid of `step`.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file, component and key — for instance a wavelength of
    /// the grid (380–780 nm) outside a table, with the wavelength.
    pub fn of_table(table: &toml::Table, origin: &str, step: Step) -> Result<Self, ConfigError> {
        let weights = ColorWeights::d65(step);
        let models = weights
            .wavelengths()
            .iter()
            .map(|&w| model_from_table_at(table, origin, Some(w)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SpectralModel { weights, models })
    }

    /// [`SpectralModel::of_table`] of model-file text.
    ///
    /// # Errors
    /// A syntax error, or as [`SpectralModel::of_table`].
    pub fn of_text(text: &str, origin: &str, step: Step) -> Result<Self, ConfigError> {
        let table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ConfigError::Syntax {
                    origin: origin.to_string(),
                    message: e.message().to_string(),
                })?;
        Self::of_table(&table, origin, step)
    }

    /// [`SpectralModel::of_table`] of a model file.
    ///
    /// # Errors
    /// An unreadable file, or as [`SpectralModel::of_text`].
    pub fn load(path: &std::path::Path, step: Step) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            origin: origin.clone(),
            message: e.to_string(),
        })?;
        Self::of_text(&text, &origin, step)
    }

    /// The same built model at every wavelength of the grid of `step` (a model without
    /// dispersion, or one built at a wavelength: a grey scatterer).
    pub fn constant(model: Model, step: Step) -> Self {
        let weights = ColorWeights::d65(step);
        let models = vec![model; weights.wavelengths().len()];
        SpectralModel { weights, models }
    }

    /// The colour weights (and wavelengths) of the grid.
    pub fn weights(&self) -> &ColorWeights {
        &self.weights
    }

    /// The model at each wavelength of [`ColorWeights::wavelengths`].
    pub fn models(&self) -> &[Model] {
        &self.models
    }

    /// Whether any wavelength's model is a Monte Carlo estimate.
    pub fn is_monte_carlo(&self) -> bool {
        self.models.iter().any(Model::is_monte_carlo)
    }

    /// How many distinct models are evaluated (a model the same at several wavelengths is
    /// evaluated once), which is the number of geometry passes [`SpectralModel::colors`]
    /// makes.
    pub fn distinct_count(&self) -> usize {
        self.distinct().iter().filter(|(w, v)| w == v).count()
    }

    /// For each wavelength, the first wavelength with an equal model.
    fn distinct(&self) -> Vec<(usize, usize)> {
        (0..self.models.len())
            .map(|w| {
                let v = (0..w)
                    .find(|&v| self.models[v] == self.models[w])
                    .unwrap_or(w);
                (w, v)
            })
            .collect()
    }

    /// The colour of the scattered light at each of `geometries`, for incident light of
    /// `polarization` (its scattered intensity `I`, which is `m00` for unpolarized light):
    /// the BRDF at every wavelength of the grid, as a radiance factor `π I`, integrated to
    /// XYZ ([`ColorWeights::xyz_of_brdf`]). `progress(k)` is called each time `k` more
    /// geometry evaluations are done, of [`SpectralModel::distinct_count`] × the number of
    /// geometries. A `wavelength` of a geometry row is not used: the colour is a sum over
    /// every wavelength of the grid.
    ///
    /// # Errors
    /// [`PlanError`] naming the first invalid geometry.
    pub fn colors(
        &self,
        geometries: Geometries,
        polarization: Polarization,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Vec<ColorRow>, PlanError> {
        // The colour sums over every wavelength: a geometry file's own wavelength column
        // has no part in it.
        let geometries = match geometries {
            Geometries::Rows(rows) => {
                Geometries::Rows(rows.into_iter().map(|r| r.with_wavelength(None)).collect())
            }
            g => g,
        };
        let request = EvalRequest::new(geometries, Output::Stokes(polarization));
        let incident = polarization.stokes()[0];
        let mut spectra: Vec<Vec<f64>> = Vec::with_capacity(self.models.len());
        let mut rows: Vec<GeometryRow> = Vec::new();
        for (w, v) in self.distinct() {
            if v < w {
                let same = spectra[v].clone();
                spectra.push(same);
                continue;
            }
            let plan = EvalPlan::new(&self.models[w], request.clone())?;
            let batched = plan.is_batched();
            let evaluation = plan.run(progress)?;
            let evaluated = evaluation.rows()?;
            if !batched {
                progress(evaluated.len());
            }
            if rows.is_empty() {
                rows = evaluated.iter().map(|r| r.geometry).collect();
            }
            spectra.push(
                evaluated
                    .iter()
                    .map(|r| match r.value {
                        Value::Stokes(s) => s.value[0] / incident,
                        _ => unreachable!("a Stokes request gives Stokes rows"),
                    })
                    .collect(),
            );
        }
        let white = self.weights.white();
        let mut brdf = vec![0.0; self.models.len()];
        Ok(rows
            .iter()
            .enumerate()
            .map(|(k, row)| {
                for (b, spectrum) in brdf.iter_mut().zip(&spectra) {
                    *b = spectrum[k];
                }
                ColorRow {
                    geometry: *row,
                    color: Color::of(self.weights.xyz_of_brdf(&brdf), &white),
                }
            })
            .collect())
    }
}

/// A colour in the spaces the program writes: XYZ, its chromaticity, CIE 1976 L*a*b*
/// (relative to the perfect white diffuser under the same light) and sRGB.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Color {
    /// Tristimulus values (`Y = 100` for the perfect white diffuser).
    pub xyz: Xyz,
    /// `(x, y)`.
    pub chromaticity: (f64, f64),
    /// L*a*b*, white point the perfect white diffuser.
    pub lab: Lab,
    /// sRGB, linear and encoded.
    pub srgb: Srgb,
}

impl Color {
    /// The colour of `xyz`, with L*a*b* relative to `white`.
    pub fn of(xyz: Xyz, white: &Xyz) -> Self {
        Color {
            xyz,
            chromaticity: xyz.chromaticity(),
            lab: xyz.lab(white),
            srgb: xyz.srgb(),
        }
    }
}

/// The colour at one geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorRow {
    /// The geometry, as written and as evaluated.
    pub geometry: GeometryRow,
    /// Its colour.
    pub color: Color,
}

/// The column names of [`ColorRow::values`].
pub const COLOR_COLUMNS: [&str; 17] = [
    "theta_i", "theta_s", "phi_s", "X", "Y", "Z", "x", "y", "L", "a", "b", "R_linear", "G_linear",
    "B_linear", "R", "G", "B",
];

impl ColorRow {
    /// The numbers of the row in [`COLOR_COLUMNS`] order: the angles as evaluated, XYZ,
    /// `x, y`, L*a*b*, linear sRGB (unclipped) and 8-bit sRGB (0–255).
    pub fn values(&self) -> [f64; 17] {
        let (ti, ts, ps) = self.geometry.evaluated_degrees();
        let c = &self.color;
        let rgb8 = c.srgb.bytes();
        [
            ti,
            ts,
            ps,
            c.xyz.x,
            c.xyz.y,
            c.xyz.z,
            c.chromaticity.0,
            c.chromaticity.1,
            c.lab.l,
            c.lab.a,
            c.lab.b,
            c.srgb.linear[0],
            c.srgb.linear[1],
            c.srgb.linear[2],
            f64::from(rgb8[0]),
            f64::from(rgb8[1]),
            f64::from(rgb8[2]),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_model;
    use crate::eval::Scan;

    fn scan() -> Geometries {
        Geometries::Scan {
            theta_i: 45.0,
            scan: Scan::new(-80.0, 80.0, 20.0).unwrap(),
            phi_s: 0.0,
        }
    }

    #[test]
    fn a_perfect_white_lambertian_diffuser_has_luminance_100_at_every_geometry() {
        let text = "[[component]]\ntype = \"lambertian\"\nreflectance = 1.0\n";
        let spectral = SpectralModel::of_text(text, "white.toml", Step::Nm5).unwrap();
        assert_eq!(spectral.distinct_count(), 1);
        let rows = spectral
            .colors(scan(), Polarization::Unpolarized, &|_| {})
            .unwrap();
        assert_eq!(rows.len(), 9);
        for r in &rows {
            let c = &r.color;
            assert!((c.xyz.y - 100.0).abs() < 1e-10, "{c:?}");
            assert!((c.lab.l - 100.0).abs() < 1e-10 && c.lab.a.abs() < 1e-10);
            assert_eq!(c.srgb.bytes(), [255, 255, 255]);
        }
    }

    #[test]
    fn a_grey_model_has_no_chroma_and_the_chromaticity_of_d65() {
        // A glossy grey paint: every key independent of wavelength, so its light has the
        // illuminant's spectrum at every geometry, however bright (the highlight included).
        let text = r#"
[[component]]
type = "facet"
n = 1.5
slopes = { distribution = "gaussian", rms = 0.1 }
[[component]]
type = "diffuse"
n = 1.5
reflectance = 0.3
"#;
        let spectral = SpectralModel::of_text(text, "grey.toml", Step::Nm5).unwrap();
        let white = spectral.weights().white();
        let (xw, yw) = white.chromaticity();
        let rows = spectral
            .colors(scan(), Polarization::Unpolarized, &|_| {})
            .unwrap();
        for r in &rows {
            let c = &r.color;
            assert!(c.lab.a.abs() < 1e-9 && c.lab.b.abs() < 1e-9, "{c:?}");
            let (x, y) = c.chromaticity;
            assert!((x - xw).abs() < 1e-12 && (y - yw).abs() < 1e-12);
            assert!((x - 0.3127).abs() < 1e-4 && (y - 0.3290).abs() < 1e-4);
        }
        // The same as the colour of the one built model.
        let model = parse_model(text, "grey.toml").unwrap();
        let constant = SpectralModel::constant(model, Step::Nm5)
            .colors(scan(), Polarization::Unpolarized, &|_| {})
            .unwrap();
        assert_eq!(constant, rows);
    }

    #[test]
    fn the_luminance_of_a_grey_model_is_pi_times_its_brdf() {
        let text = r#"
[[component]]
type = "facet"
n = 1.5
slopes = { distribution = "gaussian", rms = 0.2 }
"#;
        let model = parse_model(text, "facet.toml").unwrap();
        let spectral = SpectralModel::constant(model.clone(), Step::Nm10);
        for pol in [Polarization::Unpolarized, Polarization::S, Polarization::P] {
            let rows = spectral.colors(scan(), pol, &|_| {}).unwrap();
            for r in &rows {
                let i = (model.mueller(&r.geometry.geometry) * pol.stokes())[0];
                let y = 100.0 * std::f64::consts::PI * i;
                assert!(
                    (r.color.xyz.y - y).abs() < 1e-10 * y.max(1.0),
                    "{pol}: {r:?}"
                );
            }
        }
    }
}
