//! Solid geometry of bodies: primitives and triangle meshes turned into pieces that parry can
//! test, with one rule throughout: obstacles and links are *solid*.
//!
//! parry's convex shapes are solid already. A `TriMesh` is only a surface, so a mesh that is not
//! convex keeps its surface for intersection tests and adds an inside test (ray parity, three
//! rays, majority vote; cached on a cell grid). Two pieces then collide when their surfaces
//! touch or when one lies entirely inside the other.
//!
//! Mesh import welds duplicate vertices, drops zero-area triangles (which carry no geometry),
//! splits the mesh into connected components and keeps each component as the cheapest exact
//! shape: an axis-aligned box becomes a `Cuboid`, a convex component a `ConvexPolyhedron`,
//! anything else a `MeshSolid`. The shape of the geometry is never approximated.

pub mod bvh;
mod climb;
pub mod cover;
mod intersect;
mod mesh;
mod mesh_model;
mod mesh_solid;
mod piece;
mod piece_cache;
pub mod spheres;

pub use intersect::{boxes_separated, pieces_intersect, pieces_separated_by};
pub use mesh_model::MeshModel;
pub use mesh_solid::MeshSolid;
pub use piece::{enclosing_hull, hull_of, Piece, Solid};

use nalgebra::{Isometry3, Point3, Vector3};

pub type Iso = Isometry3<f64>;
pub type P3 = Point3<f64>;
pub type V3 = Vector3<f64>;

/// Meshes the tests of this crate share.
#[cfg(test)]
pub(crate) mod tests {
    pub(super) fn cube_mesh(half: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let h = half;
        let v = vec![[-h, -h, -h], [h, -h, -h], [h, h, -h], [-h, h, -h], [-h, -h, h], [h, -h, h], [h, h, h], [-h, h, h]];
        let f = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]];
        (v, f)
    }

    /// An L-shaped prism (non-convex), closed: legs 4 x 1, height 1.
    pub(super) fn l_prism() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        l_prism_scaled(1.0)
    }

    /// The L-shaped prism of `l_prism` scaled by `s` (the tests' non-convex mesh everywhere).
    pub(crate) fn l_prism_scaled(s: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let outline = [(0.0, 0.0), (4.0, 0.0), (4.0, 1.0), (1.0, 1.0), (1.0, 4.0), (0.0, 4.0)];
        let mut v = Vec::new();
        for z in [0.0, 1.0] {
            for (x, y) in outline {
                v.push([x * s, y * s, z * s]);
            }
        }
        let n = outline.len() as u32;
        // An explicit triangulation of the L: (0,1,2),(0,2,3),(0,3,4),(0,4,5).
        let mut f = vec![];
        for t in [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]] {
            f.push([t[0], t[2], t[1]]);
            f.push([t[0] + n, t[1] + n, t[2] + n]);
        }
        for i in 0..n {
            let j = (i + 1) % n;
            f.push([i, j, j + n]);
            f.push([i, j + n, i + n]);
        }
        (v, f)
    }
}
