//! `polscat._polscat`: the polscat models on numpy arrays.
//!
//! One class, [`Model`], built from a model file, model-file text or a dict of the same
//! shape, and evaluated on arrays of angles in degrees that broadcast against each other
//! as numpy's arguments do. The geometries are broadcast and flattened while the GIL is
//! held; the evaluation itself is the library's evaluation plan ([`polscat::eval`], the
//! one `polscat eval` runs), with the GIL released, in parallel over all cores, writing
//! straight into the arrays that are returned. `Model.integrate` and the function `fit`
//! are the command line's `integrate` and `fit` over the same library calls
//! ([`polscat::fit::FitJob`] for the fit), so their numbers are the command line's too.

use numpy::ndarray::{ArrayD, ArrayViewD, IxDyn};
use numpy::{AllowTypeChange, PyArrayDyn, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use polscat::config::ModelSource;
use polscat::eval::{
    EvalPlan, EvalRequest, Geometries as GeometrySource, Output, PlanError, Row, Value,
};
use polscat::fit::{FitJob, FitRequest, FreeSpec};
use polscat::integrate;
use polscat::{Basis, GeometryError, Polarization};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

mod color;
mod export;

/// Geometries per parallel task; arrays of at most this many are evaluated on the calling
/// thread.
const BLOCK: usize = 512;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The numpy broadcast shape of `shapes`, or `None` if they do not broadcast.
fn broadcast_shape(shapes: &[&[usize]]) -> Option<Vec<usize>> {
    let ndim = shapes.iter().map(|s| s.len()).max().unwrap_or(0);
    let mut out = vec![1; ndim];
    for s in shapes {
        for (o, &d) in out[ndim - s.len()..].iter_mut().zip(s.iter()) {
            if *o == 1 {
                *o = d;
            } else if d != 1 && d != *o {
                return None;
            }
        }
    }
    Some(out)
}

/// The multi-index of flat (row-major) position `flat` in `shape`.
fn unravel(mut flat: usize, shape: &[usize]) -> Vec<usize> {
    let mut index = vec![0; shape.len()];
    for (i, &d) in index.iter_mut().zip(shape).rev() {
        *i = flat % d;
        flat /= d;
    }
    index
}

/// The ValueError of a plan's error, naming the (multi-)index in `shape` of an invalid
/// geometry, or of one at which the basis is undefined.
fn plan_error(e: PlanError, shape: &[usize]) -> PyErr {
    match e {
        PlanError::Geometry { index, .. } if !shape.is_empty() => {
            value_error(format!("{e}, at index {:?}", unravel(index, shape)))
        }
        PlanError::Basis { error, .. } if shape.is_empty() => {
            value_error(format!("basis: {error}"))
        }
        PlanError::Basis { index, error, .. } => value_error(format!(
            "basis: {error}, at index {:?}",
            unravel(index, shape)
        )),
        PlanError::Model {
            index,
            wavelength,
            error,
        } if !shape.is_empty() => value_error(format!(
            "wavelength {wavelength} µm, at index {:?}: {error}",
            unravel(index, shape)
        )),
        PlanError::Model { error, .. } => value_error(error),
        e => value_error(e),
    }
}

/// Broadcast angle arrays (degrees), and wavelengths (µm) if given, flattened in
/// row-major order.
struct Geometries {
    shape: Vec<usize>,
    theta_i: Vec<f64>,
    theta_s: Vec<f64>,
    phi_s: Vec<f64>,
    wavelength: Option<Vec<f64>>,
}

/// An angle argument: a Python number (taken directly, the fast path of one-geometry
/// calls) or anything numpy converts to an array of float64.
enum Angles<'py> {
    Scalar(ArrayD<f64>),
    Array(PyArrayLikeDyn<'py, f64, AllowTypeChange>),
}

impl<'py> Angles<'py> {
    fn extract(ob: &Bound<'py, PyAny>) -> PyResult<Self> {
        if let Ok(x) = ob.cast_exact::<PyFloat>() {
            return Ok(Angles::Scalar(ArrayD::from_elem(IxDyn(&[]), x.value())));
        }
        if ob.is_exact_instance_of::<PyInt>() {
            if let Ok(x) = ob.extract::<f64>() {
                return Ok(Angles::Scalar(ArrayD::from_elem(IxDyn(&[]), x)));
            }
        }
        Ok(Angles::Array(ob.extract()?))
    }

    fn view(&self) -> ArrayViewD<'_, f64> {
        match self {
            Angles::Scalar(x) => x.view(),
            Angles::Array(a) => a.as_array(),
        }
    }
}

