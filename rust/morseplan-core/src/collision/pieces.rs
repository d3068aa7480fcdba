//! Links tested piece by piece: piece links (and covered links' pieces) against the world and
//! against each other.

use super::{link_vs_link, Clearance, Placed, Scratch, World};
use crate::geometry::{pieces_intersect, pieces_separated_by, Iso, Piece};
use crate::robot::{Link, RobotModel};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};

/// A covered link whose spheres are not clear of the world (`cover` is what they found): its
/// pieces decide. The spheres contain the pieces, so spheres that only come within the margin
/// leave the pieces free. A clearance proof on the pieces (closest points, costly) is tried
/// only where it can succeed where the spheres' failed: when the margin is within a few times
/// how far the spheres reach past the pieces. Elsewhere `Near` splits the interval, and the
/// halves' smaller margins come back here (an interval the pieces prove has halves they
/// prove). With a non-convex mesh piece, contact only.
pub(super) fn refine_link_world(world: &World, link: &Link, pose: &Iso, margin: Option<f64>, cover: Clearance) -> Clearance {
    if cover == Clearance::Colliding && link_hits_world(world, link, pose) {
        return Clearance::Colliding;
    }
    match margin {
        None => Clearance::Clear,
        Some(m) if worth_proving(m, link.cover.as_ref().map_or(0.0, |c| c.excess)) && !has_mesh(&link.pieces) => link_world_clearance(world, link, pose, m),
        Some(_) => Clearance::Near,
    }
}

/// Can the pieces prove a clearance of `margin` that spheres reaching `excess` past them
/// could not?
#[inline]
fn worth_proving(margin: f64, excess: f64) -> bool {
    margin <= 4.0 * excess
}

fn has_mesh(pieces: &[Piece]) -> bool {
    pieces.iter().any(|p| p.solid.mesh().is_some())
}

/// Two piece sets against each other: contact without margin, clearance with one (for meshes,
/// contact only, as in `refine_link_world`).
pub(super) fn pieces_pair(la: &Link, pa: &Iso, lb: &Link, pb: &Iso, margin: Option<f64>) -> Clearance {
    let hit = || links_intersect(&la.pieces, pa, &lb.pieces, pb);
    match margin {
        None | Some(0.0) => {
            if hit() {
                Clearance::Colliding
            } else {
                Clearance::Clear
            }
        }
        Some(m) if !has_mesh(&la.pieces) && !has_mesh(&lb.pieces) => links_clearance(&la.pieces, pa, &lb.pieces, pb, m),
        Some(_) => {
            if hit() {
                Clearance::Colliding
            } else {
                Clearance::Near
            }
        }
    }
}

/// A self-collision pair of which at least one link is covered and whose spheres meet (`cover`
/// is what they found): each link as its exact model (its own spheres, or its pieces), under
/// the rule of `refine_link_world`.
pub(super) fn link_vs_link_exact(robot: &RobotModel, a: usize, b: usize, s: &Scratch, margin: Option<f64>, cover: Clearance) -> Clearance {
    let (la, lb) = (&robot.links[a], &robot.links[b]);
    let exact = |l: usize, m: f64| Placed::robot_link_exact(robot, l, s, m);
    if cover == Clearance::Colliding && link_vs_link(&exact(a, 0.0), &exact(b, 0.0)) == Clearance::Colliding {
        return Clearance::Colliding;
    }
    let excess = [la, lb].iter().map(|l| l.cover.as_ref().map_or(0.0, |c| c.excess)).fold(0.0, f64::max);
    match margin {
        None => Clearance::Clear,
        Some(m) if m > 0.0 && worth_proving(m, excess) && !has_mesh(&la.pieces) && !has_mesh(&lb.pieces) => link_vs_link(&exact(a, m), &exact(b, 0.0)),
        Some(m) if m > 0.0 => Clearance::Near,
        Some(_) => Clearance::Clear,
    }
}

