//! The sphere fast path: sphere links against the static world, and any two placed links (of
//! the robot, or of the robot and a moving body) against each other, spheres or pieces.

use super::{fmax, links_clearance, links_intersect, Clearance, MotionBound, Scratch, World};
use crate::geometry::spheres::{exact_distance, Cluster, Frame, Points, PointsRef, SphereSet, Target};
use crate::geometry::{Iso, Piece, P3, V3};
use crate::robot::RobotModel;
use parry3d_f64::bounding_volume::Aabb;

/// Sphere `p`, `r` against a placed solid, with margin `m`: colliding, nearer than the margin,
/// or clear of it. The closed form decides alone when it can.
#[inline]
fn classify(t: &Target, piece: &Piece, pose: &Iso, p: &V3, r: f64, m: f64) -> Clearance {
    if t.exceeds(p, r + m) {
        return Clearance::Clear;
    }
    if t.is_exact() {
        return if t.exceeds(p, r) { Clearance::Near } else { Clearance::Colliding };
    }
    let bound = t.distance_bound(p);
    let d = if matches!(t, Target::Convex { .. }) && bound <= 0.0 { bound } else { exact_distance(piece, pose, p) };
    if d <= r {
        Clearance::Colliding
    } else if d > r + m {
        Clearance::Clear
    } else {
        Clearance::Near
    }
}

/// How far each sphere of a link may move: per sphere (`full[k] * frac`, the robot's own motion
/// bounds) or the same for all (`uniform`, a moving body's link).
#[derive(Clone, Copy, Debug)]
pub struct SphereMargins<'a> {
    pub full: Option<&'a [f64]>,
    pub frac: f64,
    pub uniform: f64,
}

impl<'a> SphereMargins<'a> {
    pub const NONE: SphereMargins<'static> = SphereMargins { full: None, frac: 0.0, uniform: 0.0 };

    #[inline]
    fn at(&self, k: usize) -> f64 {
        self.full.map_or(self.uniform, |f| f[k] * self.frac)
    }

    /// The margins of spheres `r`.
    #[inline]
    fn sub(&self, r: std::ops::Range<usize>) -> SphereMargins<'a> {
        SphereMargins { full: self.full.map(|f| &f[r]), frac: self.frac, uniform: self.uniform }
    }
}

/// Sphere link `l` of `robot` (placed in `s`) against the static world.
pub fn link_world(world: &World, robot: &RobotModel, l: usize, s: &mut Scratch, margins: Option<(&MotionBound, f64)>) -> Clearance {
    let set = robot.links[l].sphere_set().expect("a sphere link");
    let link_margin = margins.map_or(0.0, |(b, f)| b.link[l] * f);
    let centre = s.bounds[l];
    let reach = set.bound_radius + link_margin;
    // The link's bounding sphere first: most links of a valid configuration touch nothing, and
    // their spheres are never placed.
    let mut near = [0u32; 16];
    let mut count = 0;
    let overflow = world.pieces_near_ball(&centre, reach, |i| {
        if world.targets[i].exceeds(&centre, reach) {
            return false;
        }
        near[count] = i as u32;
        count += 1;
        count == near.len()
    });
    if count == 0 {
        return Clearance::Clear;
    }
    s.ensure_centres(robot, l);
    let range = robot.spheres.range[l].clone();
    let (centres, radii) = (s.centres.slice(range.clone()), &robot.spheres.radius[range.clone()]);
    let sm = margins.map_or(SphereMargins::NONE, |(b, f)| SphereMargins { full: Some(&b.sphere[range]), frac: f, uniform: 0.0 });
    let mut result = Clearance::Clear;
    let mut test = |i: usize| {
        match spheres_vs_target(&world.targets[i], &world.pieces[i], &world.poses[i], centres, radii, sm, 0.0) {
            Clearance::Colliding => {
                result = Clearance::Colliding;
                return true;
            }
            Clearance::Near => result = Clearance::Near,
            Clearance::Clear => {}
        }
        false
    };
    if near[..count].iter().any(|&i| test(i as usize)) {
        return Clearance::Colliding;
    }
    if overflow {
        // More than fit in `near`: the rest, straight from the broad phase.
        world.pieces_near_ball(&centre, reach, |i| !near.contains(&(i as u32)) && !world.targets[i].exceeds(&centre, reach) && test(i));
    }
    result
}

