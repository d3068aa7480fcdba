//! Self-clearance tables: for a self-collision pair whose relative pose depends on at most three
//! DOFs, a lower bound on the distance between the two links over boxes of those DOFs, made
//! once per robot.
//!
//! Why: the pairs of neighbouring links (two or three joints apart) sit within a centimetre or
//! two of each other over much of their range, so their sphere covers meet and every
//! configuration check pays the exact narrow phase on their pieces (GJK over convex
//! decompositions: half of a mesh arm's check). Their relative pose depends on a few joint
//! values only, so the answer can be tabulated: a k-d tree over those DOFs whose leaves hold a
//! distance lower bound valid over the whole leaf box, from the exact distance at the box's
//! centre minus how far the pair's distance can change within the box (the pair's motion bound
//! `pair_disp`, a Lipschitz bound). A leaf with a positive bound proves the pair apart for every
//! configuration in it, so the check skips the pair; anywhere else (near contact, in contact,
//! outside the joint limits) the check runs as it always did. Answers never change: the table
//! only skips work whose outcome it has proved.

use super::{JointKind, Link, RobotModel, Source};
use crate::cache::{Reader, Writer};
use crate::geometry::{pieces_intersect, Iso, Piece};
use parry3d_f64::query::details::distance_support_map_support_map;
use parry3d_f64::query::{DefaultQueryDispatcher, QueryDispatcher};
use rayon::prelude::*;
use std::collections::VecDeque;
use std::f64::consts::PI;

/// Pairs depending on more DOFs than this get no table (their boundary in joint space grows
/// too fast with the dimension for a table to pay).
pub const MAX_TABLE_DOFS: usize = 3;
/// Exact distance evaluations a table may spend: a few milliseconds per pair.
const MAX_EVALUATIONS: usize = 4_000;
/// Leaves free at their centre are split while the distance may change by more than this
/// within them: pairs closer than about twice this are left to the exact check.
const FINE_SLACK: f64 = 0.002;
/// Leaves in contact at their centre are split only while coarse: their free corners matter
/// less than the boundary seen from the free side.
const COARSE_SLACK: f64 = 0.02;
/// Distances computed beyond this (plus the leaf's slack) are not needed: the leaf is proved.
const DISTANCE_CAP: f64 = 0.02;
/// Kept off every bound, for the rounding of the distance queries.
const ROUNDING: f64 = 1e-7;

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Index of the first of the two children (0: a leaf; the root is never a child).
    child: u32,
    /// DOF (index into the table's `dofs`) an inner node splits.
    dim: u8,
    /// An inner node's split value (its box's midpoint along `dim`: below it, the first
    /// child); a leaf's distance lower bound over its box (0: nothing proved).
    value: f64,
}

/// One self-collision pair's table (see the module docs).
#[derive(Clone, Debug)]
pub struct PairTable {
    /// The DOFs the pair's relative pose depends on, and the box of their values covered.
    dofs: Vec<usize>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    nodes: Vec<Node>,
}

impl PairTable {
    /// A lower bound on the distance between the pair's links at q (0: not proved apart).
    #[inline]
    pub fn clearance(&self, q: &[f64]) -> f64 {
        for (i, &d) in self.dofs.iter().enumerate() {
            if !(q[d] >= self.lo[i] && q[d] <= self.hi[i]) {
                return 0.0;
            }
        }
        let mut n = 0usize;
        loop {
            let node = self.nodes[n];
            if node.child == 0 {
                return node.value;
            }
            // Branch free: the side taken is data the predictor cannot learn.
            n = node.child as usize + (q[self.dofs[node.dim as usize]] >= node.value) as usize;
        }
    }

    /// Leaves of the tree and how many of them prove the pair apart (for reports and tests).
    pub fn leaves(&self) -> (usize, usize) {
        let leaves = self.nodes.iter().filter(|n| n.child == 0);
        let proved = leaves.clone().filter(|n| n.value > 0.0).count();
        (leaves.count(), proved)
    }

    /// The DOFs the table is indexed by.
    pub fn dofs(&self) -> &[usize] {
        &self.dofs
    }
}

impl RobotModel {
    /// A table for every self-collision pair that depends on 1..=MAX_TABLE_DOFS DOFs of finite
    /// range (None for the others), built in parallel.
    pub(super) fn self_clearance_tables(&self) -> Vec<Option<PairTable>> {
        (0..self.self_pairs.len()).into_par_iter().map(|p| self.pair_table(p)).collect()
    }

