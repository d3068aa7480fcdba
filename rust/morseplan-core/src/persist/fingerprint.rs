//! Fingerprints: a 64-bit XXH64 digest of everything about a static world, a robot or a
//! configuration space that decides which roadmap is valid for it. A saved roadmap records the
//! three fingerprints of what it was built for, and loading refuses it for anything else.
//!
//! Hashed: every shape parameter (box half extents, radii, heights, capsule segments, convex
//! hull points, mesh vertices and triangles), every pose, the world bounds, the owner of every
//! piece; the robot's base kind and pose, its links' pieces, every joint (tree, kind, origin,
//! axis, post transform, limits) and the self-collision pairs; the space's DOF kinds, bounds,
//! metric weights and resolution. Not hashed: names (renaming an obstacle or a link changes no
//! motion) and what is derived from the above (boxes, hulls, displacement bounds).

use super::hash::Xxh64;
use crate::collision::World;
use crate::geometry::{Iso, Piece, Solid};
use crate::robot::{BaseKind, JointKind, RobotModel};
use crate::space::{ConfigSpace, DofKind};
use parry3d_f64::bounding_volume::Aabb;

fn pose(h: &mut Xxh64, p: &Iso) {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    for x in [t.x, t.y, t.z, q.w, q.i, q.j, q.k] {
        h.f64(x);
    }
}

fn aabb(h: &mut Xxh64, b: &Aabb) {
    for x in [b.mins.x, b.mins.y, b.mins.z, b.maxs.x, b.maxs.y, b.maxs.z] {
        h.f64(x);
    }
}

fn solid(h: &mut Xxh64, s: &Solid) {
    match s {
        Solid::Cuboid(c) => {
            h.u8(1);
            h.f64s(c.half_extents.as_slice());
        }
        Solid::Ball(b) => {
            h.u8(2);
            h.f64(b.radius);
        }
        Solid::Cylinder(c) => {
            h.u8(3);
            h.f64(c.half_height);
            h.f64(c.radius);
        }
        Solid::Capsule(c) => {
            h.u8(4);
            h.f64s(c.segment.a.coords.as_slice());
            h.f64s(c.segment.b.coords.as_slice());
            h.f64(c.radius);
        }
        Solid::Convex(c) => {
            h.u8(5);
            h.u64(c.points().len() as u64);
            for p in c.points() {
                h.f64s(p.coords.as_slice());
            }
        }
        Solid::Mesh(m) => {
            h.u8(6);
            h.u64(m.mesh.vertices().len() as u64);
            for p in m.mesh.vertices() {
                h.f64s(p.coords.as_slice());
            }
            h.u64(m.mesh.indices().len() as u64);
            for t in m.mesh.indices() {
                for &k in t {
                    h.u64(k as u64);
                }
            }
        }
    }
}

fn piece(h: &mut Xxh64, p: &Piece) {
    solid(h, &p.solid);
    pose(h, &p.pose);
}

impl World {
    /// Fingerprint of the static world: bounds, and every obstacle piece with its world pose.
    pub fn fingerprint(&self) -> u64 {
        let mut h = Xxh64::new();
        h.update(b"morseplan.world/1");
        aabb(&mut h, &self.bounds);
        self.hash_obstacles(&mut h);
        h.finish()
    }

    /// Fingerprint of the obstacles alone, whatever the bounds: the static scene that moving
    /// bodies and roadmaps must share (bodies may be drawn within other bounds of the same
    /// obstacles).
    pub fn obstacles_fingerprint(&self) -> u64 {
        let mut h = Xxh64::new();
        h.update(b"morseplan.obstacles/1");
        self.hash_obstacles(&mut h);
        h.finish()
    }

    fn hash_obstacles(&self, h: &mut Xxh64) {
        h.u64(self.pieces.len() as u64);
        for ((p, wp), &owner) in self.pieces.iter().zip(&self.poses).zip(&self.owner) {
            h.u64(owner as u64);
            piece(h, p);
            pose(h, wp);
        }
    }
}

fn base_code(b: BaseKind) -> u8 {
    match b {
        BaseKind::Fixed => 0,
        BaseKind::Planar2 => 1,
        BaseKind::Planar3 => 2,
        BaseKind::Free6 => 3,
    }
}

fn joint_code(k: JointKind) -> u8 {
    match k {
        JointKind::Revolute => 0,
        JointKind::Continuous => 1,
        JointKind::Prismatic => 2,
        JointKind::Fixed => 3,
    }
}

