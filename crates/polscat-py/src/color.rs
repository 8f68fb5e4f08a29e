//! `polscat.color`: the colour of a model's scattered light under D65 at each geometry,
//! the library's `polscat::color::SpectralModel` (as `polscat color`).

use crate::{parse_polarization, plan_error, toml_table, value_error, Geometries, Model};
use numpy::{PyArray1, PyArrayMethods};
use polscat::color::{SpectralModel, Step};
use polscat::eval::Geometries as GeometrySource;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The model at every wavelength of the colour grid, from a model file (a path, as for
/// `fit`), a model dict, or a `Model` (built at one wavelength: the same at each, a grey).
fn spectral_of(model: &Bound<'_, PyAny>, step: Step) -> PyResult<SpectralModel> {
    if let Ok(m) = model.cast::<Model>() {
        return Ok(SpectralModel::constant(m.get().inner.clone(), step));
    }
    if let Ok(d) = model.cast::<PyDict>() {
        let table = toml_table(d, "")?;
        return SpectralModel::of_table(&table, "<dict>", step).map_err(value_error);
    }
    if let Ok(path) = model.extract::<PathBuf>() {
        return SpectralModel::load(&path, step).map_err(value_error);
    }
    Err(value_error(
        "model: expected a path to a model file, a model dict or a Model",
    ))
}

/// The colour of the light `model` scatters under illuminant D65, for the CIE 1931 2°
/// observer, at each geometry (angles in degrees, broadcast as numpy does), as
/// `polscat color`: `model` is a model file (a str or path, as for `fit`), a model dict, or
/// a `Model` (built at one wavelength, so a grey). Its dispersions and spectral tables are evaluated at every
/// `step` nm of 380–780 nm; the scattered intensity for incident light of `polarization`
/// (default unpolarized: m00) is integrated to XYZ with Y = 100 for the perfect white
/// diffuser. Returns a dict of arrays of the broadcast shape plus a last axis: "XYZ" (3),
/// "xy" (2), "Lab" (3, white the perfect diffuser), "rgb_linear" (3, unclipped), "rgb"
/// (3, encoded sRGB in [0, 1]) and "rgb8" (3, 0–255).
#[pyfunction]
#[pyo3(signature = (model, theta_i, theta_s, phi_s, polarization = None, *, step = 5))]
// The Python signature: a model, three angle arrays and keyword options.
#[allow(clippy::too_many_arguments)]
pub fn color<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    theta_i: &Bound<'py, PyAny>,
    theta_s: &Bound<'py, PyAny>,
    phi_s: &Bound<'py, PyAny>,
    polarization: Option<&Bound<'py, PyAny>>,
    step: u32,
) -> PyResult<Bound<'py, PyDict>> {
    let step = Step::from_nm(step)
        .ok_or_else(|| value_error(format!("step: {step} is not 5 or 10 (nm)")))?;
    let pol = match polarization {
        None => polscat::Polarization::Unpolarized,
        Some(p) => parse_polarization(p)?,
    };
    let spectral = spectral_of(model, step)?;
    let g = Geometries::new(theta_i, theta_s, phi_s, None)?;
    let shape = g.shape.clone();
    let source = GeometrySource::Degrees {
        theta_i: g.theta_i,
        theta_s: g.theta_s,
        phi_s: g.phi_s,
    };
    let rows = py
        .detach(|| spectral.colors(source, pol, &|_| {}))
        .map_err(|e| plan_error(e, &shape))?;
    let out = PyDict::new(py);
    let put = |name: &str, width: usize, f: &dyn Fn(&polscat::color::Color) -> Vec<f64>| {
        let flat: Vec<f64> = rows.iter().flat_map(|r| f(&r.color)).collect();
        let mut full = shape.clone();
        full.push(width);
        let array = PyArray1::from_vec(py, flat).reshape(full)?;
        out.set_item(name, array)
    };
    put("XYZ", 3, &|c| vec![c.xyz.x, c.xyz.y, c.xyz.z])?;
    put("xy", 2, &|c| vec![c.chromaticity.0, c.chromaticity.1])?;
    put("Lab", 3, &|c| vec![c.lab.l, c.lab.a, c.lab.b])?;
    put("rgb_linear", 3, &|c| c.srgb.linear.to_vec())?;
    put("rgb", 3, &|c| c.srgb.encoded.to_vec())?;
    put("rgb8", 3, &|c| {
        c.srgb.bytes().iter().map(|&b| f64::from(b)).collect()
    })?;
    Ok(out)
}

/// Adds `color` to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(color, m)?)
}
