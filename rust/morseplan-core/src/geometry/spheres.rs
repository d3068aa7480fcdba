//! Sphere-modelled bodies: the fast narrow phase of articulated robots.
//!
//! A link whose collision geometry is spheres (the common "spherized" arm model) is checked as
//! those spheres, exactly. A sphere of radius r centred at p meets a solid exactly when the
//! distance from p to the solid is at most r, so every test here is a point-to-solid distance:
//! in closed form for boxes, balls, cylinders and capsules; bounded below by the face planes for
//! convex polyhedra (exact inside, refined by parry only when the bound cannot decide); and by
//! parry's point projection plus the solid's inside test for meshes.
//!
//! Distances are unsigned (0 inside the solid), which is all a sphere test needs: collision when
//! `distance <= r`, clearance above a margin m when `distance > r + m`.

use super::{Iso, Piece, Solid, P3, V3};
use nalgebra::Matrix3;
use parry3d_f64::query::PointQuery;

/// A rigid frame as a rotation matrix (row-major) and a translation: what forward kinematics of
/// sphere models produces, since placing many points needs the matrix, not a quaternion. The
/// arithmetic is written out: it is the inner loop of every sphere-model check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub r: [f64; 9],
    pub t: [f64; 3],
}

impl Frame {
    pub fn identity() -> Self {
        Frame { r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], t: [0.0; 3] }
    }

    pub fn new(rot: &Matrix3<f64>, pos: &V3) -> Self {
        let mut r = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                r[3 * i + j] = rot[(i, j)];
            }
        }
        Frame { r, t: [pos.x, pos.y, pos.z] }
    }

    pub fn from_iso(iso: &Iso) -> Self {
        Self::new(iso.rotation.to_rotation_matrix().matrix(), &iso.translation.vector)
    }

    pub fn rot(&self) -> Matrix3<f64> {
        Matrix3::from_row_slice(&self.r)
    }

    pub fn pos(&self) -> V3 {
        V3::new(self.t[0], self.t[1], self.t[2])
    }

    pub fn to_iso(&self) -> Iso {
        let rot = nalgebra::Rotation3::from_matrix_unchecked(self.rot());
        Iso::from_parts(self.pos().into(), nalgebra::UnitQuaternion::from_rotation_matrix(&rot))
    }

    #[inline]
    pub fn mul(&self, o: &Frame) -> Frame {
        let (a, b) = (&self.r, &o.r);
        let mut r = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
            }
        }
        let mut t = [0.0; 3];
        for (i, ti) in t.iter_mut().enumerate() {
            *ti = a[3 * i] * o.t[0] + a[3 * i + 1] * o.t[1] + a[3 * i + 2] * o.t[2] + self.t[i];
        }
        Frame { r, t }
    }

    /// This frame turned by angle (sin s, cos c) about its own z axis: self * Rz.
    #[inline]
    pub fn turn_z(&self, s: f64, c: f64) -> Frame {
        let mut r = self.r;
        for i in 0..3 {
            let (x, y) = (self.r[3 * i], self.r[3 * i + 1]);
            r[3 * i] = c * x + s * y;
            r[3 * i + 1] = c * y - s * x;
        }
        Frame { r, t: self.t }
    }

    #[inline]
    pub fn apply(&self, p: &V3) -> V3 {
        let r = &self.r;
        V3::new(
            r[0] * p.x + r[1] * p.y + r[2] * p.z + self.t[0],
            r[3] * p.x + r[4] * p.y + r[5] * p.z + self.t[1],
            r[6] * p.x + r[7] * p.y + r[8] * p.z + self.t[2],
        )
    }

    /// The point p (world) in this frame's coordinates.
    #[inline]
    pub fn inverse_apply(&self, p: &V3) -> V3 {
        let r = &self.r;
        let (x, y, z) = (p.x - self.t[0], p.y - self.t[1], p.z - self.t[2]);
        V3::new(r[0] * x + r[3] * y + r[6] * z, r[1] * x + r[4] * y + r[7] * z, r[2] * x + r[5] * y + r[8] * z)
    }
}

