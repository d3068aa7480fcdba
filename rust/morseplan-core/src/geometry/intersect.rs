//! Piece against piece, as solids: overlap, separation by a margin, and the box tests behind
//! them.

use super::mesh_solid::MeshSolid;
use super::{Iso, Piece, Solid, V3};
use nalgebra::Translation3;
use parry3d_f64::bounding_volume::BoundingVolume;
use parry3d_f64::query::details::{closest_points_support_map_support_map, intersection_test_support_map_support_map};
use parry3d_f64::query::{ClosestPoints, QueryDispatcher};
use parry3d_f64::shape::{SupportMap, Triangle};

/// Does piece `a` at world pose `pa` overlap piece `b` at `pb`, as solids?
/// Separating-axis test of two boxes (Gottschalk's OBB test, as in RAPID): B is placed in A's
/// frame by `pos12`. Returns true when some axis separates them by more than `margin` (for the
/// nine edge-edge axes, the margin is scaled by the axis length so that the test stays a sound
/// lower bound on the distance). Touching boxes are not separated.
#[inline]
pub fn boxes_separated(a: &V3, b: &V3, pos12: &Iso, margin: f64) -> bool {
    let rot = pos12.rotation.to_rotation_matrix();
    let r = rot.matrix();
    let t = pos12.translation.vector;
    let mut ar = [[0.0f64; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            ar[i][j] = r[(i, j)].abs() + 1e-12;
        }
    }
    let rr = |i: usize, j: usize| r[(i, j)];
    for i in 0..3 {
        let rb = b[0] * ar[i][0] + b[1] * ar[i][1] + b[2] * ar[i][2];
        if t[i].abs() > a[i] + rb + margin {
            return true;
        }
    }
    for j in 0..3 {
        let ra = a[0] * ar[0][j] + a[1] * ar[1][j] + a[2] * ar[2][j];
        let tj = t[0] * rr(0, j) + t[1] * rr(1, j) + t[2] * rr(2, j);
        if tj.abs() > ra + b[j] + margin {
            return true;
        }
    }
    // Axes A_i x B_j; |A_i x B_j| = sqrt(1 - R_ij^2).
    for i in 0..3 {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        for j in 0..3 {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            let ra = a[i1] * ar[i2][j] + a[i2] * ar[i1][j];
            let rb = b[j1] * ar[i][j2] + b[j2] * ar[i][j1];
            let tl = t[i2] * rr(i1, j) - t[i1] * rr(i2, j);
            let len = if margin > 0.0 { (1.0 - rr(i, j) * rr(i, j)).max(0.0).sqrt() } else { 0.0 };
            if tl.abs() > ra + rb + margin * len {
                return true;
            }
        }
    }
    false
}

#[inline]
pub fn pieces_intersect(a: &Piece, pa: &Iso, b: &Piece, pb: &Iso) -> bool {
    let ca = pa * a.sphere_centre;
    let cb = pb * b.sphere_centre;
    let r = a.sphere_radius + b.sphere_radius;
    if (ca - cb).norm_squared() > r * r {
        return false;
    }
    let pos12 = pa.inv_mul(pb);
    if let (Solid::Cuboid(ca), Solid::Cuboid(cb)) = (&a.solid, &b.solid) {
        return !boxes_separated(&ca.half_extents, &cb.half_extents, &pos12, 0.0);
    }
    if boxes_apart(a, pa, b, pb, 0.0) {
        return false;
    }
    if surfaces_intersect(a, b, &pos12) {
        return true;
    }
    one_inside_other(a, b, &pos12)
}

/// Are the solids' own bounding boxes (oriented with the solids) more than `margin` apart? A
/// separating-axis test that rules out most near pairs of cylinders, capsules, convex and mesh
/// pieces before GJK: what is outside a box containing a solid is outside the solid.
#[inline]
fn boxes_apart(a: &Piece, pa: &Iso, b: &Piece, pb: &Iso, margin: f64) -> bool {
    let oa = pa * Translation3::from(a.sphere_centre.coords);
    let ob = pb * Translation3::from(b.sphere_centre.coords);
    boxes_separated(&a.box_half, &b.box_half, &oa.inv_mul(&ob), margin)
}

