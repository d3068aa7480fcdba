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
pub mod cover;
pub mod spheres;

use crate::cache::{Cache, Reader, Writer};
use crate::error::{CoreError, Result};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::query::{QueryDispatcher, Ray, RayCast};
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, Shape, TriMesh};
use std::collections::HashMap;
use std::f64::consts::FRAC_PI_2;

pub type Iso = Isometry3<f64>;
pub type P3 = Point3<f64>;
pub type V3 = Vector3<f64>;

/// A solid shape in its own frame.
pub enum Solid {
    Cuboid(Cuboid),
    Ball(Ball),
    Cylinder(Cylinder),
    Capsule(Capsule),
    Convex(ConvexPolyhedron),
    Mesh(Box<MeshSolid>),
}

impl Solid {
    pub fn shape(&self) -> &dyn Shape {
        match self {
            Solid::Cuboid(s) => s,
            Solid::Ball(s) => s,
            Solid::Cylinder(s) => s,
            Solid::Capsule(s) => s,
            Solid::Convex(s) => s,
            Solid::Mesh(m) => &m.mesh,
        }
    }
    pub fn mesh(&self) -> Option<&MeshSolid> {
        match self {
            Solid::Mesh(m) => Some(m),
            _ => None,
        }
    }
}

/// One solid piece of a body, placed in the body frame.
pub struct Piece {
    pub solid: Solid,
    /// Pose of the solid in the body frame.
    pub pose: Iso,
    /// Bounding box in the body frame.
    pub aabb: Aabb,
    /// A point of the solid, in the solid's own frame (for containment tests).
    pub interior: P3,
    /// Largest distance from the body-frame origin to a point of the piece.
    pub reach: f64,
    /// Bounding sphere in the solid's own frame (a cheap early reject before GJK/SAT).
    pub sphere_centre: P3,
    pub sphere_radius: f64,
    /// Half extents of the solid's box in its own frame (centred at `sphere_centre`).
    pub box_half: V3,
}

impl Piece {
    fn new(solid: Solid, pose: Iso, interior: P3, reach: f64) -> Self {
        let aabb = solid.shape().compute_aabb(&pose);
        let local = solid.shape().compute_local_aabb();
        let sphere_centre = local.center();
        let sphere_radius = local.half_extents().norm();
        Piece { solid, pose, aabb, interior, reach, sphere_centre, sphere_radius, box_half: local.half_extents() }
    }

    pub fn cuboid(half_extents: V3, pose: Iso) -> Result<Self> {
        check_dims("box.half_extents", half_extents.as_slice())?;
        let reach = Aabb::new((-half_extents).into(), half_extents.into()).vertices().iter().map(|p| (pose * p).coords.norm()).fold(0.0, f64::max);
        Ok(Self::new(Solid::Cuboid(Cuboid::new(half_extents)), pose, P3::origin(), reach))
    }

    pub fn ball(radius: f64, pose: Iso) -> Result<Self> {
        check_dims("sphere.radius", &[radius])?;
        let reach = pose.translation.vector.norm() + radius;
        Ok(Self::new(Solid::Ball(Ball::new(radius)), pose, P3::origin(), reach))
    }

    /// Cylinder of the given radius and half height along the local z axis (URDF convention).
    pub fn cylinder(radius: f64, half_height: f64, pose: Iso) -> Result<Self> {
        check_dims("cylinder", &[radius, half_height])?;
        // parry's cylinders run along y: turn y onto z.
        let pose = pose * UnitQuaternion::from_axis_angle(&V3::x_axis(), FRAC_PI_2);
        let reach = Aabb::new(P3::new(-radius, -half_height, -radius), P3::new(radius, half_height, radius))
            .vertices()
            .iter()
            .map(|p| (pose * p).coords.norm())
            .fold(0.0, f64::max);
        Ok(Self::new(Solid::Cylinder(Cylinder::new(half_height, radius)), pose, P3::origin(), reach))
    }

