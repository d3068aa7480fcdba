//! Seeded sampling: uniform free configurations, and UOBPRM obstacle-surface configurations.
//!
//! Work is cut into fixed blocks, each with its own random stream derived from the seed, and
//! blocks are merged in order: the result depends only on the seed, never on the thread count.

use crate::collision::{Checker, Clearance, MotionBound, Scratch};
use crate::error::{CoreError, Result};
use crate::progress::{cancelled, check_cancelled, report, Progress};
use crate::rng::Rng;
use rayon::prelude::*;

const BLOCK: usize = 512;
/// Stream offsets keep the generators of different samplers apart for one seed.
const STREAM_FREE: u64 = 0x1000_0000;
const STREAM_UOBPRM: u64 = 0x2000_0000;

/// What to check when no sample is free: whether the robot is valid at all with the scene's
/// obstacles taken away (a robot that meets itself everywhere, such as a URDF's gripper links
/// that overlap without their SRDF, is not a crowded scene).
fn why_nothing_is_free(checker: &Checker, seed: u64) -> String {
    let empty = Checker::new(std::sync::Arc::new(crate::collision::World::new(checker.world.bounds, vec![])), checker.robot.clone(), checker.space.clone());
    let (mut s, mut rng) = (empty.scratch(), Rng::new(seed, STREAM_FREE - 1));
    let mut q = vec![0.0; checker.space.dof()];
    const TRIES: usize = 256;
    let invalid = (0..TRIES).filter(|_| {
        checker.space.sample_uniform(&mut rng, &mut q);
        !empty.is_valid(&q, &mut s)
    });
    match invalid.count() {
        TRIES => format!("without the scene's obstacles too, {TRIES} of {TRIES} samples are invalid: the robot meets itself (give its SRDF or ignore_pairs for links that touch by design) or does not fit the bounds"),
        k => format!("without the scene's obstacles {} of {TRIES} samples are valid: the obstacles fill the space the robot can reach (check the robot's size, the bounds and the obstacles)", TRIES - k),
    }
}

/// `n` valid configurations drawn uniformly from the space (flat, n x dof).
pub fn sample_free(checker: &Checker, n: usize, seed: u64, max_attempts: usize, progress: Option<&Progress>) -> Result<(Vec<f64>, usize)> {
    let dof = checker.space.dof();
    let mut out = Vec::with_capacity(n * dof);
    let mut attempts = 0usize;
    let mut block = 0u64;
    while out.len() < n * dof && attempts < max_attempts {
        check_cancelled(progress)?;
        // A few blocks at a time keeps both cores busy without overshooting much.
        let blocks: Vec<u64> = (block..block + 4).collect();
        block += 4;
        let results: Vec<Vec<f64>> = blocks
            .par_iter()
            .map_init(
                || checker.scratch(),
                |s, &b| {
                    let mut rng = Rng::new(seed, STREAM_FREE + b);
                    let mut q = vec![0.0; dof];
                    let mut found = Vec::new();
                    for _ in 0..BLOCK {
                        if cancelled(progress) {
                            break;
                        }
                        checker.space.sample_uniform(&mut rng, &mut q);
                        if checker.is_valid(&q, s) {
                            found.extend_from_slice(&q);
                        }
                    }
                    found
                },
            )
            .collect();
        attempts += blocks.len() * BLOCK;
        for r in results {
            out.extend(r);
        }
        report(progress, |x| x.set((out.len() / dof.max(1)).min(n) as u64));
    }
    if out.is_empty() {
        return Err(CoreError::scene(
            "free space",
            format!("0 of {attempts} samples"),
            format!("no collision-free configuration found: {}", why_nothing_is_free(checker, seed)),
        ));
    }
    out.truncate(n * dof);
    Ok((out, attempts))
}