/// parry walks the bounding-volume tree of the first composite shape and prunes it with the
/// second shape's box: give it the shape with the larger box first, so that a small link meets
/// only the few triangles of a large mesh near it.
#[inline]
fn surfaces_intersect(a: &Piece, b: &Piece, pos12: &Iso) -> bool {
    if let Some((sa, sb)) = climbing_pair(a, b) {
        return intersection_test_support_map_support_map(pos12, sa, sb);
    }
    let d = parry3d_f64::query::DefaultQueryDispatcher;
    let a_larger = a.sphere_radius >= b.sphere_radius;
    let result = if a_larger || (a.solid.mesh().is_none() && b.solid.mesh().is_none()) {
        d.intersection_test(pos12, a.solid.shape(), b.solid.shape())
    } else {
        d.intersection_test(&pos12.inverse(), b.solid.shape(), a.solid.shape())
    };
    result.unwrap_or(true)
}

/// Both pieces as support maps, when they are convex and one of them climbs (a large convex
/// polyhedron): GJK on them directly, skipping the dispatcher's linear-scan support.
#[inline]
fn climbing_pair<'a>(a: &'a Piece, b: &'a Piece) -> Option<(&'a dyn SupportMap, &'a dyn SupportMap)> {
    if !(a.climbs() || b.climbs()) {
        return None;
    }
    Some((a.support_map()?, b.support_map()?))
}

/// Surfaces are apart: the pieces overlap only if one lies wholly inside a hollow mesh.
fn one_inside_other(a: &Piece, b: &Piece, pos12: &Iso) -> bool {
    if let Some(mb) = b.solid.mesh() {
        // a's interior point, expressed in b's frame.
        let p = pos12.inverse_transform_point(&a.interior);
        if mb.contains(&p) {
            return true;
        }
    }
    if let Some(ma) = a.solid.mesh() {
        let p = pos12 * b.interior;
        if ma.contains(&p) {
            return true;
        }
    }
    false
}

/// Is the solid a box or a cylinder (whose oriented bounding box is tight or nearly so)?
fn box_like(p: &Piece) -> bool {
    matches!(p.solid, Solid::Cuboid(_) | Solid::Cylinder(_))
}

/// Are the two pieces separated by more than `margin` (as solids)? False when it cannot be
/// shown cheaply: callers use it to prove clearance, never to find contact.
pub fn pieces_separated_by(a: &Piece, pa: &Iso, b: &Piece, pb: &Iso, margin: f64) -> bool {
    let ca = pa * a.sphere_centre;
    let cb = pb * b.sphere_centre;
    let r = a.sphere_radius + b.sphere_radius + margin;
    if (ca - cb).norm_squared() > r * r {
        return true;
    }
    // A point of each solid within the margin of each other: no test can prove more. An
    // interval proof at a coarse level (a margin of a metre, say) meets this for most pairs,
    // and would otherwise pay GJK to learn it.
    if (pa * a.interior - pb * b.interior).norm_squared() <= margin * margin {
        return false;
    }
    if let (Solid::Cuboid(ba), Solid::Cuboid(bb)) = (&a.solid, &b.solid) {
        // Separating axes with a gap above the margin prove the distance exceeds it; without
        // one the pair is reported near (at worst a factor sqrt(3) pessimistic, at corners),
        // which costs an interval proof one more bisection level, not GJK at every level.
        return boxes_separated(&ba.half_extents, &bb.half_extents, &pa.inv_mul(pb), margin);
    }
    if boxes_apart(a, pa, b, pb, margin) {
        return true;
    }
    if margin > a.sphere_radius.min(b.sphere_radius) && box_like(a) && box_like(b) {
        // A margin larger than the smaller piece (a coarse interval proof): the oriented boxes
        // of boxes and cylinders are their solids or close to them (at most 0.41 of a
        // cylinder's radius off, at its rims), so GJK rarely proves what they could not, and
        // paying it at every coarse level cost more than the extra bisection level it saves.
        // Finer levels, with smaller margins, run GJK as before: a clearance that would have
        // proven the coarse interval proves its halves, so no verdict changes, in either mode.
        return false;
    }
    if let Some((sa, sb)) = climbing_pair(a, b) {
        // Both convex: no piece can sit inside a hollow one.
        return matches!(closest_points_support_map_support_map(&pa.inv_mul(pb), sa, sb, margin), ClosestPoints::Disjoint);
    }
    let pos12 = pa.inv_mul(pb);
    let near = match (a.solid.mesh(), b.solid.mesh()) {
        (Some(ma), _) => mesh_near(ma, b, &pos12, margin),
        (None, Some(mb)) => mesh_near(mb, a, &pos12.inverse(), margin),
        (None, None) => !matches!(parry3d_f64::query::closest_points(pa, a.solid.shape(), pb, b.solid.shape(), margin), Ok(ClosestPoints::Disjoint)),
    };
    !near && !one_inside_other(a, b, &pos12)
}

