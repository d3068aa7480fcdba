//! Mimic joints (a URDF `mimic`: a joint that follows another one) and where each joint's
//! value comes from.

use super::{Joint, JointKind};
use crate::error::{CoreError, Result};

/// value = multiplier * value(joint) + offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mimic {
    /// Index of the joint followed (a movable joint that is not itself a mimic).
    pub joint: usize,
    pub multiplier: f64,
    pub offset: f64,
}

/// Where a joint's value comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Source {
    Fixed,
    Dof(usize),
    Mimic { dof: usize, multiplier: f64, offset: f64 },
}

impl Source {
    #[inline]
    pub fn value(self, q: &[f64]) -> Option<f64> {
        match self {
            Source::Fixed => None,
            Source::Dof(d) => Some(q[d]),
            Source::Mimic { dof, multiplier, offset } => Some(multiplier * q[dof] + offset),
        }
    }
}

/// Mimic joints follow a movable joint that is not itself a mimic, of a kind that moves alike.
pub(super) fn check_mimics(joints: &[Joint]) -> Result<()> {
    for (j, joint) in joints.iter().enumerate() {
        let Some(m) = joint.mimic else { continue };
        if !joint.kind.is_movable() {
            continue; // a fixed joint has no value: its mimic tag means nothing
        }
        let field = format!("joints[{j}].mimic");
        let Some(master) = joints.get(m.joint) else {
            return Err(CoreError::robot(field, m.joint, format!("no such joint (robot has {})", joints.len())));
        };
        if m.joint == j || !master.kind.is_movable() || master.mimic.is_some() {
            return Err(CoreError::robot(field, &master.name, "a mimic joint must follow another movable joint that is not itself a mimic"));
        }
        if (joint.kind == JointKind::Prismatic) != (master.kind == JointKind::Prismatic) {
            return Err(CoreError::robot(field, &master.name, "a prismatic joint can only mimic a prismatic joint, a rotation only a rotation"));
        }
        if !(m.multiplier.is_finite() && m.offset.is_finite()) {
            return Err(CoreError::robot(field, format!("multiplier {}, offset {}", m.multiplier, m.offset), "must be finite"));
        }
        let bounded = joint.kind.is_bounded();
        if bounded && m.multiplier == 0.0 && !(joint.lower..=joint.upper).contains(&m.offset) {
            return Err(CoreError::robot(
                field,
                format!("offset {}", m.offset),
                format!("a mimic with multiplier 0 stands at its offset, outside its limits [{}, {}]", joint.lower, joint.upper),
            ));
        }
    }
    for (j, joint) in joints.iter().enumerate() {
        let (lo, hi) = followed_limits(joints, j);
        if lo > hi {
            return Err(CoreError::robot(
                format!("joints[{j}].limits"),
                format!("'{}' in [{}, {}]", joint.name, joint.lower, joint.upper),
                "no value of this joint keeps every joint that mimics it within its own limits",
            ));
        }
    }
    Ok(())
}