/// UOBPRM: random segments of fixed length (weighted metric); at every free/collision
/// transition between consecutive resolution samples the colliding sample is kept.
/// Returns up to `target` obstacle configurations (flat) and the number of segments drawn
/// (fewer when the progress' cancel flag is set: the caller checks it).
pub fn sample_obstacle_surface(
    checker: &Checker,
    target: usize,
    segment_length: f64,
    seed: u64,
    max_segments: usize,
    progress: Option<&Progress>,
) -> (Vec<f64>, usize) {
    let dof = checker.space.dof();
    let mut out = Vec::with_capacity(target * dof);
    let mut segments = 0usize;
    let mut block = 0u64;
    while out.len() < target * dof && segments < max_segments && !cancelled(progress) {
        let blocks: Vec<u64> = (block..block + 4).collect();
        block += 4;
        let results: Vec<Vec<f64>> = blocks
            .par_iter()
            .map_init(
                || checker.scratch(),
                |s, &b| {
                    let mut rng = Rng::new(seed, STREAM_UOBPRM + b);
                    let mut found = Vec::new();
                    for _ in 0..BLOCK / 4 {
                        if cancelled(progress) {
                            break;
                        }
                        one_segment(checker, &mut rng, segment_length, s, &mut found);
                    }
                    found
                },
            )
            .collect();
        segments += blocks.len() * (BLOCK / 4);
        for r in results {
            out.extend(r);
        }
        report(progress, |x| x.set((out.len() / dof.max(1)).min(target) as u64));
    }
    out.truncate(target * dof);
    (out, segments)
}

fn one_segment(checker: &Checker, rng: &mut Rng, length: f64, s: &mut Scratch, found: &mut Vec<f64>) {
    let space = &checker.space;
    let dof = space.dof();
    let mut centre = vec![0.0; dof];
    space.sample_uniform(rng, &mut centre);
    // Random direction, uniform on the sphere of the weighted metric.
    let mut dir: Vec<f64> = (0..dof).map(|_| rng.normal()).collect();
    let norm = dir.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300);
    for (i, d) in dir.iter_mut().enumerate() {
        // No further than the space reaches in that DOF: the part outside is dropped below,
        // and a tiny weight would otherwise make a segment of 1e20 radians whose samples no
        // walk could count.
        let reach = if space.kinds[i].wraps() { std::f64::consts::PI } else { space.upper[i] - space.lower[i] };
        *d = (*d / norm * 0.5 * length / space.weights[i]).clamp(-reach, reach);
    }
    let a: Vec<f64> = (0..dof).map(|i| centre[i] - dir[i]).collect();
    let b: Vec<f64> = (0..dof).map(|i| centre[i] + dir[i]).collect();
    // Keep the part of the segment inside the bounds (a convex box: one interval of samples).
    let n = space.steps(&a, &b);
    let mut q = vec![0.0; dof];
    let inside: Vec<usize> = (0..=n)
        .filter(|&k| {
            space.interpolate(&a, &b, k as f64 / n as f64, &mut q);
            in_bounds(space, &q)
        })
        .collect();
    let (Some(&lo), Some(&hi)) = (inside.first(), inside.last()) else { return };
    if hi == lo {
        return;
    }
    let walk = SegmentWalk::new(checker, &a, &b, n);
    let free_lo = walk.free(lo, s);
    let free_hi = walk.free(hi, s);
    walk.transitions(lo, free_lo, hi, free_hi, s, found);
}

/// Transitions between consecutive resolution samples k/n of the segment a -> b, found by
/// bisection: an interval whose ends are free and whose middle clears the obstacles by more
/// than the robot can move within it holds no transition; other intervals are split. The result
/// is the same as walking every sample, in the same order.
struct SegmentWalk<'a> {
    checker: &'a Checker,
    a: &'a [f64],
    b: &'a [f64],
    n: usize,
    bound: MotionBound,
}

impl<'a> SegmentWalk<'a> {
    fn new(checker: &'a Checker, a: &'a [f64], b: &'a [f64], n: usize) -> Self {
        let dq: Vec<f64> = (0..a.len()).map(|i| checker.space.diff(i, a[i], b[i])).collect();
        SegmentWalk { checker, a, b, n, bound: MotionBound::new(&checker.robot, &dq) }
    }

    fn config(&self, k: usize) -> Vec<f64> {
        let mut q = vec![0.0; self.a.len()];
        self.checker.space.interpolate(self.a, self.b, k as f64 / self.n as f64, &mut q);
        q
    }

