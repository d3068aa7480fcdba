//! Exact homotopy-class labels for planar robots: winding numbers around the static obstacles
//! (an H-signature after Bhattacharya, Kumar and Likhachev, "Search-based path planning with
//! homotopy class constraints", 2010).
//!
//! A *label point* is a point p of the plane of the base's (x, y) such that the robot is in
//! collision at (p, theta) for every theta and every joint value: a point P of a static obstacle
//! that also lies on the rotation axis inside the robot's root link (rotating about the axis
//! keeps P where it is, so P stays inside the link). Each static obstacle piece gets one label
//! point when such a P is found (tested exactly with the solids' containment tests; pieces
//! above or below the robot, or a robot whose axis leaves its body, give none). No free path
//! goes through a label point, so a loop of free paths (path A, then path B backwards) that
//! winds around one cannot be contracted in free space: A and B are not homotopic. The label
//! of a path is the vector of winding numbers of the closed polygon "path, then straight back
//! from the goal to the start" around the label points, counted exactly by signed crossings of
//! a ray from each point (half-open rule, so every polygon gets an integer). Each ray runs along
//! an axis to the nearest side of the scene's bounds, which no free path goes beyond, so that
//! few roadmap edges cross it (the class search computes crossings for every edge it
//! relaxes); the winding number of a closed polygon does not depend on the ray. Two paths
//! with different labels are in different homotopy classes; paths with equal labels are
//! homologous with respect to the label points (the classes the label can tell apart).
//!
//! The orientation circle is ignored: paths that differ only by a full turn of the robot get
//! the same label.

use crate::collision::Checker;
use crate::geometry::{Iso, Piece, Solid, P3, V3};
use crate::robot::BaseKind;

/// Heights (fractions of the root link's extent) at which the rotation axis is tried.
const AXIS_HEIGHTS: usize = 9;
/// Triangles of a mesh piece tried for a point just inside one of its side faces.
const MESH_TRIANGLES: usize = 256;

pub struct PlanarLabels {
    /// Label points in the plane of the base's (x, y) DOFs, ordered by x (then y).
    pub points: Vec<[f64; 2]>,
    /// Index of the world piece each point lies in.
    pub pieces: Vec<usize>,
    /// The points by the direction of their rays (`Ray`), each list ordered along the axis
    /// the ray is orthogonal to: (that coordinate, the other, point index).
    rays: [Vec<(f64, f64, u32)>; 4],
    /// Per point: its ray's direction.
    dirs: Vec<Ray>,
}

/// Side masks of a configuration (see `PlanarLabels::sides`).
pub type Sides = (u64, u64);

/// Labels with at most this many points have side masks (one bit per point).
pub const MASKED_POINTS: usize = 64;

/// Ray directions: up (+y) and down (-y) rays are crossed by edges spanning their x; right
/// (+x) and left (-x) rays by edges spanning their y.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Ray {
    Up = 0,
    Down = 1,
    Right = 2,
    Left = 3,
}

const RAYS: [Ray; 4] = [Ray::Up, Ray::Down, Ray::Right, Ray::Left];

fn solid_contains(solid: &Solid, local: &P3) -> bool {
    match solid {
        Solid::Mesh(m) => m.contains(local),
        other => other.shape().contains_local_point(local),
    }
}

fn piece_contains(piece: &Piece, pose: &Iso, world: &P3) -> bool {
    solid_contains(&piece.solid, &pose.inverse_transform_point(world))
}

