//! Mesh import: welding duplicate vertices, dropping zero-area triangles, splitting into
//! connected components and keeping each as the cheapest exact shape (box, convex, mesh).

use super::piece::centroid;
use super::{Iso, MeshSolid, Piece, Solid, P3, V3};
use crate::error::{CoreError, Result};
use nalgebra::Translation3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::shape::{ConvexPolyhedron, Cuboid};
use std::collections::HashMap;

/// A mesh after welding and dropping degenerate triangles.
pub(super) struct CleanMesh {
    vertices: Vec<P3>,
    faces: Vec<[u32; 3]>,
}

/// One connected component, with its own compact vertex list.
pub(super) struct Component {
    pub(super) vertices: Vec<P3>,
    pub(super) faces: Vec<[u32; 3]>,
}

impl CleanMesh {
    pub(super) fn new(field: &str, vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> Result<Self> {
        if vertices.is_empty() || faces.is_empty() {
            return Err(CoreError::scene(field, format!("{} vertices, {} faces", vertices.len(), faces.len()), "mesh is empty"));
        }
        for (i, v) in vertices.iter().enumerate() {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(CoreError::scene(format!("{field}.vertices[{i}]"), format!("{v:?}"), "vertex coordinates must be finite"));
            }
        }
        let n = vertices.len() as u32;
        for (i, f) in faces.iter().enumerate() {
            if f.iter().any(|&k| k >= n) {
                return Err(CoreError::scene(format!("{field}.faces[{i}]"), format!("{f:?}"), format!("index out of range (mesh has {n} vertices)")));
            }
        }
        // Weld vertices with identical coordinates so that components and convexity are found.
        let mut index: HashMap<[u64; 3], u32> = HashMap::new();
        let mut welded = Vec::new();
        let remap: Vec<u32> = vertices
            .iter()
            .map(|v| {
                let key = [v[0].to_bits(), v[1].to_bits(), v[2].to_bits()];
                *index.entry(key).or_insert_with(|| {
                    welded.push(P3::new(v[0], v[1], v[2]));
                    (welded.len() - 1) as u32
                })
            })
            .collect();
        let scale = Aabb::from_points(welded.iter().copied()).extents().norm().max(1e-300);
        let min_area2 = (1e-12 * scale * scale).powi(2);
        let given = faces.len();
        let faces: Vec<[u32; 3]> = faces
            .iter()
            .map(|f| [remap[f[0] as usize], remap[f[1] as usize], remap[f[2] as usize]])
            .filter(|f| {
                let (a, b, c) = (welded[f[0] as usize], welded[f[1] as usize], welded[f[2] as usize]);
                (b - a).cross(&(c - a)).norm_squared() > min_area2
            })
            .collect();
        if faces.is_empty() {
            return Err(CoreError::scene(
                field,
                format!("{given} triangles"),
                "mesh is degenerate: no triangle has an area (all are zero, or the coordinates are too large to square)",
            ));
        }
        Ok(CleanMesh { vertices: welded, faces })
    }