/// Points as three coordinate arrays (struct of arrays): sphere centres laid out for the
/// vectorised kernels.
#[derive(Clone, Debug, Default)]
pub struct Points {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

/// A slice of `Points`.
#[derive(Clone, Copy, Debug)]
pub struct PointsRef<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
}

impl Points {
    pub fn zeros(n: usize) -> Self {
        Points { x: vec![0.0; n], y: vec![0.0; n], z: vec![0.0; n] }
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
    }

    pub fn push(&mut self, p: V3) {
        self.x.push(p.x);
        self.y.push(p.y);
        self.z.push(p.z);
    }

    #[inline]
    pub fn set(&mut self, k: usize, p: V3) {
        self.x[k] = p.x;
        self.y[k] = p.y;
        self.z[k] = p.z;
    }

    pub fn slice(&self, r: std::ops::Range<usize>) -> PointsRef<'_> {
        PointsRef { x: &self.x[r.clone()], y: &self.y[r.clone()], z: &self.z[r] }
    }

    pub fn all(&self) -> PointsRef<'_> {
        self.slice(0..self.len())
    }
}

impl<'a> PointsRef<'a> {
    /// Points `r` of this slice.
    #[inline]
    pub fn sub(&self, r: std::ops::Range<usize>) -> PointsRef<'a> {
        PointsRef { x: &self.x[r.clone()], y: &self.y[r.clone()], z: &self.z[r] }
    }

    #[inline]
    pub fn len(&self) -> usize {
        self.x.len()
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    #[inline]
    pub fn get(&self, k: usize) -> V3 {
        V3::new(self.x[k], self.y[k], self.z[k])
    }
}

/// Spheres of one link in its own frame, in struct-of-arrays form, with a sphere that bounds
/// them all (the link's broad phase) and clusters of neighbouring spheres (the middle level of
/// pair tests: two links' spheres meet only where two of their clusters do).
#[derive(Clone, Debug, Default)]
pub struct SphereSet {
    pub centres: Vec<V3>,
    pub radii: Vec<f64>,
    pub bound_centre: V3,
    pub bound_radius: f64,
    pub clusters: Vec<Cluster>,
}

/// Consecutive spheres `start..end` of a set, all within `radius` of the centre of sphere `rep`
/// (one of them, so the cluster is placed with its spheres: no centre of its own to move).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cluster {
    pub start: u32,
    pub end: u32,
    pub rep: u32,
    pub radius: f64,
}

/// Spheres per cluster.
pub const CLUSTER_SIZE: usize = 8;

impl SphereSet {
    /// The spheres of `pieces` when every piece is a ball (None otherwise, or when empty).
    pub fn from_pieces(pieces: &[Piece]) -> Option<SphereSet> {
        let mut spheres = Vec::with_capacity(pieces.len());
        for p in pieces {
            let Solid::Ball(b) = &p.solid else { return None };
            spheres.push((p.pose.translation.vector, b.radius));
        }
        Self::from_spheres(&spheres)
    }

    /// A set of the given spheres (centre, radius) (None when empty). The spheres are
    /// reordered along the set's longest extent so that clusters are runs of neighbours.
    pub fn from_spheres(spheres: &[(V3, f64)]) -> Option<SphereSet> {
        if spheres.is_empty() {
            return None;
        }
        let mut lo = spheres[0].0;
        let mut hi = lo;
        for (c, _) in spheres {
            lo = lo.inf(c);
            hi = hi.sup(c);
        }
        let axis = (hi - lo).imax();
        let mut order: Vec<usize> = (0..spheres.len()).collect();
        order.sort_by(|&a, &b| spheres[a].0[axis].total_cmp(&spheres[b].0[axis]));
        let mut set =
            SphereSet { centres: order.iter().map(|&k| spheres[k].0).collect(), radii: order.iter().map(|&k| spheres[k].1).collect(), ..Default::default() };
        set.bound();
        set.cluster();
        Some(set)
    }