impl PlanarLabels {
    /// The label points of a planar robot among the checker's static obstacles; None when the
    /// robot is not planar, its base frame is tilted, or no label point exists.
    pub fn new(checker: &Checker) -> Option<PlanarLabels> {
        let robot = &checker.robot;
        if !matches!(robot.base, BaseKind::Planar2 | BaseKind::Planar3) {
            return None;
        }
        let base = robot.base_pose;
        // Rotations of the base must be about the world's vertical for the plane to be (x, y).
        if (base.rotation * V3::z()).z < 1.0 - 1e-9 {
            return None;
        }
        let heights = axis_heights(&robot.links[0].pieces);
        if heights.is_empty() {
            return None;
        }
        let world = &checker.world;
        let to_plane = |w: &P3| -> [f64; 2] {
            let l = base.inverse_transform_point(w);
            [l.x, l.y]
        };
        let mut found: Vec<([f64; 2], usize)> = Vec::new();
        for (k, piece) in world.pieces.iter().enumerate() {
            let pose = &world.poses[k];
            let hit = candidates(piece, pose).into_iter().find_map(|c| {
                heights.iter().find_map(|&z| {
                    let l = base.inverse_transform_point(&c);
                    let w = base * P3::new(l.x, l.y, z);
                    piece_contains(piece, pose, &w).then(|| to_plane(&w))
                })
            });
            if let Some(p) = hit {
                found.push((p, k));
            }
        }
        if found.is_empty() {
            return None;
        }
        found.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]).then(a.0[1].total_cmp(&b.0[1])).then(a.1.cmp(&b.1)));
        let s = &checker.space;
        let bounds = [s.lower[0], s.upper[0], s.lower[1], s.upper[1]];
        Some(PlanarLabels::with_rays(found.iter().map(|x| x.0).collect(), found.iter().map(|x| x.1).collect(), bounds))
    }

    /// Labels for given points, each ray towards the nearest side of `bounds` = [x lo, x hi,
    /// y lo, y hi].
    pub fn with_rays(points: Vec<[f64; 2]>, pieces: Vec<usize>, bounds: [f64; 4]) -> PlanarLabels {
        let mut rays: [Vec<(f64, f64, u32)>; 4] = Default::default();
        let mut dirs = Vec::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            let gaps = [(bounds[3] - p[1], Ray::Up), (p[1] - bounds[2], Ray::Down), (bounds[1] - p[0], Ray::Right), (p[0] - bounds[0], Ray::Left)];
            let dir = gaps.iter().min_by(|a, b| a.0.total_cmp(&b.0)).map_or(Ray::Up, |g| g.1);
            let (along, other) = if matches!(dir, Ray::Up | Ray::Down) { (p[0], p[1]) } else { (p[1], p[0]) };
            rays[dir as usize].push((along, other, i as u32));
            dirs.push(dir);
        }
        for r in &mut rays {
            r.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
        }
        PlanarLabels { points, pieces, rays, dirs }
    }

    /// Per ray direction, how many of its points lie before `q` along its axis: an edge whose
    /// ends have equal ranks crosses no ray.
    #[inline]
    pub fn ranks(&self, q: &[f64]) -> [u16; 4] {
        RAYS.map(|d| {
            let c = if matches!(d, Ray::Up | Ray::Down) { q[0] } else { q[1] };
            self.rays[d as usize].partition_point(|r| r.0 < c).min(u16::MAX as usize) as u16
        })
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Signed crossings of the straight edge a -> b with the rays of the label points:
    /// `f(point, +1)` when the edge crosses a ray counter-clockwise about its point (leftwards
    /// over an up ray, rightwards under a down ray, upwards right of a right ray, downwards
    /// left of a left ray), `f(point, -1)` the other way, so that a counter-clockwise loop round
    /// a point adds up to +1. A ray is crossed when the edge spans the ray's coordinate along its
    /// axis by the half-open rule (lo <= c < hi) and meets the ray's side of the point.
    #[inline]
    pub fn crossings(&self, a: &[f64], b: &[f64], mut f: impl FnMut(usize, i32)) {
        for d in RAYS {
            let list = &self.rays[d as usize];
            if list.is_empty() {
                continue;
            }
            let k = axis(d);
            let (lo, hi) = if a[k] <= b[k] { (a[k], b[k]) } else { (b[k], a[k]) };
            let first = list.partition_point(|r| r.0 < lo);
            for &(c, other, i) in &list[first..] {
                if c >= hi {
                    break;
                }
                if let Some(sg) = crossing(d, c, other, a, b) {
                    f(i as usize, sg);
                }
            }
        }
    }

    /// Side masks of a configuration, for labels of at most `MASKED_POINTS` points: bit i of
    /// the first when q lies past ray i's line along its axis (coordinate > the point's), of
    /// the second when q lies beyond point i in the ray's direction. An edge can cross ray i
    /// only if its ends differ in the first bit, and then does when both have the second and
    /// does not when neither has.
    pub fn sides(&self, q: &[f64]) -> Sides {
        let (mut past, mut beyond) = (0u64, 0u64);
        for (i, p) in self.points.iter().enumerate().take(MASKED_POINTS) {
            let d = self.dirs[i];
            let (k, o) = (axis(d), 1 - axis(d));
            past |= ((q[k] > p[k]) as u64) << i;
            beyond |= (is_beyond(d, q[o], p[o]) as u64) << i;
        }
        (past, beyond)
    }

    /// `sides` of many configurations given by their coordinates (x, y): one pass over the
    /// configurations per point, which the compiler vectorises.
    pub fn sides_of_all(&self, xs: &[f64], ys: &[f64]) -> Vec<Sides> {
        let mut past = vec![0u64; xs.len()];
        let mut beyond = vec![0u64; xs.len()];
        for (i, p) in self.points.iter().enumerate().take(MASKED_POINTS) {
            let d = self.dirs[i];
            let (along, across) = if axis(d) == 0 { (xs, ys) } else { (ys, xs) };
            let (pk, po) = (p[axis(d)], p[1 - axis(d)]);
            let up = matches!(d, Ray::Up | Ray::Right);
            for (m, &c) in past.iter_mut().zip(along) {
                *m |= ((c > pk) as u64) << i;
            }
            for (m, &c) in beyond.iter_mut().zip(across) {
                *m |= ((if up { c > po } else { c < po }) as u64) << i;
            }
        }
        past.into_iter().zip(beyond).collect()
    }

    /// `crossings` for an edge whose ends have the side masks `sa` and `sb` (the labels have
    /// at most `MASKED_POINTS` points): the same answers, mostly from the masks alone.
    #[inline]
    pub fn crossings_masked(&self, a: &[f64], sa: Sides, b: &[f64], sb: Sides, mut f: impl FnMut(usize, i32)) {
        let mut bits = sa.0 ^ sb.0;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if (sa.1 | sb.1) >> i & 1 == 0 {
                continue;
            }
            let d = self.dirs[i];
            let (k, o) = (axis(d), 1 - axis(d));
            if let Some(sg) = crossing(d, self.points[i][k], self.points[i][o], a, b) {
                f(i, sg);
            }
        }
    }

    /// The label of a path given as configurations (x, y first): winding numbers of the
    /// polygon closed by the straight return from its last configuration to its first.
    pub fn label(&self, configs: &[&[f64]]) -> Vec<i32> {
        let mut w = vec![0i32; self.points.len()];
        let n = configs.len();
        for k in 0..n {
            let (a, b) = (configs[k], configs[(k + 1) % n]);
            self.crossings(a, b, |i, s| w[i] += s);
        }
        w
    }
}