/// A link placed in the world, with how far it may move (its margin).
pub enum Placed<'a> {
    /// Sphere centres (world), radii, the bounding sphere (world centre, radius) and margins
    /// (the bounding sphere's margin must be at least every sphere's).
    Spheres { centres: PointsRef<'a>, radii: &'a [f64], clusters: &'a [Cluster], centre: V3, radius: f64, margins: SphereMargins<'a>, margin: f64 },
    /// Solid pieces at a link pose.
    Pieces { pieces: &'a [Piece], pose: Iso, margin: f64 },
}

impl<'a> Placed<'a> {
    /// Link `l` of the robot placed in `s`.
    pub fn robot_link(robot: &'a RobotModel, l: usize, s: &'a Scratch, margins: Option<(&'a MotionBound, f64)>) -> Placed<'a> {
        let link_margin = margins.map_or(0.0, |(b, f)| b.link[l] * f);
        // A covered link meets moving bodies as its pieces (the exact model).
        match &robot.links[l].spheres {
            Some(set) => {
                let range = robot.spheres.range[l].clone();
                let sm = margins.map_or(SphereMargins::NONE, |(b, f)| SphereMargins { full: Some(&b.sphere[range.clone()]), frac: f, uniform: 0.0 });
                Placed::Spheres {
                    centres: s.centres.slice(range.clone()),
                    radii: &robot.spheres.radius[range],
                    clusters: &set.clusters,
                    centre: s.bounds[l],
                    radius: set.bound_radius,
                    margins: sm,
                    margin: link_margin,
                }
            }
            None => Placed::Pieces { pieces: &robot.links[l].pieces, pose: s.poses[l], margin: link_margin },
        }
    }

    /// Link `l` of the robot placed in `s`, every point of which may move by `margin`: its
    /// sphere set (its own spheres, or its cover).
    pub fn robot_link_moving(robot: &'a RobotModel, l: usize, s: &'a Scratch, margin: f64) -> Placed<'a> {
        match robot.links[l].sphere_set() {
            Some(set) => {
                let range = robot.spheres.range[l].clone();
                Placed::Spheres {
                    centres: s.centres.slice(range.clone()),
                    radii: &robot.spheres.radius[range],
                    clusters: &set.clusters,
                    centre: s.bounds[l],
                    radius: set.bound_radius,
                    margins: SphereMargins { full: None, frac: 0.0, uniform: margin },
                    margin,
                }
            }
            None => Placed::Pieces { pieces: &robot.links[l].pieces, pose: s.poses[l], margin },
        }
    }

    /// Link `l` of the robot placed in `s` as its exact model: its own spheres, or its pieces
    /// (for a covered link).
    pub fn robot_link_exact(robot: &'a RobotModel, l: usize, s: &'a Scratch, margin: f64) -> Placed<'a> {
        match &robot.links[l].spheres {
            Some(_) => Self::robot_link_moving(robot, l, s, margin),
            None => Placed::Pieces { pieces: &robot.links[l].pieces, pose: s.poses[l], margin },
        }
    }

