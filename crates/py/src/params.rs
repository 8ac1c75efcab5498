//! Keyword arguments → `bid::Params` → `check()`: the names are the `bid` crate's parameter names, an
//! unknown name is a `TypeError`, a bad value a `ValueError` naming the field.

use crate::errors::value_error;
use bid::{Distance, Knn, Params, ValidParams};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The accepted parameter names (those of `bid::Params`).
pub const NAMES: [&str; 10] = [
    "decay",
    "s",
    "gamma",
    "bins",
    "bounds",
    "window",
    "sigma",
    "distance",
    "normalize_weights",
    "knn",
];

fn number(name: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: a number, got a bool"
        )));
    }
    v.extract::<f64>()
        .map_err(|_| PyTypeError::new_err(format!("{name}: a number, got {}", type_name(v))))
}

fn count(name: &str, v: &Bound<'_, PyAny>) -> PyResult<usize> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: an integer, got a bool"
        )));
    }
    let i: i64 = v
        .extract()
        .map_err(|_| PyTypeError::new_err(format!("{name}: an integer, got {}", type_name(v))))?;
    usize::try_from(i).map_err(|_| PyValueError::new_err(format!("{name} must be >= 1, got {i}")))
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// Bounds `((lo_x, lo_y), (hi_x, hi_y))` from any nested sequence.
pub fn bounds(v: &Bound<'_, PyAny>) -> PyResult<[[f64; 2]; 2]> {
    v.extract::<[[f64; 2]; 2]>().map_err(|_| {
        PyTypeError::new_err(format!(
            "bounds: ((lo_x, lo_y), (hi_x, hi_y)), got {}",
            v.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    })
}

/// `Params` from keyword arguments, then checked.
pub fn from_kwargs(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<ValidParams> {
    let mut p = Params::default();
    if let Some(kw) = kwargs {
        for (k, v) in kw.iter() {
            let key: String = k.extract()?;
            match key.as_str() {
                "decay" => p.decay = number("decay", &v)?,
                "s" => p.s = number("s", &v)?,
                "gamma" => p.gamma = number("gamma", &v)?,
                "sigma" => p.sigma = number("sigma", &v)?,
                "bins" => p.bins = count("bins", &v)?,
                "window" => p.window = count("window", &v)?,
                "bounds" => {
                    let b = bounds(&v)?;
                    p.bounds = b;
                }
                "distance" => {
                    let name: String = v.extract().map_err(|_| {
                        PyTypeError::new_err("distance: \"euclidean\" or \"cosine\"")
                    })?;
                    p.distance = name.parse::<Distance>().map_err(value_error)?;
                }
                "normalize_weights" => {
                    p.normalize_weights = v
                        .extract::<bool>()
                        .map_err(|_| PyTypeError::new_err("normalize_weights: a bool"))?;
                }
                "knn" => p.knn = knn(&v)?,
                other => {
                    return Err(PyTypeError::new_err(format!(
                        "unexpected keyword argument {other:?}; valid selector parameters: ah, {}",
                        NAMES.join(", ")
                    )));
                }
            }
        }
    }
    p.check().map_err(value_error)
}

fn knn(v: &Bound<'_, PyAny>) -> PyResult<Knn> {
    if let Ok(s) = v.extract::<String>() {
        return match s.as_str() {
            "all" => Ok(Knn::All),
            "half" => Ok(Knn::Half),
            _ => Err(PyValueError::new_err(format!(
                "knn must be \"all\", \"half\" or an integer >= 1, got {s:?}"
            ))),
        };
    }
    Ok(Knn::K(count("knn", v)?))
}

/// The checked parameters as a dict (the names of `bid::Params`).
pub fn to_dict<'py>(py: Python<'py>, p: &ValidParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("decay", p.decay())?;
    d.set_item("s", p.s())?;
    d.set_item("gamma", p.gamma())?;
    d.set_item("bins", p.grid().bins())?;
    d.set_item("bounds", (p.grid().lo(), p.grid().hi()))?;
    d.set_item("window", p.window())?;
    d.set_item("sigma", p.sigma())?;
    d.set_item("distance", p.distance().name())?;
    d.set_item("normalize_weights", p.normalize_weights())?;
    match p.knn() {
        Knn::All => d.set_item("knn", "all")?,
        Knn::Half => d.set_item("knn", "half")?,
        Knn::K(k) => d.set_item("knn", k)?,
    }
    Ok(d)
}
