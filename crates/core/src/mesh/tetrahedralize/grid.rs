//! The surface's triangles binned in a uniform grid (`TriangleGrid`), answering the queries of
//! seed part 11's carving: whether a tet or a boundary face meets a surface triangle (by the
//! tests of `overlap`), and whether a point lies in a cell that a triangle reaches.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::dilate;
use super::overlap::{triangle_meets_tet, triangles_meet};
use crate::mesh::TriMesh;

/// The surface's triangles binned in a uniform grid of cubes (each triangle in every cell whose
/// cube, widened by the tolerance, its plane's slab and bounding box reach), for the overlap
/// queries that decide which tets the solid needs.
pub(super) struct TriangleGrid {
    tris: Vec<[Vector3<f64>; 3]>,
    boxes: Vec<(Vector3<f64>, Vector3<f64>)>,
    origin: Vector3<f64>,
    cell: f64,
    dims: [usize; 3],
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Per cell: whether it or one of its 26 neighbours holds a triangle.
    near: Vec<bool>,
    /// Distances below this count as touching.
    tol: f64,
}

impl TriangleGrid {
    /// Bins the triangles of `surface` in cells of edge `cell` (the lattice spacing).
    pub(super) fn new(surface: &TriMesh, cell: f64) -> Self {
        let tris: Vec<[Vector3<f64>; 3]> =
            surface.triangles.iter().map(|t| t.map(|k| surface.vertices[k as usize])).collect();
        let tol = 1e-9 * cell;
        let boxes: Vec<(Vector3<f64>, Vector3<f64>)> = tris
            .iter()
            .map(|p| {
                (p[0].inf(&p[1]).inf(&p[2]).add_scalar(-tol), p[0].sup(&p[1]).sup(&p[2]).add_scalar(tol))
            })
            .collect();
        let (lo, hi) = boxes
            .iter()
            .fold((Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY)), |(l, h), (a, b)| {
                (l.inf(a), h.sup(b))
            });
        let origin = lo - Vector3::repeat(cell);
        let dims = [0, 1, 2].map(|a| (((hi[a] - origin[a]) / cell).ceil() as usize + 2).max(1));
        let mut grid = Self {
            tris,
            boxes,
            origin,
            cell,
            dims,
            starts: Vec::new(),
            items: Vec::new(),
            near: Vec::new(),
            tol,
        };
        // the cells of each triangle, in parallel, then counted and filled in triangle order
        let cells: Vec<Vec<u32>> = (0..grid.tris.len())
            .into_par_iter()
            .with_min_len(64)
            .map(|t| {
                let (a, b) = grid.boxes[t];
                let (c0, c1) = (grid.cell_of(&a), grid.cell_of(&b));
                let p = &grid.tris[t];
                let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
                let reach = (0.5 * cell + tol) * n.abs().sum();
                let mut out = Vec::new();
                for k in c0[2]..=c1[2] {
                    for j in c0[1]..=c1[1] {
                        for i in c0[0]..=c1[0] {
                            let centre = grid.origin
                                + cell * Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
                            if n.dot(&(centre - p[0])).abs() <= reach {
                                out.push(grid.id([i, j, k]) as u32);
                            }
                        }
                    }
                }
                out
            })
            .collect();
        let ncells = dims[0] * dims[1] * dims[2];
        let mut starts = vec![0u32; ncells + 1];
        for list in &cells {
            for &c in list {
                starts[c as usize + 1] += 1;
            }
        }
        for c in 0..ncells {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut items = vec![0u32; starts[ncells] as usize];
        for (t, list) in cells.iter().enumerate() {
            for &c in list {
                items[fill[c as usize] as usize] = t as u32;
                fill[c as usize] += 1;
            }
        }
        let mut near: Vec<bool> = (0..ncells).map(|c| starts[c + 1] > starts[c]).collect();
        dilate(&mut near, dims, 1);
        grid.starts = starts;
        grid.items = items;
        grid.near = near;
        grid
    }

    fn id(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        [0, 1, 2]
            .map(|a| (((p[a] - self.origin[a]) / self.cell).floor().max(0.0) as usize).min(self.dims[a] - 1))
    }

    /// Whether some triangle in the cells of the box `(lo, hi)` passes `meets`.
    fn any_in_box(
        &self,
        lo: &Vector3<f64>,
        hi: &Vector3<f64>,
        meets: impl Fn(&[Vector3<f64>; 3]) -> bool,
    ) -> bool {
        let (lo, hi) = (lo.add_scalar(-self.tol), hi.add_scalar(self.tol));
        // entirely outside the grid: no triangle near
        if (0..3).any(|a| hi[a] < self.origin[a] || lo[a] > self.origin[a] + self.cell * self.dims[a] as f64)
        {
            return false;
        }
        let (c0, c1) = (self.cell_of(&lo), self.cell_of(&hi));
        for k in c0[2]..=c1[2] {
            for j in c0[1]..=c1[1] {
                for i in c0[0]..=c1[0] {
                    let id = self.id([i, j, k]);
                    for &t in &self.items[self.starts[id] as usize..self.starts[id + 1] as usize] {
                        let (a, b) = &self.boxes[t as usize];
                        let apart = (0..3).any(|x| b[x] < lo[x] || a[x] > hi[x]);
                        if !apart && meets(&self.tris[t as usize]) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }

    /// Whether a triangle reaches the cell of `p`.
    pub(super) fn near(&self, p: &Vector3<f64>) -> bool {
        let outside =
            (0..3).any(|a| p[a] < self.origin[a] || p[a] > self.origin[a] + self.cell * self.dims[a] as f64);
        let id = self.id(self.cell_of(p));
        !outside && self.starts[id + 1] > self.starts[id]
    }

    /// Whether the tet `q` meets a triangle of the surface.
    pub(super) fn meets_tet(&self, q: &[Vector3<f64>; 4]) -> bool {
        let (lo, hi) = q.iter().fold((q[0], q[0]), |(l, h), p| (l.inf(p), h.sup(p)));
        // a tet no wider than a cell lies in the cells around its first vertex's: none of
        // them holding a triangle, it meets none
        let inside_grid = (0..3).all(|a| {
            q[0][a] >= self.origin[a] && q[0][a] <= self.origin[a] + self.cell * self.dims[a] as f64
        });
        if inside_grid
            && (hi - lo).max() < self.cell - 2.0 * self.tol
            && !self.near[self.id(self.cell_of(&q[0]))]
        {
            return false;
        }
        self.any_in_box(&lo, &hi, |t| triangle_meets_tet(t, q, self.tol))
    }

    /// Whether the triangle `f` meets a triangle of the surface.
    pub(super) fn meets_triangle(&self, f: &[Vector3<f64>; 3]) -> bool {
        let (lo, hi) = (f[0].inf(&f[1]).inf(&f[2]), f[0].sup(&f[1]).sup(&f[2]));
        self.any_in_box(&lo, &hi, |t| triangles_meet(t, f, self.tol))
    }
}