    /// A link given by its pieces and pose (a moving body's), spheres when it is a sphere link:
    /// `centres` receives its world sphere centres.
    pub fn body_link(pieces: &'a [Piece], spheres: Option<&'a SphereSet>, pose: Iso, margin: f64, centres: &'a mut Points) -> Placed<'a> {
        match spheres {
            Some(set) => {
                centres.clear();
                for c in &set.centres {
                    centres.push((pose * P3::from(*c)).coords);
                }
                let centre = (pose * P3::from(set.bound_centre)).coords;
                Placed::Spheres {
                    centres: centres.all(),
                    radii: &set.radii,
                    clusters: &set.clusters,
                    centre,
                    radius: set.bound_radius,
                    margins: SphereMargins { full: None, frac: 0.0, uniform: margin },
                    margin,
                }
            }
            None => Placed::Pieces { pieces, pose, margin },
        }
    }
}

/// Two placed links against each other (margins add up).
pub fn link_vs_link(a: &Placed, b: &Placed) -> Clearance {
    match (a, b) {
        (Placed::Pieces { pieces: pa, pose: xa, margin: ma }, Placed::Pieces { pieces: pb, pose: xb, margin: mb }) => {
            let m = ma + mb;
            if m == 0.0 {
                if links_intersect(pa, xa, pb, xb) {
                    Clearance::Colliding
                } else {
                    Clearance::Clear
                }
            } else {
                links_clearance(pa, xa, pb, xb, m)
            }
        }
        (Placed::Spheres { .. }, Placed::Pieces { .. }) => spheres_vs_pieces(a, b),
        (Placed::Pieces { .. }, Placed::Spheres { .. }) => spheres_vs_pieces(b, a),
        (
            Placed::Spheres { centres: ca, radii: ra, clusters: ka, centre: ba, radius: rba, margins: sa, margin: ma },
            Placed::Spheres { centres: cb, radii: rb, clusters: kb, centre: bb, radius: rbb, margins: sb, margin: mb },
        ) => {
            let sq = |x: f64| x * x;
            let m = ma + mb; // at least any two spheres' margins: the link margins bound them
            if (ba - bb).norm_squared() > sq(rba + rbb + m) {
                return Clearance::Clear;
            }
            let mut result = Clearance::Clear;
            for x in ka.iter() {
                let px = ca.get(x.rep as usize);
                // A cluster of a out of reach of b's bounding sphere, or of one of b's clusters,
                // cannot touch those spheres.
                if (px - bb).norm_squared() > sq(x.radius + rbb + m) {
                    continue;
                }
                for y in kb.iter() {
                    if (px - cb.get(y.rep as usize)).norm_squared() > sq(x.radius + y.radius + m) {
                        continue;
                    }
                    let ys = y.start as usize..y.end as usize;
                    let (pts, rads, mars) = (cb.sub(ys.clone()), &rb[ys.clone()], sb.sub(ys));
                    for i in x.start as usize..x.end as usize {
                        match ball_vs_spheres(&ca.get(i), ra[i], sa.at(i), pts, rads, mars) {
                            Clearance::Colliding => return Clearance::Colliding,
                            Clearance::Near => result = Clearance::Near,
                            Clearance::Clear => {}
                        }
                    }
                }
            }
            result
        }
    }
}

fn spheres_vs_pieces(sph: &Placed, pcs: &Placed) -> Clearance {
    let (Placed::Spheres { centres, radii, centre, radius, margins, margin, .. }, Placed::Pieces { pieces, pose, margin: pm }) = (sph, pcs) else {
        unreachable!("called with a sphere link and a piece link")
    };
    let mut result = Clearance::Clear;
    // The whole sphere link first: its bounding sphere against each piece's box, in the piece
    // link's frame (one transform for the link, not one per piece: links of convex
    // decompositions have dozens to a hundred pieces, most of them far).
    let local = pose.inverse_transform_point(&P3::from(*centre)).coords;
    let reach = radius + margin + pm;
    for p in pieces.iter() {
        if !ball_meets_box(&local, reach, &p.aabb) {
            continue;
        }
        let wp = pose * p.pose;
        let t = Target::new(p, &wp);
        if t.exceeds(centre, reach) {
            continue;
        }
        match spheres_vs_target(&t, p, &wp, *centres, radii, *margins, *pm) {
            Clearance::Colliding => return Clearance::Colliding,
            Clearance::Near => result = Clearance::Near,
            Clearance::Clear => {}
        }
    }
    result
}

#[inline]
fn ball_meets_box(c: &V3, r: f64, b: &Aabb) -> bool {
    let mut d2 = 0.0;
    for k in 0..3 {
        let v = c[k];
        let e = if v < b.mins[k] {
            b.mins[k] - v
        } else if v > b.maxs[k] {
            v - b.maxs[k]
        } else {
            0.0
        };
        d2 += e * e;
    }
    d2 <= r * r
}

/// Spheres (`centres`, `radii`, margins plus `extra`) against one placed solid. Boxes, the most
/// common obstacle, go through a branch-free kernel over the spheres; other shapes sphere by
/// sphere.
fn spheres_vs_target(t: &Target, piece: &Piece, pose: &Iso, centres: PointsRef, radii: &[f64], margins: SphereMargins, extra: f64) -> Clearance {
    if let Target::Box { to_local, half } = t {
        return box_kernel(to_local, half, centres, radii, margins, extra);
    }
    let mut result = Clearance::Clear;
    for (k, &radius) in radii.iter().enumerate().take(centres.len()) {
        match classify(t, piece, pose, &centres.get(k), radius, margins.at(k) + extra) {
            Clearance::Colliding => return Clearance::Colliding,
            Clearance::Near => result = Clearance::Near,
            Clearance::Clear => {}
        }
    }
    result
}

/// Many spheres against one box (frame `f`, half extents `half`), with the AVX2 form of the
/// same loop where the processor has it (same arithmetic, so the same answers).
#[inline]
fn box_kernel(f: &Frame, half: &V3, c: PointsRef, r: &[f64], m: SphereMargins, extra: f64) -> Clearance {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { box_kernel_avx2(f, half, c, r, m, extra) };
        }
    }
    box_kernel_body(f, half, c, r, m, extra)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn box_kernel_avx2(f: &Frame, half: &V3, c: PointsRef, r: &[f64], m: SphereMargins, extra: f64) -> Clearance {
    box_kernel_body(f, half, c, r, m, extra)
}