    fn pair_table(&self, p: usize) -> Option<PairTable> {
        let row = &self.pair_disp[p];
        let dofs: Vec<usize> = (0..row.len()).filter(|&d| row[d] > 0.0).collect();
        if dofs.is_empty() || dofs.len() > MAX_TABLE_DOFS {
            return None;
        }
        let limits: Vec<(f64, f64)> = dofs.iter().map(|&d| self.dof_limits(d)).collect::<Option<_>>()?;
        let (a, b) = self.self_pairs[p];
        let weights: Vec<f64> = dofs.iter().map(|&d| row[d]).collect();
        let mut q = vec![0.0; self.dof()];
        let mut poses = vec![Iso::identity(); self.links.len()];
        let mut distance = |x: &[f64], cap: f64| {
            for (&d, &v) in dofs.iter().zip(x) {
                q[d] = v;
            }
            self.link_poses(&q, &mut poses);
            exact_link_distance(&self.links[a], &poses[a], &self.links[b], &poses[b], cap)
        };
        let (lo, hi): (Vec<f64>, Vec<f64>) = limits.into_iter().unzip();
        let cache = crate::cache::global();
        let key = cache.dir.as_ref().map(|_| self.table_key(p, &dofs, &lo, &hi, &weights));
        if let Some(nodes) = key.as_ref().and_then(|k| cache.get("selfclear", k)).and_then(|v| decode_nodes(&v, dofs.len())) {
            return Some(PairTable { dofs, lo, hi, nodes });
        }
        let nodes = build_tree(&lo, &hi, &weights, &mut distance);
        if let Some(k) = key {
            cache.put("selfclear", &k, &encode_nodes(&nodes));
        }
        Some(PairTable { dofs, lo, hi, nodes })
    }

    /// Everything pair p's table is computed from: the build's constants, the DOFs, their
    /// ranges and weights, both links' pieces and every joint between the links.
    fn table_key(&self, p: usize, dofs: &[usize], lo: &[f64], hi: &[f64], weights: &[f64]) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.u32(TABLE_FORMAT);
        w.f64s(&[MAX_EVALUATIONS as f64, FINE_SLACK, COARSE_SLACK, DISTANCE_CAP, ROUNDING]);
        w.f64s(&dofs.iter().map(|&d| d as f64).collect::<Vec<_>>());
        w.f64s(lo);
        w.f64s(hi);
        w.f64s(weights);
        let (a, b) = self.self_pairs[p];
        for l in [a, b] {
            w.u32(self.links[l].pieces.len() as u32);
            self.links[l].pieces.iter().for_each(|piece| piece.describe(&mut w.0));
            // The joints from the link up to the root: those above the pair's common link
            // move both links alike, but the row of DOFs says which count.
            let mut cur = l;
            while let Some(j) = self.joints.iter().position(|j| j.child == cur) {
                let joint = &self.joints[j];
                let (t, r) = (joint.origin.translation.vector, joint.origin.rotation.coords);
                let (pt, pr) = (joint.post.translation.vector, joint.post.rotation.coords);
                let (kind, dof, multiplier, offset) = match self.source[j] {
                    Source::Fixed => (0.0, 0.0, 0.0, 0.0),
                    Source::Dof(d) => (1.0, d as f64, 1.0, 0.0),
                    Source::Mimic { dof, multiplier, offset } => (2.0, dof as f64, multiplier, offset),
                };
                let motion = JointKind::ALL.iter().position(|k| *k == joint.kind).unwrap_or(0) as f64;
                w.f64s(&[t.x, t.y, t.z, r.x, r.y, r.z, r.w, pt.x, pt.y, pt.z, pr.x, pr.y, pr.z, pr.w, joint.axis.x, joint.axis.y, joint.axis.z]);
                w.f64s(&[motion, kind, dof, multiplier, offset]);
                cur = joint.parent;
            }
        }
        w.0
    }

    /// The range of DOF d's values (None when it has none a table could cover).
    fn dof_limits(&self, d: usize) -> Option<(f64, f64)> {
        let j = self.joint_dof.iter().position(|&x| x == Some(d))?;
        let (lo, hi) = match self.joints[j].kind {
            JointKind::Continuous => (-PI, PI),
            JointKind::Revolute | JointKind::Prismatic => super::mimic::followed_limits(&self.joints, j),
            JointKind::Fixed => return None,
        };
        // A DOF followed by a mimic moves that joint too: its row weight already counts it.
        debug_assert!(self.source.iter().any(|s| matches!(s, Source::Dof(x) if *x == d)));
        (lo.is_finite() && hi.is_finite() && lo < hi).then_some((lo, hi))
    }
}

