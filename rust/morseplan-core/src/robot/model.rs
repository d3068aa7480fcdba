//! The robot model: its tree of links and joints, configuration space, forward kinematics
//! (isometries), self-collision pairs and default resolutions.

use super::displacement::Lever;
use super::link::cover_all_if_any;
use super::mimic::{check_mimics, followed_limits};
use super::{BaseKind, Joint, JointKin, JointKind, Link, PairTable, Source};
use crate::error::{CoreError, Result};
use crate::geometry::spheres::Frame;
use crate::geometry::{Iso, V3};
use crate::space::{ConfigSpace, DofKind};
use nalgebra::{Translation3, UnitQuaternion};
use parry3d_f64::bounding_volume::Aabb;
use std::f64::consts::PI;

pub struct RobotModel {
    pub name: String,
    pub base: BaseKind,
    pub base_pose: Iso,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    /// Joints in an order where every parent link is placed before its children.
    pub(super) order: Vec<usize>,
    /// DOF index of each joint (None for fixed and mimic joints).
    pub(super) joint_dof: Vec<Option<usize>>,
    /// Where each joint's value comes from.
    pub(super) source: Vec<Source>,
    /// Link pairs checked for self-collision.
    pub self_pairs: Vec<(usize, usize)>,
    /// `disp[link][dof]`: bound on how far any point of the link moves per unit change of the DOF.
    pub disp: Vec<Vec<f64>>,
    /// `pair_disp[pair][dof]`, for each self-collision pair: a bound on how much the distance
    /// between the two links can change per unit change of the DOF. Only the joints between
    /// the two links count: those above both move them together.
    pub pair_disp: Vec<Vec<f64>>,
    /// Per self-collision pair, its self-clearance table when it has one (see
    /// `self_clearance`): configurations it proves apart skip the pair's test.
    pub pair_tables: Vec<Option<PairTable>>,
    /// The sphere links' spheres, all links together (struct of arrays).
    pub spheres: SphereModel,
    /// Per joint, its transforms as matrices (the sphere path's forward kinematics).
    pub(super) kin: Vec<JointKin>,
    pub(super) base_frame: Frame,
    /// Per link: does it or a link below it have geometry (is its frame ever needed)?
    pub(super) placed: Vec<bool>,
}

/// Every sphere of the robot's sphere links, in link order (struct of arrays).
#[derive(Clone, Debug, Default)]
pub struct SphereModel {
    /// Link of each sphere, its centre in the link frame and its radius.
    pub link: Vec<u32>,
    pub centre: Vec<V3>,
    pub radius: Vec<f64>,
    /// Per link: the range of its spheres (empty for links that are not sphere links).
    pub range: Vec<std::ops::Range<usize>>,
    /// `disp[sphere][dof]`: bound on how far the sphere's centre moves per unit change of the DOF
    /// (tighter than the link's bound: the lever is the centre's, not the link's reach).
    pub disp: Vec<Vec<f64>>,
    /// Per link: the link it is rigidly attached to through fixed joints, the nearest one whose
    /// own joint moves (itself when its joint moves). Spheres are placed from their anchor's
    /// frame, so fixed links (flanges, hands, fingers) cost no kinematics at all.
    pub anchor: Vec<u32>,
    /// Each sphere's centre, and each link's bounding-sphere centre, in the anchor's frame.
    pub anchored: Vec<V3>,
    pub bound_anchored: Vec<V3>,
}

impl SphereModel {
    pub fn len(&self) -> usize {
        self.centre.len()
    }
    pub fn is_empty(&self) -> bool {
        self.centre.is_empty()
    }
}