    fn cluster(&mut self) {
        self.clusters = (0..self.centres.len())
            .step_by(CLUSTER_SIZE)
            .map(|start| {
                let end = (start + CLUSTER_SIZE).min(self.centres.len());
                // The member nearest the members' box centre represents the cluster.
                let (mut lo, mut hi) = (self.centres[start], self.centres[start]);
                for c in &self.centres[start..end] {
                    lo = lo.inf(c);
                    hi = hi.sup(c);
                }
                let mid = (lo + hi) * 0.5;
                let rep =
                    (start..end).min_by(|&a, &b| (self.centres[a] - mid).norm_squared().total_cmp(&(self.centres[b] - mid).norm_squared())).unwrap_or(start);
                let radius = (start..end).map(|k| (self.centres[k] - self.centres[rep]).norm() + self.radii[k]).fold(0.0, f64::max);
                Cluster { start: start as u32, end: end as u32, rep: rep as u32, radius }
            })
            .collect();
    }

    fn bound(&mut self) {
        // Centre of the centres' box: simple, and within a few percent of the tightest sphere for
        // the chains of spheres links are made of.
        let mut lo = self.centres[0];
        let mut hi = lo;
        for c in &self.centres {
            lo = lo.inf(c);
            hi = hi.sup(c);
        }
        self.bound_centre = (lo + hi) * 0.5;
        self.bound_radius = self.centres.iter().zip(&self.radii).map(|(c, r)| (c - self.bound_centre).norm() + r).fold(0.0, f64::max);
    }

    pub fn len(&self) -> usize {
        self.centres.len()
    }

    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }
}

/// A solid placed in the world, in the form sphere tests need.
#[derive(Clone, Debug)]
pub enum Target {
    /// Box: `to_local` maps world points into the box frame; `half` its half extents.
    Box {
        to_local: Frame,
        half: V3,
    },
    Ball {
        centre: V3,
        radius: f64,
    },
    /// Cylinder along the local y axis (parry's convention), of the given half height.
    Cylinder {
        to_local: Frame,
        radius: f64,
        half_height: f64,
    },
    /// Capsule: the segment a-b (world) grown by `radius`.
    Capsule {
        a: V3,
        b: V3,
        radius: f64,
    },
    /// Convex polyhedron with its outward face planes (n . x <= d inside); exact distances come
    /// from parry when the planes cannot decide.
    Convex {
        planes: Vec<(V3, f64)>,
    },
    /// Anything else (non-convex meshes): parry's projection and the solid's inside test.
    General,
}

impl Target {
    /// The sphere-test form of `piece` placed at world pose `pose` (body pose * piece pose).
    pub fn new(piece: &Piece, pose: &Iso) -> Target {
        let frame = Frame::from_iso(pose);
        let to_local = frame;
        match &piece.solid {
            Solid::Cuboid(c) => Target::Box { to_local, half: c.half_extents },
            Solid::Ball(b) => Target::Ball { centre: frame.pos(), radius: b.radius },
            Solid::Cylinder(c) => Target::Cylinder { to_local, radius: c.radius, half_height: c.half_height },
            Solid::Capsule(c) => Target::Capsule { a: frame.apply(&c.segment.a.coords), b: frame.apply(&c.segment.b.coords), radius: c.radius },
            Solid::Convex(_) => {
                let rot = frame.rot();
                let t = frame.pos();
                let planes = piece
                    .planes
                    .iter()
                    .map(|(n, d)| {
                        let n = rot * n;
                        (n, d + n.dot(&t))
                    })
                    .collect();
                Target::Convex { planes }
            }
            Solid::Mesh(_) => Target::General,
        }
    }

