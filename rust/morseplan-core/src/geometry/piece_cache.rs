//! Pieces as the on-disk cache (`crate::cache`) stores them: a mesh's convex pieces, and the
//! bytes that describe a piece.

use super::piece::centroid;
use super::{Iso, MeshModel, Piece, Solid, P3, V3};
use crate::cache::{Cache, Reader, Writer};
use crate::error::{CoreError, Result};
use nalgebra::{Translation3, UnitQuaternion};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::shape::{ConvexPolyhedron, Cuboid};

impl Piece {
    /// `from_mesh_with`, its convex pieces read from `cache` when an earlier load computed
    /// them for the same mesh and model (computed and stored otherwise). Pieces are computed in
    /// the mesh's own frame and placed by `pose` through the cache's encoding whether the cache
    /// is on or off, hit or missed, so all four give the same pieces bit for bit. A mesh kept
    /// exact (the exact model, or a flat component) is not cached.
    pub fn from_mesh_cached(field: &str, vertices: &[[f64; 3]], faces: &[[u32; 3]], pose: Iso, model: MeshModel, cache: &Cache) -> Result<(Vec<Self>, f64)> {
        let MeshModel::Convex { tolerance } = model else { return Self::from_mesh_with(field, vertices, faces, pose, model) };
        let mut key = Writer(Vec::with_capacity(8 + 24 * vertices.len() + 12 * faces.len()));
        key.f64(tolerance);
        key.u32(vertices.len() as u32);
        vertices.iter().flatten().for_each(|&x| key.f64(x));
        key.u32(faces.len() as u32);
        faces.iter().flatten().for_each(|&i| key.u32(i));
        if let Some(pieces) = cache.dir.as_ref().and_then(|_| cache.get("mesh", &key.0)).and_then(|v| decode_pieces(&v, pose)) {
            return Ok(pieces);
        }
        let (local, excess) = Self::from_mesh_with(field, vertices, faces, Iso::identity(), model)?;
        let Some(value) = encode_pieces(&local, excess) else { return Self::from_mesh_with(field, vertices, faces, pose, model) };
        let placed =
            decode_pieces(&value, pose).ok_or_else(|| CoreError::robot(field, "mesh", "its convex pieces could not be encoded (a degenerate hull)"))?;
        cache.put("mesh", &key.0, &value);
        Ok(placed)
    }

    /// Bytes that say what this piece is and where (a cache key of what is computed from it).
    pub fn describe(&self, w: &mut Vec<u8>) {
        let mut out = Writer(std::mem::take(w));
        write_pose(&mut out, &self.pose);
        match &self.solid {
            Solid::Cuboid(c) => {
                out.u32(0);
                out.f64s(c.half_extents.as_slice());
            }
            Solid::Ball(b) => {
                out.u32(1);
                out.f64(b.radius);
            }
            Solid::Cylinder(c) => {
                out.u32(2);
                out.f64s(&[c.radius, c.half_height]);
            }
            Solid::Capsule(c) => {
                out.u32(3);
                out.f64s(&[c.segment.a.x, c.segment.a.y, c.segment.a.z, c.segment.b.x, c.segment.b.y, c.segment.b.z, c.radius]);
            }
            Solid::Convex(h) => {
                out.u32(4);
                out.f64s(&h.points().iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>());
            }
            Solid::Mesh(m) => {
                out.u32(5);
                out.f64s(&m.mesh.vertices().iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>());
                out.u32(m.mesh.indices().len() as u32);
                m.mesh.indices().iter().flatten().for_each(|&i| out.u32(i));
            }
        }
        *w = out.0;
    }
}

/// The convex pieces of a mesh (in its own frame) and their excess, as the cache stores them:
/// boxes by their pose and half extents, convex pieces by their pose and hull points (None
/// when a piece is of another kind).
fn encode_pieces(pieces: &[Piece], excess: f64) -> Option<Vec<u8>> {
    let mut w = Writer(Vec::new());
    w.f64(excess);
    w.u32(pieces.len() as u32);
    for p in pieces {
        write_pose(&mut w, &p.pose);
        match &p.solid {
            Solid::Cuboid(c) => {
                w.u32(0);
                w.f64s(c.half_extents.as_slice());
            }
            Solid::Convex(h) => {
                w.u32(1);
                w.f64s(&h.points().iter().flat_map(|q| [q.x, q.y, q.z]).collect::<Vec<_>>());
            }
            _ => return None,
        }
    }
    Some(w.0)
}

/// A pose as the cache writes it: translation, then the rotation's quaternion (i, j, k, w).
fn write_pose(w: &mut Writer, pose: &Iso) {
    let (t, r) = (pose.translation.vector, pose.rotation.coords);
    w.f64s(&[t.x, t.y, t.z, r.x, r.y, r.z, r.w]);
}

/// `encode_pieces`' pieces placed by `pose` (None: not a sound encoding).
fn decode_pieces(bytes: &[u8], pose: Iso) -> Option<(Vec<Piece>, f64)> {
    let mut r = Reader(bytes);
    let excess = r.f64()?;
    let n = r.u32()? as usize;
    let mut pieces = Vec::with_capacity(n.min(4096));
    for _ in 0..n {
        let p = r.f64s()?;
        let [x, y, z, i, j, k, w] = p[..] else { return None };
        let local = Iso::from_parts(Translation3::new(x, y, z), UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, i, j, k)));
        let placed = pose * local;
        let (solid, points, interior) = match r.u32()? {
            0 => {
                let h = r.f64s()?;
                let [hx, hy, hz] = h[..] else { return None };
                let half = V3::new(hx, hy, hz);
                let corners = Aabb::new((-half).into(), half.into()).vertices().to_vec();
                (Solid::Cuboid(Cuboid::new(half)), corners, P3::origin())
            }
            1 => {
                let flat = r.f64s()?;
                let points: Vec<P3> = flat.chunks_exact(3).map(|c| P3::new(c[0], c[1], c[2])).collect();
                let hull = ConvexPolyhedron::from_convex_hull(&points)?;
                let c = centroid(&points);
                (Solid::Convex(hull), points, c)
            }
            _ => return None,
        };
        if points.is_empty() || points.iter().any(|q| !q.coords.iter().all(|x| x.is_finite())) {
            return None;
        }
        let reach = points.iter().map(|q| (placed * q).coords.norm()).fold(0.0, f64::max);
        pieces.push(Piece::new(solid, placed, interior, reach));
    }
    r.is_empty().then_some((pieces, excess))
}