impl Geometries {
    fn new(
        theta_i: &Bound<'_, PyAny>,
        theta_s: &Bound<'_, PyAny>,
        phi_s: &Bound<'_, PyAny>,
        wavelength: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let (a, b, c) = (
            Angles::extract(theta_i)?,
            Angles::extract(theta_s)?,
            Angles::extract(phi_s)?,
        );
        let w = wavelength.map(Angles::extract).transpose()?;
        let (a, b, c) = (a.view(), b.view(), c.view());
        let w = w.as_ref().map(Angles::view);
        let mut shapes = vec![a.shape(), b.shape(), c.shape()];
        shapes.extend(w.as_ref().map(|w| w.shape()));
        let shape = broadcast_shape(&shapes).ok_or_else(|| {
            let names = if w.is_some() {
                "theta_i, theta_s, phi_s and wavelength"
            } else {
                "theta_i, theta_s and phi_s"
            };
            value_error(format!(
                "{names} do not broadcast together: shapes {}",
                shapes
                    .iter()
                    .map(|s| format!("{s:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        let n: usize = shape.iter().product();
        let flat = |v: &ArrayViewD<'_, f64>| -> Vec<f64> {
            match v.as_slice() {
                // Contiguous and already of the full shape: one copy.
                Some(x) if x.len() == n => x.to_vec(),
                _ => v
                    .broadcast(shape.clone())
                    .expect("a shape broadcast_shape accepted")
                    .iter()
                    .copied()
                    .collect(),
            }
        };
        Ok(Geometries {
            theta_i: flat(&a),
            theta_s: flat(&b),
            phi_s: flat(&c),
            wavelength: w.as_ref().map(flat),
            shape,
        })
    }

    /// Arrays of shape `self.shape + tails[k]` (new ones, or the caller's `out` for a
    /// single output), filled by `write(row, j, outputs)` (which fills slot `j`, of
    /// `product(tails[k])` numbers, of each flat output) from the library's evaluation
    /// plan of `output` (standard errors if `stderr`) in the polarization basis `basis`,
    /// evaluated without the GIL and in parallel for large arrays.
    ///
    /// # Errors
    /// ValueError naming the first invalid geometry (or one at which the basis is
    /// undefined), or what is wrong with `out`.
    // The arrays' shapes, the request and the output slot are all needed.
    #[allow(clippy::too_many_arguments)]
    fn evaluate<'py, F>(
        self,
        py: Python<'py>,
        model: &Model,
        tails: &[&[usize]],
        output: Output,
        stderr: bool,
        basis: Basis,
        out: Option<&Bound<'py, PyAny>>,
        write: F,
    ) -> PyResult<Vec<Bound<'py, PyArrayDyn<f64>>>>
    where
        F: Fn(&Row, usize, &mut [&mut [f64]]) + Sync,
    {
        let n = self.theta_i.len();
        let shape_of = |tail: &[usize]| {
            let mut shape = self.shape.clone();
            shape.extend_from_slice(tail);
            shape
        };
        let arrays: Vec<Bound<'py, PyArrayDyn<f64>>> = match out {
            Some(out) => {
                if tails.len() != 1 {
                    return Err(value_error("out: only for a single result (stderr=False)"));
                }
                let array = out
                    .cast::<PyArrayDyn<f64>>()
                    .map_err(|_| value_error("out: expected a numpy array of dtype float64"))?;
                let want = shape_of(tails[0]);
                if array.shape() != want.as_slice() {
                    return Err(value_error(format!(
                        "out: shape {:?} is not the result's shape {want:?}",
                        array.shape()
                    )));
                }
                vec![array.clone()]
            }
            // numpy's allocator (with its huge-page advice) rather than Rust's: for large
            // outputs the first touch of fresh pages is a good part of the cost.
            None => tails
                .iter()
                .map(|tail| PyArrayDyn::zeros(py, shape_of(tail), false))
                .collect(),
        };
        let mut guards = Vec::with_capacity(arrays.len());
        for array in &arrays {
            guards.push(
                array
                    .try_readwrite()
                    .map_err(|e| value_error(format!("out: {e}")))?,
            );
        }
        let widths: Vec<usize> = tails.iter().map(|t| t.iter().product()).collect();
        let mut blocks: Vec<Vec<&mut [f64]>> = (0..n.div_ceil(BLOCK))
            .map(|_| Vec::with_capacity(widths.len()))
            .collect();
        for (guard, &w) in guards.iter_mut().zip(&widths) {
            let flat = guard
                .as_slice_mut()
                .map_err(|_| value_error("out: must be a C-contiguous array"))?;
            for (block, chunk) in blocks.iter_mut().zip(flat.chunks_mut(BLOCK * w)) {
                block.push(chunk);
            }
        }
        let reshaped = |e: PlanError| plan_error(e, &self.shape);
        let request = EvalRequest::new(
            GeometrySource::Degrees {
                theta_i: self.theta_i,
                theta_s: self.theta_s,
                phi_s: self.phi_s,
            },
            output,
        )
        .with_stderr(stderr)
        .with_basis(basis);
        // With wavelengths, the model is built once per distinct wavelength from its source.
        let plan = match self.wavelength {
            None => EvalPlan::new(&model.inner, request),
            Some(w) => EvalPlan::from_source(&model.source, request.with_wavelengths(w)),
        }
        .map_err(&reshaped)?;
        let invalid = AtomicBool::new(false);
        // A Monte Carlo model is estimated in one batch, as `polscat eval` does: the
        // incident side is then drawn once per angle of incidence, and Stokes vectors are
        // estimated directly, with their covariance.
        let evaluation = py.detach(|| plan.run(&|_| {})).map_err(&reshaped)?;
        py.detach(|| {
            let run = |(b, mut slices): (usize, Vec<&mut [f64]>)| {
                let start = b * BLOCK;
                for (j, k) in (start..(start + BLOCK).min(n)).enumerate() {
                    let Ok(row) = evaluation.row(k) else {
                        invalid.store(true, Ordering::Relaxed);
                        return;
                    };
                    write(&row, j, &mut slices);
                }
            };
            if blocks.len() <= 1 {
                blocks.into_iter().enumerate().for_each(run);
            } else {
                blocks.into_par_iter().enumerate().for_each(run);
            }
        });
        drop(guards);
        if invalid.load(Ordering::Relaxed) {
            if let Err(e) = plan.validate() {
                return Err(reshaped(e));
            }
        }
        Ok(arrays)
    }
}

/// The value array alone, or the pair (value, standard errors).
fn pair_or_single<'py>(
    py: Python<'py>,
    mut arrays: Vec<Bound<'py, PyArrayDyn<f64>>>,
) -> PyResult<Bound<'py, PyAny>> {
    if arrays.len() == 2 {
        let se = arrays.pop().expect("two arrays");
        let value = arrays.pop().expect("two arrays");
        Ok(PyTuple::new(py, [value, se])?.into_any())
    } else {
        Ok(arrays.pop().expect("one array").into_any())
    }
}

/// Writes a Mueller matrix row-major (nalgebra stores it column-major).
#[inline]
fn put_mueller(m: &polscat::Mueller, out: &mut [f64]) {
    for r in 0..4 {
        for c in 0..4 {
            out[4 * r + c] = m[(r, c)];
        }
    }
}

/// The incident polarization of a `polarization=` argument: a name as on the command
/// line (`s`, `p`, `45`, `-45`, `R`, `L`, `unpolarized`, `"I,Q,U,V"`) or four numbers.
fn parse_polarization(a: &Bound<'_, PyAny>) -> PyResult<Polarization> {
    let text = if let Ok(s) = a.cast::<PyString>() {
        s.to_str()?.to_string()
    } else if let Ok(v) = a.extract::<Vec<f64>>() {
        v.iter().map(f64::to_string).collect::<Vec<_>>().join(",")
    } else {
        a.str()?.to_str()?.to_string()
    };
    text.parse::<Polarization>()
        .map_err(|e| value_error(format!("polarization: {e}")))
}

/// The basis of a `basis=` argument (`"psps"`, `"xyxy"` or `"plane"`).
fn parse_basis(text: &str) -> PyResult<Basis> {
    text.parse::<Basis>()
        .map_err(|e| value_error(format!("basis: {e}")))
}

/// The incident polarization of a `polarization=` argument, 45° linear if none is given.
fn polarization(arg: Option<&Bound<'_, PyAny>>) -> PyResult<Polarization> {
    match arg {
        None => Ok(Polarization::Plus45),
        Some(a) => parse_polarization(a),
    }
}

/// A Python value as a TOML value; `key` (dotted) names it in errors.
fn toml_value(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    Ok(if v.is_instance_of::<PyBool>() {
        toml::Value::Boolean(v.extract()?)
    } else if v.is_instance_of::<PyInt>() {
        toml::Value::Integer(
            v.extract()
                .map_err(|_| value_error(format!("<dict>: key '{key}': integer out of range")))?,
        )
    } else if v.is_instance_of::<PyFloat>() {
        toml::Value::Float(v.extract()?)
    } else if let Ok(s) = v.cast::<PyString>() {
        toml::Value::String(s.to_str()?.to_string())
    } else if let Ok(d) = v.cast::<PyDict>() {
        toml::Value::Table(toml_table(d, key)?)
    } else if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            items.push(toml_value(&item?, &format!("{key}[{i}]"))?);
        }
        toml::Value::Array(items)
    } else if v.hasattr("__index__")? {
        // numpy integers
        toml::Value::Integer(
            v.extract()
                .map_err(|_| value_error(format!("<dict>: key '{key}': integer out of range")))?,
        )
    } else if let Ok(x) = v.extract::<f64>() {
        // numpy floating-point scalars
        toml::Value::Float(x)
    } else {
        return Err(value_error(format!(
            "<dict>: key '{key}': a value of type '{}' has no model-file form \
             (expected a number, string, bool, dict or list)",
            v.get_type().name()?
        )));
    })
}

