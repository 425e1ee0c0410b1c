//! The metadata records that open a recording, so that it is self-describing (and a file
//! whose writer died still says what it holds): `hooke` (version, integrator, dt, counts)
//! and `hooke.topology` (springs, masses, pinned flags, rest lengths, bodies, as JSON).

use std::collections::BTreeMap;

use hooke_core::Simulation;

use crate::sink::Metadata;

/// The records `hooke` and `hooke.topology` of `sim`'s model, in that order.
pub(crate) fn records(sim: &Simulation) -> Vec<Metadata> {
    let model = sim.model();
    let mut meta = BTreeMap::new();
    meta.insert("version".to_string(), env!("CARGO_PKG_VERSION").to_string());
    meta.insert("integrator".to_string(), sim.integrator().name().to_string());
    meta.insert("dt".to_string(), format!("{:e}", sim.dt()));
    meta.insert("particle_count".to_string(), model.particle_count().to_string());
    meta.insert("spring_count".to_string(), model.spring_count().to_string());
    meta.insert("body_count".to_string(), model.bodies().len().to_string());
    meta.insert("obstacle_count".to_string(), model.obstacles().len().to_string());
    meta.insert("obstacle_mesh_count".to_string(), model.obstacle_meshes().len().to_string());
    meta.insert("spring_law".to_string(), model.spring_law().name().to_string());
    let mut topo = BTreeMap::new();
    let json = |v: serde_json::Value| v.to_string();
    topo.insert("springs".to_string(), json(serde_json::json!(model.springs().ends)));
    topo.insert("masses".to_string(), json(serde_json::json!(model.masses())));
    topo.insert("fixed".to_string(), json(serde_json::json!(model.fixed())));
    topo.insert("rest_lengths".to_string(), json(serde_json::json!(model.springs().rest_length)));
    let bodies: Vec<_> = model
        .bodies()
        .iter()
        .map(|b| {
            let mut body = serde_json::json!({"particles": b.particles, "triangles": b.surface_triangles});
            if !b.tets.is_empty() {
                body["tets"] = serde_json::json!(b.tets);
            }
            if let Some(e) = &b.embedding {
                // the triangles index the embedded surface: vertex v = sum_k w[v][k] x[particles[tets[t[v]][k]]]
                body["embedding"] = serde_json::json!({"tet_indices": e.tet_indices, "weights": e.weights});
            }
            body
        })
        .collect();
    topo.insert("bodies".to_string(), json(serde_json::Value::Array(bodies)));
    vec![("hooke".to_string(), meta), ("hooke.topology".to_string(), topo)]
}
