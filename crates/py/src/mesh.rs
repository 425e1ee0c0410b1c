//! `TriMesh`, `TetMesh`, `Embedding` and the mesh functions of `hooke.mesh`: conversions around
//! hooke-core's `mesh` module.

use std::path::PathBuf;

use hooke_core::mesh as core;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{
    index_rows_u32, indices_to_numpy, indices1_to_numpy, rows3, to_numpy3, weights_to_numpy,
};
use crate::error::{IntoPyResult, guard};

type F64Like<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;
type I64Like<'py> = crate::convert::Indices<'py>;

/// A triangle surface: `vertices` (V, 3) float64 and `triangles` (F, 3) int64, validated
/// (indices in range, no repeated vertex, duplicate or zero-area triangle, finite coordinates).
///
/// >>> import hooke
/// >>> s = hooke.TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
/// >>> s.triangles.shape
/// (1, 3)
#[pyclass(module = "hooke._native", frozen)]
pub struct TriMesh {
    pub(crate) inner: core::TriMesh,
}

#[pymethods]
impl TriMesh {
    #[new]
    fn new(vertices: F64Like<'_>, triangles: I64Like<'_>) -> PyResult<Self> {
        crate::error::guarded("TriMesh()", || {
            let v = rows3(&vertices, "vertices")?;
            let t = index_rows_u32::<3>(&triangles, "triangles")?;
            Ok(Self { inner: core::TriMesh::try_new(v, t).py()? })
        })
    }
    /// Vertex positions (V, 3) [m].
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.inner.vertices)
    }
    /// Triangles (F, 3), outward by the right-hand rule for a closed surface.
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        indices_to_numpy(py, &self.inner.triangles)
    }
    /// Total area [m^2].
    fn area(&self) -> f64 {
        self.inner.area()
    }
    /// Enclosed volume [m^3] (divergence theorem; exact for a closed outward surface).
    fn volume(&self) -> f64 {
        self.inner.signed_volume()
    }
    /// Number of edges used by one triangle only (0 when closed).
    fn boundary_edge_count(&self) -> usize {
        self.inner.boundary_edge_count()
    }
    /// Whether every edge is shared by two triangles.
    fn is_closed(&self) -> bool {
        self.inner.boundary_edge_count() == 0
    }
    fn __repr__(&self) -> String {
        format!("TriMesh(vertices={}, triangles={})", self.inner.vertices.len(), self.inner.triangles.len())
    }
}

/// A tetrahedral mesh: `vertices` (V, 3) float64 and `tets` (T, 4) int64, validated (indices in
/// range, no repeated vertex, duplicate or flat tet, finite coordinates); negatively oriented
/// tets are reoriented (last two vertices swapped), so every tet is positive.
///
/// >>> import hooke
/// >>> t = hooke.TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])
/// >>> float(t.volumes()[0]) == 1 / 6
/// True
#[pyclass(module = "hooke._native", frozen)]
pub struct TetMesh {
    pub(crate) inner: core::TetMesh,
}