fn toml_table(d: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in d.iter() {
        let k: String = k.extract().map_err(|_| {
            value_error(format!(
                "<dict>: keys must be strings, got {} in '{prefix}'",
                k.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })?;
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        table.insert(k, toml_value(&v, &path)?);
    }
    Ok(table)
}

/// An incoherent sum of scattering components, as a model file describes it.
///
/// Build one with `Model.from_file`, `Model.from_toml` or `Model.from_dict`; evaluate it
/// with `mueller`, `stokes` and `parameters`. Angles are in degrees and broadcast against
/// each other; a negative theta_s is the signed in-plane convention (polar angle
/// |theta_s| at azimuth phi_s + 180°). Invalid models, angles or polarizations raise
/// ValueError with the command line's message.
#[pyclass(module = "polscat", frozen)]
struct Model {
    inner: polscat::Model,
    /// The model file it was built from, to build it at other wavelengths.
    source: ModelSource,
}

impl Model {
    fn of_source(source: ModelSource) -> PyResult<Self> {
        Ok(Model {
            inner: source.model().map_err(value_error)?,
            source,
        })
    }
}

#[pymethods]
impl Model {
    /// Reads and validates a model file (TOML).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        Model::of_source(ModelSource::load(&path).map_err(value_error)?)
    }

    /// Parses and validates model-file text; `origin` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<Self> {
        Model::of_source(ModelSource::parse(text, origin).map_err(value_error)?)
    }

    /// Builds a model from a dict shaped like a model file: an optional "mode" and a
    /// "component" list of dicts, each with a "type" and its parameters.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyDict>) -> PyResult<Self> {
        let table = toml_table(d, "")?;
        Model::of_source(ModelSource::from_table(table, "<dict>").map_err(value_error)?)
    }

    /// "reflection" (a BRDF) or "transmission" (a BTDF).
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode().name()
    }

    /// The component type names, in file order.
    #[getter]
    fn components(&self) -> Vec<&'static str> {
        self.inner
            .components()
            .iter()
            .map(|w| w.component.type_name())
            .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(mode={:?}, components={:?})",
            self.mode(),
            self.components()
        )
    }

    /// The Mueller-matrix BRDF (or BTDF) in sr⁻¹, shape (..., 4, 4) with M[..., r, c] the
    /// element m_rc, in the polarization basis `basis` ("psps", the s/p basis; "xyxy";
    /// "plane", of scattering: THEORY.md Sec. 12); with stderr=True, a pair
    /// (M, standard errors). `out`, a C-contiguous float64 array of that shape, receives
    /// the result instead of a new array (and is returned). `wavelength` (µm, broadcast
    /// with the angles) evaluates each geometry with the model built at its wavelength
    /// (once per distinct value) instead of at the model file's.
    #[pyo3(signature = (theta_i, theta_s, phi_s, *, stderr = false, out = None, basis = "psps", wavelength = None))]
    // The Python signature: three angle arrays and keyword options.
    #[allow(clippy::too_many_arguments)]
    fn mueller<'py>(
        &self,
        py: Python<'py>,
        theta_i: &Bound<'py, PyAny>,
        theta_s: &Bound<'py, PyAny>,
        phi_s: &Bound<'py, PyAny>,
        stderr: bool,
        out: Option<&Bound<'py, PyAny>>,
        basis: &str,
        wavelength: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let basis = parse_basis(basis)?;
        let g = Geometries::new(theta_i, theta_s, phi_s, wavelength)?;
        let tails: &[&[usize]] = if stderr {
            &[&[4, 4], &[4, 4]]
        } else {
            &[&[4, 4]]
        };
        let arrays = g.evaluate(
            py,
            self,
            tails,
            Output::Mueller,
            stderr,
            basis,
            out,
            |row, j, o| {
                let Value::Mueller(e) = &row.value else {
                    unreachable!("a Mueller plan gives Mueller matrices")
                };
                put_mueller(&e.value, &mut o[0][16 * j..16 * j + 16]);
                if let Some(se) = o.get_mut(1) {
                    put_mueller(&e.stderr, &mut se[16 * j..16 * j + 16]);
                }
            },
        )?;
        pair_or_single(py, arrays)
    }

    /// The scattered Stokes vector (I, Q, U, V) in sr⁻¹ for unit incident light of the
    /// given polarization, shape (..., 4); with stderr=True, a pair (S, standard errors).
    /// `out`, a C-contiguous float64 array of that shape, receives the result instead of
    /// a new array (and is returned). The incident state and the result are in the basis
    /// `basis`, as for `mueller`; `wavelength` as for `mueller`.
    #[pyo3(signature = (theta_i, theta_s, phi_s, polarization = None, *, stderr = false, out = None, basis = "psps", wavelength = None))]
    // The Python signature: three angle arrays and keyword options.
    #[allow(clippy::too_many_arguments)]
    fn stokes<'py>(
        &self,
        py: Python<'py>,
        theta_i: &Bound<'py, PyAny>,
        theta_s: &Bound<'py, PyAny>,
        phi_s: &Bound<'py, PyAny>,
        polarization: Option<&Bound<'py, PyAny>>,
        stderr: bool,
        out: Option<&Bound<'py, PyAny>>,
        basis: &str,
        wavelength: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let basis = parse_basis(basis)?;
        let output = Output::Stokes(self::polarization(polarization)?);
        let g = Geometries::new(theta_i, theta_s, phi_s, wavelength)?;
        let tails: &[&[usize]] = if stderr { &[&[4], &[4]] } else { &[&[4]] };
        let arrays = g.evaluate(py, self, tails, output, stderr, basis, out, |row, j, o| {
            let Value::Stokes(s) = &row.value else {
                unreachable!("a Stokes plan gives Stokes vectors")
            };
            o[0][4 * j..4 * j + 4].copy_from_slice(s.value.as_slice());
            if let Some(o) = o.get_mut(1) {
                o[4 * j..4 * j + 4].copy_from_slice(s.stderr.as_slice());
            }
        })?;
        pair_or_single(py, arrays)
    }

    /// The goniometer's parameters of the scattered light for unit incident light of the
    /// given polarization: a dict of arrays of the broadcast shape, "brdf" (sr⁻¹), "eta"
    /// (principal angle of polarization, degrees from s towards p), "dop" and "docp"; with
    /// stderr=True also "brdf_se", "eta_se", "dop_se" and "docp_se". The incident state
    /// and `eta` are in the basis `basis`, as for `mueller`; `wavelength` as for `mueller`.
    #[pyo3(signature = (theta_i, theta_s, phi_s, polarization = None, *, stderr = false, basis = "psps", wavelength = None))]
    // The Python signature: three angle arrays and keyword options.
    #[allow(clippy::too_many_arguments)]
    fn parameters<'py>(
        &self,
        py: Python<'py>,
        theta_i: &Bound<'py, PyAny>,
        theta_s: &Bound<'py, PyAny>,
        phi_s: &Bound<'py, PyAny>,
        polarization: Option<&Bound<'py, PyAny>>,
        stderr: bool,
        basis: &str,
        wavelength: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let basis = parse_basis(basis)?;
        let output = Output::Parameters(self::polarization(polarization)?);
        let g = Geometries::new(theta_i, theta_s, phi_s, wavelength)?;
        const SCALAR: &[usize] = &[];
        let tails: &[&[usize]] = if stderr { &[SCALAR; 8] } else { &[SCALAR; 4] };
        let out = g.evaluate(py, self, tails, output, stderr, basis, None, |row, j, o| {
            let Value::Parameters {
                value: p, stderr, ..
            } = &row.value
            else {
                unreachable!("a parameter plan gives parameters")
            };
            for (k, x) in [p.brdf, p.eta, p.dop, p.docp].into_iter().enumerate() {
                o[k][j] = x;
            }
            if let Some(pe) = stderr {
                for (k, x) in [pe.brdf, pe.eta, pe.dop, pe.docp].into_iter().enumerate() {
                    o[4 + k][j] = x;
                }
            }
        })?;
        let names = [
            "brdf", "eta", "dop", "docp", "brdf_se", "eta_se", "dop_se", "docp_se",
        ];
        let dict = PyDict::new(py);
        for (name, data) in names.into_iter().zip(out) {
            dict.set_item(name, data)?;
        }
        Ok(dict)
    }
    /// The directional–hemispherical reflectance (transmittance in transmission mode), as
    /// `polscat integrate`: for unit incident light of the given polarization (default
    /// unpolarized) at each angle of incidence theta_i (degrees, any array shape), the
    /// hemispherically integrated Stokes vector, shape (..., 4), and the estimated
    /// absolute error of its I, shape (...). `rel_tol` is the target relative error of I.
    #[pyo3(signature = (theta_i, polarization = None, *, rel_tol = 1e-10))]
    fn integrate<'py>(
        &self,
        py: Python<'py>,
        theta_i: &Bound<'py, PyAny>,
        polarization: Option<&Bound<'py, PyAny>>,
        rel_tol: f64,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let s_in = match polarization {
            None => Polarization::Unpolarized,
            Some(_) => self::polarization(polarization)?,
        }
        .stokes();
        if !(rel_tol > 0.0 && rel_tol.is_finite()) {
            return Err(value_error(format!(
                "rel_tol: must be positive, got {rel_tol}"
            )));
        }
        let options = integrate::Options {
            rel_tol,
            ..integrate::Options::default()
        };
        let angles = Angles::extract(theta_i)?;
        let view = angles.view();
        let shape = view.shape().to_vec();
        let thetas: Vec<f64> = view.iter().copied().collect();
        for &t in &thetas {
            if !t.is_finite() {
                return Err(value_error(GeometryError::NotFinite(t)));
            }
        }
        let model = &self.inner;
        let results = py.detach(|| {
            thetas
                .iter()
                .map(|&t| integrate::hemispherical(model, t.to_radians(), &s_in, &options))
                .collect::<Result<Vec<_>, _>>()
        });
        let results = results.map_err(value_error)?;
        let mut stokes_shape = shape.clone();
        stokes_shape.push(4);
        let stokes = PyArrayDyn::<f64>::zeros(py, stokes_shape, false);
        let error = PyArrayDyn::<f64>::zeros(py, shape, false);
        {
            let mut s = stokes.try_readwrite().map_err(value_error)?;
            let mut e = error.try_readwrite().map_err(value_error)?;
            let s = s.as_slice_mut().map_err(value_error)?;
            let e = e.as_slice_mut().map_err(value_error)?;
            for (k, r) in results.iter().enumerate() {
                s[4 * k..4 * k + 4].copy_from_slice(r.stokes.as_slice());
                e[k] = r.error;
            }
        }
        PyTuple::new(py, [stokes.into_any(), error.into_any()])
    }
}

