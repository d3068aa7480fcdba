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
mod kinematics;
mod trig;

pub use kinematics::JointKin;

use crate::geometry::spheres::{Frame, SphereSet};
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
    pub const ALIASES: [(&'static str, BaseKind); 4] =
        [("planar_translational", BaseKind::Planar2), ("planar3", BaseKind::Planar3), ("free6", BaseKind::Free6), ("volumetric", BaseKind::Free6)];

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

    /// Does the joint have limits (revolute or prismatic)?
    pub fn is_bounded(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Prismatic)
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
    /// A URDF `mimic`: this joint follows another one and adds no DOF.
    pub mimic: Option<Mimic>,
    /// A movable joint held at one value (an SRDF planning group's other joints): fixed for
    /// kinematics, but not a weld for self-collision adjacency (its links are checked against
    /// the links beyond it as they were with the joint free).
    pub locked: bool,
}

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

pub struct Link {
    pub name: String,
    pub pieces: Vec<Piece>,
    /// Box around the pieces in the link frame (None for a link without geometry).
    pub aabb: Option<Aabb>,
    /// Largest distance from the link origin to a point of its geometry.
    pub reach: f64,
    /// Convex hull of all pieces, for links made of several pieces or of meshes.
    pub hull: Option<Piece>,
    /// The link's geometry as spheres, when every piece is a ball: checked by the sphere fast
    /// path (exact for that model).
    pub spheres: Option<SphereSet>,
    /// For a link of meshes or convex pieces: spheres whose union contains its pieces (the fast
    /// model). The sphere path tests them first; only where they are not clear are the pieces
    /// themselves consulted, so answers stay those of the pieces (see `collision`).
    pub cover: Option<Cover>,
    /// How far at most the pieces reach past the geometry they were made from (convex pieces
    /// of a mesh: see `geometry::MeshModel`); 0 when they are that geometry.
    pub model_excess: f64,
}

/// A link's fast model: a conservative sphere cover of its pieces.
#[derive(Clone, Debug)]
pub struct Cover {
    pub spheres: SphereSet,
    /// How far at most a sphere reaches past the pieces.
    pub excess: f64,
    /// The tolerance the cover was fitted to (the default, or larger when the sphere budget
    /// needed it).
    pub tolerance: f64,
}

/// Spheres a link's automatic cover may have: a pair of covers costs the product of their
/// counts where their bounding spheres meet, and the pieces decide the rest.
pub const COVER_MAX_SPHERES: usize = 48;

/// Tolerance of a link's automatic cover: 10% of the half-diagonal of its box. Answers do not
/// depend on it (the pieces decide wherever the spheres are not clear); a tighter cover is
/// clear of more configurations and costs more spheres.
pub fn default_cover_tolerance(aabb: &Aabb) -> f64 {
    0.1 * aabb.half_extents().norm()
}

impl Link {
    pub fn new(name: impl Into<String>, pieces: Vec<Piece>) -> Self {
        let aabb = pieces.iter().map(|p| p.aabb).reduce(|a, b| a.merged(&b));
        let reach = pieces.iter().map(|p| p.reach).fold(0.0, f64::max);
        let spheres = SphereSet::from_pieces(&pieces);
        // Sphere links are tested sphere by sphere: a hull would only add work.
        let hull = if spheres.is_some() { None } else { crate::geometry::enclosing_hull(&pieces) };
        let cover = match aabb {
            Some(bb) if spheres.is_none() && needs_cover(&pieces) => Cover::fit(&pieces, default_cover_tolerance(&bb)),
            _ => None,
        };
        Link { name: name.into(), pieces, aabb, reach, hull, spheres, cover, model_excess: 0.0 }
    }

    /// The spheres the sphere path tests for this link: its own (exact) or its cover.
    pub fn sphere_set(&self) -> Option<&SphereSet> {
        self.spheres.as_ref().or(self.cover.as_ref().map(|c| &c.spheres))
    }

    /// Is this link tested through a cover (spheres first, then its pieces)?
    pub fn is_covered(&self) -> bool {
        self.cover.is_some()
    }
}

/// Links with a mesh or convex piece gain from a cover; links of primitives only have exact
/// closed-form and box tests already as fast as spheres.
fn needs_cover(pieces: &[Piece]) -> bool {
    use crate::geometry::Solid;
    pieces.iter().any(|p| matches!(p.solid, Solid::Convex(_) | Solid::Mesh(_)))
}

/// In a robot with a covered link, the links of primitives are covered too: a pair of covers
/// meets through the sphere path (bounding spheres, clusters), where a cover against a link of
/// pieces would place and test every piece.
fn cover_all_if_any(mut links: Vec<Link>) -> Vec<Link> {
    if links.iter().any(Link::is_covered) {
        for l in links.iter_mut() {
            if let (None, None, Some(bb)) = (&l.cover, &l.spheres, l.aabb) {
                l.cover = Cover::fit(&l.pieces, default_cover_tolerance(&bb));
            }
        }
    }
    links
}

impl Cover {
    /// The automatic cover of `pieces`, read from the process-wide cache (`crate::cache`) when
    /// an earlier load fitted it to the same pieces, fitted and stored otherwise. The spheres
    /// pass through the cache's encoding either way (f64s, bit for bit).
    fn fit(pieces: &[Piece], tolerance: f64) -> Option<Cover> {
        let cache = crate::cache::global();
        let mut key = Vec::new();
        if cache.dir.is_some() {
            key.extend_from_slice(&tolerance.to_le_bytes());
            key.extend_from_slice(&(COVER_MAX_SPHERES as u64).to_le_bytes());
            pieces.iter().for_each(|p| p.describe(&mut key));
            if let Some(c) = cache.get("cover", &key).and_then(|v| Cover::decode(&v)) {
                return Some(c);
            }
        }
        let (spheres, excess, tolerance) = crate::geometry::cover::auto_cover(pieces, tolerance, COVER_MAX_SPHERES).ok()?;
        let set = SphereSet::from_spheres(&spheres)?;
        let cover = Cover { spheres: set, excess, tolerance };
        if cache.dir.is_some() {
            cache.put("cover", &key, &cover.encode(&spheres));
        }
        Some(cover)
    }

    fn encode(&self, spheres: &[crate::geometry::cover::Sphere]) -> Vec<u8> {
        let mut w = crate::cache::Writer(Vec::new());
        w.f64(self.excess);
        w.f64(self.tolerance);
        w.f64s(&spheres.iter().flat_map(|(c, r)| [c.x, c.y, c.z, *r]).collect::<Vec<_>>());
        w.0
    }

    fn decode(bytes: &[u8]) -> Option<Cover> {
        let mut r = crate::cache::Reader(bytes);
        let (excess, tolerance, flat) = (r.f64()?, r.f64()?, r.f64s()?);
        if !r.is_empty() || flat.is_empty() || flat.len() % 4 != 0 || !flat.iter().all(|x| x.is_finite()) {
            return None;
        }
        let spheres: Vec<crate::geometry::cover::Sphere> = flat.chunks_exact(4).map(|c| (crate::geometry::V3::new(c[0], c[1], c[2]), c[3])).collect();
        Some(Cover { spheres: SphereSet::from_spheres(&spheres)?, excess, tolerance })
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
    /// DOF index of each joint (None for fixed and mimic joints).
    joint_dof: Vec<Option<usize>>,
    /// Where each joint's value comes from.
    source: Vec<Source>,
    /// Link pairs checked for self-collision.
    pub self_pairs: Vec<(usize, usize)>,
    /// `disp[link][dof]`: bound on how far any point of the link moves per unit change of the DOF.
    pub disp: Vec<Vec<f64>>,
    /// `pair_disp[pair][dof]`, for each self-collision pair: a bound on how much the distance
    /// between the two links can change per unit change of the DOF. Only the joints between
    /// the two links count: those above both move them together.
    pub pair_disp: Vec<Vec<f64>>,
    /// The sphere links' spheres, all links together (struct of arrays).
    pub spheres: SphereModel,
    /// Per joint, its transforms as matrices (the sphere path's forward kinematics).
    kin: Vec<JointKin>,
    base_frame: Frame,
    /// Per link: does it or a link below it have geometry (is its frame ever needed)?
    placed: Vec<bool>,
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

    /// For every link, how each DOF moves it (see `disp`): translations move every point by
    /// |dq|; a rotation moves a point by at most |dq| times its distance from the axis, bounded
    /// here by the length of the chain of joint offsets from the rotation centre to the link
    /// origin (the arm) plus the point's distance from the link origin. A mimic joint moves its
    /// links |multiplier| times as fast as the DOF it follows.
    fn levers(&self, parent_of: &[Option<usize>]) -> Vec<Vec<Lever>> {
        let n = self.links.len();
        let offset = |j: &Joint| {
            let travel = if j.kind == JointKind::Prismatic { j.lower.abs().max(j.upper.abs()) } else { 0.0 };
            j.origin.translation.vector.norm() + travel + j.post.translation.vector.norm()
        };
        let mut chain = vec![0.0; n];
        for &j in &self.order {
            let joint = &self.joints[j];
            chain[joint.child] = chain[joint.parent] + offset(joint);
        }
        let slide = |dof| Lever { dof, scale: 1.0, arm: None, joint: None };
        (0..n)
            .map(|l| {
                let mut row = Vec::new();
                let turn = |dof| Lever { dof, scale: 1.0, arm: Some(chain[l]), joint: None };
                match self.base {
                    BaseKind::Fixed => {}
                    BaseKind::Planar2 => row.extend([slide(0), slide(1)]),
                    BaseKind::Planar3 => row.extend([slide(0), slide(1), turn(2)]),
                    BaseKind::Free6 => row.extend([slide(0), slide(1), slide(2), turn(3), turn(4), turn(5)]),
                }
                // Walk up from the link: every movable joint on the way moves it.
                let mut cur = l;
                while let Some(j) = parent_of[cur] {
                    let joint = &self.joints[j];
                    let driven = match self.source[j] {
                        Source::Fixed => None,
                        Source::Dof(d) => Some((d, 1.0)),
                        Source::Mimic { dof, multiplier, .. } => Some((dof, multiplier.abs())),
                    };
                    if let Some((dof, scale)) = driven {
                        let arm = (joint.kind != JointKind::Prismatic).then(|| chain[l] - chain[joint.parent] - joint.origin.translation.vector.norm());
                        row.push(Lever { dof, scale, arm, joint: Some(j) });
                    }
                    cur = joint.parent;
                }
                row
            })
            .collect()
    }

    /// pair_disp row of links a and b: the levers of the joints below their lowest common link.
    fn pair_row(&self, a: usize, b: usize, levers: &[Vec<Lever>], parent_of: &[Option<usize>]) -> Vec<f64> {
        let up = |x: usize| std::iter::successors(Some(x), |&c| parent_of[c].map(|j| self.joints[j].parent));
        let above_b: Vec<usize> = up(b).collect();
        let lca = up(a).find(|x| above_b.contains(x)).expect("links of one tree share the root");
        let joints_below = |x: usize| -> Vec<usize> { up(x).take_while(|&c| c != lca).filter_map(|c| parent_of[c]).collect() };
        let mut row = vec![0.0; self.dof()];
        for (link, joints) in [(a, joints_below(a)), (b, joints_below(b))] {
            for lv in levers[link].iter().filter(|lv| lv.joint.is_some_and(|j| joints.contains(&j))) {
                row[lv.dof] += lv.scale * lv.arm.map_or(1.0, |arm| arm + self.links[link].reach);
            }
        }
        row
    }

    /// disp row of a point at distance `reach` from the link origin, from the link's levers.
    fn bound_row(&self, levers: &[Lever], reach: f64) -> Vec<f64> {
        let mut row = vec![0.0; self.dof()];
        for lv in levers {
            row[lv.dof] += lv.scale * lv.arm.map_or(1.0, |a| a + reach);
        }
        row
    }

    /// Largest change of the distance between the links of self-collision pair `p` when the
    /// configuration changes by `dq`.
    #[inline]
    pub fn pair_displacement(&self, p: usize, dq: &[f64]) -> f64 {
        self.pair_disp[p].iter().zip(dq).map(|(w, d)| w * d.abs()).sum()
    }

    /// Largest displacement of any point of `link` when the configuration changes by `dq`.
    #[inline]
    pub fn link_displacement(&self, link: usize, dq: &[f64]) -> f64 {
        self.disp[link].iter().zip(dq).map(|(w, d)| w * d.abs()).sum()
    }
}

/// How one DOF moves a link: `scale` per unit of the DOF, times (arm + the point's distance from
/// the link origin) for a rotation (`arm` Some), times 1 for a translation.
#[derive(Clone, Copy, Debug)]
struct Lever {
    dof: usize,
    scale: f64,
    arm: Option<f64>,
    /// The joint that moves the link this way (None for the base).
    joint: Option<usize>,
}

/// Mimic joints follow a movable joint that is not itself a mimic, of a kind that moves alike.
fn check_mimics(joints: &[Joint]) -> Result<()> {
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
fn followed_limits(joints: &[Joint], j: usize) -> (f64, f64) {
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
pub(crate) mod tests {
    use super::*;
    use crate::geometry::P3;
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
                mimic: None,
                locked: false,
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

    fn random_q(r: &RobotModel, rng: &mut Rng) -> Vec<f64> {
        let space = r.space(&Aabb::new(P3::new(-5.0, -5.0, -5.0), P3::new(5.0, 5.0, 5.0)), 0.01, 0.05);
        let mut q = vec![0.0; r.dof()];
        space.sample_uniform(rng, &mut q);
        q
    }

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

    /// The per-sphere bounds really bound how far every sphere centre moves, and never exceed
    /// the link's bound.
    #[test]
    fn sphere_displacement_bounds_hold() {
        let r = sphere_arm();
        let mut rng = Rng::new(13, 0);
        let n = r.links.len();
        let (mut fa, mut fb) = (vec![Frame::identity(); n], vec![Frame::identity(); n]);
        let (mut ca, mut cb) = (vec![V3::zeros(); r.spheres.len()], vec![V3::zeros(); r.spheres.len()]);
        for _ in 0..3000 {
            let qa = random_q(&r, &mut rng);
            let dq: Vec<f64> = (0..r.dof()).map(|_| rng.range(-0.2, 0.2)).collect();
            let qb: Vec<f64> = qa.iter().zip(&dq).map(|(a, d)| a + d).collect();
            r.frames(&qa, &mut fa);
            r.frames(&qb, &mut fb);
            r.sphere_centres(&fa, &mut ca);
            r.sphere_centres(&fb, &mut cb);
            for k in 0..r.spheres.len() {
                let bound = r.sphere_displacement(k, &dq);
                let moved = (ca[k] - cb[k]).norm();
                assert!(moved <= bound + 1e-12, "sphere {k}: moved {moved} > bound {bound}");
                assert!(bound <= r.link_displacement(r.spheres.link[k] as usize, &dq) + 1e-12);
            }
        }
    }

    /// The distance between two links of a self-collision pair changes by no more than the pair
    /// bound, which counts only the joints between them, on random motions.
    #[test]
    fn pair_bounds_bound_relative_motion() {
        for r in [four_link_chain(), sphere_arm()] {
            let mut rng = Rng::new(14, 0);
            let n = r.links.len();
            let (mut pa, mut pb) = (vec![Iso::identity(); n], vec![Iso::identity(); n]);
            assert!(!r.self_pairs.is_empty());
            for _ in 0..2000 {
                let qa = random_q(&r, &mut rng);
                let dq: Vec<f64> = (0..r.dof()).map(|_| rng.range(-0.2, 0.2)).collect();
                let qb: Vec<f64> = qa.iter().zip(&dq).map(|(a, d)| a + d).collect();
                r.link_poses(&qa, &mut pa);
                r.link_poses(&qb, &mut pb);
                for (p, &(a, b)) in r.self_pairs.iter().enumerate() {
                    let bound = r.pair_displacement(p, &dq);
                    assert!(bound <= r.link_displacement(a, &dq) + r.link_displacement(b, &dq) + 1e-12);
                    // Points of a, expressed relative to points of b, move by at most the bound.
                    // Points of the geometry: box corners, or the poles of each ball.
                    let corners = |l: usize| -> Vec<P3> {
                        match &r.links[l].spheres {
                            None => r.links[l].aabb.unwrap().vertices().to_vec(),
                            Some(set) => set
                                .centres
                                .iter()
                                .zip(&set.radii)
                                .flat_map(|(c, rad)| [V3::x(), V3::y(), V3::z(), -V3::x(), -V3::y(), -V3::z()].map(|e| P3::from(c + e * *rad)))
                                .collect(),
                        }
                    };
                    for x in corners(a) {
                        for y in corners(b) {
                            let before = (pa[a] * x - pa[b] * y).norm();
                            let after = (pb[a] * x - pb[b] * y).norm();
                            assert!((after - before).abs() <= bound + 1e-9, "pair {a}-{b}: {before} -> {after}, bound {bound}");
                        }
                    }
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