#[pymethods]
impl TetMesh {
    #[new]
    fn new(vertices: F64Like<'_>, tets: I64Like<'_>) -> PyResult<Self> {
        let v = rows3(&vertices, "vertices")?;
        let t = index_rows_u32::<4>(&tets, "tets")?;
        Ok(Self { inner: guard("TetMesh()", || core::TetMesh::try_new(v, t))?.py()? })
    }
    /// Vertex positions (V, 3) [m].
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.inner.vertices)
    }
    /// Tets (T, 4), positively oriented.
    #[getter]
    fn tets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        indices_to_numpy(py, &self.inner.tets)
    }
    /// Volume of each tet (T,) [m^3].
    fn volumes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.volumes().into_pyarray(py)
    }
    /// Total volume [m^3].
    fn volume(&self) -> f64 {
        self.inner.volume()
    }
    /// Unique edges (E, 2), `a < b`, sorted.
    fn edges<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        indices_to_numpy(py, &self.inner.edges())
    }
    /// Boundary faces (F, 3): faces of one tet only, outward.
    fn boundary_faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let f: Vec<[u32; 3]> = self.inner.boundary_faces().into_iter().map(|(f, _)| f).collect();
        indices_to_numpy(py, &f)
    }
    /// Lumped vertex masses (V,) [kg]: each tet's `density x volume` spread over its 4 vertices.
    fn lumped_masses<'py>(&self, py: Python<'py>, density: f64) -> Bound<'py, PyArray1<f64>> {
        self.inner.lumped_masses(density).into_pyarray(py)
    }
    /// Quality statistics: a dict with tets, min_dihedral and max_dihedral [degrees],
    /// min_aspect and mean_aspect (3 r_in / r_circ, 1 for a regular tet), poor (a dihedral
    /// angle below 10 or above 170 degrees), inverted.
    fn quality<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::error::guarded("TetMesh.quality", || {
            let q = self.inner.quality();
            let d = PyDict::new(py);
            d.set_item("tets", q.tets)?;
            d.set_item("min_dihedral", q.min_dihedral)?;
            d.set_item("max_dihedral", q.max_dihedral)?;
            d.set_item("min_aspect", q.min_aspect)?;
            d.set_item("mean_aspect", q.mean_aspect)?;
            d.set_item("poor", q.poor)?;
            d.set_item("inverted", q.inverted)?;
            Ok(d)
        })
    }
    fn __repr__(&self) -> String {
        format!("TetMesh(vertices={}, tets={})", self.inner.vertices.len(), self.inner.tets.len())
    }
}

/// Barycentric anchoring of points in a tet mesh: `tet_indices` (P,), `weights` (P, 4) whose
/// rows sum to 1, `outside` (indices of points in no tet, extrapolated from the nearest).
#[pyclass(module = "hooke._native", frozen)]
pub struct Embedding {
    pub(crate) inner: core::Embedding,
}

#[pymethods]
impl Embedding {
    /// Containing tet of each point (P,).
    #[getter]
    fn tet_indices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices1_to_numpy(py, &self.inner.tet_indices)
    }
    /// Barycentric weights (P, 4).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        weights_to_numpy(py, &self.inner.weights)
    }
    /// Points that lie in no tet (their weights extrapolate).
    #[getter]
    fn outside<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices1_to_numpy(py, &self.inner.outside)
    }
    /// The embedded points (P, 3) for tet-mesh vertex positions (V, 3).
    fn apply<'py>(
        &self,
        py: Python<'py>,
        tet_positions: F64Like<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = rows3(&tet_positions, "tet_positions")?;
        Ok(to_numpy3(py, &guard("Embedding.apply", || self.inner.apply(&x))?.py()?))
    }
    fn __len__(&self) -> usize {
        self.inner.tet_indices.len()
    }
    fn __repr__(&self) -> String {
        format!("Embedding(points={}, outside={})", self.inner.tet_indices.len(), self.inner.outside.len())
    }
}

/// An axis-aligned box of extents `size` centred at the origin.
#[pyfunction]
#[pyo3(signature = (size = (1.0, 1.0, 1.0)))]
pub fn mesh_box(size: (f64, f64, f64)) -> PyResult<TriMesh> {
    crate::error::guarded("mesh.box", || {
        Ok(TriMesh { inner: core::shapes::cuboid([size.0, size.1, size.2]).py()? })
    })
}

/// An icosphere of `radius`, `subdivisions` times refined.
#[pyfunction]
#[pyo3(signature = (radius = 0.5, subdivisions = 3))]
pub fn mesh_sphere(radius: f64, subdivisions: i128) -> PyResult<TriMesh> {
    crate::error::guarded("mesh.sphere", || {
        let subdivisions = crate::error::count("subdivisions", subdivisions)?;
        Ok(TriMesh { inner: core::shapes::sphere(radius, subdivisions).py()? })
    })
}

/// A torus around the y axis.
#[pyfunction]
#[pyo3(signature = (major_radius = 0.5, minor_radius = 0.2, segments = 48, sides = 24))]
pub fn mesh_torus(major_radius: f64, minor_radius: f64, segments: i128, sides: i128) -> PyResult<TriMesh> {
    crate::error::guarded("mesh.torus", || {
        let (segments, sides) =
            (crate::error::count("segments", segments)?, crate::error::count("sides", sides)?);
        Ok(TriMesh { inner: core::shapes::torus(major_radius, minor_radius, segments, sides).py()? })
    })
}

