//! Links: a link's pieces, its bounds and its fast sphere model (its own spheres or a cover).

use crate::geometry::spheres::SphereSet;
use crate::geometry::Piece;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};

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
pub(super) fn cover_all_if_any(mut links: Vec<Link>) -> Vec<Link> {
    if links.iter().any(Link::is_covered) {
        for l in links.iter_mut() {
            if let (None, None, Some(bb)) = (&l.cover, &l.spheres, l.aabb) {
                l.cover = Cover::fit(&l.pieces, default_cover_tolerance(&bb));
            }
        }
    }
    links
}

/// Groups a link of too many pieces is covered through.
const COVER_GROUPS: usize = 12;

/// The convex hulls of `groups` runs of pieces, in the order of their boxes' centres along the
/// link's longest extent (None when a hull cannot be made).
fn group_hulls(pieces: &[Piece], groups: usize) -> Option<Vec<Piece>> {
    let all = pieces.iter().map(|p| p.aabb).reduce(|a, b| a.merged(&b))?;
    let axis = all.extents().imax();
    let mut order: Vec<usize> = (0..pieces.len()).collect();
    order.sort_by(|&a, &b| pieces[a].aabb.center()[axis].total_cmp(&pieces[b].aabb.center()[axis]));
    let per = pieces.len().div_ceil(groups);
    order
        .chunks(per)
        .map(|run| {
            let members: Vec<&Piece> = run.iter().map(|&k| &pieces[k]).collect();
            crate::geometry::hull_of(&members)
        })
        .collect()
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
            if pieces.len() > COVER_MAX_SPHERES {
                key.extend_from_slice(&(COVER_GROUPS as u64).to_le_bytes());
            }
            if let Some(c) = cache.get("cover", &key).and_then(|v| Cover::decode(&v)) {
                return Some(c);
            }
        }
        // A link of more pieces than a cover has spheres (each piece needs one of its own) is
        // covered through the hulls of groups of neighbouring pieces: the spheres contain the
        // hulls, which contain the pieces. Its excess is then measured against the hulls.
        let groups;
        let covered = if pieces.len() > COVER_MAX_SPHERES {
            groups = group_hulls(pieces, COVER_GROUPS)?;
            &groups[..]
        } else {
            pieces
        };
        let (spheres, excess, tolerance) = crate::geometry::cover::auto_cover(covered, tolerance, COVER_MAX_SPHERES).ok()?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Iso, V3};

    /// A link of more pieces than a cover has spheres is covered through the hulls of groups
    /// of pieces: every corner of every piece lies in some sphere, within the sphere budget.
    #[test]
    fn links_of_many_pieces_are_covered_through_group_hulls() {
        let pieces: Vec<Piece> = (0..60)
            .map(|k| {
                let x = k as f64 * 0.03;
                Piece::cuboid(V3::new(0.01, 0.02, 0.015), Iso::new(V3::new(x, 0.05 * (x * 7.0).sin(), 0.0), V3::new(0.0, 0.0, x))).unwrap()
            })
            .collect();
        let bb = pieces.iter().map(|p| p.aabb).reduce(|a, b| a.merged(&b)).unwrap();
        let cover = Cover::fit(&pieces, default_cover_tolerance(&bb)).expect("a cover");
        let set = &cover.spheres;
        assert!(set.centres.len() <= COVER_MAX_SPHERES);
        for p in &pieces {
            for corner in parry3d_f64::bounding_volume::Aabb::new((-V3::new(0.01, 0.02, 0.015)).into(), V3::new(0.01, 0.02, 0.015).into()).vertices() {
                let c = (p.pose * corner).coords;
                assert!(set.centres.iter().zip(&set.radii).any(|(s, r)| (c - s).norm() <= r + 1e-9), "corner {c:?} outside the cover");
            }
        }
    }
}