/// Version of the tables' cache entries (their build rule and encoding).
const TABLE_FORMAT: u32 = 2;

fn encode_nodes(nodes: &[Node]) -> Vec<u8> {
    let mut w = Writer(Vec::with_capacity(4 + 16 * nodes.len()));
    w.u32(nodes.len() as u32);
    for n in nodes {
        w.u32(n.child);
        w.u32(n.dim as u32);
        w.f64(n.value);
    }
    w.0
}

/// The nodes `encode_nodes` wrote (None unless they form a sound tree: children after their
/// parent, inside the table, splitting a DOF the table has).
fn decode_nodes(bytes: &[u8], k: usize) -> Option<Vec<Node>> {
    let mut r = Reader(bytes);
    let n = r.u32()? as usize;
    if n == 0 || n > bytes.len() / 16 {
        return None;
    }
    let mut nodes = Vec::with_capacity(n);
    for i in 0..n {
        let (child, dim, value) = (r.u32()?, r.u32()?, r.f64()?);
        let sound_child = child == 0 || (child as usize > i && (child as usize) + 1 < n);
        let sound_value = value.is_finite() && (child != 0 || value >= 0.0);
        if !sound_child || dim as usize >= k || !sound_value {
            return None;
        }
        nodes.push(Node { child, dim: dim as u8, value });
    }
    r.is_empty().then_some(nodes)
}

/// The k-d tree over the box `lo..hi`, breadth first (coarse leaves first, so a spent budget
/// leaves fine leaves unproved, never wrong): a box is a proved leaf when the distance at its
/// centre exceeds how much the distance can change within it; else it is split at the midpoint
/// of the DOF along which the distance can change most, while that change is above the slack
/// its centre's state allows.
fn build_tree(lo: &[f64], hi: &[f64], weights: &[f64], distance: &mut impl FnMut(&[f64], f64) -> f64) -> Vec<Node> {
    let k = lo.len();
    let mut nodes = vec![Node { child: 0, dim: 0, value: 0.0 }];
    let mut queue = VecDeque::from([(0usize, lo.to_vec(), hi.to_vec())]);
    let mut centre = vec![0.0; k];
    let mut evaluations = 0;
    while let Some((n, blo, bhi)) = queue.pop_front() {
        if evaluations == MAX_EVALUATIONS {
            break;
        }
        evaluations += 1;
        let mut slack = 0.0;
        for i in 0..k {
            centre[i] = 0.5 * (blo[i] + bhi[i]);
            slack += weights[i] * 0.5 * (bhi[i] - blo[i]);
        }
        let d = distance(&centre, slack + DISTANCE_CAP);
        if d - slack > ROUNDING {
            nodes[n].value = d - slack - ROUNDING;
            continue;
        }
        if slack <= if d > 0.0 { FINE_SLACK } else { COARSE_SLACK } {
            continue;
        }
        let dim = (0..k).max_by(|&x, &y| (weights[x] * (bhi[x] - blo[x])).total_cmp(&(weights[y] * (bhi[y] - blo[y])))).expect("k >= 1");
        let mid = 0.5 * (blo[dim] + bhi[dim]);
        let child = nodes.len();
        nodes[n] = Node { child: child as u32, dim: dim as u8, value: mid };
        nodes.push(Node { child: 0, dim: 0, value: 0.0 });
        nodes.push(Node { child: 0, dim: 0, value: 0.0 });
        let (mut lo_half, mut hi_half) = (bhi.clone(), blo.clone());
        lo_half[dim] = mid;
        hi_half[dim] = mid;
        queue.push_back((child, blo, lo_half));
        queue.push_back((child + 1, hi_half, bhi));
    }
    nodes
}

/// Distance between two links' exact models (their own spheres, or their pieces) at the given
/// poses: 0 when they meet; at least `cap` when that is all that needed showing.
pub fn exact_link_distance(la: &Link, pa: &Iso, lb: &Link, pb: &Iso, cap: f64) -> f64 {
    match (&la.spheres, &lb.spheres) {
        (Some(sa), Some(sb)) => {
            let mut best = cap;
            for (ca, ra) in sa.centres.iter().zip(&sa.radii) {
                let wa = pa * nalgebra::Point3::from(*ca);
                for (cb, rb) in sb.centres.iter().zip(&sb.radii) {
                    let wb = pb * nalgebra::Point3::from(*cb);
                    best = best.min((wa - wb).norm() - ra - rb);
                }
            }
            best.max(0.0)
        }
        (Some(_), None) => pieces_distance(&la.pieces, pa, &lb.pieces, pb, cap),
        (None, Some(_)) => pieces_distance(&la.pieces, pa, &lb.pieces, pb, cap),
        (None, None) => {
            // What is farther than `cap` from a link's hull is farther from its pieces: one GJK
            // call settles most coarse boxes.
            if let (Some(ha), Some(hb)) = (&la.hull, &lb.hull) {
                if piece_distance(ha, &(pa * ha.pose), hb, &(pb * hb.pose)).is_some_and(|d| d >= cap) {
                    return cap;
                }
            }
            pieces_distance(&la.pieces, pa, &lb.pieces, pb, cap)
        }
    }
}