/// A capsule along the y axis: cylinder `length` between hemispheres of `radius`.
#[pyfunction]
#[pyo3(signature = (radius = 0.25, length = 0.5, segments = 32, rings = 8))]
pub fn mesh_capsule(radius: f64, length: f64, segments: i128, rings: i128) -> PyResult<TriMesh> {
    crate::error::guarded("mesh.capsule", || {
        let (segments, rings) =
            (crate::error::count("segments", segments)?, crate::error::count("rings", rings)?);
        Ok(TriMesh { inner: core::shapes::capsule(radius, length, segments, rings).py()? })
    })
}

/// A box of extents `size` filled with a conforming grid of `divisions` cubes, six tets each.
#[pyfunction]
#[pyo3(signature = (size = (1.0, 1.0, 1.0), divisions = (4, 4, 4)))]
pub fn mesh_tet_box(size: (f64, f64, f64), divisions: (i128, i128, i128)) -> PyResult<TetMesh> {
    crate::error::guarded("mesh.tet_box", || {
        let count = |v: i128| crate::error::count::<usize, i128>("divisions", v);
        let d = [count(divisions.0)?, count(divisions.1)?, count(divisions.2)?];
        Ok(TetMesh { inner: core::shapes::tet_box([size.0, size.1, size.2], d).py()? })
    })
}

/// Tetrahedralises a closed surface (see `hooke.mesh.tetrahedralize`).
#[pyfunction]
#[pyo3(signature = (surface, spacing, method = "bcc", seed = 0))]
pub fn mesh_tetrahedralize(
    py: Python<'_>,
    surface: &TriMesh,
    spacing: f64,
    method: &str,
    seed: i128,
) -> PyResult<TetMesh> {
    let seed = crate::error::count("seed", seed)?;
    let options =
        core::TetrahedralizeOptions { spacing, method: core::Method::from_name(method).py()?, seed };
    let s = &surface.inner;
    Ok(TetMesh { inner: guard("tetrahedralize", || py.detach(|| core::tetrahedralize(s, &options)))?.py()? })
}

/// A `UserWarning` when some of `e`'s points lie far outside every tet
/// ([`core::Embedding::extrapolation_warning`]). `stacklevel` as `warnings.warn` takes it,
/// counted from the native call.
pub(crate) fn warn_if_extrapolated(
    py: Python<'_>,
    e: &core::Embedding,
    what: &str,
    stacklevel: i32,
) -> PyResult<()> {
    let Some(msg) = e.extrapolation_warning(what) else { return Ok(()) };
    let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
    PyErr::warn(py, &category, &std::ffi::CString::new(msg).expect("no NUL in message"), stacklevel)
}

/// Embeds `points` (P, 3) in `tets`; warns when some lie far outside ([`warn_if_extrapolated`]).
#[pyfunction]
pub fn mesh_embed(py: Python<'_>, points: F64Like<'_>, tets: &TetMesh) -> PyResult<Embedding> {
    let p = rows3(&points, "points")?;
    let t = &tets.inner;
    let inner = guard("embed", || py.detach(|| core::embed(&p, t)))?.py()?;
    warn_if_extrapolated(py, &inner, "embed", 2)?; // from hooke.mesh.embed, to its caller
    Ok(Embedding { inner })
}

/// Reads a surface file (.obj, .stl, .ply).
#[pyfunction]
pub fn mesh_load(py: Python<'_>, path: PathBuf) -> PyResult<TriMesh> {
    Ok(TriMesh { inner: guard("load", || py.detach(|| core::io::load_surface(&path)))?.py()? })
}

/// Reads a surface file, merging repeated vertices and dropping degenerate and duplicate
/// triangles: the mesh and a description of what was merged and dropped (empty when nothing was).
#[pyfunction]
pub fn mesh_load_cleaned(py: Python<'_>, path: PathBuf) -> PyResult<(TriMesh, String)> {
    let (inner, dropped) = guard("load", || py.detach(|| core::io::load_surface_cleaned(&path)))?.py()?;
    Ok((TriMesh { inner }, dropped.summary()))
}

/// Writes a surface file (.obj).
#[pyfunction]
pub fn mesh_save(py: Python<'_>, mesh: &TriMesh, path: PathBuf) -> PyResult<()> {
    crate::error::guarded("mesh.save", || {
        let m = &mesh.inner;
        py.detach(|| core::io::save_surface(m, &path)).py()
    })
}

