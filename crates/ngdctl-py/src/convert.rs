//! NumPy in and out, and the one argument helper every entry point shares: (A, B) or a
//! discrete-time `control.StateSpace` (duck-typed: attributes `A`, `B`, `dt`), followed by
//! the function's data arguments, positional or by keyword.

use crate::core::{self, Noise};
use crate::errors::{argument, dimension, usage};
use nalgebra::{Complex, DMatrix};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

/// `obj` as a real float64 array of any dimension; `ArgumentError` for complex, non-numeric
/// or ragged input and, for a matrix (`bounded`), `UsageError` for entries that are not
/// finite or exceed the plant file's magnitude. Parameters (α, λ) are left to the library's own checks.
fn real_array(name: &str, obj: &Bound<'_, PyAny>, bounded: bool) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| argument(py, format!("{name}: not an array of numbers ({e})")))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        let dtype = arr.getattr("dtype")?.str()?.to_string();
        return Err(argument(
            py,
            format!("{name}: dtype {dtype} is not supported (expected real numbers: float64 or an integer type)"),
        ));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    kwargs.set_item("order", "C")?;
    let arr = np.call_method("asarray", (arr,), Some(&kwargs))?;
    let arr = arr.cast_into::<PyArrayDyn<f64>>()?;
    let view = arr.readonly();
    let view = view.as_array();
    let shape = view.shape().to_vec();
    let data: Vec<f64> = view.iter().copied().collect();
    if let Some((i, x)) = data
        .iter()
        .enumerate()
        .find(|(_, x)| bounded && (!x.is_finite() || x.abs() > core::MAX_ABS))
    {
        return Err(usage(
            py,
            format!(
                "{name}: entry {} is {x:?} (entries must be finite, |x| <= {:e})",
                index(&shape, i),
                core::MAX_ABS
            ),
        ));
    }
    Ok((shape, data))
}

/// The NumPy index of flat (row-major) position `i`, e.g. "[1, 2]".
fn index(shape: &[usize], mut i: usize) -> String {
    let mut idx = vec![0; shape.len()];
    for (k, &d) in shape.iter().enumerate().rev() {
        idx[k] = i % d.max(1);
        i /= d.max(1);
    }
    format!("{idx:?}")
}

