//! `hooke.collide`: collision detection and penetration depth on plain arrays, and the
//! `Contacts` a simulation reports. Conversions around hooke-collide.

use hooke_collide as collide;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{index_rows, indices_to_numpy, indices1_to_numpy, rows3, to_numpy3, weights_to_numpy};
use crate::error::IntoPyResult;

type F64Like<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;
type I64Like<'py> = crate::convert::Indices<'py>;

/// Penetrations: `particles` (K,), `bodies` (K,) the body each penetrates, `depths` (K,) >= 0,
/// `directions` (K, 3) unit vectors that push the particle out of that body, `tets` (K,) the
/// tet of that body it lies in, `weights` (K, 4) its barycentric weights there, and
/// `unresolved` (U, 2) (particle, body) pairs with no path to the surface (a body wholly inside
/// another).
#[pyclass(module = "hooke._native", frozen)]
pub struct Contacts {
    inner: collide::Contacts,
}

impl From<&collide::Contacts> for Contacts {
    fn from(c: &collide::Contacts) -> Self {
        Self { inner: c.clone() }
    }
}

#[pymethods]
impl Contacts {
    /// Penetrating particles (K,).
    #[getter]
    fn particles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices1_to_numpy(py, &self.inner.particles)
    }
    /// The body each penetrates (K,).
    #[getter]
    fn bodies<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices1_to_numpy(py, &self.inner.bodies)
    }
    /// Penetration depths (K,) [m], >= 0.
    #[getter]
    fn depths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.depths.clone().into_pyarray(py)
    }
    /// Unit push-out directions (K, 3).
    #[getter]
    fn directions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.inner.directions)
    }
    /// The penetrated body's tet containing each particle (K,).
    #[getter]
    fn tets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices1_to_numpy(py, &self.inner.tets)
    }
    /// Barycentric weights of each particle in that tet (K, 4).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        weights_to_numpy(py, &self.inner.weights)
    }
    /// (particle, body) pairs with no path to a border point (U, 2).
    #[getter]
    fn unresolved<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let rows: Vec<[u32; 2]> = self.inner.unresolved.iter().map(|&(p, b)| [p, b]).collect();
        indices_to_numpy(py, &rows)
    }
    fn __len__(&self) -> usize {
        self.inner.len()
    }
    fn __repr__(&self) -> String {
        format!("Contacts(len={}, unresolved={})", self.inner.len(), self.inner.unresolved.len())
    }
}

/// Arrays of the `Bodies` view, owned.
struct Owned {
    positions: Vec<nalgebra::Vector3<f64>>,
    tets: Vec<[u32; 4]>,
    tet_body: Vec<u32>,
    vertex_body: Vec<u32>,
}

impl Owned {
    fn bodies(&self) -> collide::Bodies<'_> {
        collide::Bodies {
            positions: &self.positions,
            tets: &self.tets,
            tet_body: &self.tet_body,
            vertex_body: &self.vertex_body,
        }
    }
}

/// `body_ids` is one id per tet (T,) or per vertex (V,); with one per tet, a vertex takes the
/// body of the first tet that uses it. A vertex in no tet belongs to no body (it is ignored).
fn owned(positions: F64Like<'_>, tets: I64Like<'_>, body_ids: I64Like<'_>) -> PyResult<Owned> {
    let positions = rows3(&positions, "positions")?;
    let n = positions.len();
    let tets: Vec<[u32; 4]> = index_rows::<4>(&tets, "tets")?
        .into_iter()
        .enumerate()
        .map(|(t, r)| {
            if let Some(&k) = r.iter().find(|&&k| k >= n) {
                return Err(crate::error::invalid_index(format!(
                    "tets: row {t} has vertex index {k}, out of range (there are {n} positions)"
                )));
            }
            Ok(r.map(|k| k as u32))
        })
        .collect::<PyResult<_>>()?;
    if body_ids.shape().len() != 1 {
        return Err(PyValueError::new_err(format!("body_ids must be 1-D, got shape {:?}", body_ids.shape())));
    }
    let ids: Vec<u32> = body_ids
        .as_array()
        .iter()
        .enumerate()
        .map(|(i, &b)| {
            u32::try_from(b)
                .ok()
                .filter(|&b| b != collide::NO_BODY)
                .ok_or_else(|| PyValueError::new_err(format!("body_ids[{i}] = {b} must be in 0..2^32-1")))
        })
        .collect::<PyResult<_>>()?;
    let collide::attach::BodyIds { tet_body, vertex_body } =
        collide::attach::body_ids(&tets, n, ids).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let o = Owned { positions, tets, tet_body, vertex_body };
    o.bodies().validate().map_err(hooke_core::Error::from).py()?;
    Ok(o)
}

