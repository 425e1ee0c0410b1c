//! numpy <-> Rust conversions, with shape errors that name the argument and the expected shape.

use nalgebra::Vector3;
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// An `(N, 3)` float64 array (anything `np.asarray` takes) as vectors.
pub fn rows3(a: &PyArrayLikeDyn<'_, f64, AllowTypeChange>, what: &str) -> PyResult<Vec<Vector3<f64>>> {
    let shape = a.shape();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!("{what} must have shape (N, 3), got {shape:?}")));
    }
    let view = a.as_array();
    Ok(view.rows().into_iter().map(|r| Vector3::new(r[0], r[1], r[2])).collect())
}

/// A 3-vector from anything `np.asarray` takes with shape (3,).
pub fn vec3(a: &PyArrayLikeDyn<'_, f64, AllowTypeChange>, what: &str) -> PyResult<[f64; 3]> {
    let shape = a.shape();
    if shape != [3] {
        return Err(PyValueError::new_err(format!("{what} must have shape (3,), got {shape:?}")));
    }
    let v = a.as_array();
    Ok([v[[0]], v[[1]], v[[2]]])
}

/// A scalar or a length-`n` array, as `n` values.
pub fn scalar_or_n(a: &PyArrayLikeDyn<'_, f64, AllowTypeChange>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let shape = a.shape();
    let view = a.as_array();
    match shape {
        [] => Ok(vec![view[[]]; n]),
        [m] if *m == n => Ok(view.iter().copied().collect()),
        _ => {
            Err(PyValueError::new_err(format!("{what} must be a scalar or have shape ({n},), got {shape:?}")))
        }
    }
}

/// An index array argument: anything `np.asarray` takes whose values are integers. Floats
/// convert only when every value is a whole number (numpy's cast would truncate 1.9 to 1
/// silently); booleans, strings and objects are refused.
pub struct Indices<'py>(pub PyArrayLikeDyn<'py, i64, AllowTypeChange>);

impl<'a, 'py> pyo3::FromPyObject<'a, 'py> for Indices<'py> {
    type Error = PyErr;

    fn extract(ob: pyo3::Borrowed<'a, 'py, pyo3::PyAny>) -> PyResult<Self> {
        if ob.cast::<numpy::PyArrayDyn<i64>>().is_err() {
            let np = ob.py().import("numpy")?;
            let a = np.call_method1("asarray", (ob,)).map_err(|e| {
                if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(ob.py()) {
                    crate::error::invalid_index(format!("an index is out of range (beyond int64): {e}"))
                } else {
                    e
                }
            })?;
            let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
            match kind.as_str() {
                "i" => {}
                "u" => {
                    // numpy's cast to int64 would wrap 2**63 to a negative index
                    if a.getattr("size")?.extract::<usize>()? > 0 {
                        let max: u64 = np.call_method1("max", (&a,))?.extract()?;
                        if max > i64::MAX as u64 {
                            return Err(crate::error::invalid_index(format!(
                                "index {max} is out of range (at most {})",
                                i64::MAX
                            )));
                        }
                    }
                }
                "f" => {
                    let finite = np.call_method1("isfinite", (&a,))?;
                    let integral = np.call_method1("equal", (&a, np.call_method1("trunc", (&a,))?))?;
                    let both = np.call_method1("logical_and", (finite, integral))?;
                    let whole: bool = np.call_method1("all", (both,))?.extract()?;
                    if !whole {
                        return Err(pyo3::exceptions::PyTypeError::new_err(
                            "indices must be integers, got a number with a fractional part (or not finite)",
                        ));
                    }
                    if a.getattr("size")?.extract::<usize>()? > 0 {
                        // the cast to int64 would overflow (or wrap) beyond 2**63
                        let max: f64 =
                            np.call_method1("max", (np.call_method1("abs", (&a,))?,))?.extract()?;
                        if max >= 2f64.powi(63) {
                            return Err(crate::error::invalid_index(format!(
                                "index {max:.0} is out of range (beyond int64)"
                            )));
                        }
                    }
                }
                _ => {
                    let name: String = a.getattr("dtype")?.str()?.extract()?;
                    return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                        "indices must be integers, got an array of dtype {name}"
                    )));
                }
            }
        }
        Ok(Self(ob.extract()?))
    }
}