/// World pieces whose boxes overlap the link's box (grown by `margin`) and that are not already
/// ruled out by the link's hull.
fn candidates(world: &World, link: &Link, pose: &Iso, margin: f64) -> Option<Vec<usize>> {
    let bb = link.aabb?.transform_by(pose).loosened(margin);
    let mut out = Vec::new();
    world.bvh.any(&bb, |i| {
        let keep = match &link.hull {
            Some(h) => !pieces_separated_by(h, pose, &world.pieces[i], &world.poses[i], margin),
            None => true,
        };
        if keep {
            out.push(i);
        }
        false
    });
    Some(out)
}

/// Does a link placed at `pose` hit any static obstacle?
pub fn link_hits_world(world: &World, link: &Link, pose: &Iso) -> bool {
    if link.hull.is_none() {
        // A single convex piece: straight to the broad phase.
        return link.pieces.iter().any(|p| {
            let wp = pose * p.pose;
            let bb = p.aabb.transform_by(pose);
            world.bvh.any(&bb, |i| pieces_intersect(p, &wp, &world.pieces[i], &world.poses[i]))
        });
    }
    let Some(cands) = candidates(world, link, pose, 0.0) else { return false };
    link.pieces.iter().any(|p| {
        let wp = pose * p.pose;
        let bb = p.aabb.transform_by(pose);
        cands.iter().any(|&i| world.aabbs[i].intersects(&bb) && pieces_intersect(p, &wp, &world.pieces[i], &world.poses[i]))
    })
}

pub(super) fn link_world_clearance(world: &World, link: &Link, pose: &Iso, margin: f64) -> Clearance {
    let Some(cands) = candidates(world, link, pose, margin) else { return Clearance::Clear };
    let mut near = false;
    for p in &link.pieces {
        let wp = pose * p.pose;
        let bb = p.aabb.transform_by(pose).loosened(margin);
        for &i in &cands {
            if !world.aabbs[i].intersects(&bb) {
                continue;
            }
            let (o, op) = (&world.pieces[i], &world.poses[i]);
            if !near && pieces_separated_by(p, &wp, o, op, margin) {
                continue;
            }
            near = true;
            if pieces_intersect(p, &wp, o, op) {
                return Clearance::Colliding;
            }
        }
    }
    if near {
        Clearance::Near
    } else {
        Clearance::Clear
    }
}

/// Do two placed sets of pieces intersect?
pub fn links_intersect(a: &[Piece], pa: &Iso, b: &[Piece], pb: &Iso) -> bool {
    let (boxes, all) = world_boxes(b, pb);
    for x in a {
        let bx = x.aabb.transform_by(pa);
        if !bx.intersects(&all) {
            continue;
        }
        let wx = pa * x.pose;
        for (y, by) in b.iter().zip(&boxes) {
            if bx.intersects(by) && pieces_intersect(x, &wx, y, &(pb * y.pose)) {
                return true;
            }
        }
    }
    false
}

/// World boxes of pieces placed at `pose`, and the box around them all: made once per pair of
/// links, not once per pair of pieces (links of convex decompositions have dozens).
fn world_boxes(pieces: &[Piece], pose: &Iso) -> (Vec<Aabb>, Aabb) {
    let boxes: Vec<Aabb> = pieces.iter().map(|p| p.aabb.transform_by(pose)).collect();
    let all = boxes.iter().copied().reduce(|u, b| u.merged(&b)).unwrap_or_else(Aabb::new_invalid);
    (boxes, all)
}

pub fn links_clearance(a: &[Piece], pa: &Iso, b: &[Piece], pb: &Iso, margin: f64) -> Clearance {
    let mut near = false;
    let (boxes, all) = world_boxes(b, pb);
    for x in a {
        let bx = x.aabb.transform_by(pa).loosened(margin);
        if !bx.intersects(&all) {
            continue;
        }
        let wx = pa * x.pose;
        for (y, by) in b.iter().zip(&boxes) {
            if !bx.intersects(by) {
                continue;
            }
            let wy = pb * y.pose;
            if pieces_separated_by(x, &wx, y, &wy, margin) {
                continue;
            }
            near = true;
            if pieces_intersect(x, &wx, y, &wy) {
                return Clearance::Colliding;
            }
        }
    }
    if near {
        Clearance::Near
    } else {
        Clearance::Clear
    }
}