impl RobotModel {
    /// Fingerprint of the robot: base, link geometry, joints and limits, self-collision pairs.
    pub fn fingerprint(&self) -> u64 {
        let mut h = Xxh64::new();
        h.update(b"morseplan.robot/1");
        h.u8(base_code(self.base));
        pose(&mut h, &self.base_pose);
        h.u64(self.links.len() as u64);
        for l in &self.links {
            h.u64(l.pieces.len() as u64);
            for p in &l.pieces {
                piece(&mut h, p);
            }
        }
        h.u64(self.joints.len() as u64);
        for j in &self.joints {
            h.u64(j.parent as u64);
            h.u64(j.child as u64);
            h.u8(joint_code(j.kind));
            pose(&mut h, &j.origin);
            h.f64s(j.axis.as_slice());
            pose(&mut h, &j.post);
            h.f64(j.lower);
            h.f64(j.upper);
            match j.mimic {
                None => h.u8(0),
                Some(m) => {
                    h.u8(1);
                    h.u64(m.joint as u64);
                    h.f64(m.multiplier);
                    h.f64(m.offset);
                }
            }
        }
        h.u64(self.self_pairs.len() as u64);
        for &(a, b) in &self.self_pairs {
            h.u64(a as u64);
            h.u64(b as u64);
        }
        h.finish()
    }
}

/// The code of a DOF kind in fingerprints and roadmap files.
pub fn dof_code(k: DofKind) -> u8 {
    match k {
        DofKind::Linear => 0,
        DofKind::Angular { wrap: false } => 1,
        DofKind::Angular { wrap: true } => 2,
    }
}

impl ConfigSpace {
    /// Fingerprint of the configuration space: DOF kinds, bounds, weights, resolution.
    pub fn fingerprint(&self) -> u64 {
        let mut h = Xxh64::new();
        h.update(b"morseplan.space/1");
        h.u64(self.dof() as u64);
        for &k in &self.kinds {
            h.u8(dof_code(k));
        }
        for v in [&self.lower, &self.upper, &self.weights, &self.resolution] {
            h.f64s(v);
        }
        h.finish()
    }
}

#[cfg(test)]
mod tests {
    use crate::collision::tests::room_checker;
    use crate::collision::World;
    use crate::geometry::{Iso, Piece, V3};
    use crate::robot::tests::{box_link, four_link_chain};
    use crate::robot::{BaseKind, RobotModel};
    use nalgebra::Point3;
    use parry3d_f64::bounding_volume::Aabb;

    #[test]
    fn fingerprints_are_stable_and_see_every_change() {
        let c = room_checker();
        assert_eq!(c.world.fingerprint(), room_checker().world.fingerprint(), "same world, same fingerprint");
        assert_eq!(c.space.fingerprint(), c.space.clone().fingerprint());
        let mut s = c.space.clone();
        s.resolution[0] *= 1.0 + 1e-12;
        assert_ne!(s.fingerprint(), c.space.fingerprint(), "resolution is hashed");
        let mut s = c.space.clone();
        s.weights[2] = 2.0;
        assert_ne!(s.fingerprint(), c.space.fingerprint(), "weights are hashed");

        let a = four_link_chain();
        assert_eq!(a.fingerprint(), four_link_chain().fingerprint());
        let mut b = four_link_chain();
        b.joints[1].upper = 2.0 + 1e-9;
        assert_ne!(a.fingerprint(), b.fingerprint(), "joint limits are hashed");
        let mut b = four_link_chain();
        b.links[2].name = "renamed".into();
        assert_eq!(a.fingerprint(), b.fingerprint(), "names are not");
        let one = |hx: f64| {
            RobotModel::new("r", BaseKind::Planar3, Iso::identity(), vec![box_link("b", hx, 1.0, 1.0, V3::zeros())], vec![], &[]).unwrap().fingerprint()
        };
        assert_ne!(one(1.0), one(1.0 + 1e-9), "link geometry is hashed");
    }

    #[test]
    fn world_fingerprints_see_shapes_poses_and_bounds() {
        let world = |hy: f64, cy: f64, top: f64| {
            let bounds = Aabb::new(Point3::new(-10.0, -10.0, -1.0), Point3::new(10.0, top, 1.0));
            World::new(bounds, vec![("wall".into(), Iso::identity(), vec![Piece::cuboid(V3::new(0.5, hy, 1.0), Iso::translation(0.0, cy, 0.0)).unwrap()])])
                .fingerprint()
        };
        let a = world(4.0, 6.0, 10.0);
        assert_eq!(a, world(4.0, 6.0, 10.0));
        assert_ne!(a, world(4.0 + 1e-9, 6.0, 10.0), "a box's size");
        assert_ne!(a, world(4.0, 6.0 + 1e-9, 10.0), "a pose");
        assert_ne!(a, world(4.0, 6.0, 10.5), "the bounds");
    }
}
