//! Tight conservative sphere covers of solid pieces: the fast model of links that are not
//! spheres already (meshes, convex hulls, boxes, cylinders).
//!
//! A cover is a set of spheres whose union contains the piece. It is built by cutting the
//! piece's bounding box into cells, coarse to fine: for each cell C, the sphere is the smallest
//! ball found around the *vertices of P ∩ C*, where P is a convex polytope containing the piece
//! (the piece itself for boxes and convex pieces, a circumscribed prism for a cylinder, the
//! convex hull for a non-convex mesh). A ball contains a convex set exactly when it contains
//! its vertices, so the ball contains P ∩ C, and the balls of all cells contain P, hence the
//! piece. Every vertex of P ∩ C lies on an edge of P inside C or on an edge of C inside P (each
//! vertex meets three faces, two of them of the same polytope), so clipping the edges of each
//! against the other gives them all.
//!
//! A ball reaches at most `r + sd(c)` past the piece, where `sd(c)` is the signed distance from
//! its centre to the piece (negative inside): if B(c, d) lies in the piece, every point of the
//! ball is within `r - d` of it. A cell is split along its longest side until that bound is
//! within the tolerance; cells that miss the piece (a mesh's concavities inside its hull) are
//! dropped. Links therefore get tens of spheres where a grid of cells gave thousands.

use super::spheres::exact_distance;
use super::{pieces_intersect, Iso, Piece, Solid, P3, V3};
use crate::error::{CoreError, Result};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::ConvexPolyhedron;
use std::collections::HashSet;

/// The most spheres a link's cover may have.
pub const MAX_COVER_SPHERES: usize = 100_000;

/// A sphere: centre (in the pieces' frame) and radius.
pub type Sphere = (V3, f64);

/// A convex polytope by its vertices, edges and outward face planes (n . x <= d inside).
struct Polytope {
    edges: Vec<(V3, V3)>,
    planes: Vec<(V3, f64)>,
    lo: V3,
    hi: V3,
}

impl Polytope {
    /// The hull of `points` (None when they span no volume).
    fn hull(points: &[P3]) -> Option<Polytope> {
        let hull = ConvexPolyhedron::from_convex_hull(points)?;
        let (v, t) = hull.to_trimesh();
        Self::from_triangles(&v, &t)
    }

    fn from_triangles(v: &[P3], tris: &[[u32; 3]]) -> Option<Polytope> {
        let n = v.len() as f64;
        let centroid: V3 = v.iter().map(|p| p.coords).sum::<V3>() / n;
        let mut planes = Vec::new();
        let mut seen = HashSet::new();
        let mut edges = Vec::new();
        for t in tris {
            let (a, b, c) = (v[t[0] as usize].coords, v[t[1] as usize].coords, v[t[2] as usize].coords);
            let normal = (b - a).cross(&(c - a));
            let len = normal.norm();
            if len > 0.0 {
                let mut nrm = normal / len;
                let mut d = nrm.dot(&a);
                if nrm.dot(&centroid) > d {
                    nrm = -nrm;
                    d = -d;
                }
                planes.push((nrm, d));
            }
            for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                if seen.insert((i.min(j), i.max(j))) {
                    edges.push((v[i as usize].coords, v[j as usize].coords));
                }
            }
        }
        if planes.len() < 4 {
            return None;
        }
        let (mut lo, mut hi) = (v[0].coords, v[0].coords);
        for p in v {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        Some(Polytope { edges, planes, lo, hi })
    }

    /// Depth of `c` inside the polytope (distance to its boundary), or None outside.
    fn depth(&self, c: &V3) -> Option<f64> {
        let mut depth = f64::INFINITY;
        for (n, d) in &self.planes {
            let s = d - n.dot(c);
            if s < 0.0 {
                return None;
            }
            depth = depth.min(s);
        }
        Some(depth)
    }

    /// The vertices of this polytope intersected with the box [lo, hi] (and perhaps a few
    /// other points of the intersection).
    fn clipped_vertices(&self, lo: &V3, hi: &V3, out: &mut Vec<V3>) {
        out.clear();
        for (a, b) in &self.edges {
            if let Some((p, q)) = clip_to_box(a, b, lo, hi) {
                out.push(p);
                out.push(q);
            }
        }
        for (a, b) in box_edges(lo, hi) {
            if let Some((p, q)) = clip_to_planes(&a, &b, &self.planes) {
                out.push(p);
                out.push(q);
            }
        }
    }
}

