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

use crate::error::{CoreError, Result};
use crate::geometry::{Iso, Piece, V3};
use crate::space::{ConfigSpace, DofKind};
use nalgebra::{Translation3, Unit, UnitQuaternion};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseKind {
    /// Root link fixed at `base_pose` (manipulators).
    Fixed,
    /// x, y translation in the plane.
    Planar2,
    /// x, y, theta (rotation about z).
    Planar3,
    /// x, y, z, roll, pitch, yaw.
    Free6,
}

impl BaseKind {
    pub fn dof(self) -> usize {
        match self {
            BaseKind::Fixed => 0,
            BaseKind::Planar2 => 2,
            BaseKind::Planar3 => 3,
            BaseKind::Free6 => 6,
        }
    }
    pub const ALL: [BaseKind; 4] = [BaseKind::Fixed, BaseKind::Planar2, BaseKind::Planar3, BaseKind::Free6];
    /// Other spellings `parse` accepts (PMPL's names among them).
    pub const ALIASES: [(&'static str, BaseKind); 4] = [("planar_translational", BaseKind::Planar2), ("planar3", BaseKind::Planar3), ("free6", BaseKind::Free6), ("volumetric", BaseKind::Free6)];

    pub fn name(self) -> &'static str {
        match self {
            BaseKind::Fixed => "fixed",
            BaseKind::Planar2 => "planar2",
            BaseKind::Planar3 => "planar",
            BaseKind::Free6 => "free",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        let named = Self::ALL.into_iter().find(|b| b.name() == s);
        named.or_else(|| Self::ALIASES.iter().find(|a| a.0 == s).map(|a| a.1)).ok_or_else(|| {
            let valid: Vec<&str> = Self::ALL.iter().map(|b| b.name()).chain(Self::ALIASES.iter().map(|a| a.0)).collect();
            CoreError::robot("base", s, format!("unknown base kind (valid: {})", valid.join(", ")))
        })
    }
    pub fn is_planar(self) -> bool {
        matches!(self, BaseKind::Planar2 | BaseKind::Planar3)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

impl JointKind {
    pub const ALL: [JointKind; 4] = [JointKind::Revolute, JointKind::Continuous, JointKind::Prismatic, JointKind::Fixed];

    pub fn name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|j| j.name() == s).ok_or_else(|| {
            let valid: Vec<&str> = Self::ALL.iter().map(|j| j.name()).collect();
            CoreError::robot("joint.type", s, format!("unsupported joint type (valid: {})", valid.join(", ")))
        })
    }
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

pub struct Joint {
    pub name: String,
    pub parent: usize,
    pub child: usize,
    pub kind: JointKind,
    pub origin: Iso,
    pub axis: Unit<V3>,
    pub post: Iso,
    pub lower: f64,
    pub upper: f64,
}

pub struct Link {
    pub name: String,
    pub pieces: Vec<Piece>,
    /// Box around the pieces in the link frame (None for a link without geometry).
    pub aabb: Option<Aabb>,
    /// Largest distance from the link origin to a point of its geometry.
    pub reach: f64,
    /// Convex hull of all pieces, for links made of several pieces or of meshes.
    pub hull: Option<Piece>,
}

impl Link {
    pub fn new(name: impl Into<String>, pieces: Vec<Piece>) -> Self {
        let aabb = pieces.iter().map(|p| p.aabb).reduce(|a, b| a.merged(&b));
        let reach = pieces.iter().map(|p| p.reach).fold(0.0, f64::max);
        let hull = crate::geometry::enclosing_hull(&pieces);
        Link { name: name.into(), pieces, aabb, reach, hull }
    }
}

pub struct RobotModel {
    pub name: String,
    pub base: BaseKind,
    pub base_pose: Iso,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    /// Joints in an order where every parent link is placed before its children.
    order: Vec<usize>,
    /// DOF index of each joint (None for fixed joints).
    joint_dof: Vec<Option<usize>>,
    /// Link pairs checked for self-collision.
    pub self_pairs: Vec<(usize, usize)>,
    /// disp[link][dof]: bound on how far any point of the link moves per unit change of the DOF.
    pub disp: Vec<Vec<f64>>,
}

impl RobotModel {
    pub fn new(
        name: impl Into<String>,
        base: BaseKind,
        base_pose: Iso,
        links: Vec<Link>,
        joints: Vec<Joint>,
        ignore_pairs: &[(usize, usize)],
    ) -> Result<Self> {
        if links.is_empty() {
            return Err(CoreError::robot("links", 0, "a robot needs at least one link"));
        }
        let n = links.len();
        let mut parent_of = vec![None; n];
        for (j, joint) in joints.iter().enumerate() {
            for (field, v) in [("parent", joint.parent), ("child", joint.child)] {
                if v >= n {
                    return Err(CoreError::robot(format!("joints[{j}].{field}"), v, format!("link index out of range (robot has {n} links)")));
                }
            }
            if joint.child == 0 {
                return Err(CoreError::robot(format!("joints[{j}].child"), 0, "link 0 is the root and cannot be a child"));
            }
            if parent_of[joint.child].is_some() {
                return Err(CoreError::robot(format!("joints[{j}].child"), joint.child, "link already has a parent joint"));
            }
            parent_of[joint.child] = Some(j);
            if joint.kind == JointKind::Revolute || joint.kind == JointKind::Prismatic {
                if !(joint.lower.is_finite() && joint.upper.is_finite() && joint.lower <= joint.upper) {
                    return Err(CoreError::robot(format!("joints[{j}].limits"), format!("[{}, {}]", joint.lower, joint.upper), "limits must be finite with lower <= upper"));
                }
            }
            if !joint.axis.iter().all(|x| x.is_finite()) {
                return Err(CoreError::robot(format!("joints[{j}].axis"), format!("{:?}", joint.axis), "axis must be finite"));
            }
        }
        for (l, p) in parent_of.iter().enumerate().skip(1) {
            if p.is_none() {
                return Err(CoreError::robot(format!("links[{l}]"), &links[l].name, "link is not attached to the tree by any joint"));
            }
        }
        let order = topological_order(&joints, n)
            .ok_or_else(|| CoreError::robot("joints", joints.len(), "joints form a cycle"))?;
        let mut next = base.dof();
        let joint_dof = joints
            .iter()
            .map(|j| {
                j.kind.is_movable().then(|| {
                    next += 1;
                    next - 1
                })
            })
            .collect();
        let mut robot = RobotModel {
            name: name.into(),
            base,
            base_pose,
            links,
            joints,
            order,
            joint_dof,
            self_pairs: Vec::new(),
            disp: Vec::new(),
        };
        robot.self_pairs = robot.default_self_pairs(&parent_of, ignore_pairs);
        robot.disp = robot.displacement_bounds(&parent_of);
        Ok(robot)
    }

    pub fn dof(&self) -> usize {
        self.base.dof() + self.joint_dof.iter().filter(|d| d.is_some()).count()
    }

    /// Configuration space for this robot moving inside `bounds` (world box for the base).
    pub fn space(&self, bounds: &Aabb, pos_res: f64, ang_res: f64) -> ConfigSpace {
        let mut kinds = Vec::new();
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        let lin = |k: usize, kinds: &mut Vec<DofKind>, lower: &mut Vec<f64>, upper: &mut Vec<f64>| {
            kinds.push(DofKind::Linear);
            lower.push(bounds.mins[k]);
            upper.push(bounds.maxs[k]);
        };
        let ang = |kinds: &mut Vec<DofKind>, lower: &mut Vec<f64>, upper: &mut Vec<f64>| {
            kinds.push(DofKind::Angular { wrap: true });
            lower.push(-PI);
            upper.push(PI);
        };
        match self.base {
            BaseKind::Fixed => {}
            BaseKind::Planar2 => {
                lin(0, &mut kinds, &mut lower, &mut upper);
                lin(1, &mut kinds, &mut lower, &mut upper);
            }
            BaseKind::Planar3 => {
                lin(0, &mut kinds, &mut lower, &mut upper);
                lin(1, &mut kinds, &mut lower, &mut upper);
                ang(&mut kinds, &mut lower, &mut upper);
            }
            BaseKind::Free6 => {
                for k in 0..3 {
                    lin(k, &mut kinds, &mut lower, &mut upper);
                }
                for _ in 0..3 {
                    ang(&mut kinds, &mut lower, &mut upper);
                }
            }
        }
        for j in &self.joints {
            match j.kind {
                JointKind::Fixed => {}
                JointKind::Continuous => ang(&mut kinds, &mut lower, &mut upper),
                JointKind::Revolute => {
                    kinds.push(DofKind::Angular { wrap: false });
                    lower.push(j.lower);
                    upper.push(j.upper);
                }
                JointKind::Prismatic => {
                    kinds.push(DofKind::Linear);
                    lower.push(j.lower);
                    upper.push(j.upper);
                }
            }
        }
        let weights = self.default_weights();
        let resolution = kinds.iter().map(|k| if matches!(k, DofKind::Linear) { pos_res } else { ang_res }).collect();
        ConfigSpace { kinds, lower, upper, weights, resolution }
    }

    /// Metric weights: 1 for translations; for a rotation, the largest distance any robot point
    /// can move per radian of it (so the metric approximates workspace displacement).
    pub fn default_weights(&self) -> Vec<f64> {
        (0..self.dof())
            .map(|d| {
                let w = self.disp.iter().map(|row| row[d]).fold(0.0, f64::max);
                if w > 0.0 { w } else { 1.0 }
            })
            .collect()
    }

    /// World pose of every link at configuration q.
    pub fn link_poses(&self, q: &[f64], out: &mut [Iso]) {
        out[0] = self.base_pose * self.base_transform(q);
        for &j in &self.order {
            let joint = &self.joints[j];
            let motion = match (joint.kind, self.joint_dof[j]) {
                (JointKind::Fixed, _) | (_, None) => Iso::identity(),
                (JointKind::Prismatic, Some(d)) => Iso::from_parts(Translation3::from(joint.axis.into_inner() * q[d]), UnitQuaternion::identity()),
                (_, Some(d)) => Iso::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&joint.axis, q[d])),
            };
            out[joint.child] = out[joint.parent] * joint.origin * motion * joint.post;
        }
    }

    fn base_transform(&self, q: &[f64]) -> Iso {
        match self.base {
            BaseKind::Fixed => Iso::identity(),
            BaseKind::Planar2 => Iso::translation(q[0], q[1], 0.0),
            BaseKind::Planar3 => Iso::new(V3::new(q[0], q[1], 0.0), V3::new(0.0, 0.0, q[2])),
            BaseKind::Free6 => Iso::from_parts(
                Translation3::new(q[0], q[1], q[2]),
                UnitQuaternion::from_euler_angles(q[3], q[4], q[5]),
            ),
        }
    }

    fn default_self_pairs(&self, parent_of: &[Option<usize>], ignore: &[(usize, usize)]) -> Vec<(usize, usize)> {
        let n = self.links.len();
        // Links joined by fixed joints move as one rigid group: collisions inside it never change.
        let mut group: Vec<usize> = (0..n).collect();
        for &j in &self.order {
            let joint = &self.joints[j];
            if joint.kind == JointKind::Fixed {
                group[joint.child] = group[joint.parent];
            }
        }
        let adjacent = |a: usize, b: usize| {
            let pa = parent_of[a].map(|j| self.joints[j].parent);
            let pb = parent_of[b].map(|j| self.joints[j].parent);
            pa == Some(b) || pb == Some(a) || group[a] == group[b]
                || pa.map(|p| group[p] == group[b]).unwrap_or(false)
                || pb.map(|p| group[p] == group[a]).unwrap_or(false)
        };
        let mut pairs = Vec::new();
        for a in 0..n {
            for b in a + 1..n {
                if self.links[a].pieces.is_empty() || self.links[b].pieces.is_empty() {
                    continue;
                }
                if adjacent(a, b) || ignore.iter().any(|&(x, y)| (x, y) == (a, b) || (y, x) == (a, b)) {
                    continue;
                }
                pairs.push((a, b));
            }
        }
        pairs
    }

    /// disp[link][dof] (see the field): translations move every point by |dq|; a rotation moves
    /// a point by at most |dq| times its distance from the axis, bounded here by the length of
    /// the chain of joint offsets from the rotation centre to the link plus the link's reach.
    fn displacement_bounds(&self, parent_of: &[Option<usize>]) -> Vec<Vec<f64>> {
        let n = self.links.len();
        let dof = self.dof();
        let offset = |j: &Joint| {
            let travel = if j.kind == JointKind::Prismatic { j.lower.abs().max(j.upper.abs()) } else { 0.0 };
            j.origin.translation.vector.norm() + travel + j.post.translation.vector.norm()
        };
        let mut chain = vec![0.0; n];
        for &j in &self.order {
            let joint = &self.joints[j];
            chain[joint.child] = chain[joint.parent] + offset(joint);
        }
        let mut disp = vec![vec![0.0; dof]; n];
        for l in 0..n {
            let reach = self.links[l].reach;
            let base_rot = chain[l] + reach;
            match self.base {
                BaseKind::Fixed => {}
                BaseKind::Planar2 => disp[l][..2].fill(1.0),
                BaseKind::Planar3 => {
                    disp[l][..2].fill(1.0);
                    disp[l][2] = base_rot;
                }
                BaseKind::Free6 => {
                    disp[l][..3].fill(1.0);
                    disp[l][3..6].fill(base_rot);
                }
            }
            // Walk up from the link: every movable joint on the way moves it.
            let mut cur = l;
            while let Some(j) = parent_of[cur] {
                let joint = &self.joints[j];
                if let Some(d) = self.joint_dof[j] {
                    disp[l][d] = match joint.kind {
                        JointKind::Prismatic => 1.0,
                        _ => chain[l] - chain[joint.parent] - joint.origin.translation.vector.norm() + reach,
                    };
                }
                cur = joint.parent;
            }
        }
        disp
    }

    /// Largest displacement of any point of `link` when the configuration changes by `dq`.
    #[inline]
    pub fn link_displacement(&self, link: usize, dq: &[f64]) -> f64 {
        self.disp[link].iter().zip(dq).map(|(w, d)| w * d.abs()).sum()
    }
}

fn topological_order(joints: &[Joint], n: usize) -> Option<Vec<usize>> {
    let mut placed = vec![false; n];
    placed[0] = true;
    let mut order = Vec::with_capacity(joints.len());
    let mut done = vec![false; joints.len()];
    loop {
        let mut progress = false;
        for (j, joint) in joints.iter().enumerate() {
            if !done[j] && placed[joint.parent] {
                placed[joint.child] = true;
                done[j] = true;
                order.push(j);
                progress = true;
            }
        }
        if order.len() == joints.len() {
            return Some(order);
        }
        if !progress {
            return None;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::rng::Rng;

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
            })
            .collect();
        RobotModel::new("chain", BaseKind::Free6, Iso::identity(), links, joints, &[]).unwrap()
    }