    /// A lower bound on the distance from `p` to the solid (exact except for `Convex`, whose
    /// bound is the largest face-plane distance, and `General`, which has none: 0).
    #[inline]
    pub fn distance_bound(&self, p: &V3) -> f64 {
        match self {
            Target::Box { to_local, half } => {
                let l = to_local.inverse_apply(p);
                let q = V3::new((l.x.abs() - half.x).max(0.0), (l.y.abs() - half.y).max(0.0), (l.z.abs() - half.z).max(0.0));
                q.norm()
            }
            Target::Ball { centre, radius } => ((p - centre).norm() - radius).max(0.0),
            Target::Cylinder { to_local, radius, half_height } => {
                let l = to_local.inverse_apply(p);
                let radial = ((l.x * l.x + l.z * l.z).sqrt() - radius).max(0.0);
                let axial = (l.y.abs() - half_height).max(0.0);
                (radial * radial + axial * axial).sqrt()
            }
            Target::Capsule { a, b, radius } => (point_segment_distance(p, a, b) - radius).max(0.0),
            Target::Convex { planes } => planes.iter().map(|(n, d)| n.dot(p) - d).fold(0.0, f64::max),
            Target::General => 0.0,
        }
    }

    /// Is the distance from `p` to the solid certainly greater than `reach` (>= 0)? The same
    /// answer as `distance_bound(p) > reach`, from squared distances (no square root on the
    /// common paths).
    #[inline]
    pub fn exceeds(&self, p: &V3, reach: f64) -> bool {
        let r2 = reach * reach;
        match self {
            Target::Box { to_local, half } => {
                let l = to_local.inverse_apply(p);
                let q = V3::new((l.x.abs() - half.x).max(0.0), (l.y.abs() - half.y).max(0.0), (l.z.abs() - half.z).max(0.0));
                q.norm_squared() > r2
            }
            Target::Ball { centre, radius } => (p - centre).norm_squared() > (radius + reach) * (radius + reach),
            Target::Cylinder { to_local, radius, half_height } => {
                let l = to_local.inverse_apply(p);
                let axial = (l.y.abs() - half_height).max(0.0);
                let rr = l.x * l.x + l.z * l.z;
                if rr <= radius * radius {
                    return axial > reach;
                }
                let radial = rr.sqrt() - radius;
                radial * radial + axial * axial > r2
            }
            Target::Capsule { a, b, radius } => point_segment_distance_sq(p, a, b) > (radius + reach) * (radius + reach),
            Target::Convex { planes } => planes.iter().any(|(n, d)| n.dot(p) - d > reach),
            Target::General => false,
        }
    }

    /// Is `distance_bound` the exact distance?
    #[inline]
    pub fn is_exact(&self) -> bool {
        !matches!(self, Target::Convex { .. } | Target::General)
    }
}

/// Exact distance from `p` (world) to `piece` placed at `pose`: 0 inside the solid.
pub fn exact_distance(piece: &Piece, pose: &Iso, p: &V3) -> f64 {
    let pt = P3::from(*p);
    match &piece.solid {
        Solid::Mesh(m) => {
            let local = pose.inverse_transform_point(&pt);
            if m.contains(&local) {
                0.0
            } else {
                m.mesh.distance_to_local_point(&local, false)
            }
        }
        s => s.shape().distance_to_point(pose, &pt, true),
    }
}

/// Distance from `p` to `piece` at `pose`, decided against `r` (the sphere radius plus any
/// margin): is it greater than `r`? Uses the closed form when there is one, and the exact
/// distance only when the bound cannot decide.
#[inline]
pub fn farther_than(target: &Target, piece: &Piece, pose: &Iso, p: &V3, r: f64) -> bool {
    if target.exceeds(p, r) {
        return true;
    }
    match target {
        Target::General => exact_distance(piece, pose, p) > r,
        // Inside every face plane means inside the convex solid.
        Target::Convex { .. } if target.distance_bound(p) <= 0.0 => false,
        Target::Convex { .. } => exact_distance(piece, pose, p) > r,
        _ => false,
    }
}

pub fn point_segment_distance(p: &V3, a: &V3, b: &V3) -> f64 {
    point_segment_distance_sq(p, a, b).sqrt()
}

