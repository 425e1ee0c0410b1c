//! What a step never changes for the penetration depth (seed part 13, collision response):
//! every body's tet-mesh edges as an adjacency list (the paths of stage 2's intersecting
//! edges and of stage 4's breadth-first propagation) and its boundary faces with the tet
//! vertex opposite each (which says which way is out), grouped by body.

/// A boundary face of a tet mesh and the fourth vertex of its tet (which says which way is
/// out).
#[derive(Debug, Clone, Copy)]
pub(super) struct Face {
    /// The face's vertices.
    pub(super) v: [u32; 3],
    /// The fourth vertex of its tet.
    pub(super) opposite: u32,
}

/// What a step never changes: edges and boundary faces of all bodies.
#[derive(Debug, Clone)]
pub(super) struct Topology {
    pub(super) vertex_count: usize,
    pub(super) tet_count: usize,
    /// Neighbours of vertex `v` along tet edges: `adj[offsets[v]..offsets[v + 1]]`, ascending.
    offsets: Vec<u32>,
    adj: Vec<u32>,
    /// The distinct body indices of the tets, ascending (body indices need not be dense).
    pub(super) body_ids: Vec<u32>,
    /// Boundary faces, grouped by body: the `b`-th body's are
    /// `faces[face_start[b]..face_start[b + 1]]`.
    pub(super) faces: Vec<Face>,
    pub(super) face_start: Vec<u32>,
    /// Boundary vertices of each body (ascending).
    pub(super) boundary_vertices: Vec<Vec<u32>>,
}

impl Topology {
    /// The edges and boundary faces of the bodies `tets` (of bodies `tet_body`) over
    /// `vertex_count` vertices.
    pub(super) fn new(tets: &[[u32; 4]], tet_body: &[u32], vertex_count: usize) -> Self {
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(12 * tets.len());
        for t in tets {
            for a in 0..4 {
                for b in 0..4 {
                    if a != b {
                        edges.push((t[a], t[b]));
                    }
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mut offsets = vec![0u32; vertex_count + 1];
        for &(a, _) in &edges {
            offsets[a as usize + 1] += 1;
        }
        for v in 0..vertex_count {
            offsets[v + 1] += offsets[v];
        }
        let adj = edges.iter().map(|&(_, b)| b).collect();
        let mut body_ids = tet_body.to_vec();
        body_ids.sort_unstable();
        body_ids.dedup();
        let bodies = body_ids.len();
        let dense = |b: u32| body_ids.binary_search(&b).expect("a tet's body is listed");
        let mut faces = Vec::new();
        let mut face_start = vec![0u32; bodies + 1];
        for (t, k) in crate::boundary::boundary_faces(tets, tet_body) {
            let tet = tets[t as usize];
            let k = k as usize;
            faces.push(Face { v: [tet[(k + 1) % 4], tet[(k + 2) % 4], tet[(k + 3) % 4]], opposite: tet[k] });
            face_start[dense(tet_body[t as usize]) + 1] += 1;
        }
        for b in 0..bodies {
            face_start[b + 1] += face_start[b];
        }
        let boundary_vertices = (0..bodies)
            .map(|b| {
                let mut v: Vec<u32> = faces[face_start[b] as usize..face_start[b + 1] as usize]
                    .iter()
                    .flat_map(|f| f.v)
                    .collect();
                v.sort_unstable();
                v.dedup();
                v
            })
            .collect();
        Self {
            vertex_count,
            tet_count: tets.len(),
            offsets,
            adj,
            body_ids,
            faces,
            face_start,
            boundary_vertices,
        }
    }

    /// The neighbours of `v` along tet edges, ascending.
    pub(super) fn neighbours(&self, v: u32) -> &[u32] {
        &self.adj[self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize]
    }
}