/// The coordinate a ray's direction runs across (x for up and down rays, y for the others).
#[inline]
fn axis(d: Ray) -> usize {
    if matches!(d, Ray::Up | Ray::Down) {
        0
    } else {
        1
    }
}

/// Is a coordinate `q` (across the ray's axis) beyond the point's `p` in the ray's direction?
#[inline]
fn is_beyond(d: Ray, q: f64, p: f64) -> bool {
    match d {
        Ray::Up | Ray::Right => q > p,
        Ray::Down | Ray::Left => q < p,
    }
}

/// The signed crossing of edge a -> b with the ray `d` of the point at (`c` along the axis,
/// `other` across it), given that the edge spans c (half-open). When both ends are beyond the
/// point or neither is, the answer needs no arithmetic, which keeps `crossings` and
/// `crossings_masked` identical.
#[inline]
fn crossing(d: Ray, c: f64, other: f64, a: &[f64], b: &[f64]) -> Option<i32> {
    let (k, o) = (axis(d), 1 - axis(d));
    let (ba, bb) = (is_beyond(d, a[o], other), is_beyond(d, b[o], other));
    let hit = if ba == bb { ba } else { is_beyond(d, a[o] + (c - a[k]) * (b[o] - a[o]) / (b[k] - a[k]), other) };
    if !hit {
        return None;
    }
    // Moving up the axis (a before c, b after it) or down; counter-clockwise is leftwards
    // over an up ray, rightwards under a down ray, upwards right of a right ray, downwards
    // left of a left ray.
    let forward = a[k] <= c;
    Some(match d {
        Ray::Up | Ray::Left => {
            if forward {
                -1
            } else {
                1
            }
        }
        Ray::Down | Ray::Right => {
            if forward {
                1
            } else {
                -1
            }
        }
    })
}