impl<'py> std::ops::Deref for Indices<'py> {
    type Target = PyArrayLikeDyn<'py, i64, AllowTypeChange>;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

/// An `(N, k)` int64 index array as rows, checked to be non-negative.
pub fn index_rows<const K: usize>(
    a: &PyArrayLikeDyn<'_, i64, AllowTypeChange>,
    what: &str,
) -> PyResult<Vec<[usize; K]>> {
    let shape = a.shape();
    if shape.len() != 2 || shape[1] != K {
        return Err(PyValueError::new_err(format!("{what} must have shape (N, {K}), got {shape:?}")));
    }
    let view = a.as_array();
    view.rows()
        .into_iter()
        .enumerate()
        .map(|(r, row)| {
            let mut out = [0usize; K];
            for (k, &v) in row.iter().enumerate() {
                out[k] = usize::try_from(v).map_err(|_| {
                    PyValueError::new_err(format!("{what}: row {r} has a negative index {v}"))
                })?;
            }
            Ok(out)
        })
        .collect()
}

/// An `(N, k)` int64 index array as `u32` rows (hooke's index type), checked to be
/// non-negative and to fit.
pub fn index_rows_u32<const K: usize>(
    a: &PyArrayLikeDyn<'_, i64, AllowTypeChange>,
    what: &str,
) -> PyResult<Vec<[u32; K]>> {
    index_rows::<K>(a, what)?
        .into_iter()
        .enumerate()
        .map(|(r, row)| {
            let mut out = [0u32; K];
            for (k, v) in row.into_iter().enumerate() {
                out[k] = u32::try_from(v).map_err(|_| {
                    PyValueError::new_err(format!("{what}: row {r} has index {v} beyond u32"))
                })?;
            }
            Ok(out)
        })
        .collect()
}

/// A non-negative Python int as an index.
pub fn index<V: Copy + Default + PartialOrd + std::fmt::Display>(i: V, what: &str) -> PyResult<usize>
where
    usize: TryFrom<V>,
{
    usize::try_from(i).map_err(|_| {
        crate::error::invalid_index(if i < V::default() {
            format!("{what} index {i} is negative")
        } else {
            format!("{what} index {i} is out of range")
        })
    })
}

/// Vectors as a fresh `(N, 3)` float64 array.
pub fn to_numpy3<'py>(py: Python<'py>, v: &[Vector3<f64>]) -> Bound<'py, PyArray2<f64>> {
    let mut flat = Vec::with_capacity(3 * v.len());
    for p in v {
        flat.extend_from_slice(p.as_slice());
    }
    Array2::from_shape_vec((v.len(), 3), flat).expect("3 values per row").into_pyarray(py)
}

/// A 3-vector as a fresh `(3,)` float64 array.
pub fn to_numpy_vec<'py>(py: Python<'py>, v: &Vector3<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

/// `u32` indices as a fresh `(N,)` int64 array.
pub fn indices1_to_numpy<'py>(py: Python<'py>, v: &[u32]) -> Bound<'py, PyArray1<i64>> {
    v.iter().map(|&i| i as i64).collect::<Vec<_>>().into_pyarray(py)
}

/// Rows of four weights as a fresh `(N, 4)` float64 array.
pub fn weights_to_numpy<'py>(py: Python<'py>, w: &[[f64; 4]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = w.iter().flatten().copied().collect();
    Array2::from_shape_vec((w.len(), 4), flat).expect("4 values per row").into_pyarray(py)
}

/// `u32` index rows as a fresh `(N, K)` int64 array.
pub fn indices_to_numpy<'py, const K: usize>(
    py: Python<'py>,
    rows: &[[u32; K]],
) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = rows.iter().flat_map(|r| r.iter().map(|&i| i as i64)).collect();
    Array2::from_shape_vec((rows.len(), K), flat).expect("K values per row").into_pyarray(py)
}