/// Reads a tet mesh file (.msh, .node/.ele, .vtu).
#[pyfunction]
pub fn mesh_load_tets(py: Python<'_>, path: PathBuf) -> PyResult<TetMesh> {
    Ok(TetMesh { inner: guard("load_tets", || py.detach(|| core::io::load_tets(&path)))?.py()? })
}

/// Writes a tet mesh file (.msh, .node/.ele, .vtu).
#[pyfunction]
pub fn mesh_save_tets(py: Python<'_>, mesh: &TetMesh, path: PathBuf) -> PyResult<()> {
    crate::error::guarded("mesh.save_tets", || {
        let m = &mesh.inner;
        py.detach(|| core::io::save_tets(m, &path)).py()
    })
}

/// Writes frames of an export (see `hooke.Recording.export`): frame `k`'s `points[k]` (N, 3) to
/// `paths[k]` in `format` ("obj", "ply", "vtu"), all with the cells `lone` (point indices),
/// `triangles` (F, 3) and `tets` (K, 4), the cell data `body` (one per cell, VTU only, may be
/// empty) and, when given, the point data `velocity[k]` (N, 3, VTU only). `pvd`, when given, is
/// `(path, times, files)`: the ParaView collection written after the frames.
#[pyfunction]
#[pyo3(signature = (format, paths, points, lone, triangles, tets, body, velocity = None, pvd = None))]
#[allow(clippy::too_many_arguments, reason = "one flat call from Python: the arrays of one export")]
pub fn mesh_export_frames(
    py: Python<'_>,
    format: &str,
    paths: Vec<PathBuf>,
    points: Vec<F64Like<'_>>,
    lone: Vec<u32>,
    triangles: I64Like<'_>,
    tets: I64Like<'_>,
    body: Vec<i64>,
    velocity: Option<Vec<F64Like<'_>>>,
    pvd: Option<(PathBuf, Vec<f64>, Vec<String>)>,
) -> PyResult<()> {
    crate::error::guarded("export", || {
        use hooke_core::mesh::io::{frame, series};
        let format = frame::Format::from_name(format).py()?;
        if points.len() != paths.len() {
            return Err(hooke_core::Error::ShapeMismatch {
                what: "points",
                expected: paths.len(),
                got: points.len(),
            })
            .py();
        }
        let points = points.iter().map(|p| rows3(p, "points")).collect::<PyResult<Vec<_>>>()?;
        let velocity = match &velocity {
            Some(v) if v.len() != paths.len() => {
                return Err(hooke_core::Error::ShapeMismatch {
                    what: "velocity",
                    expected: paths.len(),
                    got: v.len(),
                })
                .py();
            }
            Some(v) => Some(v.iter().map(|p| rows3(p, "velocity")).collect::<PyResult<Vec<_>>>()?),
            None => None,
        };
        let triangles = index_rows_u32::<3>(&triangles, "triangles")?;
        let tets = index_rows_u32::<4>(&tets, "tets")?;
        let fields = [frame::CellField { name: "body", values: &body }];
        let data: &[frame::CellField] = if body.is_empty() { &[] } else { &fields };
        let cells = frame::Cells { points: &lone, triangles: &triangles, tets: &tets, data };
        let frames: Vec<series::FrameFile> = paths
            .into_iter()
            .enumerate()
            .map(|(k, path)| series::FrameFile {
                path,
                points: &points[k],
                point_data: velocity
                    .iter()
                    .map(|v| frame::PointField { name: "velocity", values: &v[k] })
                    .collect(),
            })
            .collect();
        if let Some((_, times, files)) = &pvd
            && times.len() != files.len()
        {
            return Err(hooke_core::Error::ShapeMismatch {
                what: "pvd times",
                expected: files.len(),
                got: times.len(),
            })
            .py();
        }
        py.detach(|| {
            series::write_frames(format, &cells, &frames)?;
            match &pvd {
                Some((path, times, files)) => {
                    let entries: Vec<(f64, &str)> =
                        times.iter().copied().zip(files.iter().map(String::as_str)).collect();
                    series::write_pvd(path, &entries)
                }
                None => Ok(()),
            }
        })
        .py()
    })
}