#[inline(always)]
fn box_kernel_body(f: &Frame, half: &V3, c: PointsRef, r: &[f64], m: SphereMargins, extra: f64) -> Clearance {
    let n = c.len();
    let (x, y, z, r) = (&c.x[..n], &c.y[..n], &c.z[..n], &r[..n]);
    let (rr, t, h) = (&f.r, &f.t, [half.x, half.y, half.z]);
    let (mut collide, mut near) = (false, false);
    for k in 0..n {
        let (dx, dy, dz) = (x[k] - t[0], y[k] - t[1], z[k] - t[2]);
        let lx = rr[0] * dx + rr[3] * dy + rr[6] * dz;
        let ly = rr[1] * dx + rr[4] * dy + rr[7] * dz;
        let lz = rr[2] * dx + rr[5] * dy + rr[8] * dz;
        let qx = fmax(lx.abs() - h[0], 0.0);
        let qy = fmax(ly.abs() - h[1], 0.0);
        let qz = fmax(lz.abs() - h[2], 0.0);
        let d2 = qx * qx + qy * qy + qz * qz;
        let reach = r[k] + m.full.map_or(m.uniform, |f| f[k] * m.frac) + extra;
        collide |= d2 <= r[k] * r[k];
        near |= d2 <= reach * reach;
    }
    if collide {
        Clearance::Colliding
    } else if near {
        Clearance::Near
    } else {
        Clearance::Clear
    }
}

/// One ball (centre `p`, radius `r`, margin `m`) against many spheres.
#[inline]
fn ball_vs_spheres(p: &V3, r: f64, m: f64, c: PointsRef, radii: &[f64], margins: SphereMargins) -> Clearance {
    let n = c.len();
    let (x, y, z, radii) = (&c.x[..n], &c.y[..n], &c.z[..n], &radii[..n]);
    let (mut collide, mut near) = (false, false);
    for k in 0..n {
        let (dx, dy, dz) = (x[k] - p.x, y[k] - p.y, z[k] - p.z);
        let d2 = dx * dx + dy * dy + dz * dz;
        let touch = r + radii[k];
        let reach = touch + m + margins.full.map_or(margins.uniform, |f| f[k] * margins.frac);
        collide |= d2 <= touch * touch;
        near |= d2 <= reach * reach;
    }
    if collide {
        Clearance::Colliding
    } else if near {
        Clearance::Near
    } else {
        Clearance::Clear
    }
}
