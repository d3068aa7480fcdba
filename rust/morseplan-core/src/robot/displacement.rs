//! Motion bounds: how far a link, a sphere or the distance between two links can move per unit
//! change of each DOF (the levers of the joints that move them).

use super::{BaseKind, Joint, JointKind, RobotModel, Source};

impl RobotModel {
    /// For every link, how each DOF moves it (see `disp`): translations move every point by
    /// |dq|; a rotation moves a point by at most |dq| times its distance from the axis, bounded
    /// here by the length of the chain of joint offsets from the rotation centre to the link
    /// origin (the arm) plus the point's distance from the link origin. A mimic joint moves its
    /// links |multiplier| times as fast as the DOF it follows.
    pub(super) fn levers(&self, parent_of: &[Option<usize>]) -> Vec<Vec<Lever>> {
        let n = self.links.len();
        let offset = |j: &Joint| {
            let travel = if j.kind == JointKind::Prismatic { j.lower.abs().max(j.upper.abs()) } else { 0.0 };
            j.origin.translation.vector.norm() + travel + j.post.translation.vector.norm()
        };
        let mut chain = vec![0.0; n];
        for &j in &self.order {
            let joint = &self.joints[j];
            chain[joint.child] = chain[joint.parent] + offset(joint);
        }
        let slide = |dof| Lever { dof, scale: 1.0, arm: None, joint: None };
        (0..n)
            .map(|l| {
                let mut row = Vec::new();
                let turn = |dof| Lever { dof, scale: 1.0, arm: Some(chain[l]), joint: None };
                match self.base {
                    BaseKind::Fixed => {}
                    BaseKind::Planar2 => row.extend([slide(0), slide(1)]),
                    BaseKind::Planar3 => row.extend([slide(0), slide(1), turn(2)]),
                    BaseKind::Free6 => row.extend([slide(0), slide(1), slide(2), turn(3), turn(4), turn(5)]),
                }
                // Walk up from the link: every movable joint on the way moves it.
                let mut cur = l;
                while let Some(j) = parent_of[cur] {
                    let joint = &self.joints[j];
                    let driven = match self.source[j] {
                        Source::Fixed => None,
                        Source::Dof(d) => Some((d, 1.0)),
                        Source::Mimic { dof, multiplier, .. } => Some((dof, multiplier.abs())),
                    };
                    if let Some((dof, scale)) = driven {
                        let arm = (joint.kind != JointKind::Prismatic).then(|| chain[l] - chain[joint.parent] - joint.origin.translation.vector.norm());
                        row.push(Lever { dof, scale, arm, joint: Some(j) });
                    }
                    cur = joint.parent;
                }
                row
            })
            .collect()
    }

    /// pair_disp row of links a and b: the levers of the joints below their lowest common link.
    pub(super) fn pair_row(&self, a: usize, b: usize, levers: &[Vec<Lever>], parent_of: &[Option<usize>]) -> Vec<f64> {
        let up = |x: usize| std::iter::successors(Some(x), |&c| parent_of[c].map(|j| self.joints[j].parent));
        let above_b: Vec<usize> = up(b).collect();
        let lca = up(a).find(|x| above_b.contains(x)).expect("links of one tree share the root");
        let joints_below = |x: usize| -> Vec<usize> { up(x).take_while(|&c| c != lca).filter_map(|c| parent_of[c]).collect() };
        let mut row = vec![0.0; self.dof()];
        for (link, joints) in [(a, joints_below(a)), (b, joints_below(b))] {
            for lv in levers[link].iter().filter(|lv| lv.joint.is_some_and(|j| joints.contains(&j))) {
                row[lv.dof] += lv.scale * lv.arm.map_or(1.0, |arm| arm + self.links[link].reach);
            }
        }
        row
    }

    /// disp row of a point at distance `reach` from the link origin, from the link's levers.
    pub(super) fn bound_row(&self, levers: &[Lever], reach: f64) -> Vec<f64> {
        let mut row = vec![0.0; self.dof()];
        for lv in levers {
            row[lv.dof] += lv.scale * lv.arm.map_or(1.0, |a| a + reach);
        }
        row
    }

    /// Largest change of the distance between the links of self-collision pair `p` when the
    /// configuration changes by `dq`.
    #[inline]
    pub fn pair_displacement(&self, p: usize, dq: &[f64]) -> f64 {
        self.pair_disp[p].iter().zip(dq).map(|(w, d)| w * d.abs()).sum()
    }

    /// Largest displacement of any point of `link` when the configuration changes by `dq`.
    #[inline]
    pub fn link_displacement(&self, link: usize, dq: &[f64]) -> f64 {
        self.disp[link].iter().zip(dq).map(|(w, d)| w * d.abs()).sum()
    }
}

/// How one DOF moves a link: `scale` per unit of the DOF, times (arm + the point's distance from
/// the link origin) for a rotation (`arm` Some), times 1 for a translation.
#[derive(Clone, Copy, Debug)]
pub(super) struct Lever {
    dof: usize,
    scale: f64,
    arm: Option<f64>,
    /// The joint that moves the link this way (None for the base).
    joint: Option<usize>,
}