/// Converts the arrays and the settings, runs `f` on them with the GIL released, and maps its
/// error through the one error mapping.
fn run<T: Send>(
    py: Python<'_>,
    (positions, tets, body_ids): (F64Like<'_>, I64Like<'_>, I64Like<'_>),
    self_collisions: bool,
    cell_size: Option<f64>,
    f: impl FnOnce(&collide::Bodies<'_>, &collide::Config) -> collide::Result<T> + Send,
) -> PyResult<T> {
    crate::error::guarded("hooke.collide", || {
        let o = owned(positions, tets, body_ids)?;
        let c = collide::Config { cell_size, self_collisions, ..collide::Config::default() };
        c.validate().map_err(hooke_core::Error::from).py()?;
        py.detach(|| f(&o.bodies(), &c)).map_err(hooke_core::Error::from).py()
    })
}

/// (K, 2) (vertex, tet) pairs: a vertex inside a tet of another body (or, with
/// `self_collisions`, of its own body but not a tet it belongs to), by Teschner's spatial hash.
#[pyfunction]
#[pyo3(signature = (positions, tets, body_ids, self_collisions = false, cell_size = None))]
pub fn colliding_points<'py>(
    py: Python<'py>,
    positions: F64Like<'py>,
    tets: I64Like<'py>,
    body_ids: I64Like<'py>,
    self_collisions: bool,
    cell_size: Option<f64>,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let arrays = (positions, tets, body_ids);
    let hits = run(py, arrays, self_collisions, cell_size, collide::colliding_points)?;
    let rows: Vec<[u32; 2]> = hits.iter().map(|h| [h.vertex, h.tet]).collect();
    Ok(indices_to_numpy(py, &rows))
}

/// (K, 2) pairs of intersecting tets `a < b` (of different bodies, or of one body sharing no
/// vertex with `self_collisions`), by the exact separating-axis test.
#[pyfunction]
#[pyo3(signature = (positions, tets, body_ids, self_collisions = false, cell_size = None))]
pub fn tet_pairs<'py>(
    py: Python<'py>,
    positions: F64Like<'py>,
    tets: I64Like<'py>,
    body_ids: I64Like<'py>,
    self_collisions: bool,
    cell_size: Option<f64>,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let arrays = (positions, tets, body_ids);
    let pairs = run(py, arrays, self_collisions, cell_size, collide::tet_pairs)?;
    Ok(indices_to_numpy(py, &pairs))
}

/// Consistent penetration depth (Heidelberger 2004) of every penetrating vertex, per body it
/// penetrates: a `Contacts`.
#[pyfunction]
#[pyo3(signature = (positions, tets, body_ids, self_collisions = false, cell_size = None))]
pub fn penetration(
    py: Python<'_>,
    positions: F64Like<'_>,
    tets: I64Like<'_>,
    body_ids: I64Like<'_>,
    self_collisions: bool,
    cell_size: Option<f64>,
) -> PyResult<Contacts> {
    let arrays = (positions, tets, body_ids);
    let contacts = run(py, arrays, self_collisions, cell_size, collide::penetration)?;
    Ok(Contacts { inner: contacts })
}