impl RobotModel {
    pub fn new(name: impl Into<String>, base: BaseKind, base_pose: Iso, links: Vec<Link>, joints: Vec<Joint>, ignore_pairs: &[(usize, usize)]) -> Result<Self> {
        if links.is_empty() {
            return Err(CoreError::robot("links", 0, "a robot needs at least one link"));
        }
        // Mimic joints and SRDF pairs refer to links and joints by name: a repeated name is
        // ambiguous (URDF requires them unique).
        if let Some(name) = first_repeated(links.iter().map(|l| l.name.as_str())) {
            return Err(CoreError::robot("links", name, "two links have this name (names must be unique)"));
        }
        if let Some(name) = first_repeated(joints.iter().map(|j| j.name.as_str())) {
            return Err(CoreError::robot("joints", name, "two joints have this name (names must be unique)"));
        }
        let links = cover_all_if_any(links);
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
            let bounded = joint.kind.is_bounded();
            if bounded && !(joint.lower.is_finite() && joint.upper.is_finite() && joint.lower <= joint.upper) {
                return Err(CoreError::robot(
                    format!("joints[{j}].limits"),
                    format!("[{}, {}]", joint.lower, joint.upper),
                    "limits must be finite with lower <= upper",
                ));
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
        let order = topological_order(&joints, n).ok_or_else(|| CoreError::robot("joints", joints.len(), "joints form a cycle"))?;
        check_mimics(&joints)?;
        let mut next = base.dof();
        let joint_dof: Vec<Option<usize>> = joints
            .iter()
            .map(|j| {
                (j.kind.is_movable() && j.mimic.is_none()).then(|| {
                    next += 1;
                    next - 1
                })
            })
            .collect();
        let source = joints
            .iter()
            .zip(&joint_dof)
            .map(|(j, d)| match (j.kind.is_movable(), d, j.mimic) {
                (false, _, _) => Source::Fixed,
                (true, Some(d), _) => Source::Dof(*d),
                (true, None, Some(m)) => {
                    Source::Mimic { dof: joint_dof[m.joint].expect("checked: a mimic follows a movable joint"), multiplier: m.multiplier, offset: m.offset }
                }
                (true, None, None) => unreachable!("a movable joint without mimic has a DOF"),
            })
            .collect();
        let kin = joints.iter().map(JointKin::new).collect();
        let mut robot = RobotModel {
            name: name.into(),
            base,
            base_frame: Frame::from_iso(&base_pose),
            base_pose,
            links,
            joints,
            order,
            joint_dof,
            source,
            self_pairs: Vec::new(),
            disp: Vec::new(),
            pair_disp: Vec::new(),
            pair_tables: Vec::new(),
            spheres: SphereModel::default(),
            kin,
            placed: Vec::new(),
        };
        robot.self_pairs = robot.default_self_pairs(&parent_of, ignore_pairs);
        let levers = robot.levers(&parent_of);
        robot.disp = (0..n).map(|l| robot.bound_row(&levers[l], robot.links[l].reach)).collect();
        robot.pair_disp = robot.self_pairs.iter().map(|&(a, b)| robot.pair_row(a, b, &levers, &parent_of)).collect();
        robot.spheres = robot.sphere_model(&levers, &parent_of);
        robot.placed = robot.links_with_geometry_below();
        robot.pair_tables = robot.self_clearance_tables();
        Ok(robot)
    }

    /// The spheres of every sphere link, with per-sphere motion bounds.
    fn sphere_model(&self, levers: &[Vec<Lever>], parent_of: &[Option<usize>]) -> SphereModel {
        let (anchor, offset) = self.anchors(parent_of);
        let mut m = SphereModel { anchor: anchor.iter().map(|&a| a as u32).collect(), ..Default::default() };
        for (l, link) in self.links.iter().enumerate() {
            let start = m.centre.len();
            m.bound_anchored.push(V3::zeros());
            if let Some(set) = link.sphere_set() {
                for (c, r) in set.centres.iter().zip(&set.radii) {
                    m.link.push(l as u32);
                    m.centre.push(*c);
                    m.anchored.push(offset[l].apply(c));
                    m.radius.push(*r);
                    m.disp.push(self.bound_row(&levers[l], c.norm()));
                }
                m.bound_anchored[l] = offset[l].apply(&set.bound_centre);
            }
            m.range.push(start..m.centre.len());
        }
        m
    }

    /// Anchor of every link (see `SphereModel::anchor`) and the link's constant frame in it.
    fn anchors(&self, parent_of: &[Option<usize>]) -> (Vec<usize>, Vec<Frame>) {
        let n = self.links.len();
        let mut anchor: Vec<usize> = (0..n).collect();
        let mut offset = vec![Frame::identity(); n];
        for &j in &self.order {
            let joint = &self.joints[j];
            if joint.kind == JointKind::Fixed {
                anchor[joint.child] = anchor[joint.parent];
                offset[joint.child] = offset[joint.parent].mul(&Frame::from_iso(&(joint.origin * joint.post)));
            }
        }
        debug_assert!(parent_of.len() == n);
        (anchor, offset)
    }

    /// Links whose frames the sphere path needs: piece links (their poses), sphere links'
    /// anchors, and every link above those.
    fn links_with_geometry_below(&self) -> Vec<bool> {
        let mut placed = vec![false; self.links.len()];
        for (l, link) in self.links.iter().enumerate() {
            if link.sphere_set().is_some() {
                placed[self.spheres.anchor[l] as usize] = true;
            }
            // A covered link's pieces are tested where its spheres are not clear: its own frame.
            if link.spheres.is_none() && !link.pieces.is_empty() {
                placed[l] = true;
            }
        }
        for &j in self.order.iter().rev() {
            let joint = &self.joints[j];
            placed[joint.parent] |= placed[joint.child];
        }
        placed
    }

    /// Value of joint j at configuration q (None for fixed joints).
    #[inline]
    pub fn joint_value(&self, j: usize, q: &[f64]) -> Option<f64> {
        self.source[j].value(q)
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
        for (k, (j, d)) in self.joints.iter().zip(&self.joint_dof).enumerate() {
            if d.is_none() {
                continue; // fixed and mimic joints add no DOF
            }
            match j.kind {
                JointKind::Fixed => {}
                JointKind::Continuous => ang(&mut kinds, &mut lower, &mut upper),
                JointKind::Revolute | JointKind::Prismatic => {
                    kinds.push(if j.kind == JointKind::Revolute { DofKind::Angular { wrap: false } } else { DofKind::Linear });
                    let (lo, hi) = followed_limits(&self.joints, k);
                    lower.push(lo);
                    upper.push(hi);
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
                if w > 0.0 {
                    w
                } else {
                    1.0
                }
            })
            .collect()
    }

    /// World pose of every link at configuration q.
    pub fn link_poses(&self, q: &[f64], out: &mut [Iso]) {
        out[0] = self.base_pose * self.base_transform(q);
        for &j in &self.order {
            let joint = &self.joints[j];
            let motion = match (joint.kind, self.source[j].value(q)) {
                (JointKind::Fixed, _) | (_, None) => Iso::identity(),
                (JointKind::Prismatic, Some(v)) => Iso::from_parts(Translation3::from(joint.axis.into_inner() * v), UnitQuaternion::identity()),
                (_, Some(v)) => Iso::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&joint.axis, v)),
            };
            out[joint.child] = out[joint.parent] * joint.origin * motion * joint.post;
        }
    }

