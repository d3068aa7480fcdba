//! Solids and pieces: the primitive shapes, a solid placed in a body frame, and the convex hull
//! around a body's pieces.

use super::climb::Climber;
use super::mesh::{piece_from_component, CleanMesh};
use super::{Iso, MeshSolid, P3, V3};
use crate::error::{CoreError, Result};
use nalgebra::UnitQuaternion;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, Shape, SupportMap};
use std::f64::consts::FRAC_PI_2;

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
    /// For a convex solid of many vertices, its support points by hill climbing (GJK's inner
    /// loop; see `climb`).
    climber: Option<Box<Climber>>,
    /// A convex solid's face planes (outward normal, offset) in its own frame, each offset the
    /// solid's support value along the normal: a supporting plane even where parry's faces are
    /// not the points' hull (nearly flat point sets), so a point beyond one is outside.
    pub planes: Vec<(V3, f64)>,
}

impl Piece {
    pub(super) fn new(solid: Solid, pose: Iso, interior: P3, reach: f64) -> Self {
        let aabb = solid.shape().compute_aabb(&pose);
        let local = solid.shape().compute_local_aabb();
        let sphere_centre = local.center();
        let sphere_radius = local.half_extents().norm();
        let (climber, planes) = match &solid {
            Solid::Convex(c) => {
                let climber = Climber::for_polyhedron(c).map(Box::new);
                let support = |n: &V3| match &climber {
                    Some(k) => k.local_support_point(n).coords.dot(n),
                    None => c.points().iter().map(|p| p.coords.dot(n)).fold(f64::NEG_INFINITY, f64::max),
                };
                let planes = c.faces().iter().map(|f| (f.normal.into_inner(), support(&f.normal))).collect();
                (climber, planes)
            }
            _ => (None, Vec::new()),
        };
        Piece { solid, pose, aabb, interior, reach, sphere_centre, sphere_radius, box_half: local.half_extents(), climber, planes }
    }

    /// The solid as GJK sees it, when it is convex: the climber of a large convex solid, else
    /// parry's own support map (None for meshes).
    #[inline]
    pub fn support_map(&self) -> Option<&dyn SupportMap> {
        match &self.climber {
            Some(c) => Some(&**c),
            None => self.solid.shape().as_support_map(),
        }
    }

    /// Does GJK gain from asking this piece through `support_map` rather than parry's query
    /// dispatch (which has closed forms for balls and boxes)?
    #[inline]
    pub fn climbs(&self) -> bool {
        self.climber.is_some()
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
    hull_of(&pieces.iter().collect::<Vec<_>>())
}

/// The convex hull of some pieces, as one convex piece in their body frame (None when the
/// points are degenerate).
pub fn hull_of(pieces: &[&Piece]) -> Option<Piece> {
    let pts: Vec<P3> = pieces.iter().flat_map(|p| hull_points(p)).collect();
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

pub(super) fn centroid(v: &[P3]) -> P3 {
    let s: V3 = v.iter().map(|p| p.coords).sum();
    P3::from(s / v.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_runs_along_z() {
        let c = Piece::cylinder(0.5, 2.0, Iso::identity()).unwrap();
        assert!((c.aabb.maxs.z - 2.0).abs() < 1e-9);
        assert!((c.aabb.maxs.x - 0.5).abs() < 1e-9);
    }
}