/// The part of segment a-b inside the box (Liang-Barsky).
fn clip_to_box(a: &V3, b: &V3, lo: &V3, hi: &V3) -> Option<(V3, V3)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        if d[k].abs() < 1e-300 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return None;
            }
            continue;
        }
        let (mut ta, mut tb) = ((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
        if t0 > t1 {
            return None;
        }
    }
    Some((a + d * t0, a + d * t1))
}

/// The part of segment a-b inside every half-space n . x <= d (Cyrus-Beck).
fn clip_to_planes(a: &V3, b: &V3, planes: &[(V3, f64)]) -> Option<(V3, V3)> {
    let dir = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (n, d) in planes {
        let num = d - n.dot(a);
        let den = n.dot(&dir);
        if den.abs() < 1e-300 {
            if num < 0.0 {
                return None;
            }
            continue;
        }
        let t = num / den;
        if den > 0.0 {
            t1 = t1.min(t);
        } else {
            t0 = t0.max(t);
        }
        if t0 > t1 {
            return None;
        }
    }
    Some((a + dir * t0, a + dir * t1))
}

fn box_edges(lo: &V3, hi: &V3) -> [(V3, V3); 12] {
    let c = |i: usize| V3::new(if i & 1 == 0 { lo.x } else { hi.x }, if i & 2 == 0 { lo.y } else { hi.y }, if i & 4 == 0 { lo.z } else { hi.z });
    let pairs = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)];
    pairs.map(|(i, j)| (c(i), c(j)))
}

/// A small ball around `pts`: the centre of their box, moved towards the farthest point with
/// shrinking steps (Badoiu-Clarkson), keeping the best; the radius reaches every point.
fn enclosing_ball(pts: &[V3]) -> Sphere {
    let radius_at = |c: &V3| pts.iter().map(|p| (p - c).norm_squared()).fold(0.0, f64::max).sqrt();
    let (mut lo, mut hi) = (pts[0], pts[0]);
    for p in pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let mut c = (lo + hi) * 0.5;
    let mut best = (c, radius_at(&c));
    for i in 1..64 {
        let far = pts.iter().max_by(|a, b| (*a - c).norm_squared().total_cmp(&(*b - c).norm_squared())).copied().unwrap_or(c);
        c += (far - c) / (i as f64 + 1.0);
        let r = radius_at(&c);
        if r < best.1 {
            best = (c, r);
        }
    }
    best
}

/// A ball around `pts` that reaches least past the polytope `planes`: `f(c) = max |p - c| -
/// depth(c)` bounds that reach, and both terms are convex in `c` (the depth in a convex
/// polytope is a minimum of affine functions), so a descent along a subgradient from the
/// enclosing ball's centre finds the best centre. It moves the centre inwards: a ball deeper
/// inside covers a wider patch of a face for the same reach past it.
fn fit_ball(pts: &[V3], planes: &[(V3, f64)], size: f64) -> Sphere {
    let (c0, r0) = enclosing_ball(pts);
    let f = |c: &V3| -> (f64, V3) {
        let (mut far, mut d2) = (pts[0], -1.0);
        for p in pts {
            let d = (p - c).norm_squared();
            if d > d2 {
                (far, d2) = (*p, d);
            }
        }
        let (mut depth, mut normal) = (f64::INFINITY, V3::zeros());
        for (n, d) in planes {
            let s = d - n.dot(c);
            if s < depth {
                (depth, normal) = (s, *n);
            }
        }
        let r = d2.sqrt();
        let g = if r > 0.0 { (c - far) / r + normal } else { normal };
        (r - depth, g)
    };
    let (mut c, (mut fc, mut g)) = (c0, f(&c0));
    let mut step = 0.25 * r0.max(1e-12);
    for _ in 0..80 {
        let gn = g.norm();
        if gn < 1e-12 || step < 1e-7 * size {
            break;
        }
        let trial = c - g * (step / gn);
        let (ft, gt) = f(&trial);
        if ft < fc {
            (c, fc, g) = (trial, ft, gt);
            step *= 1.3;
        } else {
            step *= 0.5;
        }
    }
    let r = pts.iter().map(|p| (p - c).norm_squared()).fold(0.0, f64::max).sqrt();
    (c, r)
}

/// What a cover must contain: the piece (for the signed distance and, when P is larger than
/// the piece, the test that a cell meets it) and a convex polytope containing it.
struct Target<'a> {
    piece: &'a Piece,
    hull: Polytope,
    /// Is the polytope the piece itself (a box or a convex piece)?
    exact_hull: bool,
}

