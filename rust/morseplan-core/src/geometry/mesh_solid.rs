//! A non-convex mesh made solid: parry's surface plus an inside test (ray parity, cached on a
//! cell grid).

use super::{P3, V3};
use crate::error::{CoreError, Result};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::TriMesh;

/// A non-convex mesh: parry's surface plus an inside test that makes it solid.
pub struct MeshSolid {
    pub mesh: TriMesh,
    grid: InsideGrid,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Cell {
    Outside,
    Inside,
    /// The surface may pass through the cell: decide exactly.
    Surface,
}

struct InsideGrid {
    bb: Aabb,
    dims: [usize; 3],
    cell: V3,
    cells: Vec<Cell>,
}

// Three fixed, irrational-ish directions: no ray runs along an axis-aligned edge or face.
const RAY_DIRS: [[f64; 3]; 3] = [
    [0.577_215_664_9, 0.303_577_269_0, 0.758_220_131_1],
    [-0.381_966_011_2, 0.852_868_554_8, -0.355_998_671_4],
    [0.207_879_576_3, -0.468_693_063_6, -0.858_565_422_7],
];

impl MeshSolid {
    pub(super) fn new(field: &str, vertices: Vec<P3>, faces: Vec<[u32; 3]>) -> Result<Self> {
        let mesh = TriMesh::new(vertices, faces).map_err(|e| CoreError::scene(field, format!("{e:?}"), "mesh could not be built"))?;
        let grid = InsideGrid::new(&mesh);
        Ok(MeshSolid { mesh, grid })
    }

    /// Is the point (in the mesh frame) inside the solid bounded by the mesh?
    pub fn contains(&self, p: &P3) -> bool {
        match self.grid.lookup(p) {
            Some(Cell::Inside) => true,
            Some(Cell::Outside) | None => false,
            Some(Cell::Surface) => parity_inside(&self.mesh, p),
        }
    }
}

/// Majority vote of three ray-parity tests; each crossing is counted once by stepping past it.
fn parity_inside(mesh: &TriMesh, p: &P3) -> bool {
    let reach = mesh.local_aabb().extents().norm() * 2.0 + 1.0;
    let eps = 1e-9 * reach;
    let mut votes = 0;
    for d in RAY_DIRS {
        let dir = V3::new(d[0], d[1], d[2]).normalize();
        let mut origin = *p;
        let mut crossings = 0;
        let mut travelled = 0.0;
        while let Some(t) = mesh.cast_local_ray(&Ray::new(origin, dir), reach - travelled, false) {
            crossings += 1;
            let step = t + eps;
            origin += dir * step;
            travelled += step;
            if crossings > 10_000 {
                break;
            }
        }
        votes += (crossings % 2 == 1) as usize;
    }
    votes >= 2
}

impl InsideGrid {
    fn new(mesh: &TriMesh) -> Self {
        let bb = mesh.local_aabb();
        let ext = bb.extents();
        let longest = ext.max().max(1e-300);
        // Up to 128 cells along the longest side: fine cells keep exact parity tests rare.
        let per_axis = 128.0;
        let dims = [0, 1, 2].map(|k| ((ext[k] / longest * per_axis).ceil() as usize).clamp(1, 128));
        let cell = V3::new(ext[0] / dims[0] as f64, ext[1] / dims[1] as f64, ext[2] / dims[2] as f64);
        let mut cells = vec![Cell::Outside; dims[0] * dims[1] * dims[2]];
        let idx = |i: usize, j: usize, k: usize| (k * dims[1] + j) * dims[0] + i;
        // Mark every cell a triangle's box touches (conservative: such cells decide exactly).
        for tri in mesh.triangles() {
            let tb = Aabb::from_points([tri.a, tri.b, tri.c]);
            let lo = [0, 1, 2].map(|k| (((tb.mins[k] - bb.mins[k]) / cell[k]).floor().max(0.0) as usize).min(dims[k] - 1));
            let hi = [0, 1, 2].map(|k| (((tb.maxs[k] - bb.mins[k]) / cell[k]).floor().max(0.0) as usize).min(dims[k] - 1));
            for k in lo[2]..=hi[2] {
                for j in lo[1]..=hi[1] {
                    for i in lo[0]..=hi[0] {
                        cells[idx(i, j, k)] = Cell::Surface;
                    }
                }
            }
        }
        // Surface-free cells that touch each other are on the same side: flood fill each group
        // and decide it once, by parity at one of its cell centres.
        let mut label: Vec<Option<Cell>> = cells.iter().map(|c| if *c == Cell::Surface { Some(Cell::Surface) } else { None }).collect();
        let mut stack = Vec::new();
        for start in 0..cells.len() {
            if label[start].is_some() {
                continue;
            }
            let (i, j, k) = (start % dims[0], (start / dims[0]) % dims[1], start / (dims[0] * dims[1]));
            let centre = P3::new(bb.mins.x + (i as f64 + 0.5) * cell.x, bb.mins.y + (j as f64 + 0.5) * cell.y, bb.mins.z + (k as f64 + 0.5) * cell.z);
            let side = if parity_inside(mesh, &centre) { Cell::Inside } else { Cell::Outside };
            label[start] = Some(side);
            stack.push(start);
            while let Some(c) = stack.pop() {
                let (i, j, k) = (c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1]));
                let mut visit = |ii: usize, jj: usize, kk: usize| {
                    let n = idx(ii, jj, kk);
                    if label[n].is_none() {
                        label[n] = Some(side);
                        stack.push(n);
                    }
                };
                if i > 0 {
                    visit(i - 1, j, k)
                }
                if i + 1 < dims[0] {
                    visit(i + 1, j, k)
                }
                if j > 0 {
                    visit(i, j - 1, k)
                }
                if j + 1 < dims[1] {
                    visit(i, j + 1, k)
                }
                if k > 0 {
                    visit(i, j, k - 1)
                }
                if k + 1 < dims[2] {
                    visit(i, j, k + 1)
                }
            }
        }
        let cells = label.into_iter().map(|c| c.unwrap_or(Cell::Surface)).collect();
        InsideGrid { bb, dims, cell, cells }
    }

    fn lookup(&self, p: &P3) -> Option<Cell> {
        if !self.bb.contains_local_point(p) {
            return None;
        }
        let mut ijk = [0usize; 3];
        for k in 0..3 {
            let c = if self.cell[k] > 0.0 { ((p[k] - self.bb.mins[k]) / self.cell[k]).floor() } else { 0.0 };
            ijk[k] = (c.max(0.0) as usize).min(self.dims[k] - 1);
        }
        Some(self.cells[(ijk[2] * self.dims[1] + ijk[1]) * self.dims[0] + ijk[0]])
    }
}

#[cfg(test)]
mod tests {
    use crate::geometry::tests::l_prism;
    use crate::geometry::{Iso, Piece, P3};

    #[test]
    fn l_prism_is_a_solid_mesh() {
        let (v, f) = l_prism();
        let pieces = Piece::from_mesh("m", &v, &f, Iso::identity()).unwrap();
        assert_eq!(pieces.len(), 1);
        let m = pieces[0].solid.mesh().expect("L shape is not convex");
        assert!(m.contains(&P3::new(0.5, 0.5, 0.5)));
        assert!(m.contains(&P3::new(3.5, 0.5, 0.5)));
        assert!(m.contains(&P3::new(0.5, 3.5, 0.5)));
        assert!(!m.contains(&P3::new(2.0, 2.0, 0.5)), "the notch of the L is outside");
        assert!(!m.contains(&P3::new(0.5, 0.5, 1.5)));
    }
}
