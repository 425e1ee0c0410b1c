//! hooke-py: the Python module `hooke._native`. A thin layer: each method converts its
//! arguments, calls hooke-core (or hooke-record) and converts back; errors map through
//! [`error::to_py`] (and [`error::record_to_py`]).

mod collide;
mod convert;
mod error;
mod live;
mod mesh;
mod model;
mod options;
mod recording;
mod results;
mod sim;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<model::ModelBuilder>()?;
    m.add_class::<model::Model>()?;
    m.add_class::<model::Body>()?;
    m.add_class::<mesh::TriMesh>()?;
    m.add_class::<mesh::TetMesh>()?;
    m.add_class::<mesh::Embedding>()?;
    m.add_function(wrap_pyfunction!(error::_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_box, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_sphere, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_torus, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_capsule, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_tetrahedralize, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_tet_box, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_embed, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_load, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_load_cleaned, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_save, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_load_tets, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_save_tets, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_export_frames, m)?)?;
    m.add_class::<collide::Contacts>()?;
    m.add_function(wrap_pyfunction!(collide::colliding_points, m)?)?;
    m.add_function(wrap_pyfunction!(collide::tet_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(collide::penetration, m)?)?;
    m.add_class::<sim::Simulation>()?;
    m.add_class::<options::Verlet>()?;
    m.add_class::<options::ImplicitEuler>()?;
    m.add_class::<options::ProjectiveDynamics>()?;
    m.add_class::<results::Energy>()?;
    m.add_class::<results::StepStats>()?;
    m.add_class::<results::Drag>()?;
    m.add_class::<results::Snapshot>()?;
    m.add_class::<recording::NativeRecorder>()?;
    m.add_function(wrap_pyfunction!(recording::read_recording_raw, m)?)?;
    m.add_class::<live::NativeLiveStream>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("INTEGRATORS", hooke_core::INTEGRATOR_NAMES)?;
    Ok(())
}