impl Target<'_> {
    /// An upper bound on the signed distance from `c` to the piece (negative inside).
    fn signed_distance(&self, c: &V3, near: &[V3]) -> f64 {
        if self.exact_hull {
            return match self.hull.depth(c) {
                Some(d) => -d,
                // Any point of P ∩ C is a point of the piece: the nearest bounds the distance.
                None => near.iter().map(|p| (p - c).norm()).fold(f64::INFINITY, f64::min),
            };
        }
        let p = &self.piece;
        let local = p.pose.inverse_transform_point(&P3::from(*c));
        match &p.solid {
            Solid::Cylinder(cyl) => {
                let radial = (local.x * local.x + local.z * local.z).sqrt();
                let (dr, dy) = (radial - cyl.radius, local.y.abs() - cyl.half_height);
                if dr <= 0.0 && dy <= 0.0 {
                    dr.max(dy)
                } else {
                    (dr.max(0.0).powi(2) + dy.max(0.0).powi(2)).sqrt()
                }
            }
            Solid::Capsule(cap) => super::spheres::point_segment_distance(&local.coords, &cap.segment.a.coords, &cap.segment.b.coords) - cap.radius,
            Solid::Mesh(m) => {
                let to_surface = m.mesh.distance_to_local_point(&local, false);
                if m.contains(&local) {
                    -to_surface
                } else {
                    to_surface
                }
            }
            _ => exact_distance(p, &p.pose, c),
        }
    }

    fn meets(&self, lo: &V3, hi: &V3) -> bool {
        if self.exact_hull {
            return true; // a non-empty P ∩ C is a non-empty piece ∩ C
        }
        let half = (hi - lo) * 0.5;
        let Ok(cell) = Piece::cuboid(half.map(|h| h.max(1e-12)), Iso::translation((lo.x + hi.x) * 0.5, (lo.y + hi.y) * 0.5, (lo.z + hi.z) * 0.5)) else {
            return true;
        };
        pieces_intersect(&cell, &cell.pose, self.piece, &self.piece.pose)
    }
}

/// The convex polytope a piece is covered through (None for balls, covered as themselves).
fn target(piece: &Piece) -> Option<Target<'_>> {
    let place = |pts: Vec<P3>| pts.into_iter().map(|p| piece.pose * p).collect::<Vec<_>>();
    let (points, exact_hull) = match &piece.solid {
        Solid::Ball(_) => return None,
        Solid::Cuboid(c) => {
            let h = c.half_extents;
            (
                place(
                    (0..8)
                        .map(|i| P3::new(if i & 1 == 0 { -h.x } else { h.x }, if i & 2 == 0 { -h.y } else { h.y }, if i & 4 == 0 { -h.z } else { h.z }))
                        .collect(),
                ),
                true,
            )
        }
        Solid::Convex(c) => (place(c.points().to_vec()), true),
        Solid::Mesh(m) => (place(m.mesh.vertices().to_vec()), false),
        // Along y (parry's axis): a 32-gon prism whose faces touch the circle contains it.
        Solid::Cylinder(c) => (place(prism(c.radius, -c.half_height, c.half_height)), false),
        // The segment's prism; the end caps are the balls `cover_piece` adds.
        Solid::Capsule(c) => {
            let axis = c.segment.b - c.segment.a;
            let len = axis.norm();
            let rot = nalgebra::UnitQuaternion::rotation_between(&V3::y(), &axis)
                .unwrap_or_else(|| nalgebra::UnitQuaternion::from_axis_angle(&V3::x_axis(), std::f64::consts::PI));
            let mid = nalgebra::center(&c.segment.a, &c.segment.b);
            let local = Iso::from_parts(mid.coords.into(), rot);
            (place(prism(c.radius, -len / 2.0, len / 2.0).into_iter().map(|p| local * p).collect()), false)
        }
    };
    Some(Target { piece, hull: Polytope::hull(&points)?, exact_hull })
}

fn prism(radius: f64, y0: f64, y1: f64) -> Vec<P3> {
    const SIDES: usize = 32;
    let r = radius / (std::f64::consts::PI / SIDES as f64).cos();
    (0..SIDES)
        .flat_map(|i| {
            let a = std::f64::consts::TAU * i as f64 / SIDES as f64;
            [P3::new(r * a.cos(), y0, r * a.sin()), P3::new(r * a.cos(), y1, r * a.sin())]
        })
        .collect()
}