    pub(super) fn components(&self) -> Vec<Component> {
        let mut parent: Vec<u32> = (0..self.vertices.len() as u32).collect();
        fn find(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        for f in &self.faces {
            let a = find(&mut parent, f[0]);
            for &k in &f[1..] {
                let b = find(&mut parent, k);
                if a != b {
                    parent[b as usize] = a;
                }
            }
        }
        let mut comp_of_root: HashMap<u32, usize> = HashMap::new();
        // Per component: its triangles, old -> new vertex ids, its vertices.
        type Gathered = (Vec<[u32; 3]>, HashMap<u32, u32>, Vec<P3>);
        let mut comps: Vec<Gathered> = Vec::new();
        for f in &self.faces {
            let root = find(&mut parent, f[0]);
            let ci = *comp_of_root.entry(root).or_insert_with(|| {
                comps.push((Vec::new(), HashMap::new(), Vec::new()));
                comps.len() - 1
            });
            let (faces, local, verts) = &mut comps[ci];
            let mut lf = [0u32; 3];
            for (j, &k) in f.iter().enumerate() {
                lf[j] = *local.entry(k).or_insert_with(|| {
                    verts.push(self.vertices[k as usize]);
                    (verts.len() - 1) as u32
                });
            }
            faces.push(lf);
        }
        comps.into_iter().map(|(faces, _, vertices)| Component { vertices, faces }).collect()
    }
}

pub(super) fn piece_from_component(field: &str, comp: &Component, pose: Iso) -> Result<Piece> {
    let reach = comp.vertices.iter().map(|p| (pose * p).coords.norm()).fold(0.0, f64::max);
    if let Some((center, half)) = axis_aligned_box(comp) {
        let p = pose * Translation3::from(center.coords);
        return Ok(Piece::new(Solid::Cuboid(Cuboid::new(half)), p, P3::origin(), reach));
    }
    if is_convex(comp) {
        if let Some(hull) = ConvexPolyhedron::from_convex_hull(&comp.vertices) {
            let c = centroid(&comp.vertices);
            return Ok(Piece::new(Solid::Convex(hull), pose, c, reach));
        }
    }
    let mesh = MeshSolid::new(field, comp.vertices.clone(), comp.faces.clone())?;
    let interior = comp.vertices[0];
    Ok(Piece::new(Solid::Mesh(Box::new(mesh)), pose, interior, reach))
}

/// A closed component with exactly the 8 corners of an axis-aligned box.
fn axis_aligned_box(comp: &Component) -> Option<(P3, V3)> {
    if comp.vertices.len() != 8 || comp.faces.len() < 12 {
        return None;
    }
    let bb = Aabb::from_points(comp.vertices.iter().copied());
    let ext = bb.extents();
    if ext.iter().any(|&e| e <= 0.0) {
        return None;
    }
    let tol = 1e-9 * ext.norm();
    let on_corner = |p: &P3| (0..3).all(|k| (p[k] - bb.mins[k]).abs() <= tol || (p[k] - bb.maxs[k]).abs() <= tol);
    let mut seen = [false; 8];
    for p in &comp.vertices {
        if !on_corner(p) {
            return None;
        }
        let idx = (0..3).fold(0, |acc, k| acc | (((p[k] - bb.maxs[k]).abs() <= tol) as usize) << k);
        seen[idx] = true;
    }
    if !seen.iter().all(|&s| s) {
        return None;
    }
    Some((bb.center(), bb.half_extents()))
}

/// Every vertex lies on one side of every face plane (orientation-agnostic, so meshes with
/// inconsistent winding are judged correctly), and the component is not flat.
fn is_convex(comp: &Component) -> bool {
    let n = comp.vertices.len();
    if n < 4 || (comp.faces.len() as f64) * (n as f64) > 5e7 {
        return false;
    }
    let bb = Aabb::from_points(comp.vertices.iter().copied());
    let tol = 1e-9 * bb.extents().norm();
    let mut any_volume = false;
    for f in &comp.faces {
        let a = comp.vertices[f[0] as usize];
        let normal = (comp.vertices[f[1] as usize] - a).cross(&(comp.vertices[f[2] as usize] - a));
        let len = normal.norm();
        if len == 0.0 {
            continue;
        }
        let normal = normal / len;
        let (mut pos, mut neg) = (false, false);
        for p in &comp.vertices {
            let d = normal.dot(&(p - a));
            pos |= d > tol;
            neg |= d < -tol;
            if pos && neg {
                return false;
            }
        }
        any_volume |= pos || neg;
    }
    // A convex component must also be closed: every edge shared by exactly two triangles.
    any_volume && is_closed(&comp.faces)
}

fn is_closed(faces: &[[u32; 3]]) -> bool {
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for f in faces {
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    count.values().all(|&c| c == 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tests::cube_mesh;

    #[test]
    fn box_mesh_becomes_a_cuboid() {
        let (v, f) = cube_mesh(1.0);
        let pieces = Piece::from_mesh("m", &v, &f, Iso::identity()).unwrap();
        assert_eq!(pieces.len(), 1);
        assert!(matches!(pieces[0].solid, Solid::Cuboid(_)));
    }

    #[test]
    fn bad_meshes_are_typed_errors() {
        assert!(Piece::from_mesh("m", &[], &[], Iso::identity()).is_err());
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let e = Piece::from_mesh("m", &v, &[[0, 1, 2]], Iso::identity()).err().unwrap();
        assert!(e.reason.contains("degenerate"), "{e}");
        let e = Piece::from_mesh("m", &v, &[[0, 1, 7]], Iso::identity()).err().unwrap();
        assert!(e.field.contains("faces[0]"), "{e}");
        let v = vec![[0.0, 0.0, f64::NAN], [1.0, 0.0, 0.0], [2.0, 1.0, 0.0]];
        assert!(Piece::from_mesh("m", &v, &[[0, 1, 2]], Iso::identity()).is_err());
    }
}
