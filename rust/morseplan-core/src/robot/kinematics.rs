//! Forward kinematics as rotation matrices: the form sphere models need to place their
//! centres. `RobotModel::link_poses` (isometries, for parry) and `RobotModel::frames` compute
//! the same poses; the tests hold them together.

use super::trig::sin_cos;
use super::{BaseKind, Joint, JointKind, RobotModel};
use crate::geometry::spheres::Frame;
use crate::geometry::V3;
use nalgebra::Matrix3;

/// A joint's fixed transforms and motion, precomputed as matrices.
#[derive(Clone, Debug)]
pub struct JointKin {
    origin: Frame,
    post: Option<Frame>,
    motion: Motion,
}

#[derive(Clone, Debug)]
enum Motion {
    Fixed,
    /// Rotation about the joint frame's z axis (URDF's most common axis, and every DH joint).
    AboutZ,
    /// Rotation about another unit axis: R = I + sin(q) K + (1 - cos(q)) K^2.
    About {
        k: Matrix3<f64>,
        k2: Matrix3<f64>,
    },
    Slide(V3),
}

impl JointKin {
    pub fn new(j: &Joint) -> Self {
        let axis = j.axis.into_inner();
        let motion = match j.kind {
            JointKind::Fixed => Motion::Fixed,
            JointKind::Prismatic => Motion::Slide(axis),
            _ if (axis - V3::z()).norm() < 1e-15 => Motion::AboutZ,
            _ => {
                let k = axis.cross_matrix();
                Motion::About { k, k2: k * k }
            }
        };
        let post = (j.post != crate::geometry::Iso::identity()).then(|| Frame::from_iso(&j.post));
        JointKin { origin: Frame::from_iso(&j.origin), post, motion }
    }

    /// The child's frame, from the parent's, at joint value `v`.
    #[inline]
    fn child(&self, parent: &Frame, v: Option<f64>) -> Frame {
        let moved = match (&self.motion, v) {
            (Motion::Fixed, _) | (_, None) => parent.mul(&self.origin),
            (Motion::AboutZ, Some(v)) => {
                let (s, c) = sin_cos(v);
                parent.mul(&self.origin).turn_z(s, c)
            }
            (Motion::About { k, k2 }, Some(v)) => {
                let (s, c) = sin_cos(v);
                let r = Matrix3::identity() + k * s + k2 * (1.0 - c);
                parent.mul(&self.origin).mul(&Frame::new(&r, &V3::zeros()))
            }
            (Motion::Slide(axis), Some(v)) => parent.mul(&self.origin).mul(&Frame::new(&Matrix3::identity(), &(axis * v))),
        };
        match &self.post {
            Some(p) => moved.mul(p),
            None => moved,
        }
    }
}

impl RobotModel {
    /// World frame of the links the sphere path needs at configuration q: piece links, sphere
    /// links' anchors (see `SphereModel::anchor`) and the links above them; the others are left
    /// as they were.
    pub fn frames(&self, q: &[f64], out: &mut [Frame]) {
        out[0] = self.base_frame.mul(&self.base_motion(q));
        for &j in &self.order {
            let joint = &self.joints[j];
            if self.placed[joint.child] {
                out[joint.child] = self.kin[j].child(&out[joint.parent], self.source[j].value(q));
            }
        }
    }

    fn base_motion(&self, q: &[f64]) -> Frame {
        match self.base {
            BaseKind::Fixed => Frame::identity(),
            BaseKind::Planar2 => Frame::new(&Matrix3::identity(), &V3::new(q[0], q[1], 0.0)),
            BaseKind::Planar3 => {
                let (s, c) = sin_cos(q[2]);
                Frame::new(&Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0), &V3::new(q[0], q[1], 0.0))
            }
            BaseKind::Free6 => {
                // R = Rz(yaw) Ry(pitch) Rx(roll), as nalgebra's from_euler_angles.
                let (sr, cr) = sin_cos(q[3]);
                let (sp, cp) = sin_cos(q[4]);
                let (sy, cy) = sin_cos(q[5]);
                let rot = Matrix3::new(
                    cy * cp,
                    cy * sp * sr - sy * cr,
                    cy * sp * cr + sy * sr,
                    sy * cp,
                    sy * sp * sr + cy * cr,
                    sy * sp * cr - cy * sr,
                    -sp,
                    cp * sr,
                    cp * cr,
                );
                Frame::new(&rot, &V3::new(q[0], q[1], q[2]))
            }
        }
    }

    /// World centre of every sphere, from the frames `frames` computes.
    pub fn sphere_centres(&self, frames: &[Frame], out: &mut [V3]) {
        let m = &self.spheres;
        for (k, (c, &l)) in m.anchored.iter().zip(&m.link).enumerate() {
            out[k] = frames[m.anchor[l as usize] as usize].apply(c);
        }
    }

    /// Largest displacement of sphere `k`'s centre when the configuration changes by `dq`.
    #[inline]
    pub fn sphere_displacement(&self, k: usize, dq: &[f64]) -> f64 {
        self.spheres.disp[k].iter().zip(dq).map(|(w, d)| w * d.abs()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Iso, P3};
    use crate::rng::Rng;
    use crate::robot::tests::{four_link_chain, random_q, sphere_arm};

    #[test]
    fn matrix_kinematics_match_isometries() {
        let mut rng = Rng::new(12, 0);
        for r in [four_link_chain(), sphere_arm()] {
            let mut poses = vec![Iso::identity(); r.links.len()];
            let mut frames = vec![Frame::identity(); r.links.len()];
            for _ in 0..300 {
                let q = random_q(&r, &mut rng);
                r.link_poses(&q, &mut poses);
                r.frames(&q, &mut frames);
                for (p, f) in poses.iter().zip(&frames) {
                    let x = V3::new(0.3, -0.2, 0.7);
                    assert!((p * P3::from(x) - P3::from(f.apply(&x))).norm() < 1e-12);
                }
            }
        }
    }
}