    #[test]
    fn chain_has_nine_dof_and_skips_adjacent_pairs() {
        let r = four_link_chain();
        assert_eq!(r.dof(), 9);
        assert_eq!(r.self_pairs, vec![(0, 2), (0, 3), (1, 3)]);
    }

    #[test]
    fn forward_kinematics_of_a_straight_chain() {
        let r = four_link_chain();
        let mut poses = vec![Iso::identity(); 4];
        let mut q = vec![0.0; 9];
        q[0] = 1.0;
        r.link_poses(&q, &mut poses);
        assert!((poses[3].translation.vector - V3::new(1.0 + 4.8, 0.0, 0.0)).norm() < 1e-12);
        q[6] = PI / 2.0; // first joint bends the rest of the chain by 90 degrees about z
        r.link_poses(&q, &mut poses);
        assert!((poses[2].translation.vector - V3::new(1.0 + 1.6, 1.6, 0.0)).norm() < 1e-12);
    }

    /// The displacement bound really bounds how far link corners move.
    #[test]
    fn displacement_bound_holds_on_random_motions() {
        let r = four_link_chain();
        let mut rng = Rng::new(3, 0);
        let mut pa = vec![Iso::identity(); 4];
        let mut pb = vec![Iso::identity(); 4];
        for _ in 0..2000 {
            let qa: Vec<f64> = (0..9).map(|i| if i < 3 { rng.range(-5.0, 5.0) } else { rng.range(-2.0, 2.0) }).collect();
            let dq: Vec<f64> = (0..9).map(|_| rng.range(-0.3, 0.3)).collect();
            let qb: Vec<f64> = qa.iter().zip(&dq).map(|(a, d)| a + d).collect();
            r.link_poses(&qa, &mut pa);
            r.link_poses(&qb, &mut pb);
            for l in 0..4 {
                let bound = r.link_displacement(l, &dq);
                for c in r.links[l].aabb.unwrap().vertices() {
                    let moved = (pa[l] * c - pb[l] * c).norm();
                    assert!(moved <= bound + 1e-9, "link {l}: moved {moved} > bound {bound}");
                }
            }
        }
    }