/// The limits of joint j (revolute or prismatic) narrowed to the values that keep every
/// bounded joint mimicking it within its own limits: a URDF gives each mimic joint its limits,
/// and a configuration that drives one past them is not one the robot can take. Other joints:
/// their own limits.
pub(super) fn followed_limits(joints: &[Joint], j: usize) -> (f64, f64) {
    let master = &joints[j];
    let (mut lo, mut hi) = (master.lower, master.upper);
    if !master.kind.is_bounded() {
        return (lo, hi);
    }
    for joint in joints {
        let Some(m) = joint.mimic.filter(|m| m.joint == j && m.multiplier != 0.0) else { continue };
        if !joint.kind.is_bounded() {
            continue; // a continuous mimic has no limits
        }
        // lower <= multiplier * q + offset <= upper, for q.
        let (a, b) = ((joint.lower - m.offset) / m.multiplier, (joint.upper - m.offset) / m.multiplier);
        lo = lo.max(a.min(b));
        hi = hi.min(a.max(b));
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::spheres::Frame;
    use crate::geometry::{Iso, P3};
    use crate::rng::Rng;
    use crate::robot::tests::sphere_arm;
    use crate::robot::{BaseKind, RobotModel};
    use parry3d_f64::bounding_volume::Aabb;

    #[test]
    fn mimic_joints_follow_and_add_no_dof() {
        let r = sphere_arm();
        assert_eq!(r.dof(), 5, "finger_b follows finger_a");
        let mut frames = vec![Frame::identity(); r.links.len()];
        let q = vec![0.3, -0.4, 0.05, 1.0, 0.25];
        r.frames(&q, &mut frames);
        assert_eq!(r.joint_value(5, &q), Some(-0.25 + 0.1));
        // finger_b's rotation about x relative to the wrist is -q + 0.1.
        let rel = frames[4].rot().transpose() * frames[6].rot();
        assert!((rel[(2, 1)].atan2(rel[(1, 1)]) - (-0.25 + 0.1)).abs() < 1e-12);
        let bad = |m: Mimic| {
            let mut a = sphere_arm();
            a.joints[5].mimic = Some(m);
            let joints = std::mem::take(&mut a.joints);
            RobotModel::new("bad", BaseKind::Fixed, Iso::identity(), a.links, joints, &[]).err().map(|e| e.field)
        };
        assert_eq!(bad(Mimic { joint: 9, multiplier: 1.0, offset: 0.0 }).as_deref(), Some("joints[5].mimic"));
        assert!(bad(Mimic { joint: 2, multiplier: 1.0, offset: 0.0 }).is_some(), "a rotation cannot mimic a slide");
        assert!(bad(Mimic { joint: 5, multiplier: 1.0, offset: 0.0 }).is_some(), "not itself");
    }

    /// A mimic joint's own limits narrow the joint it follows: every configuration of the space
    /// keeps it within them, and limits no value satisfies are a typed error.
    #[test]
    fn mimic_limits_narrow_the_followed_joint() {
        let with_limits = |lower: f64, upper: f64| {
            let mut a = sphere_arm();
            (a.joints[5].lower, a.joints[5].upper) = (lower, upper);
            let joints = std::mem::take(&mut a.joints);
            RobotModel::new("arm", BaseKind::Fixed, Iso::identity(), a.links, joints, &[])
        };
        let bounds = Aabb::new(P3::new(-1.0, -1.0, -1.0), P3::new(1.0, 1.0, 1.0));
        // finger_b = -finger_a + 0.1 within [-0.2, 0.05]: finger_a within [0.05, 0.3].
        let r = with_limits(-0.2, 0.05).unwrap();
        let space = r.space(&bounds, 0.01, 0.01);
        let d = r.joint_dof[4].unwrap();
        assert!((space.lower[d] - 0.05).abs() < 1e-12 && (space.upper[d] - 0.3).abs() < 1e-12, "{} {}", space.lower[d], space.upper[d]);
        // The fixture's own finger_b, within [-0.5, 0.5], keeps finger_a above -0.4.
        let default = sphere_arm().space(&bounds, 0.01, 0.01);
        assert!((default.lower[d] + 0.4).abs() < 1e-12 && default.upper[d] == 0.5, "{} {}", default.lower[d], default.upper[d]);
        let mut rng = Rng::new(15, 0);
        for _ in 0..200 {
            let q: Vec<f64> = (0..r.dof()).map(|i| rng.range(space.lower[i], space.upper[i])).collect();
            let v = r.joint_value(5, &q).unwrap();
            assert!((-0.2 - 1e-12..=0.05 + 1e-12).contains(&v), "finger_b at {v}");
        }
        // finger_b within [0.7, 0.9] needs finger_a within [-0.8, -0.6]: outside its [-0.5, 0.5].
        assert_eq!(with_limits(0.7, 0.9).err().map(|e| e.field).as_deref(), Some("joints[4].limits"));
    }
}