/// A 2-D real array as a matrix.
pub fn matrix(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<DMatrix<f64>> {
    let (shape, data) = real_array(name, obj, true)?;
    match shape[..] {
        [r, c] if r > 0 && c > 0 => Ok(DMatrix::from_row_slice(r, c, &data)),
        _ => Err(dimension(
            obj.py(),
            format!("{name}: expected a nonempty 2-D array, got shape {}", shape_str(&shape)),
        )),
    }
}

/// A real array promoted to 2-D as python-control promotes its arguments
/// (`np.array(x, ndmin=2)`): a scalar is 1x1, a 1-D array of length k one row (1 x k).
pub fn promoted(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<DMatrix<f64>> {
    let (shape, data) = real_array(name, obj, true)?;
    match shape[..] {
        [] => Ok(DMatrix::from_element(1, 1, data[0])),
        [k] if k > 0 => Ok(DMatrix::from_row_slice(1, k, &data)),
        [r, c] if r > 0 && c > 0 => Ok(DMatrix::from_row_slice(r, c, &data)),
        _ => Err(dimension(
            obj.py(),
            format!(
                "{name}: expected a scalar, a 1-D or a nonempty 2-D array, got shape {}",
                shape_str(&shape)
            ),
        )),
    }
}

/// A 1-D real array (a scalar counts as one entry).
pub fn vector(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (shape, data) = real_array(name, obj, false)?;
    match shape[..] {
        [] | [_] if !data.is_empty() => Ok(data),
        _ => Err(dimension(
            obj.py(),
            format!("{name}: expected a nonempty 1-D array, got shape {}", shape_str(&shape)),
        )),
    }
}

/// The keyword arguments `u_max`, `x_max` (a scalar for all, or one value per input/state;
/// `inf` unlimited) and `x0` (one point, shape (n,), or one per row, shape (k, n)); None
/// (or absent) keeps the plant's. Values are checked by the library (`core::with_limits`).
pub fn limit_args<'py>(
    u_max: Option<Bound<'py, PyAny>>,
    x_max: Option<Bound<'py, PyAny>>,
    x0: Option<Bound<'py, PyAny>>,
) -> PyResult<core::LimitArgs> {
    let given = |v: Option<Bound<'py, PyAny>>| v.filter(|x| !x.is_none());
    let x0 = match given(x0) {
        None => None,
        Some(obj) => {
            let (shape, data) = real_array("x0", &obj, false)?;
            match shape[..] {
                [n] if n > 0 => Some(vec![data]),
                [k, n] if k > 0 && n > 0 => Some(data.chunks(n).map(<[f64]>::to_vec).collect()),
                _ => {
                    return Err(dimension(
                        obj.py(),
                        format!(
                            "x0: expected one point (shape (n,)) or one point per row (shape (k, n)), got shape {}",
                            shape_str(&shape)
                        ),
                    ))
                }
            }
        }
    };
    Ok(core::LimitArgs {
        u_max: given(u_max).map(|v| vector("u_max", &v)).transpose()?,
        x_max: given(x_max).map(|v| vector("x_max", &v)).transpose()?,
        x0,
    })
}

/// A real scalar.
pub fn scalar(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    let (shape, data) = real_array(name, obj, false)?;
    match shape[..] {
        [] => Ok(data[0]),
        _ => Err(dimension(
            obj.py(),
            format!("{name}: expected a scalar, got shape {}", shape_str(&shape)),
        )),
    }
}

/// W as a scalar s (s·I) or a matrix.
pub fn noise(obj: &Bound<'_, PyAny>) -> PyResult<Noise> {
    let (shape, data) = real_array("W", obj, true)?;
    match shape[..] {
        [] => Ok(Noise::Scalar(data[0])),
        [r, c] if r > 0 && c > 0 => Ok(Noise::Matrix(DMatrix::from_row_slice(r, c, &data))),
        _ => Err(dimension(
            obj.py(),
            format!(
                "W: expected a scalar (s for s*I) or a nonempty 2-D array, got shape {}",
                shape_str(&shape)
            ),
        )),
    }
}

/// A shape as NumPy prints it: "(4,)", "(2, 3)".
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [d] => format!("({d},)"),
        _ => format!(
            "({})",
            shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// A matrix as a new float64 array.
pub fn array2<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyAny> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)])
        .into_pyarray(py)
        .into_any()
}

/// Complex numbers as a new complex128 array.
pub fn complex1<'py>(py: Python<'py>, z: &[Complex<f64>]) -> Bound<'py, PyAny> {
    Array1::from_iter(z.iter().map(|z| numpy::Complex64::new(z.re, z.im)))
        .into_pyarray(py)
        .into_any()
}