    #[test]
    fn bad_trees_are_rejected() {
        let links = vec![box_link("a", 1.0, 1.0, 1.0, V3::zeros()), box_link("b", 1.0, 1.0, 1.0, V3::zeros())];
        let e = RobotModel::new("r", BaseKind::Fixed, Iso::identity(), links, vec![], &[]).err().unwrap();
        assert!(e.field.contains("links[1]"), "{e}");
    }
}

/// Default position resolution: 1% of the smallest extent of any link (for planar robots only
/// the in-plane extents count, since they never move along z).
pub fn default_position_resolution(robot: &RobotModel) -> f64 {
    let axes: &[usize] = if robot.base.is_planar() && robot.joints.is_empty() { &[0, 1] } else { &[0, 1, 2] };
    let smallest = robot
        .links
        .iter()
        .flat_map(|l| l.pieces.iter())
        .map(|p| {
            let e = p.solid.shape().compute_local_aabb().extents();
            axes.iter().map(|&k| e[k]).fold(f64::INFINITY, f64::min)
        })
        .filter(|e| *e > 0.0 && e.is_finite())
        .fold(f64::INFINITY, f64::min);
    if smallest.is_finite() { 0.01 * smallest } else { 0.01 }
}

/// Default angular resolution: 3 degrees.
pub const DEFAULT_ANGULAR_RESOLUTION: f64 = 3.0 * std::f64::consts::PI / 180.0;
