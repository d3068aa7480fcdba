//! Mesh models: a non-convex mesh kept exact, or turned into convex pieces containing it (its
//! hull or a convex decomposition).

use super::mesh::{piece_from_component, CleanMesh, Component};
use super::piece::centroid;
use super::{Iso, MeshSolid, Piece, Solid, P3};
use crate::error::Result;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::shape::ConvexPolyhedron;

/// How a non-convex mesh component becomes pieces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MeshModel {
    /// The mesh itself, solid (exact; slow to test).
    Exact,
    /// Convex pieces containing the mesh surface: its convex hull when that reaches at most
    /// `tolerance` past the mesh, else an approximate convex decomposition (parry's V-HACD, the
    /// hulls of the mesh's triangles clipped to each part's voxels: together they contain
    /// every triangle). Conservative: what misses the pieces misses the mesh.
    Convex { tolerance: f64 },
}

impl Piece {
    /// Pieces of a triangle mesh under `model` (see `MeshModel`), with the largest distance
    /// from a point of the pieces to the mesh (0 for the exact model), sampled on the pieces'
    /// faces.
    pub fn from_mesh_with(field: &str, vertices: &[[f64; 3]], faces: &[[u32; 3]], pose: Iso, model: MeshModel) -> Result<(Vec<Self>, f64)> {
        let MeshModel::Convex { tolerance } = model else { return Ok((Self::from_mesh(field, vertices, faces, pose)?, 0.0)) };
        crate::error::require_positive("mesh_tolerance", tolerance)?;
        let cleaned = CleanMesh::new(field, vertices, faces)?;
        let mut pieces = Vec::new();
        let mut excess = 0.0f64;
        for comp in cleaned.components() {
            let exact = piece_from_component(field, &comp, pose)?;
            let Solid::Mesh(mesh) = &exact.solid else {
                pieces.push(exact);
                continue;
            };
            let hull = ConvexPolyhedron::from_convex_hull(&comp.vertices);
            let hull_excess = hull.as_ref().map_or(f64::INFINITY, |h| hull_reach(std::slice::from_ref(h), mesh));
            let (parts, e) = if hull_excess <= tolerance {
                (hull.into_iter().collect(), hull_excess)
            } else {
                let parts = decompose(&comp, tolerance);
                let e = hull_reach(&parts, mesh);
                // A decomposition that does worse than the hull (tiny or degenerate meshes) is
                // not worth its pieces.
                if parts.is_empty() || e >= hull_excess {
                    (hull.into_iter().collect(), hull_excess)
                } else {
                    (parts, e)
                }
            };
            if parts.is_empty() {
                pieces.push(exact); // flat: no volume to take the hull of
                continue;
            }
            excess = excess.max(e);
            for h in parts {
                let c = centroid(h.points());
                let reach = h.points().iter().map(|p| (pose * p).coords.norm()).fold(0.0, f64::max);
                pieces.push(Piece::new(Solid::Convex(h), pose, c, reach));
            }
        }
        Ok((drop_nested(pieces), excess))
    }
}

/// Convex pieces that lie inside another convex piece of the same mesh (a screw head inside a
/// housing's hull) add nothing to the solid and cost a test each: drop them.
fn drop_nested(mut pieces: Vec<Piece>) -> Vec<Piece> {
    let volume = |p: &Piece| p.box_half.x * p.box_half.y * p.box_half.z;
    pieces.sort_by(|a, b| volume(b).total_cmp(&volume(a)));
    let mut kept: Vec<Piece> = Vec::with_capacity(pieces.len());
    for p in pieces {
        let Solid::Convex(c) = &p.solid else {
            kept.push(p);
            continue;
        };
        let inside = |k: &Piece| -> bool {
            let Solid::Convex(h) = &k.solid else { return false };
            let to_k = k.pose.inverse() * p.pose;
            let tol = 1e-9 * (k.box_half.norm() + 1e-300);
            c.points().iter().all(|v| {
                let q = to_k * v;
                h.faces().iter().all(|f| {
                    let n = f.normal.into_inner();
                    let on = h.points()[h.vertices_adj_to_face()[f.first_vertex_or_edge as usize] as usize];
                    n.dot(&(q - on)) <= tol
                })
            })
        };
        if !kept.iter().any(inside) {
            kept.push(p);
        }
    }
    kept
}

/// V-HACD of one component: at most 16 parts, voxels of half the tolerance (24 to 64 along its
/// longest side).
fn decompose(comp: &Component, tolerance: f64) -> Vec<ConvexPolyhedron> {
    use parry3d_f64::transformation::vhacd::{VHACDParameters, VHACD};
    let ext = Aabb::from_points(comp.vertices.iter().copied()).extents().max();
    let resolution = ((ext / (0.5 * tolerance)).ceil() as u32).clamp(24, 64);
    let params = VHACDParameters { resolution, concavity: 0.002, max_convex_hulls: 16, ..Default::default() };
    let d = VHACD::decompose(&params, &comp.vertices, &comp.faces, true);
    d.compute_exact_convex_hulls(&comp.vertices, &comp.faces).into_iter().filter_map(|(v, _)| ConvexPolyhedron::from_convex_hull(&v)).collect()
}

/// Largest distance from a point of the hulls' faces to the mesh (0 inside it), sampled at the
/// faces' vertices, edge midpoints, centroids and the points between.
fn hull_reach(hulls: &[ConvexPolyhedron], mesh: &MeshSolid) -> f64 {
    use parry3d_f64::query::PointQuery;
    let dist = |p: &P3| if mesh.contains(p) { 0.0 } else { mesh.mesh.distance_to_local_point(p, false) };
    let mut worst = 0.0f64;
    for h in hulls {
        let (v, t) = h.to_trimesh();
        for tri in &t {
            let (a, b, c) = (v[tri[0] as usize], v[tri[1] as usize], v[tri[2] as usize]);
            for (wa, wb) in [(1.0, 0.0), (0.5, 0.5), (0.5, 0.0), (0.0, 0.5), (1.0 / 3.0, 1.0 / 3.0), (0.25, 0.25), (0.5, 0.25), (0.25, 0.5)] {
                let p = P3::from(a.coords * wa + b.coords * wb + c.coords * (1.0 - wa - wb));
                worst = worst.max(dist(&p));
            }
        }
    }
    worst
}