/// A serde JSON value as Python objects (null → None).
pub fn json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(x) => match (x.as_i64(), x.as_f64()) {
            (Some(i), _) if x.is_i64() || x.is_u64() => i.into_pyobject(py)?.into_any(),
            (_, Some(f)) => f.into_pyobject(py)?.into_any(),
            _ => py.None().into_bound(py),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            PyList::new(py, items.iter().map(|x| json(py, x)).collect::<PyResult<Vec<_>>>()?)?.into_any()
        }
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, x) in map {
                d.set_item(k, json(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// (A, B) and the sample time of a call, from arrays or a discrete-time system object.
pub struct System {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    /// `dt` of a system object (None for arrays or `dt = True`).
    pub sample_time: Option<f64>,
}

/// Whether `obj` looks like a `control.StateSpace` (or an `ngdctl.Plant`): has A, B and dt.
fn is_system(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(obj.hasattr("A")? && obj.hasattr("B")? && obj.hasattr("dt")?)
}

/// Whether `obj` is a system object of another form (a `control.TransferFunction`, an FRD
/// or any LTI object without A and B): it has a timebase `dt`, or is an instance of
/// python-control's `LTI`.
fn is_other_system(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    if obj.hasattr("dt")? || obj.hasattr("num")? {
        return Ok(true);
    }
    let module = obj.get_type().module().map(|m| m.to_string()).unwrap_or_default();
    Ok(module == "control" || module.starts_with("control."))
}

/// The one hint of every refused system object.
pub const STATE_SPACE_HINT: &str = "must be a discrete-time state-space system";

fn system(obj: &Bound<'_, PyAny>) -> PyResult<System> {
    let py = obj.py();
    let dt = obj.getattr("dt")?;
    // dt = None: timebase unspecified, which python-control treats as either continuous or
    // discrete (its dlqr accepts it); so does ngdctl.
    let sample_time = if dt.is_none() {
        None
    } else if let Ok(flag) = dt.extract::<bool>() {
        if !flag {
            return Err(continuous(py));
        }
        None
    } else {
        let ts = scalar("sys.dt", &dt)?;
        if ts.is_nan() || ts <= 0.0 {
            return Err(continuous(py));
        }
        Some(ts)
    };
    Ok(System {
        a: matrix("sys.A", &obj.getattr("A")?)?,
        b: matrix("sys.B", &obj.getattr("B")?)?,
        sample_time,
    })
}

fn continuous(py: Python<'_>) -> PyErr {
    argument(
        py,
        format!("sys: a continuous-time system (dt = 0): the LTI system {STATE_SPACE_HINT}; ngdctl designs for discrete time: discretise first, e.g. sys.sample(Ts) or control.c2d(sys, Ts)"),
    )
}

fn not_state_space(obj: &Bound<'_, PyAny>) -> PyErr {
    let kind = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "object".into());
    argument(
        obj.py(),
        format!("sys: a {kind}: the LTI system {STATE_SPACE_HINT} (convert a transfer function with control.ss(sys))"),
    )
}

/// Splits a call's positional arguments into the system and the data arguments `names`
/// (in order), merging those given by keyword (`keywords[i]` for `names[i]`). Either
/// `f(A, B, names...)` or `f(sys, names...)`. Returns the system and, per name, its value.
pub fn unpack<'py>(
    func: &str,
    args: &Bound<'py, PyTuple>,
    names: &[&str],
    keywords: Vec<Option<Bound<'py, PyAny>>>,
) -> PyResult<(System, Vec<Option<Bound<'py, PyAny>>>)> {
    unpack_with(func, args, names, keywords, false)
}

/// [`unpack`], with A and B given as arrays promoted as python-control promotes them
/// ([`promoted`]) when `promote` is set (scalars for a one-state plant).
pub fn unpack_with<'py>(
    func: &str,
    args: &Bound<'py, PyTuple>,
    names: &[&str],
    keywords: Vec<Option<Bound<'py, PyAny>>>,
    promote: bool,
) -> PyResult<(System, Vec<Option<Bound<'py, PyAny>>>)> {
    let array = |name: &str, obj: &Bound<'py, PyAny>| match promote {
        true => promoted(name, obj),
        false => matrix(name, obj),
    };
    let py = args.py();
    let first = args.get_item(0).map_err(|_| {
        argument(
            py,
            format!("{func}() missing required argument: 'A' (or a StateSpace; not enough input arguments)"),
        )
    })?;
    let (sys, skip) = if is_system(&first)? {
        (system(&first)?, 1)
    } else if is_other_system(&first)? {
        return Err(not_state_space(&first));
    } else {
        let b = args.get_item(1).map_err(|_| {
            argument(
                py,
                format!("{func}() missing required argument: 'B' (not enough input arguments)"),
            )
        })?;
        (
            System {
                a: array("A", &first)?,
                b: array("B", &b)?,
                sample_time: None,
            },
            2,
        )
    };
    let rest: Vec<_> = args.iter().skip(skip).collect();
    if rest.len() > names.len() {
        return Err(argument(
            py,
            format!(
                "{func}() takes at most {} positional arguments after (A, B) or sys ({}), {} given",
                names.len(),
                names.join(", "),
                rest.len()
            ),
        ));
    }
    let mut values = keywords;
    for (i, v) in rest.into_iter().enumerate() {
        if values[i].is_some() {
            return Err(argument(
                py,
                format!("{func}() got multiple values for argument '{}'", names[i]),
            ));
        }
        values[i] = Some(v);
    }
    Ok((sys, values))
}

/// A required argument from [`unpack`].
pub fn required<'a, 'py>(func: &str, name: &str, v: &'a Option<Bound<'py, PyAny>>) -> PyResult<&'a Bound<'py, PyAny>> {
    v.as_ref().ok_or_else(|| {
        Python::attach(|py| {
            argument(
                py,
                format!("{func}() missing required argument: '{name}' (not enough input arguments)"),
            )
        })
    })
}