/// Distance between two sets of solid pieces (a sphere link's pieces are its balls): 0 when
/// any two overlap as solids, else the least distance between them. Pairs are taken nearest
/// bounding spheres first, and skipped once their bounding spheres are farther apart than the
/// best so far; a pair parry has no query for counts as contact (0: nothing proved).
fn pieces_distance(a: &[Piece], pa: &Iso, b: &[Piece], pb: &Iso, cap: f64) -> f64 {
    let wa: Vec<Iso> = a.iter().map(|x| pa * x.pose).collect();
    let wb: Vec<Iso> = b.iter().map(|y| pb * y.pose).collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(a.len() * b.len());
    for (i, x) in a.iter().enumerate() {
        let cx = wa[i] * x.sphere_centre;
        for (j, y) in b.iter().enumerate() {
            let apart = (cx - wb[j] * y.sphere_centre).norm() - x.sphere_radius - y.sphere_radius;
            if apart < cap {
                pairs.push((apart, i, j));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut best = cap;
    for (apart, i, j) in pairs {
        if apart >= best {
            break;
        }
        match piece_distance(&a[i], &wa[i], &b[j], &wb[j]) {
            Some(d) if d > 0.0 => best = best.min(d),
            _ => return 0.0,
        }
    }
    best
}

/// Distance between two placed pieces as solids (0 when they overlap, a piece inside a hollow
/// mesh included; for disjoint solids the distance of their surfaces is theirs). Convex pieces
/// go to GJK directly: parry's own box-box distance is wrong for some parallel boxes.
fn piece_distance(x: &Piece, wx: &Iso, y: &Piece, wy: &Iso) -> Option<f64> {
    if (x.solid.mesh().is_some() || y.solid.mesh().is_some()) && pieces_intersect(x, wx, y, wy) {
        return Some(0.0);
    }
    let pos12 = wx.inv_mul(wy);
    match (x.support_map(), y.support_map()) {
        (Some(sa), Some(sb)) => Some(distance_support_map_support_map(&pos12, sa, sb)),
        _ => DefaultQueryDispatcher.distance(&pos12, x.solid.shape(), y.solid.shape()).ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::V3;
    use crate::rng::Rng;
    use crate::robot::tests::{four_link_chain, random_q, sphere_arm};

    /// Every table's bound is below the pair's true distance, on random configurations of
    /// robots of boxes and of spheres, and the tables prove most far configurations.
    #[test]
    fn bounds_never_exceed_the_distance() {
        for robot in [four_link_chain(), sphere_arm()] {
            let tables = robot.self_clearance_tables();
            assert!(tables.iter().any(|t| t.is_some()), "{}: some pair gets a table", robot.name);
            let mut rng = Rng::new(7, 0);
            let mut poses = vec![Iso::identity(); robot.links.len()];
            let (mut proved, mut apart) = (0, 0);
            for _ in 0..3000 {
                let q = random_q(&robot, &mut rng);
                robot.link_poses(&q, &mut poses);
                for (p, t) in tables.iter().enumerate() {
                    let Some(t) = t else { continue };
                    let (a, b) = robot.self_pairs[p];
                    let d = exact_link_distance(&robot.links[a], &poses[a], &robot.links[b], &poses[b], f64::INFINITY);
                    let bound = t.clearance(&q);
                    assert!(bound <= d + 1e-12, "{}: pair {p} bound {bound} > distance {d} at {q:?}", robot.name);
                    assert!(
                        bound <= 0.0 || !inflated_boxes_meet(&robot.links[a], &poses[a], &robot.links[b], &poses[b], bound),
                        "{}: pair {p} at {q:?}",
                        robot.name
                    );
                    if d > 0.02 {
                        apart += 1;
                        proved += (bound > 0.0) as usize;
                    }
                }
            }
            assert!(proved * 10 >= apart * 9, "{}: {proved} of {apart} configurations 2 cm apart proved", robot.name);
        }
    }

    /// Independently of the distance query: do the link's boxes meet when b's are rounded by
    /// `r` (parry's intersection test of a box against a rounded box)? False for other pieces.
    fn inflated_boxes_meet(la: &Link, pa: &Iso, lb: &Link, pb: &Iso, r: f64) -> bool {
        use crate::geometry::Solid;
        use parry3d_f64::shape::RoundCuboid;
        la.pieces.iter().any(|x| {
            lb.pieces.iter().any(|y| match (&x.solid, &y.solid) {
                (Solid::Cuboid(cx), Solid::Cuboid(cy)) => {
                    let round = RoundCuboid { inner_shape: *cy, border_radius: r };
                    parry3d_f64::query::intersection_test(&(pa * x.pose), cx, &(pb * y.pose), &round).unwrap()
                }
                _ => false,
            })
        })
    }

    /// Cached tables read back as built; a changed joint or piece changes the key; damaged
    /// bytes are refused.
    #[test]
    fn cache_entries_round_trip_and_keys_follow_the_model() {
        let robot = four_link_chain();
        let (p, t) = robot.pair_tables.iter().enumerate().find_map(|(p, t)| t.as_ref().map(|t| (p, t))).unwrap();
        let bytes = encode_nodes(&t.nodes);
        let back = decode_nodes(&bytes, t.dofs.len()).unwrap();
        assert_eq!(back.len(), t.nodes.len());
        assert!(back.iter().zip(&t.nodes).all(|(x, y)| x.child == y.child && x.dim == y.dim && x.value.to_bits() == y.value.to_bits()));
        assert!(decode_nodes(&bytes[..bytes.len() - 3], t.dofs.len()).is_none());
        assert!(decode_nodes(&bytes, 0).is_none() || t.nodes.len() == 1);
        let key = |r: &RobotModel| {
            let row = &r.pair_disp[p];
            r.table_key(p, &t.dofs, &t.lo, &t.hi, &t.dofs.iter().map(|&d| row[d]).collect::<Vec<_>>())
        };
        let mut moved = four_link_chain();
        assert_eq!(key(&robot), key(&moved));
        moved.joints[1].origin = Iso::translation(1.7, 0.0, 0.0);
        assert_ne!(key(&robot), key(&moved));
    }

    /// Outside the covered range nothing is proved.
    #[test]
    fn outside_the_limits_nothing_is_proved() {
        let robot = four_link_chain();
        let tables = robot.self_clearance_tables();
        let t = tables.iter().flatten().next().unwrap();
        let mut q = vec![0.0; robot.dof()];
        q[t.dofs()[0]] = 10.0;
        assert_eq!(t.clearance(&q), 0.0);
        q[t.dofs()[0]] = f64::NAN;
        assert_eq!(t.clearance(&q), 0.0);
    }

    /// The distance of two links' exact models, against closed forms.
    #[test]
    fn exact_distance_of_boxes_and_balls() {
        let boxes = |x: f64| {
            let a = crate::robot::tests::box_link("a", 0.5, 0.5, 0.5, V3::zeros());
            let b = crate::robot::tests::box_link("b", 0.5, 0.5, 0.5, V3::zeros());
            exact_link_distance(&a, &Iso::identity(), &b, &Iso::translation(x, 0.0, 0.0), f64::INFINITY)
        };
        assert!((boxes(1.3) - 0.3).abs() < 1e-9);
        assert_eq!(boxes(0.9), 0.0);
        assert!((boxes(1.3 + 0.05) - 0.35).abs() < 1e-9);
        let ball = Link::new("s", vec![Piece::ball(0.2, Iso::identity()).unwrap()]);
        let cube = crate::robot::tests::box_link("c", 0.5, 0.5, 0.5, V3::zeros());
        let d = exact_link_distance(&ball, &Iso::translation(1.0, 0.0, 0.0), &cube, &Iso::identity(), f64::INFINITY);
        assert!((d - 0.3).abs() < 1e-9, "{d}");
        let d = exact_link_distance(&ball, &Iso::translation(1.0, 0.0, 0.0), &ball, &Iso::identity(), f64::INFINITY);
        assert!((d - 0.6).abs() < 1e-9, "{d}");
        // With a cap, distances past it are reported as the cap.
        assert_eq!(exact_link_distance(&ball, &Iso::translation(5.0, 0.0, 0.0), &ball, &Iso::identity(), 0.1), 0.1);
    }
}