    /// Capsule of the given radius whose segment runs along local z, from -half_height to +half_height.
    pub fn capsule(radius: f64, half_height: f64, pose: Iso) -> Result<Self> {
        check_dims("capsule", &[radius])?;
        if !(half_height.is_finite() && half_height >= 0.0) {
            return Err(CoreError::scene("capsule.half_height", half_height, "must be finite and >= 0"));
        }
        let a = P3::new(0.0, 0.0, -half_height);
        let b = P3::new(0.0, 0.0, half_height);
        let reach = (pose * a).coords.norm().max((pose * b).coords.norm()) + radius;
        Ok(Self::new(Solid::Capsule(Capsule::new(a, b, radius)), pose, P3::origin(), reach))
    }

    /// Pieces of a triangle mesh given in the body frame after `pose`.
    pub fn from_mesh(field: &str, vertices: &[[f64; 3]], faces: &[[u32; 3]], pose: Iso) -> Result<Vec<Self>> {
        let cleaned = CleanMesh::new(field, vertices, faces)?;
        let mut pieces = Vec::new();
        for comp in cleaned.components() {
            pieces.push(piece_from_component(field, &comp, pose)?);
        }
        Ok(pieces)
    }
}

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

/// Points (in the body frame) whose convex hull contains the piece.
fn hull_points(p: &Piece) -> Vec<P3> {
    match &p.solid {
        Solid::Convex(c) => c.points().iter().map(|v| p.pose * v).collect(),
        Solid::Mesh(m) => m.mesh.vertices().iter().map(|v| p.pose * v).collect(),
        _ => p.solid.shape().compute_local_aabb().vertices().iter().map(|v| p.pose * v).collect(),
    }
}

/// A convex piece containing all of `pieces` (None for a single convex piece: nothing to gain).
/// Used as a sound early reject: what misses the hull misses every piece inside it.
pub fn enclosing_hull(pieces: &[Piece]) -> Option<Piece> {
    let worth_it = pieces.len() > 1 || pieces.iter().any(|p| p.solid.mesh().is_some());
    if !worth_it {
        return None;
    }
    let pts: Vec<P3> = pieces.iter().flat_map(hull_points).collect();
    let hull = ConvexPolyhedron::from_convex_hull(&pts)?;
    let reach = pts.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
    let c = centroid(&pts);
    Some(Piece::new(Solid::Convex(hull), Iso::identity(), c, reach))
}

fn check_dims(field: &str, v: &[f64]) -> Result<()> {
    for &x in v {
        if !(x.is_finite() && x > 0.0) {
            return Err(CoreError::scene(field, format!("{v:?}"), "dimensions must be finite and > 0"));
        }
    }
    Ok(())
}

/// A mesh after welding and dropping degenerate triangles.
struct CleanMesh {
    vertices: Vec<P3>,
    faces: Vec<[u32; 3]>,
}

/// One connected component, with its own compact vertex list.
struct Component {
    vertices: Vec<P3>,
    faces: Vec<[u32; 3]>,
}

