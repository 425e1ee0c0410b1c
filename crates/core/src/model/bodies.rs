//! [`Body`]: the particles one builder call made (a cloth, a rope, a soft body), with its
//! surface triangles, its tets and an embedded surface (seed part 11's barycentric anchoring).

use nalgebra::Vector3;

/// A group of particles made by one builder call (a cloth, a rope, a soft body), with its
/// surface if any.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Body {
    /// The body's particles, in the body's own order.
    pub particles: Vec<u32>,
    /// Triangles, outward by the right-hand rule. Without an embedding they index `particles`
    /// (local indices); with one they index the embedded surface's vertices.
    pub surface_triangles: Vec<[u32; 3]>,
    /// A soft body's tets, indexing `particles` (local indices), positively oriented.
    pub tets: Vec<[u32; 4]>,
    /// A detailed surface anchored in the tets by barycentric weights (its weights refer to
    /// local particle indices).
    pub embedding: Option<crate::mesh::Embedding>,
}

impl Body {
    /// The surface's vertices for the model's particle positions `x`: through the embedding
    /// when there is one, else the body's particles in local order.
    pub fn surface_vertices(&self, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let local: Vec<Vector3<f64>> = self.particles.iter().map(|&p| x[p as usize]).collect();
        match &self.embedding {
            Some(e) => e.apply_unchecked(&local),
            None => local,
        }
    }

    /// Number of surface vertices ([`Body::surface_vertices`] rows).
    pub fn surface_vertex_count(&self) -> usize {
        self.embedding.as_ref().map_or(self.particles.len(), |e| e.tet_indices.len())
    }
}
