//! Support points of large convex polyhedra by hill climbing over their edges.
//!
//! Why: GJK asks a convex piece for its support point (the vertex farthest along a direction)
//! a few dozen times per query, and parry answers by scanning every vertex. The convex pieces
//! of shipped arm meshes keep the tessellation of curved surfaces: hundreds to thousands of
//! vertices each, so a mesh arm's narrow phase spent most of its time in that scan. On a convex
//! polytope a vertex is the farthest along a direction exactly when no edge from it leads
//! farther (the simplex method's optimality rule), so greedy ascent along edges, started from
//! the vertex farthest along the nearest axis, finds the same support value in a few dozen dot
//! products.

use super::{P3, V3};
use parry3d_f64::shape::{ConvexPolyhedron, SupportMap};

/// Below this many vertices a scan is as fast as a climb.
pub const CLIMB_MIN_VERTICES: usize = 48;

/// A convex polyhedron's vertices with their edge graph (compressed rows) and, for each of the
/// six axis directions, the vertex farthest along it (where climbs start).
pub struct Climber {
    points: Vec<P3>,
    row: Vec<u32>,
    adj: Vec<u32>,
    seeds: [u32; 6],
}

impl Climber {
    /// A climber for `poly` when it has enough vertices to gain from one and its edge graph is
    /// that of a convex polytope (`is_locally_convex`).
    pub fn for_polyhedron(poly: &ConvexPolyhedron) -> Option<Climber> {
        let points = poly.points();
        if points.len() < CLIMB_MIN_VERTICES || !is_locally_convex(poly) {
            return None;
        }
        let n = points.len();
        let mut degree = vec![0u32; n];
        for e in poly.edges() {
            degree[e.vertices.x as usize] += 1;
            degree[e.vertices.y as usize] += 1;
        }
        let mut row = vec![0u32; n + 1];
        for v in 0..n {
            row[v + 1] = row[v] + degree[v];
        }
        let mut fill = row.clone();
        let mut adj = vec![0u32; row[n] as usize];
        for e in poly.edges() {
            let (a, b) = (e.vertices.x as usize, e.vertices.y as usize);
            adj[fill[a] as usize] = b as u32;
            fill[a] += 1;
            adj[fill[b] as usize] = a as u32;
            fill[b] += 1;
        }
        let mut seeds = [0u32; 6];
        for (k, seed) in seeds.iter_mut().enumerate() {
            let mut dir = V3::zeros();
            dir[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
            *seed = scan(points, &dir) as u32;
        }
        Some(Climber { points: points.to_vec(), row, adj, seeds })
    }

    /// Index of a vertex farthest along `dir`.
    #[inline]
    pub fn support_index(&self, dir: &V3) -> usize {
        let axis = dir.iamax();
        let mut v = self.seeds[2 * axis + (dir[axis] < 0.0) as usize] as usize;
        let mut best = self.points[v].coords.dot(dir);
        loop {
            let from = v;
            for &u in &self.adj[self.row[from] as usize..self.row[from + 1] as usize] {
                let d = self.points[u as usize].coords.dot(dir);
                if d > best {
                    best = d;
                    v = u as usize;
                }
            }
            if v == from {
                return v;
            }
        }
    }
}

impl SupportMap for Climber {
    #[inline]
    fn local_support_point(&self, dir: &V3) -> P3 {
        self.points[self.support_index(dir)]
    }
}

/// Is `poly` a closed polyhedral surface convex at every edge (each face's vertices on or below
/// the planes of the faces it shares an edge with)? A closed, connected surface convex at every
/// edge bounds a convex body, so its edges are a convex polytope's and climbing is exact. parry
/// makes a two-sided fan of the projected outline for nearly flat point sets (thinner than
/// about a thousandth of their size) while keeping the points' true coordinates: that graph is
/// not the points' hull's, and is refused (it has two faces, or fails the edge test).
pub fn is_locally_convex(poly: &ConvexPolyhedron) -> bool {
    let (points, faces, ring) = (poly.points(), poly.faces(), poly.vertices_adj_to_face());
    if faces.len() < 4 || points.is_empty() {
        return false;
    }
    let (mut lo, mut hi) = (points[0].coords, points[0].coords);
    for p in points {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    let eps = 1e-9 * (hi - lo).norm().max(1e-12);
    let face_vertices = |f: usize| {
        let face = &faces[f];
        ring[face.first_vertex_or_edge as usize..(face.first_vertex_or_edge + face.num_vertices_or_edges) as usize].iter().map(|&v| points[v as usize].coords)
    };
    let offsets: Vec<f64> = (0..faces.len()).map(|f| face_vertices(f).map(|v| faces[f].normal.dot(&v)).fold(f64::NEG_INFINITY, f64::max)).collect();
    let below = |f: usize, g: usize| face_vertices(g).all(|v| faces[f].normal.dot(&v) <= offsets[f] + eps);
    poly.edges().iter().all(|e| {
        let (f, g) = (e.faces.x as usize, e.faces.y as usize);
        f < faces.len() && g < faces.len() && (f == g || (below(f, g) && below(g, f)))
    })
}

fn scan(points: &[P3], dir: &V3) -> usize {
    let mut best = (f64::NEG_INFINITY, 0);
    for (i, p) in points.iter().enumerate() {
        let d = p.coords.dot(dir);
        if d > best.0 {
            best = (d, i);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn unit(rng: &mut Rng) -> V3 {
        loop {
            let v = V3::new(rng.normal(), rng.normal(), rng.normal());
            if v.norm() > 1e-6 {
                return v.normalize();
            }
        }
    }

    /// The climb reaches the scan's support value, on hulls of random clouds and of a finely
    /// tessellated cylinder (many coplanar and nearly coplanar vertices, long thin faces).
    #[test]
    fn climb_matches_the_scan() {
        let mut rng = Rng::new(5, 1);
        let mut clouds: Vec<Vec<P3>> = (0..20).map(|_| (0..400).map(|_| P3::from(unit(&mut rng) * rng.range(0.5, 1.0))).collect()).collect();
        let cylinder: Vec<P3> = (0..256)
            .flat_map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 256.0;
                [P3::new(a.cos(), a.sin(), -0.5), P3::new(a.cos(), a.sin(), 0.5)]
            })
            .collect();
        clouds.push(cylinder);
        for pts in &clouds {
            let poly = ConvexPolyhedron::from_convex_hull(pts).unwrap();
            let climber = Climber::for_polyhedron(&poly).unwrap();
            for _ in 0..2000 {
                let d = unit(&mut rng);
                let want = poly.points()[scan(poly.points(), &d)].coords.dot(&d);
                let got = climber.local_support_point(&d).coords.dot(&d);
                assert!(got >= want - 1e-12, "climb {got} < scan {want}");
            }
            // Axis directions and their negations (ties on faces).
            for k in 0..6 {
                let mut d = V3::zeros();
                d[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
                let want = poly.points()[scan(poly.points(), &d)].coords.dot(&d);
                assert!(climber.local_support_point(&d).coords.dot(&d) >= want - 1e-12);
            }
        }
    }

    /// A disc 0.4 mm thick and a metre wide: parry's hull of it is a flat two-sided fan whose
    /// edges are not the disc's, so it gets no climber (the scan stays exact).
    #[test]
    fn nearly_flat_hulls_get_no_climber() {
        let disc: Vec<P3> = (0..64)
            .flat_map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 64.0;
                [P3::new(0.5 * a.cos(), 0.5 * a.sin(), -0.0002), P3::new(0.5 * a.cos(), 0.5 * a.sin(), 0.0002)]
            })
            .collect();
        let poly = ConvexPolyhedron::from_convex_hull(&disc).unwrap();
        assert!(!is_locally_convex(&poly));
        assert!(Climber::for_polyhedron(&poly).is_none());
        let thick: Vec<P3> = disc.iter().map(|p| P3::new(p.x, p.y, p.z * 100.0)).collect();
        assert!(is_locally_convex(&ConvexPolyhedron::from_convex_hull(&thick).unwrap()));
    }

    #[test]
    fn small_polyhedra_get_no_climber() {
        let cube: Vec<P3> = (0..8).map(|k| P3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64)).collect();
        assert!(Climber::for_polyhedron(&ConvexPolyhedron::from_convex_hull(&cube).unwrap()).is_none());
    }
}