#[inline]
pub fn point_segment_distance_sq(p: &V3, a: &V3, b: &V3) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 { ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * t - p).norm_squared()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::Vector3;

    fn random_pose(rng: &mut Rng) -> Iso {
        Iso::new(
            Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)),
            Vector3::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)),
        )
    }

    fn random_piece(rng: &mut Rng, kind: usize) -> Piece {
        let d = |rng: &mut Rng| rng.range(0.1, 1.0);
        match kind {
            0 => Piece::cuboid(V3::new(d(rng), d(rng), d(rng)), Iso::identity()).unwrap(),
            1 => Piece::ball(d(rng), Iso::identity()).unwrap(),
            2 => Piece::cylinder(d(rng), d(rng), Iso::identity()).unwrap(),
            3 => Piece::capsule(d(rng), d(rng), Iso::identity()).unwrap(),
            _ => {
                // An irregular convex polyhedron: the hull of random points.
                let pts: Vec<[f64; 3]> = (0..12).map(|_| [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)]).collect();
                let p3: Vec<P3> = pts.iter().map(|p| P3::new(p[0], p[1], p[2])).collect();
                let (v, f) = parry3d_f64::transformation::convex_hull(&p3);
                let v: Vec<[f64; 3]> = v.iter().map(|p| [p.x, p.y, p.z]).collect();
                Piece::from_mesh("hull", &v, &f, Iso::identity()).unwrap().remove(0)
            }
        }
    }

    /// The closed forms and the plane bounds agree with parry's exact point distance: exact for
    /// primitives, never above it for convex polyhedra, and `farther_than` decides exactly.
    #[test]
    fn distances_agree_with_parry() {
        let mut rng = Rng::new(5, 5);
        for kind in 0..5 {
            let mut decided = [0usize; 2];
            for _ in 0..3000 {
                let piece = random_piece(&mut rng, kind);
                let world = random_pose(&mut rng) * piece.pose;
                let target = Target::new(&piece, &world);
                let p = V3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
                let exact = piece.solid.shape().distance_to_point(&world, &P3::from(p), true);
                let bound = target.distance_bound(&p);
                if target.is_exact() {
                    assert!((bound - exact).abs() < 1e-9, "kind {kind}: {bound} vs {exact}");
                } else {
                    assert!(bound <= exact + 1e-9, "kind {kind}: bound {bound} above {exact}");
                }
                let reach = rng.range(0.0, 1.0);
                if (bound - reach).abs() > 1e-9 {
                    assert_eq!(target.exceeds(&p, reach), bound > reach, "kind {kind}: exceeds");
                }
                let r = rng.range(0.0, 1.2);
                if (exact - r).abs() > 1e-9 {
                    assert_eq!(farther_than(&target, &piece, &world, &p, r), exact > r, "kind {kind}");
                    decided[(exact > r) as usize] += 1;
                }
            }
            assert!(decided[0] > 100 && decided[1] > 100, "kind {kind}: {decided:?}");
        }
    }

    #[test]
    fn frames_compose_like_isometries() {
        let mut rng = Rng::new(6, 1);
        for _ in 0..200 {
            let (a, b) = (random_pose(&mut rng), random_pose(&mut rng));
            let p = V3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
            let f = Frame::from_iso(&a).mul(&Frame::from_iso(&b));
            let expect = (a * b) * P3::from(p);
            assert!((f.apply(&p) - expect.coords).norm() < 1e-12);
            assert!((f.inverse_apply(&f.apply(&p)) - p).norm() < 1e-12);
            assert!((f.to_iso() * P3::from(p) - expect).norm() < 1e-9);
        }
    }

    #[test]
    fn sphere_sets_come_only_from_balls() {
        let balls = vec![Piece::ball(0.1, Iso::translation(0.0, 0.0, 0.2)).unwrap(), Piece::ball(0.2, Iso::translation(0.0, 0.0, -0.1)).unwrap()];
        let set = SphereSet::from_pieces(&balls).unwrap();
        assert_eq!(set.len(), 2);
        for (c, r) in set.centres.iter().zip(&set.radii) {
            assert!((c - set.bound_centre).norm() + r <= set.bound_radius + 1e-12);
        }
        let mixed = vec![Piece::ball(0.1, Iso::identity()).unwrap(), Piece::cuboid(V3::new(0.1, 0.1, 0.1), Iso::identity()).unwrap()];
        assert!(SphereSet::from_pieces(&mixed).is_none());
        assert!(SphereSet::from_pieces(&[]).is_none());
    }
}