impl CleanMesh {
    fn new(field: &str, vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> Result<Self> {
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
        let faces: Vec<[u32; 3]> = faces
            .iter()
            .map(|f| [remap[f[0] as usize], remap[f[1] as usize], remap[f[2] as usize]])
            .filter(|f| {
                let (a, b, c) = (welded[f[0] as usize], welded[f[1] as usize], welded[f[2] as usize]);
                (b - a).cross(&(c - a)).norm_squared() > min_area2
            })
            .collect();
        if faces.is_empty() {
            return Err(CoreError::scene(field, format!("{} triangles", vertices.len()), "mesh is degenerate: every triangle has zero area"));
        }
        Ok(CleanMesh { vertices: welded, faces })
    }

    fn components(&self) -> Vec<Component> {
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

fn piece_from_component(field: &str, comp: &Component, pose: Iso) -> Result<Piece> {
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

fn centroid(v: &[P3]) -> P3 {
    let s: V3 = v.iter().map(|p| p.coords).sum();
    P3::from(s / v.len() as f64)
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
    fn new(field: &str, vertices: Vec<P3>, faces: Vec<[u32; 3]>) -> Result<Self> {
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

/// Does piece `a` at world pose `pa` overlap piece `b` at `pb`, as solids?
/// Separating-axis test of two boxes (Gottschalk's OBB test, as in RAPID): B is placed in A's
/// frame by `pos12`. Returns true when some axis separates them by more than `margin` (for the
/// nine edge-edge axes, the margin is scaled by the axis length so that the test stays a sound
/// lower bound on the distance). Touching boxes are not separated.
#[inline]
pub fn boxes_separated(a: &V3, b: &V3, pos12: &Iso, margin: f64) -> bool {
    let rot = pos12.rotation.to_rotation_matrix();
    let r = rot.matrix();
    let t = pos12.translation.vector;
    let mut ar = [[0.0f64; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            ar[i][j] = r[(i, j)].abs() + 1e-12;
        }
    }
    let rr = |i: usize, j: usize| r[(i, j)];
    for i in 0..3 {
        let rb = b[0] * ar[i][0] + b[1] * ar[i][1] + b[2] * ar[i][2];
        if t[i].abs() > a[i] + rb + margin {
            return true;
        }
    }
    for j in 0..3 {
        let ra = a[0] * ar[0][j] + a[1] * ar[1][j] + a[2] * ar[2][j];
        let tj = t[0] * rr(0, j) + t[1] * rr(1, j) + t[2] * rr(2, j);
        if tj.abs() > ra + b[j] + margin {
            return true;
        }
    }
    // Axes A_i x B_j; |A_i x B_j| = sqrt(1 - R_ij^2).
    for i in 0..3 {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        for j in 0..3 {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            let ra = a[i1] * ar[i2][j] + a[i2] * ar[i1][j];
            let rb = b[j1] * ar[i][j2] + b[j2] * ar[i][j1];
            let tl = t[i2] * rr(i1, j) - t[i1] * rr(i2, j);
            let len = if margin > 0.0 { (1.0 - rr(i, j) * rr(i, j)).max(0.0).sqrt() } else { 0.0 };
            if tl.abs() > ra + rb + margin * len {
                return true;
            }
        }
    }
    false
}

#[inline]
pub fn pieces_intersect(a: &Piece, pa: &Iso, b: &Piece, pb: &Iso) -> bool {
    let ca = pa * a.sphere_centre;
    let cb = pb * b.sphere_centre;
    let r = a.sphere_radius + b.sphere_radius;
    if (ca - cb).norm_squared() > r * r {
        return false;
    }
    let pos12 = pa.inv_mul(pb);
    if let (Solid::Cuboid(ca), Solid::Cuboid(cb)) = (&a.solid, &b.solid) {
        return !boxes_separated(&ca.half_extents, &cb.half_extents, &pos12, 0.0);
    }
    if boxes_apart(a, pa, b, pb, 0.0) {
        return false;
    }
    if surfaces_intersect(a, b, &pos12) {
        return true;
    }
    one_inside_other(a, b, &pos12)
}

/// Are the solids' own bounding boxes (oriented with the solids) more than `margin` apart? A
/// separating-axis test that rules out most near pairs of cylinders, capsules, convex and mesh
/// pieces before GJK: what is outside a box containing a solid is outside the solid.
#[inline]
fn boxes_apart(a: &Piece, pa: &Iso, b: &Piece, pb: &Iso, margin: f64) -> bool {
    let oa = pa * Translation3::from(a.sphere_centre.coords);
    let ob = pb * Translation3::from(b.sphere_centre.coords);
    boxes_separated(&a.box_half, &b.box_half, &oa.inv_mul(&ob), margin)
}

/// parry walks the bounding-volume tree of the first composite shape and prunes it with the
/// second shape's box: give it the shape with the larger box first, so that a small link meets
/// only the few triangles of a large mesh near it.
#[inline]
fn surfaces_intersect(a: &Piece, b: &Piece, pos12: &Iso) -> bool {
    let d = parry3d_f64::query::DefaultQueryDispatcher;
    let a_larger = a.sphere_radius >= b.sphere_radius;
    let result = if a_larger || (a.solid.mesh().is_none() && b.solid.mesh().is_none()) {
        d.intersection_test(pos12, a.solid.shape(), b.solid.shape())
    } else {
        d.intersection_test(&pos12.inverse(), b.solid.shape(), a.solid.shape())
    };
    result.unwrap_or(true)
}

/// Surfaces are apart: the pieces overlap only if one lies wholly inside a hollow mesh.
fn one_inside_other(a: &Piece, b: &Piece, pos12: &Iso) -> bool {
    if let Some(mb) = b.solid.mesh() {
        // a's interior point, expressed in b's frame.
        let p = pos12.inverse_transform_point(&a.interior);
        if mb.contains(&p) {
            return true;
        }
    }
    if let Some(ma) = a.solid.mesh() {
        let p = pos12 * b.interior;
        if ma.contains(&p) {
            return true;
        }
    }
    false
}

/// Is the solid a box or a cylinder (whose oriented bounding box is tight or nearly so)?
fn box_like(p: &Piece) -> bool {
    matches!(p.solid, Solid::Cuboid(_) | Solid::Cylinder(_))
}

/// Are the two pieces separated by more than `margin` (as solids)? False when it cannot be
/// shown cheaply: callers use it to prove clearance, never to find contact.
pub fn pieces_separated_by(a: &Piece, pa: &Iso, b: &Piece, pb: &Iso, margin: f64) -> bool {
    use parry3d_f64::query::ClosestPoints;
    let ca = pa * a.sphere_centre;
    let cb = pb * b.sphere_centre;
    let r = a.sphere_radius + b.sphere_radius + margin;
    if (ca - cb).norm_squared() > r * r {
        return true;
    }
    // A point of each solid within the margin of each other: no test can prove more. An
    // interval proof at a coarse level (a margin of a metre, say) meets this for most pairs,
    // and would otherwise pay GJK to learn it.
    if (pa * a.interior - pb * b.interior).norm_squared() <= margin * margin {
        return false;
    }
    if let (Solid::Cuboid(ba), Solid::Cuboid(bb)) = (&a.solid, &b.solid) {
        // Separating axes with a gap above the margin prove the distance exceeds it; without
        // one the pair is reported near (at worst a factor sqrt(3) pessimistic, at corners),
        // which costs an interval proof one more bisection level, not GJK at every level.
        return boxes_separated(&ba.half_extents, &bb.half_extents, &pa.inv_mul(pb), margin);
    }
    if boxes_apart(a, pa, b, pb, margin) {
        return true;
    }
    if margin > a.sphere_radius.min(b.sphere_radius) && box_like(a) && box_like(b) {
        // A margin larger than the smaller piece (a coarse interval proof): the oriented boxes
        // of boxes and cylinders are their solids or close to them (at most 0.41 of a
        // cylinder's radius off, at its rims), so GJK rarely proves what they could not, and
        // paying it at every coarse level cost more than the extra bisection level it saves.
        // Finer levels, with smaller margins, run GJK as before: a clearance that would have
        // proven the coarse interval proves its halves, so no verdict changes, in either mode.
        return false;
    }
    match parry3d_f64::query::closest_points(pa, a.solid.shape(), pb, b.solid.shape(), margin) {
        Ok(ClosestPoints::Disjoint) => !one_inside_other(a, b, &pa.inv_mul(pb)),
        Ok(_) => false,
        Err(_) => false,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn cube_mesh(half: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let h = half;
        let v = vec![[-h, -h, -h], [h, -h, -h], [h, h, -h], [-h, h, -h], [-h, -h, h], [h, -h, h], [h, h, h], [-h, h, h]];
        let f = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]];
        (v, f)
    }

    /// An L-shaped prism (non-convex), closed: legs 4 x 1, height 1.
    fn l_prism() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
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

    #[test]
    fn box_mesh_becomes_a_cuboid() {
        let (v, f) = cube_mesh(1.0);
        let pieces = Piece::from_mesh("m", &v, &f, Iso::identity()).unwrap();
        assert_eq!(pieces.len(), 1);
        assert!(matches!(pieces[0].solid, Solid::Cuboid(_)));
    }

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

    #[test]
    fn small_box_inside_hollow_mesh_collides() {
        let (v, f) = l_prism();
        let obstacle = Piece::from_mesh("m", &v, &f, Iso::identity()).unwrap().remove(0);
        let link = Piece::cuboid(V3::new(0.1, 0.1, 0.1), Iso::identity()).unwrap();
        let inside = Iso::translation(0.5, 2.0, 0.5);
        let outside = Iso::translation(2.5, 2.5, 0.5);
        assert!(pieces_intersect(&link, &inside, &obstacle, &Iso::identity()));
        assert!(!pieces_intersect(&link, &outside, &obstacle, &Iso::identity()));
        assert!(!pieces_separated_by(&link, &inside, &obstacle, &Iso::identity(), 0.01));
    }

    #[test]
    fn mesh_inside_a_large_link_collides() {
        let (v, f) = l_prism();
        let small: Vec<[f64; 3]> = v.iter().map(|p| [p[0] * 0.1, p[1] * 0.1, p[2] * 0.1]).collect();
        let obstacle = Piece::from_mesh("m", &small, &f, Iso::identity()).unwrap().remove(0);
        let (cv, cf) = l_prism();
        let big: Vec<[f64; 3]> = cv.iter().map(|p| [p[0] * 10.0 - 5.0, p[1] * 10.0 - 5.0, p[2] * 10.0 - 5.0]).collect();
        let link = Piece::from_mesh("link", &big, &cf, Iso::identity()).unwrap().remove(0);
        // The small L sits deep inside the big L's first arm.
        let pose = Iso::translation(-4.0, -4.0, -4.6);
        assert!(pieces_intersect(&link, &Iso::identity(), &obstacle, &pose));
    }

    #[test]
    fn separated_by_margin() {
        let a = Piece::cuboid(V3::new(1.0, 1.0, 1.0), Iso::identity()).unwrap();
        let b = Piece::ball(1.0, Iso::identity()).unwrap();
        let pb = Iso::translation(2.5, 0.0, 0.0);
        assert!(pieces_separated_by(&a, &Iso::identity(), &b, &pb, 0.4));
        assert!(!pieces_separated_by(&a, &Iso::identity(), &b, &pb, 0.6));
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

    /// The hand-written box test agrees with parry's general one on random box pairs, and its
    /// margin form never claims a separation larger than the true distance.
    #[test]
    fn box_test_matches_parry() {
        use crate::rng::Rng;
        use parry3d_f64::query;
        let mut rng = Rng::new(8, 8);
        let mut hits = 0;
        for _ in 0..20_000 {
            let ha = V3::new(rng.range(0.1, 2.0), rng.range(0.1, 2.0), rng.range(0.1, 2.0));
            let hb = V3::new(rng.range(0.1, 2.0), rng.range(0.1, 2.0), rng.range(0.1, 2.0));
            let pos = Iso::new(
                V3::new(rng.range(-4.0, 4.0), rng.range(-4.0, 4.0), rng.range(-4.0, 4.0)),
                V3::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)),
            );
            let (ca, cb) = (Cuboid::new(ha), Cuboid::new(hb));
            let parry_hit = query::intersection_test(&Iso::identity(), &ca, &pos, &cb).unwrap();
            assert_eq!(!boxes_separated(&ha, &hb, &pos, 0.0), parry_hit);
            hits += parry_hit as usize;
            let margin = rng.range(0.0, 1.0);
            if boxes_separated(&ha, &hb, &pos, margin) {
                let d = query::distance(&Iso::identity(), &ca, &pos, &cb).unwrap();
                assert!(d > margin - 1e-9, "claimed separation {margin} but distance is {d}");
            }
        }
        assert!(hits > 1000);
    }

    #[test]
    fn cylinder_runs_along_z() {
        let c = Piece::cylinder(0.5, 2.0, Iso::identity()).unwrap();
        assert!((c.aabb.maxs.z - 2.0).abs() < 1e-9);
        assert!((c.aabb.maxs.x - 0.5).abs() < 1e-9);
    }
}