/// Spheres covering one piece within `tolerance`, appended to `out`; the largest reach of a
/// sphere past the piece is returned. Err when `max_spheres` would be exceeded.
fn cover_piece(piece: &Piece, tolerance: f64, max_spheres: usize, out: &mut Vec<Sphere>) -> std::result::Result<f64, ()> {
    let push = |out: &mut Vec<Sphere>, s: Sphere| {
        if out.len() >= max_spheres {
            return Err(());
        }
        out.push(s);
        Ok(())
    };
    match &piece.solid {
        Solid::Ball(b) => {
            push(out, (piece.pose.translation.vector, b.radius))?;
            return Ok(0.0);
        }
        Solid::Capsule(c) => {
            push(out, ((piece.pose * c.segment.a).coords, c.radius))?;
            push(out, ((piece.pose * c.segment.b).coords, c.radius))?;
        }
        _ => {}
    }
    let Some(t) = target(piece) else { return Ok(0.0) };
    let size = (t.hull.hi - t.hull.lo).norm().max(1e-300);
    let mut excess = 0.0f64;
    let mut pts = Vec::new();
    let pad = V3::repeat(1e-9 * size);
    let mut cells = vec![(t.hull.lo - pad, t.hull.hi + pad)];
    while let Some((lo, hi)) = cells.pop() {
        t.hull.clipped_vertices(&lo, &hi, &mut pts);
        if pts.is_empty() || !t.meets(&lo, &hi) {
            continue;
        }
        let (c, r) = fit_ball(&pts, &t.hull.planes, size);
        let reach = r + t.signed_distance(&c, &pts);
        // The points' own box: cells are split where the piece is, not where the cell is.
        let (mut plo, mut phi) = (pts[0], pts[0]);
        for p in &pts {
            plo = plo.inf(p);
            phi = phi.sup(p);
        }
        let ext = phi - plo;
        let k = ext.imax();
        if reach <= tolerance || ext[k] <= 1e-6 * size {
            excess = excess.max(reach);
            push(out, (c, r))?;
            continue;
        }
        let cut = (plo[k] + phi[k]) * 0.5;
        let (mut a, mut b) = ((lo, hi), (lo, hi));
        a.1[k] = cut;
        b.0[k] = cut;
        cells.push(a);
        cells.push(b);
    }
    Ok(excess)
}

/// A conservative sphere cover of some solid pieces (a link's): spheres whose union contains
/// every piece, each reaching at most `tolerance` past the geometry. Returns the spheres
/// (centre in the pieces' frame, radius) and the largest distance from a point of a sphere to
/// the geometry (an upper bound, reported to the user as the approximation made).
pub fn cover(pieces: &[Piece], tolerance: f64, max_spheres: usize) -> Result<(Vec<Sphere>, f64)> {
    crate::error::require_positive("tolerance", tolerance)?;
    if max_spheres == 0 || max_spheres > MAX_COVER_SPHERES {
        return Err(CoreError::robot(
            "max_spheres",
            max_spheres,
            format!("must be between 1 and {MAX_COVER_SPHERES} (a cover of more spheres is slower than the link's own geometry)"),
        ));
    }
    let mut out = Vec::new();
    let mut excess = 0.0f64;
    for p in pieces {
        let e = cover_piece(p, tolerance, max_spheres, &mut out).map_err(|_| {
            CoreError::robot(
                "tolerance",
                tolerance,
                format!("the cover needs more than max_spheres = {max_spheres} spheres: raise the tolerance or max_spheres"),
            )
        })?;
        excess = excess.max(e);
    }
    Ok((drop_contained(out), excess))
}

/// The cover a link gets automatically: within `tolerance` if `max_spheres` suffice, else at
/// the smallest tolerance (growing by half) that they do. Returns (spheres, excess, tolerance).
pub fn auto_cover(pieces: &[Piece], tolerance: f64, max_spheres: usize) -> Result<(Vec<Sphere>, f64, f64)> {
    if pieces.len() > max_spheres {
        // Every piece gets a sphere of its own: no tolerance helps (UR3's upper arm has 115
        // convex pieces, and 64 growing tolerances cost 6 s at every load).
        return Err(CoreError::robot("max_spheres", max_spheres, format!("{} pieces need at least as many spheres", pieces.len())));
    }
    let mut tol = tolerance;
    for _ in 0..64 {
        match cover(pieces, tol, max_spheres) {
            Ok((s, e)) => return Ok((s, e, tol)),
            Err(e) if e.field == "tolerance" => tol *= 1.5,
            Err(e) => return Err(e),
        }
    }
    Err(CoreError::robot("tolerance", tolerance, "no sphere cover within the sphere budget"))
}