#[cfg(test)]
mod tests {
    use crate::geometry::spheres::Frame;
    use crate::geometry::{Iso, P3, V3};
    use crate::rng::Rng;
    use crate::robot::tests::{four_link_chain, random_q, sphere_arm};

    /// The displacement bound really bounds how far link corners move.
    #[test]
    fn displacement_bound_holds_on_random_motions() {
        let r = four_link_chain();
        let mut rng = Rng::new(3, 0);
        let mut pa = vec![Iso::identity(); 4];
        let mut pb = vec![Iso::identity(); 4];
        for _ in 0..2000 {
            let qa: Vec<f64> = (0..9).map(|i| if i < 3 { rng.range(-5.0, 5.0) } else { rng.range(-2.0, 2.0) }).collect();
            let dq: Vec<f64> = (0..9).map(|_| rng.range(-0.3, 0.3)).collect();
            let qb: Vec<f64> = qa.iter().zip(&dq).map(|(a, d)| a + d).collect();
            r.link_poses(&qa, &mut pa);
            r.link_poses(&qb, &mut pb);
            for l in 0..4 {
                let bound = r.link_displacement(l, &dq);
                for c in r.links[l].aabb.unwrap().vertices() {
                    let moved = (pa[l] * c - pb[l] * c).norm();
                    assert!(moved <= bound + 1e-9, "link {l}: moved {moved} > bound {bound}");
                }
            }
        }
    }

    /// The per-sphere bounds really bound how far every sphere centre moves, and never exceed
    /// the link's bound.
    #[test]
    fn sphere_displacement_bounds_hold() {
        let r = sphere_arm();
        let mut rng = Rng::new(13, 0);
        let n = r.links.len();
        let (mut fa, mut fb) = (vec![Frame::identity(); n], vec![Frame::identity(); n]);
        let (mut ca, mut cb) = (vec![V3::zeros(); r.spheres.len()], vec![V3::zeros(); r.spheres.len()]);
        for _ in 0..3000 {
            let qa = random_q(&r, &mut rng);
            let dq: Vec<f64> = (0..r.dof()).map(|_| rng.range(-0.2, 0.2)).collect();
            let qb: Vec<f64> = qa.iter().zip(&dq).map(|(a, d)| a + d).collect();
            r.frames(&qa, &mut fa);
            r.frames(&qb, &mut fb);
            r.sphere_centres(&fa, &mut ca);
            r.sphere_centres(&fb, &mut cb);
            for k in 0..r.spheres.len() {
                let bound = r.sphere_displacement(k, &dq);
                let moved = (ca[k] - cb[k]).norm();
                assert!(moved <= bound + 1e-12, "sphere {k}: moved {moved} > bound {bound}");
                assert!(bound <= r.link_displacement(r.spheres.link[k] as usize, &dq) + 1e-12);
            }
        }
    }

    /// The distance between two links of a self-collision pair changes by no more than the pair
    /// bound, which counts only the joints between them, on random motions.
    #[test]
    fn pair_bounds_bound_relative_motion() {
        for r in [four_link_chain(), sphere_arm()] {
            let mut rng = Rng::new(14, 0);
            let n = r.links.len();
            let (mut pa, mut pb) = (vec![Iso::identity(); n], vec![Iso::identity(); n]);
            assert!(!r.self_pairs.is_empty());
            for _ in 0..2000 {
                let qa = random_q(&r, &mut rng);
                let dq: Vec<f64> = (0..r.dof()).map(|_| rng.range(-0.2, 0.2)).collect();
                let qb: Vec<f64> = qa.iter().zip(&dq).map(|(a, d)| a + d).collect();
                r.link_poses(&qa, &mut pa);
                r.link_poses(&qb, &mut pb);
                for (p, &(a, b)) in r.self_pairs.iter().enumerate() {
                    let bound = r.pair_displacement(p, &dq);
                    assert!(bound <= r.link_displacement(a, &dq) + r.link_displacement(b, &dq) + 1e-12);
                    // Points of a, expressed relative to points of b, move by at most the bound.
                    // Points of the geometry: box corners, or the poles of each ball.
                    let corners = |l: usize| -> Vec<P3> {
                        match &r.links[l].spheres {
                            None => r.links[l].aabb.unwrap().vertices().to_vec(),
                            Some(set) => set
                                .centres
                                .iter()
                                .zip(&set.radii)
                                .flat_map(|(c, rad)| [V3::x(), V3::y(), V3::z(), -V3::x(), -V3::y(), -V3::z()].map(|e| P3::from(c + e * *rad)))
                                .collect(),
                        }
                    };
                    for x in corners(a) {
                        for y in corners(b) {
                            let before = (pa[a] * x - pa[b] * y).norm();
                            let after = (pb[a] * x - pb[b] * y).norm();
                            assert!((after - before).abs() <= bound + 1e-9, "pair {a}-{b}: {before} -> {after}, bound {bound}");
                        }
                    }
                }
            }
        }
    }
}
