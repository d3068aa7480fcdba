//! The maximum deflected distance (paper, eq. 4) and the directed Hausdorff distance between
//! paths it is computed with.

/// Maximum deflected distance (paper, eq. 4): over the deflected path's configurations b (at
/// resolution), the largest distance to the nearest configuration a of the original path.
pub fn max_deflection(space: &crate::space::ConfigSpace, original: &[f64], deflected: &[f64]) -> f64 {
    let (a, _) = space.densify(original);
    let (b, _) = space.densify(deflected);
    directed_hausdorff(space, &a, &b)
}

/// Points of `a` looked at around a point's neighbour's nearest, for its first upper bound.
const HAUSDORFF_WINDOW: usize = 32;
/// Consecutive points of `a` bounded together by one ball.
const HAUSDORFF_BLOCK: usize = 64;
/// Consecutive blocks bounded together by one ball (a second level: a point far from the whole
/// group skips its blocks without a distance to each).
const HAUSDORFF_GROUP: usize = 16;

/// Consecutive points `lo..hi` of a path bounded by the ball of radius `r` round point `c`.
#[derive(Clone, Copy)]
struct Ball {
    lo: usize,
    hi: usize,
    c: usize,
    r: f64,
}

/// Balls over consecutive runs of `size` of `n` items, with the centre and radius the closures
/// give for a run lo..hi.
fn balls(n: usize, size: usize, centre_of: impl Fn(usize, usize) -> usize, radius: impl Fn(usize, usize, usize) -> f64) -> Vec<Ball> {
    (0..n)
        .step_by(size)
        .map(|lo| {
            let hi = (lo + size).min(n);
            let c = centre_of(lo, hi);
            Ball { lo, hi, c, r: radius(lo, hi, c) }
        })
        .collect()
}

/// max over b of min over a of the distance, exactly, for point sequences along paths (0 when
/// either is empty). A kd-tree is the wrong tool here: the samples of a path lie on a curve, and
/// in a space with wrapping angles the seam images multiply its searches (seconds for the
/// 16,000 samples of a Pipes path). Instead: an upper bound for every b from a window around
/// its predecessor's nearest a (consecutive samples are close); then exact minima in decreasing
/// order of those bounds, all stopping once the bounds fall below the running maximum, each
/// stopping as soon as it finds an a closer than that maximum (such a b cannot raise it) and
/// skipping groups of blocks, then blocks, of consecutive a whose bounding ball is farther than
/// its best so far (the metric, weighted and wrapped, obeys the triangle inequality). Only the
/// balls that could hold a closer point are sorted: a point far from most of `a` (a long
/// deflection) costs a distance per group, not one per block and a sort of them all.
pub fn directed_hausdorff(space: &crate::space::ConfigSpace, a: &[f64], b: &[f64]) -> f64 {
    let d = space.dof();
    if d == 0 || a.is_empty() || b.is_empty() {
        return 0.0;
    }
    let (na, nb) = (a.len() / d, b.len() / d);
    let pa = |i: usize| &a[i * d..(i + 1) * d];
    let pb = |j: usize| &b[j * d..(j + 1) * d];
    let upper = window_bounds(space, a, b);
    let blocks = balls(na, HAUSDORFF_BLOCK, |lo, hi| (lo + hi) / 2, |lo, hi, c| (lo..hi).map(|i| space.distance(pa(c), pa(i))).fold(0.0, f64::max));
    // A group's ball holds its blocks' balls (centre: its middle block's centre).
    let groups = balls(
        blocks.len(),
        HAUSDORFF_GROUP,
        |lo, hi| blocks[(lo + hi) / 2].c,
        |lo, hi, c| (lo..hi).map(|k| space.distance(pa(c), pa(blocks[k].c)) + blocks[k].r).fold(0.0, f64::max),
    );
    let mut order: Vec<usize> = (0..nb).collect();
    order.sort_by(|&x, &y| upper[y].total_cmp(&upper[x]).then(x.cmp(&y)));
    let mut cmax = 0.0f64;
    // (lower bound, ball index) of the balls that could hold a sample closer than the best.
    let mut near_groups: Vec<(f64, usize)> = Vec::new();
    let mut near_blocks: Vec<(f64, usize)> = Vec::new();
    let candidates = |balls: &[Ball], range: std::ops::Range<usize>, q: &[f64], below: f64, out: &mut Vec<(f64, usize)>| {
        out.clear();
        out.extend(range.filter_map(|k| {
            let lower = space.distance(q, pa(balls[k].c)) - balls[k].r;
            (lower < below).then_some((lower, k))
        }));
        out.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    };
    for j in order {
        let q = pb(j);
        let mut cmin = upper[j];
        if cmin <= cmax {
            break;
        }
        candidates(&groups, 0..groups.len(), q, cmin, &mut near_groups);
        'groups: for &(lower, g) in &near_groups {
            if lower >= cmin {
                break;
            }
            candidates(&blocks, groups[g].lo..groups[g].hi, q, cmin, &mut near_blocks);
            for &(lower, k) in &near_blocks {
                if lower >= cmin {
                    break;
                }
                for i in blocks[k].lo..blocks[k].hi {
                    cmin = cmin.min(space.distance(q, pa(i)));
                }
                if cmin <= cmax {
                    break 'groups; // this b cannot raise the maximum
                }
            }
        }
        cmax = cmax.max(cmin);
    }
    cmax
}