    fn base_transform(&self, q: &[f64]) -> Iso {
        match self.base {
            BaseKind::Fixed => Iso::identity(),
            BaseKind::Planar2 => Iso::translation(q[0], q[1], 0.0),
            BaseKind::Planar3 => Iso::new(V3::new(q[0], q[1], 0.0), V3::new(0.0, 0.0, q[2])),
            BaseKind::Free6 => Iso::from_parts(Translation3::new(q[0], q[1], q[2]), UnitQuaternion::from_euler_angles(q[3], q[4], q[5])),
        }
    }

    /// Group of every link when the fixed joints that `counts` accepts join links into one.
    fn fixed_groups(&self, counts: impl Fn(&Joint) -> bool) -> Vec<usize> {
        let mut group: Vec<usize> = (0..self.links.len()).collect();
        for &j in &self.order {
            let joint = &self.joints[j];
            if joint.kind == JointKind::Fixed && counts(joint) {
                group[joint.child] = group[joint.parent];
            }
        }
        group
    }

    fn default_self_pairs(&self, parent_of: &[Option<usize>], ignore: &[(usize, usize)]) -> Vec<(usize, usize)> {
        let n = self.links.len();
        // Links joined by fixed joints move as one rigid group: collisions inside it never change.
        // Adjacency counts only the robot's own welds (fixed joints that are not locked ones):
        // a link beside a locked arm is checked against it as against the arm free.
        let rigid = self.fixed_groups(|_| true);
        let weld = self.fixed_groups(|j| !j.locked);
        let adjacent = |a: usize, b: usize| {
            let pa = parent_of[a].map(|j| self.joints[j].parent);
            let pb = parent_of[b].map(|j| self.joints[j].parent);
            pa == Some(b)
                || pb == Some(a)
                || rigid[a] == rigid[b]
                || pa.map(|p| weld[p] == weld[b]).unwrap_or(false)
                || pb.map(|p| weld[p] == weld[a]).unwrap_or(false)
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
    if smallest.is_finite() {
        0.01 * smallest
    } else {
        0.01
    }
}

/// Default angular resolution: 3 degrees.
pub const DEFAULT_ANGULAR_RESOLUTION: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// The first name met twice, if any.
fn first_repeated<'a>(names: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let mut seen = std::collections::HashSet::new();
    names.into_iter().find(|&n| !seen.insert(n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::tests::{box_link, four_link_chain};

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

    #[test]
    fn bad_trees_are_rejected() {
        let links = vec![box_link("a", 1.0, 1.0, 1.0, V3::zeros()), box_link("b", 1.0, 1.0, 1.0, V3::zeros())];
        let e = RobotModel::new("r", BaseKind::Fixed, Iso::identity(), links, vec![], &[]).err().unwrap();
        assert!(e.field.contains("links[1]"), "{e}");
    }
}