/// Heights z (in the root link's frame) at which the rotation axis (0, 0, z) lies inside the
/// root link: evenly spread over the link's extent.
fn axis_heights(pieces: &[Piece]) -> Vec<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in pieces {
        lo = lo.min(p.aabb.mins.z);
        hi = hi.max(p.aabb.maxs.z);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    (0..AXIS_HEIGHTS)
        .map(|i| lo + (hi - lo) * (i as f64 + 0.5) / AXIS_HEIGHTS as f64)
        .filter(|&z| pieces.iter().any(|p| piece_contains(p, &p.pose, &P3::new(0.0, 0.0, z))))
        .collect()
}

/// World points near which a piece is looked into: its centre, then (meshes) points just
/// behind side faces, where walls and furniture are thin.
fn candidates(piece: &Piece, pose: &Iso) -> Vec<P3> {
    let local = piece.solid.shape().compute_local_aabb();
    let mut out = vec![pose * local.center()];
    if let Some(m) = piece.solid.mesh() {
        let verts = m.mesh.vertices();
        let delta = 1e-3 * local.extents().norm();
        for tri in m.mesh.indices().iter().take(MESH_TRIANGLES) {
            let [a, b, c] = tri.map(|i| pose * verts[i as usize]);
            let n = (b - a).cross(&(c - a));
            let h = V3::new(n.x, n.y, 0.0);
            // Side faces only: a point behind a top or bottom face is at another height.
            if h.norm() < 0.7 * n.norm() || h.norm() == 0.0 {
                continue;
            }
            let h = h.normalize();
            let centre = P3::from((a.coords + b.coords + c.coords) / 3.0);
            out.push(centre - h * delta);
            out.push(centre + h * delta);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels_in(points: &[[f64; 2]], bounds: [f64; 4]) -> PlanarLabels {
        let mut points = points.to_vec();
        points.sort_by(|a, b| a[0].total_cmp(&b[0]));
        PlanarLabels::with_rays(points.clone(), (0..points.len()).collect(), bounds)
    }

    fn labels(points: &[[f64; 2]]) -> PlanarLabels {
        labels_in(points, [-10.0, 10.0, -10.0, 10.0])
    }

    #[test]
    fn counter_clockwise_loops_wind_plus_one() {
        let l = labels(&[[0.0, 0.0], [5.0, 0.0]]);
        let sq: Vec<[f64; 2]> = vec![[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
        let cfg: Vec<&[f64]> = sq.iter().map(|p| &p[..]).collect();
        assert_eq!(l.label(&cfg), vec![1, 0]);
        let rev: Vec<&[f64]> = sq.iter().rev().map(|p| &p[..]).collect();
        assert_eq!(l.label(&rev), vec![-1, 0]);
    }

    #[test]
    fn two_ways_round_a_point_differ_and_a_closing_line_through_it_still_counts_whole() {
        let l = labels(&[[0.0, 0.0]]);
        let above: Vec<[f64; 2]> = vec![[-2.0, 0.0], [0.0, 2.0], [2.0, 0.0]];
        let below: Vec<[f64; 2]> = vec![[-2.0, 0.0], [0.0, -2.0], [2.0, 0.0]];
        let la = l.label(&above.iter().map(|p| &p[..]).collect::<Vec<_>>());
        let lb = l.label(&below.iter().map(|p| &p[..]).collect::<Vec<_>>());
        // The straight return runs through the point: the half-open rule still gives integers
        // whose difference is the winding number of the loop above-then-below (clockwise: -1).
        assert_eq!(la[0] - lb[0], -1);
    }

    #[test]
    fn the_walled_room_gives_label_points_inside_its_obstacles() {
        use crate::collision::tests::room_checker;
        let c = room_checker();
        let l = PlanarLabels::new(&c).expect("a planar box robot in a room with obstacles");
        let mut s = c.scratch();
        for p in &l.points {
            for k in 0..16 {
                let th = -std::f64::consts::PI + k as f64 * std::f64::consts::PI / 8.0;
                assert!(!c.is_valid(&[p[0], p[1], th], &mut s), "label point {p:?} is free at theta {th}");
            }
        }
        assert!(l.points.windows(2).all(|w| w[0][0] <= w[1][0]));
    }
}