/// For every b, the distance to its nearest a within a window around its predecessor's.
fn window_bounds(space: &crate::space::ConfigSpace, a: &[f64], b: &[f64]) -> Vec<f64> {
    let d = space.dof();
    let na = a.len() / d;
    let mut hint = 0usize;
    b.chunks(d)
        .map(|q| {
            let (lo, hi) = (hint.saturating_sub(HAUSDORFF_WINDOW), (hint + HAUSDORFF_WINDOW + 1).min(na));
            let (mut best, mut at) = (f64::INFINITY, hint);
            for i in lo..hi {
                let x = space.distance(q, &a[i * d..(i + 1) * d]);
                if x < best {
                    best = x;
                    at = i;
                }
            }
            hint = at;
            best
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directed_hausdorff_matches_brute_force_with_wrapping_angles() {
        use crate::rng::Rng;
        use crate::space::{ConfigSpace, DofKind};
        use std::f64::consts::PI;
        let space = ConfigSpace {
            kinds: vec![DofKind::Linear, DofKind::Angular { wrap: true }, DofKind::Angular { wrap: true }],
            lower: vec![-5.0, -PI, -PI],
            upper: vec![5.0, PI, PI],
            weights: vec![1.0, 2.0, 0.5],
            resolution: vec![0.05, 0.05, 0.05],
        };
        let mut rng = Rng::new(7, 0);
        for case in 0..44 {
            let path = |n: usize, rng: &mut Rng| -> Vec<f64> {
                (0..n).flat_map(|_| [10.0 * rng.uniform() - 5.0, PI * (2.0 * rng.uniform() - 1.0), PI * (2.0 * rng.uniform() - 1.0)]).collect()
            };
            // The last cases are long (thousands of samples: several groups of blocks).
            let original = path(if case >= 40 { 30 } else { 2 + case % 5 }, &mut rng);
            // Half the cases share the original's ends and part of its route, as deflections do.
            let deflected = if case % 2 == 0 {
                let mut d = original.clone();
                let mid = path(1, &mut rng);
                d.splice(3..3, mid);
                d
            } else {
                path(2 + case % 4, &mut rng)
            };
            let (a, _) = space.densify(&original);
            let (b, _) = space.densify(&deflected);
            let brute = b.chunks(3).map(|q| a.chunks(3).map(|p| space.distance(q, p)).fold(f64::INFINITY, f64::min)).fold(0.0, f64::max);
            assert_eq!(max_deflection(&space, &original, &deflected), brute, "case {case}");
        }
        assert_eq!(directed_hausdorff(&space, &[], &[1.0, 0.0, 0.0]), 0.0);
    }
}