/// The result of [`fit`]: the fitted model, its model-file text and the report.
#[pyclass(module = "polscat", frozen)]
struct FitResult {
    model: Py<Model>,
    toml: String,
    report: Py<PyDict>,
}

#[pymethods]
impl FitResult {
    /// The fitted model.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<Model> {
        self.model.clone_ref(py)
    }

    /// The model file with the fitted values (comments and layout kept), as
    /// `polscat fit -o` writes it.
    #[getter]
    fn toml(&self) -> &str {
        &self.toml
    }

    /// The report, as `polscat fit --report` writes it: per parameter "path", "value",
    /// "stderr" (and more), and "chi2", "dof", "iterations", the correlation matrix.
    #[getter]
    fn report(&self, py: Python<'_>) -> Py<PyDict> {
        self.report.clone_ref(py)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let report = self.report.bind(py);
        let get = |k: &str| {
            report
                .get_item(k)
                .ok()
                .flatten()
                .map(|v| v.to_string())
                .unwrap_or_default()
        };
        format!("FitResult(chi2={}, dof={})", get("chi2"), get("dof"))
    }
}

/// Fits a model file to a measured data file, as `polscat fit MODEL DATA --free …`: the
/// parameters named in `free` (each "PATH" or "PATH=LO:HI", PATH as `component[I].KEY`,
/// `component[I].slopes.rms`, or a bare key for that key of every component, tied;
/// `KEY.cauchy[J]` for a Cauchy coefficient, a trailing `@each` for one value per
/// wavelength of the data) are adjusted to minimize chi-square over every quantity in the
/// data, weighted by its _err columns. `polarization` is the incident state of rows
/// without a polarization column, `basis` the polarization basis of rows without a basis
/// column (as `--basis`: the model is converted into it). `wavelength` (µm) is the
/// wavelength of the rows without a wavelength column (as `--wavelength`; default: the
/// model file's); rows with one are compared with the model at theirs. `difference_step`
/// is `--difference-step`. Returns a FitResult (fitted model, its text, the report).
#[pyfunction]
#[pyo3(signature = (model, data, free, *, polarization = None, max_iterations = 200, basis = "psps", wavelength = None, difference_step = None))]
#[allow(clippy::too_many_arguments)]
fn fit(
    py: Python<'_>,
    model: PathBuf,
    data: PathBuf,
    free: Vec<String>,
    polarization: Option<&Bound<'_, PyAny>>,
    max_iterations: usize,
    basis: &str,
    wavelength: Option<f64>,
    difference_step: Option<f64>,
) -> PyResult<FitResult> {
    let basis = parse_basis(basis)?;
    let pol = match polarization {
        None => Polarization::Plus45,
        Some(p) => parse_polarization(p)?,
    };
    let specs = free
        .iter()
        .map(|f| {
            f.parse::<FreeSpec>()
                .map_err(|e| value_error(format!("free: {e}")))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let origin = model.display().to_string();
    let request = FitRequest::new(model, data, specs)
        .with_wavelength(wavelength)
        .with_polarization(pol)
        .with_basis(basis)
        .with_max_iterations(max_iterations)
        .with_difference_step(difference_step);
    let outcome = py
        .detach(|| FitJob::prepare(&request)?.run(|_| {}))
        .map_err(value_error)?;
    let source = ModelSource::parse(&outcome.fitted_text, &origin).map_err(value_error)?;
    let fitted_model = Model::of_source(source)?;
    let report = py
        .import("json")?
        .call_method1("loads", (outcome.report_json(),))?
        .cast_into::<PyDict>()?
        .unbind();
    let fitted = outcome.fitted_text;
    Ok(FitResult {
        model: Py::new(py, fitted_model)?,
        toml: fitted,
        report,
    })
}

/// The polscat models on numpy arrays.
#[pymodule]
fn _polscat(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_class::<FitResult>()?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    export::register(m)?;
    color::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
