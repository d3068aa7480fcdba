//! The static world: obstacle pieces placed in the scene, with their broad phase.

use crate::geometry::bvh::Bvh;
use crate::geometry::spheres::Target;
use crate::geometry::{Iso, Piece, V3};
use parry3d_f64::bounding_volume::Aabb;

/// Static obstacles placed in the world.
pub struct World {
    pub pieces: Vec<Piece>,
    /// World pose of each piece (body pose * piece pose).
    pub poses: Vec<Iso>,
    pub aabbs: Vec<Aabb>,
    /// Index of the obstacle each piece belongs to.
    pub owner: Vec<usize>,
    pub names: Vec<String>,
    pub bvh: Bvh,
    /// Each piece in the form sphere tests need.
    pub targets: Vec<Target>,
    /// The pieces' boxes as arrays (min x, y, z, max x, y, z): for a few dozen pieces a scan of
    /// these is faster than the BVH.
    pub box_soa: [Vec<f64>; 6],
    /// The scene boundary: where the robot's base may go.
    pub bounds: Aabb,
}

impl World {
    pub fn new(bounds: Aabb, obstacles: Vec<(String, Iso, Vec<Piece>)>) -> Self {
        let mut pieces = Vec::new();
        let mut poses = Vec::new();
        let mut aabbs = Vec::new();
        let mut owner = Vec::new();
        let mut names = Vec::new();
        for (k, (name, pose, ps)) in obstacles.into_iter().enumerate() {
            names.push(name);
            for p in ps {
                let wp = pose * p.pose;
                aabbs.push(p.solid.shape().compute_aabb(&wp));
                poses.push(wp);
                owner.push(k);
                pieces.push(p);
            }
        }
        let bvh = Bvh::build(&aabbs);
        let targets = pieces.iter().zip(&poses).map(|(p, pose)| Target::new(p, pose)).collect();
        let box_soa = [0, 1, 2, 3, 4, 5].map(|k| aabbs.iter().map(|b: &Aabb| if k < 3 { b.mins[k] } else { b.maxs[k - 3] }).collect());
        World { pieces, poses, aabbs, owner, names, bvh, targets, box_soa, bounds }
    }

    /// Pieces whose boxes a ball (centre, radius) may touch: `visit(i)` for each, stopping when
    /// it returns true (returns whether it stopped).
    #[inline]
    pub fn pieces_near_ball(&self, c: &V3, r: f64, mut visit: impl FnMut(usize) -> bool) -> bool {
        const SCAN_BELOW: usize = 64;
        if self.pieces.len() >= SCAN_BELOW {
            let query = Aabb::from_half_extents((*c).into(), V3::repeat(r));
            return self.bvh.any(&query, visit);
        }
        let mut mask = near_boxes_mask(&self.box_soa, c, r);
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            if visit(i) {
                return true;
            }
            mask &= mask - 1;
        }
        false
    }

    /// Smallest extent of any obstacle piece (used for default resolutions).
    pub fn smallest_piece_extent(&self) -> Option<f64> {
        self.aabbs.iter().map(|b| b.extents().min()).filter(|e| *e > 0.0).reduce(f64::min)
    }
}

/// Bit i set when the ball (c, r) may touch box i of `soa` (fewer than 64 boxes): a
/// branch-free loop, in its AVX2 form where the processor has it (same arithmetic).
#[inline]
fn near_boxes_mask(soa: &[Vec<f64>; 6], c: &V3, r: f64) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { near_boxes_mask_avx2(soa, c, r) };
        }
    }
    near_boxes_mask_body(soa, c, r)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn near_boxes_mask_avx2(soa: &[Vec<f64>; 6], c: &V3, r: f64) -> u64 {
    near_boxes_mask_body(soa, c, r)
}

#[inline(always)]
fn near_boxes_mask_body(soa: &[Vec<f64>; 6], c: &V3, r: f64) -> u64 {
    let [lx, ly, lz, hx, hy, hz] = soa;
    let n = lx.len().min(64);
    let (lx, ly, lz, hx, hy, hz) = (&lx[..n], &ly[..n], &lz[..n], &hx[..n], &hy[..n], &hz[..n]);
    let r2 = r * r;
    let mut mask = 0u64;
    for i in 0..n {
        let dx = fmax(fmax(lx[i] - c.x, c.x - hx[i]), 0.0);
        let dy = fmax(fmax(ly[i] - c.y, c.y - hy[i]), 0.0);
        let dz = fmax(fmax(lz[i] - c.z, c.z - hz[i]), 0.0);
        mask |= ((dx * dx + dy * dy + dz * dz <= r2) as u64) << i;
    }
    mask
}

/// max without NaN handling (a plain compare-and-select, which vectorises).
#[inline(always)]
pub(crate) fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}
