//! Kinematic models and forward kinematics.
//!
//! Every robot is a tree of links. The root link is carried by a *base*: fixed in the world,
//! planar (x, y [, theta]) or free-flying (x, y, z, roll, pitch, yaw with
//! R = Rz(yaw) * Ry(pitch) * Rx(roll)). Every other link hangs from its parent by a joint:
//! child pose = parent pose * origin * motion(q) * post, where motion is a rotation about `axis`
//! (revolute, continuous) or a translation along it (prismatic). URDF joints use post = identity;
//! PMPL DH chains put the DH-to-child transform in `post`.
//!
//! DOF order: base DOFs first, then one DOF per movable joint in the order the joints were given.

mod displacement;
mod joint;
mod kinematics;
mod link;
mod mimic;
mod model;
mod self_clearance;
mod trig;

pub use joint::{BaseKind, Joint, JointKind};
pub use kinematics::JointKin;
pub use link::{default_cover_tolerance, Cover, Link, COVER_MAX_SPHERES};
pub use mimic::{Mimic, Source};
pub use model::{default_position_resolution, RobotModel, SphereModel, DEFAULT_ANGULAR_RESOLUTION};
pub use self_clearance::{exact_link_distance, PairTable, MAX_TABLE_DOFS};

/// Robots the tests of this crate share.
#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::{Iso, Piece, P3, V3};
    use crate::rng::Rng;
    use nalgebra::Unit;
    use parry3d_f64::bounding_volume::Aabb;

    pub fn box_link(name: &str, hx: f64, hy: f64, hz: f64, offset: V3) -> Link {
        Link::new(name, vec![Piece::cuboid(V3::new(hx, hy, hz), Iso::translation(offset.x, offset.y, offset.z)).unwrap()])
    }

    /// The paper's 4-link free-flying chain: 1.6 x 0.2 x 0.2 links, revolute about z.
    pub fn four_link_chain() -> RobotModel {
        let links = (0..4).map(|i| box_link(&format!("l{i}"), 0.8, 0.1, 0.1, V3::new(0.8, 0.0, 0.0))).collect();
        let joints = (0..3)
            .map(|i| Joint {
                name: format!("j{i}"),
                parent: i,
                child: i + 1,
                kind: JointKind::Revolute,
                origin: Iso::translation(1.6, 0.0, 0.0),
                axis: V3::z_axis(),
                post: Iso::identity(),
                lower: -2.0,
                upper: 2.0,
                mimic: None,
                locked: false,
            })
            .collect();
        RobotModel::new("chain", BaseKind::Free6, Iso::identity(), links, joints, &[]).unwrap()
    }

    /// A fixed-base arm with every kind of joint: revolute about z and about a tilted axis,
    /// prismatic, continuous, a fixed joint with a non-trivial origin, a DH-style `post`, and a
    /// mimic joint. Its links are spheres.
    pub fn sphere_arm() -> RobotModel {
        let ball = |x: f64, y: f64, z: f64, r: f64| Piece::ball(r, Iso::translation(x, y, z)).unwrap();
        let links = vec![
            Link::new("base", vec![ball(0.0, 0.0, 0.05, 0.08)]),
            Link::new("upper", vec![ball(0.0, 0.0, 0.1, 0.05), ball(0.0, 0.0, 0.3, 0.05)]),
            Link::new("fore", vec![ball(0.1, 0.0, 0.0, 0.04), ball(0.25, 0.0, 0.0, 0.04)]),
            Link::new("slider", vec![ball(0.0, 0.05, 0.0, 0.03)]),
            Link::new("wrist", vec![ball(0.0, 0.0, 0.05, 0.03)]),
            Link::new("finger_a", vec![ball(0.0, 0.02, 0.03, 0.01)]),
            Link::new("finger_b", vec![ball(0.0, -0.02, 0.03, 0.01)]),
        ];
        let j = |name: &str, parent, child, kind, origin: Iso, axis: V3, lower, upper| Joint {
            name: name.into(),
            parent,
            child,
            kind,
            origin,
            axis: Unit::new_normalize(axis),
            post: Iso::identity(),
            lower,
            upper,
            mimic: None,
            locked: false,
        };
        let mut joints = vec![
            j("shoulder", 0, 1, JointKind::Revolute, Iso::translation(0.0, 0.0, 0.1), V3::z(), -2.5, 2.5),
            j("elbow", 1, 2, JointKind::Revolute, Iso::new(V3::new(0.0, 0.0, 0.4), V3::new(0.3, -0.2, 0.1)), V3::new(0.2, 1.0, 0.1), -2.0, 2.0),
            j("slide", 2, 3, JointKind::Prismatic, Iso::translation(0.3, 0.0, 0.0), V3::x(), 0.0, 0.1),
            j("wrist", 3, 4, JointKind::Continuous, Iso::new(V3::new(0.05, 0.0, 0.0), V3::new(0.0, 1.2, 0.0)), V3::z(), 0.0, 0.0),
            j("finger_a", 4, 5, JointKind::Revolute, Iso::translation(0.0, 0.0, 0.08), V3::x(), -0.5, 0.5),
            j("finger_b", 4, 6, JointKind::Revolute, Iso::translation(0.0, 0.0, 0.08), V3::x(), -0.5, 0.5),
        ];
        joints[1].post = Iso::new(V3::new(0.02, 0.0, 0.01), V3::new(0.0, 0.0, 0.4));
        joints[5].mimic = Some(Mimic { joint: 4, multiplier: -1.0, offset: 0.1 });
        RobotModel::new("arm", BaseKind::Fixed, Iso::new(V3::new(0.1, 0.2, 0.3), V3::new(0.0, 0.0, 0.5)), links, joints, &[]).unwrap()
    }

    pub(super) fn random_q(r: &RobotModel, rng: &mut Rng) -> Vec<f64> {
        let space = r.space(&Aabb::new(P3::new(-5.0, -5.0, -5.0), P3::new(5.0, 5.0, 5.0)), 0.01, 0.05);
        let mut q = vec![0.0; r.dof()];
        space.sample_uniform(rng, &mut q);
        q
    }
}