/// Spheres lying inside another sphere of the set add nothing.
fn drop_contained(mut s: Vec<Sphere>) -> Vec<Sphere> {
    s.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut out: Vec<Sphere> = Vec::with_capacity(s.len());
    for (c, r) in s {
        if !out.iter().any(|(c2, r2)| (c - c2).norm() + r <= *r2) {
            out.push((c, r));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_pose(rng: &mut Rng) -> Iso {
        Iso::new(
            V3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)),
            V3::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)),
        )
    }

    /// An L-shaped prism (non-convex, closed), legs 0.4 x 0.1.
    fn l_prism(pose: Iso) -> Piece {
        let (v, f) = crate::geometry::tests::l_prism_scaled(0.1);
        Piece::from_mesh("l", &v, &f, pose).unwrap().remove(0)
    }

    fn random_piece(rng: &mut Rng, kind: usize) -> Piece {
        let d = |rng: &mut Rng| rng.range(0.05, 0.4);
        let pose = random_pose(rng);
        match kind {
            0 => Piece::cuboid(V3::new(d(rng), d(rng), d(rng)), pose).unwrap(),
            1 => Piece::cylinder(d(rng), d(rng), pose).unwrap(),
            2 => Piece::capsule(d(rng), d(rng), pose).unwrap(),
            3 => {
                let pts: Vec<[f64; 3]> = (0..14).map(|_| [rng.range(-0.3, 0.3), rng.range(-0.2, 0.2), rng.range(-0.1, 0.1)]).collect();
                let p3: Vec<P3> = pts.iter().map(|p| P3::new(p[0], p[1], p[2])).collect();
                let (v, f) = parry3d_f64::transformation::convex_hull(&p3);
                let v: Vec<[f64; 3]> = v.iter().map(|p| [p.x, p.y, p.z]).collect();
                Piece::from_mesh("hull", &v, &f, pose).unwrap().remove(0)
            }
            _ => l_prism(pose),
        }
    }

    /// Every sampled point of every kind of piece lies in some sphere of its cover; no sphere
    /// point lies farther from the piece than the reported excess, which is within the
    /// tolerance; and the covers stay small.
    #[test]
    fn covers_contain_the_piece_within_the_tolerance() {
        let mut rng = Rng::new(91, 4);
        for kind in 0..5 {
            for _ in 0..4 {
                let piece = random_piece(&mut rng, kind);
                let tol = rng.range(0.01, 0.05);
                let (spheres, excess) = cover(std::slice::from_ref(&piece), tol, 5000).unwrap_or_else(|e| panic!("kind {kind}: {e}"));
                assert!(excess <= tol + 1e-12, "kind {kind}: excess {excess} > {tol}");
                // Flat faces with sharp edges (boxes) need many small spheres along the edges.
                let bound = if kind == 0 { 3000 } else { 800 };
                assert!(spheres.len() < bound, "kind {kind}: {} spheres at tolerance {tol}", spheres.len());
                let bb = piece.aabb;
                let mut inside = 0;
                for _ in 0..3000 {
                    let p = V3::new(rng.range(bb.mins.x, bb.maxs.x), rng.range(bb.mins.y, bb.maxs.y), rng.range(bb.mins.z, bb.maxs.z));
                    if exact_distance(&piece, &piece.pose, &p) == 0.0 {
                        inside += 1;
                        assert!(spheres.iter().any(|(c, r)| (c - p).norm() <= r + 1e-9), "kind {kind}: {p:?} not covered");
                    }
                }
                assert!(inside > 50, "kind {kind}: the test needs points inside ({inside})");
                for (c, r) in &spheres {
                    for _ in 0..8 {
                        let dir = V3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
                        let d = exact_distance(&piece, &piece.pose, &(c + dir * *r));
                        assert!(d <= excess + 1e-9, "kind {kind}: a sphere point {d} past the piece, beyond the reported {excess}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_box_cover_is_tens_of_spheres() {
        let b = Piece::cuboid(V3::new(0.05, 0.05, 0.2), Iso::identity()).unwrap();
        let (s, e) = cover(&[b], 0.01, 1000).unwrap();
        assert!(s.len() <= 250, "{} spheres", s.len());
        assert!(e <= 0.01);
        assert!(cover(&[Piece::cuboid(V3::new(1.0, 1.0, 1.0), Iso::identity()).unwrap()], 1e-4, 100).is_err(), "too fine a cover is refused");
        let (s2, _, tol) = auto_cover(&[Piece::cuboid(V3::new(1.0, 1.0, 1.0), Iso::identity()).unwrap()], 1e-4, 100).unwrap();
        assert!(s2.len() <= 100 && tol > 1e-4);
    }
}