    fn free(&self, k: usize, s: &mut Scratch) -> bool {
        self.checker.is_valid(&self.config(k), s)
    }

    fn transitions(&self, lo: usize, free_lo: bool, hi: usize, free_hi: bool, s: &mut Scratch, found: &mut Vec<f64>) {
        if hi <= lo {
            return; // a single sample inside the bounds: no pair, no transition
        }
        if hi - lo == 1 {
            if free_lo != free_hi {
                found.extend(self.config(if free_lo { hi } else { lo }));
            }
            return;
        }
        let mid = (lo + hi) / 2;
        if free_lo && free_hi {
            let half = (mid - lo).max(hi - mid) as f64 / self.n as f64;
            if self.checker.clearance(&self.config(mid), &self.bound, half, s) == Clearance::Clear {
                return;
            }
        }
        let free_mid = self.free(mid, s);
        self.transitions(lo, free_lo, mid, free_mid, s, found);
        self.transitions(mid, free_mid, hi, free_hi, s, found);
    }
}

fn in_bounds(space: &crate::space::ConfigSpace, q: &[f64]) -> bool {
    (0..q.len()).all(|i| space.kinds[i].wraps() || (q[i] >= space.lower[i] && q[i] <= space.upper[i]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::room_checker;

    #[test]
    fn free_samples_are_valid_and_seeded() {
        let c = room_checker();
        let (a, _) = sample_free(&c, 500, 42, 1_000_000, None).unwrap();
        let (b, _) = sample_free(&c, 500, 42, 1_000_000, None).unwrap();
        let (d, _) = sample_free(&c, 500, 43, 1_000_000, None).unwrap();
        assert_eq!(a.len(), 1500);
        assert_eq!(a, b);
        assert_ne!(a, d);
        let mut s = c.scratch();
        for q in a.chunks(3) {
            assert!(c.is_valid(q, &mut s));
        }
    }

    /// Bisection finds exactly the transitions that walking every sample finds.
    #[test]
    fn bisection_matches_walking_every_sample() {
        let c = room_checker();
        let mut s = c.scratch();
        let mut rng = Rng::new(21, 0);
        let mut total = 0;
        for _ in 0..300 {
            let mut a = vec![0.0; 3];
            let mut b = vec![0.0; 3];
            c.space.sample_uniform(&mut rng, &mut a);
            c.space.sample_uniform(&mut rng, &mut b);
            a[0] = rng.range(-4.0, 4.0);
            b[0] = rng.range(-4.0, 4.0);
            let n = c.space.steps(&a, &b);
            let walk = SegmentWalk::new(&c, &a, &b, n);
            let mut fast = Vec::new();
            let (f0, f1) = (walk.free(0, &mut s), walk.free(n, &mut s));
            walk.transitions(0, f0, n, f1, &mut s, &mut fast);
            let states: Vec<bool> = (0..=n).map(|k| walk.free(k, &mut s)).collect();
            let mut slow = Vec::new();
            for k in 1..=n {
                if states[k] != states[k - 1] {
                    slow.extend(walk.config(if states[k - 1] { k } else { k - 1 }));
                }
            }
            assert_eq!(fast, slow);
            total += slow.len() / 3;
        }
        assert!(total > 100, "test needs transitions, got {total}");
    }

    #[test]
    fn obstacle_samples_collide_and_lie_near_free_space() {
        let c = room_checker();
        let (o, _) = sample_obstacle_surface(&c, 300, 2.0, 9, 1_000_000, None);
        assert_eq!(o.len(), 900);
        let mut s = c.scratch();
        for q in o.chunks(3) {
            assert!(!c.is_valid(q, &mut s), "kept samples are on the colliding side");
        }
        // Every kept sample has a free configuration one resolution step away (on its segment),
        // so it is near the wall: |x| <= 0.5 + robot half length + step.
        for q in o.chunks(3) {
            assert!(q[0].abs() < 0.5 + 1.2 + 0.1, "{q:?}");
        }
    }
}