/// Is some triangle of `mesh` within `margin` of `other` (placed at `pos` in the mesh's frame)?
/// Triangle by triangle, each near the other's box, with GJK: parry 0.25's closest points
/// between a shape and a whole triangle mesh answer "disjoint" for a box 6 cm from a large
/// open sheet (its best-first walk of the mesh's tree), which proved motions through the sheet
/// free.
fn mesh_near(mesh: &MeshSolid, other: &Piece, pos: &Iso, margin: f64) -> bool {
    let within = |tri: &Triangle, g: &dyn SupportMap| !matches!(closest_points_support_map_support_map(pos, tri, g, margin), ClosestPoints::Disjoint);
    let reach = other.solid.shape().compute_aabb(pos).loosened(margin);
    let mut near = mesh.mesh.bvh().intersect_aabb(&reach).map(|i| mesh.mesh.triangle(i));
    let found = match (other.solid.mesh(), other.support_map()) {
        (None, Some(g)) => near.any(|tri| within(&tri, g)),
        (Some(om), _) => {
            // Each near triangle against the other's triangles near it (in the other's frame).
            let to_other = pos.inverse();
            near.any(|tri| {
                let around = tri.local_aabb().transform_by(&to_other).loosened(margin);
                let hit = om.mesh.bvh().intersect_aabb(&around).any(|j| within(&tri, &om.mesh.triangle(j)));
                hit
            })
        }
        (None, None) => near.next().is_some(), // no support map: cannot be proven apart
    };
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tests::l_prism;
    use parry3d_f64::shape::Cuboid;

    #[test]
    fn small_box_inside_hollow_mesh_collides() {
        let (v, f) = l_prism();
        let obstacle = Piece::from_mesh("m", &v, &f, Iso::identity()).unwrap().remove(0);
        let link = Piece::cuboid(V3::new(0.1, 0.1, 0.1), Iso::identity()).unwrap();
        let inside = Iso::translation(0.5, 2.0, 0.5);
        let outside = Iso::translation(2.5, 2.5, 0.5);
        assert!(pieces_intersect(&link, &inside, &obstacle, &Iso::identity()));
        assert!(!pieces_intersect(&link, &outside, &obstacle, &Iso::identity()));
        assert!(!pieces_separated_by(&link, &inside, &obstacle, &Iso::identity(), 0.01));
    }

    #[test]
    fn mesh_inside_a_large_link_collides() {
        let (v, f) = l_prism();
        let small: Vec<[f64; 3]> = v.iter().map(|p| [p[0] * 0.1, p[1] * 0.1, p[2] * 0.1]).collect();
        let obstacle = Piece::from_mesh("m", &small, &f, Iso::identity()).unwrap().remove(0);
        let (cv, cf) = l_prism();
        let big: Vec<[f64; 3]> = cv.iter().map(|p| [p[0] * 10.0 - 5.0, p[1] * 10.0 - 5.0, p[2] * 10.0 - 5.0]).collect();
        let link = Piece::from_mesh("link", &big, &cf, Iso::identity()).unwrap().remove(0);
        // The small L sits deep inside the big L's first arm.
        let pose = Iso::translation(-4.0, -4.0, -4.6);
        assert!(pieces_intersect(&link, &Iso::identity(), &obstacle, &pose));
    }

    /// A link near an open sheet (a mesh of two large triangles, no inside) is never proven
    /// farther than a margin it is within: the reference is each triangle's own distance.
    #[test]
    fn open_sheets_are_never_proven_apart_within_the_margin() {
        use crate::rng::Rng;
        let v = vec![[0.0, -30.0, -2.0], [0.0, 30.0, -2.0], [0.0, 30.0, 2.0], [0.0, -30.0, 2.0]];
        let f = vec![[0u32, 1, 2], [0, 2, 3]];
        let sheet = Piece::from_mesh("m", &v, &f, Iso::identity()).unwrap().remove(0);
        let tris: Vec<Triangle> = sheet.solid.mesh().unwrap().mesh.triangles().collect();
        let links = [Piece::cuboid(V3::new(1.0, 0.5, 0.5), Iso::identity()).unwrap(), Piece::ball(0.3, Iso::identity()).unwrap()];
        let mut rng = Rng::new(23, 12);
        let (mut near, mut proven) = (0, 0);
        for _ in 0..4000 {
            let link = &links[rng.below(2)];
            let pose = Iso::new(V3::new(rng.range(-2.0, 2.0), rng.range(-28.0, 28.0), rng.range(-1.5, 1.5)), V3::new(0.0, 0.0, rng.range(-3.2, 3.2)));
            let margin = rng.range(0.001, 0.5);
            let d = tris.iter().map(|t| parry3d_f64::query::distance(&pose, link.solid.shape(), &Iso::identity(), t).unwrap()).fold(f64::INFINITY, f64::min);
            let apart = pieces_separated_by(link, &pose, &sheet, &Iso::identity(), margin);
            if d <= margin {
                near += 1;
                assert!(!apart, "proven {margin} apart at distance {d}");
            } else if apart {
                proven += 1;
            }
        }
        assert!(near > 100 && proven > 1000, "{near} near, {proven} proven apart");
    }

    #[test]
    fn separated_by_margin() {
        let a = Piece::cuboid(V3::new(1.0, 1.0, 1.0), Iso::identity()).unwrap();
        let b = Piece::ball(1.0, Iso::identity()).unwrap();
        let pb = Iso::translation(2.5, 0.0, 0.0);
        assert!(pieces_separated_by(&a, &Iso::identity(), &b, &pb, 0.4));
        assert!(!pieces_separated_by(&a, &Iso::identity(), &b, &pb, 0.6));
    }

    /// The hand-written box test agrees with parry's general one on random box pairs, and its
    /// margin form never claims a separation larger than the true distance.
    #[test]
    fn box_test_matches_parry() {
        use crate::rng::Rng;
        use parry3d_f64::query;
        let mut rng = Rng::new(8, 8);
        let mut hits = 0;
        for _ in 0..20_000 {
            let ha = V3::new(rng.range(0.1, 2.0), rng.range(0.1, 2.0), rng.range(0.1, 2.0));
            let hb = V3::new(rng.range(0.1, 2.0), rng.range(0.1, 2.0), rng.range(0.1, 2.0));
            let pos = Iso::new(
                V3::new(rng.range(-4.0, 4.0), rng.range(-4.0, 4.0), rng.range(-4.0, 4.0)),
                V3::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)),
            );
            let (ca, cb) = (Cuboid::new(ha), Cuboid::new(hb));
            let parry_hit = query::intersection_test(&Iso::identity(), &ca, &pos, &cb).unwrap();
            assert_eq!(!boxes_separated(&ha, &hb, &pos, 0.0), parry_hit);
            hits += parry_hit as usize;
            let margin = rng.range(0.0, 1.0);
            if boxes_separated(&ha, &hb, &pos, margin) {
                let d = query::distance(&Iso::identity(), &ca, &pos, &cb).unwrap();
                assert!(d > margin - 1e-9, "claimed separation {margin} but distance is {d}");
            }
        }
        assert!(hits > 1000);
    }
}
