//! The planners tested together on random problems (every planner's paths valid, acceleration
//! limits kept, waiting's effort and rescues, T1's validation, cancellation), and the
//! roadmaps, bodies and problems the tests of this crate share.

use super::query::Query;
use super::*;
use crate::collision::tests::walled_room;
use crate::collision::Checker;
use crate::geometry::{Iso, V3};
use crate::graph::search::GraphPath;
use crate::progress::Cancel;
use crate::rng::Rng;
use crate::roadmap::BuildParams;
use crate::robot::{tests::box_link, BaseKind, RobotModel};
use crate::spacetime::{MovingBody, Repeat, Trajectory};
use crate::topology::diverse::DiverseParams;
use std::sync::Arc;

use crate::roadmap::Roadmap;
use crate::spacetime::Obstacles;
use crate::timing::Timing;

pub(crate) fn planar_box(hx: f64, hy: f64) -> Arc<RobotModel> {
    Arc::new(RobotModel::new("box", BaseKind::Planar3, Iso::identity(), vec![box_link("body", hx, hy, 0.5, V3::zeros())], vec![], &[]).unwrap())
}

pub(crate) fn roadmap(robot: Arc<RobotModel>, samples: usize, seed: u64) -> Roadmap {
    let world = Arc::new(walled_room());
    let space = robot.space(&world.bounds, 0.02, 0.05);
    Roadmap::build(Arc::new(Checker::new(world, robot, space)), &BuildParams::new(samples, seed)).unwrap()
}

/// A body on random timed waypoints through free vertices of the roadmap (or parked).
pub(crate) fn random_body(rm: &Roadmap, rng: &mut Rng, name: String) -> MovingBody {
    let model = planar_box(rng.range(0.15, 0.6), rng.range(0.15, 0.6));
    let space = model.space(&rm.checker.world.bounds, 0.02, 0.05);
    let n = rm.complex.num_vertices();
    let count = 1 + rng.below(5);
    let (mut configs, mut times, mut t) = (Vec::new(), Vec::new(), rng.range(0.0, 3.0));
    for _ in 0..count {
        configs.extend_from_slice(rm.complex.vertex(rng.below(n)));
        times.push(t);
        t += rng.range(0.5, 8.0);
    }
    let repeat = Repeat::ALL[rng.below(3)];
    MovingBody::new(name, model, space, Trajectory::new(3, configs, times, repeat, "body").unwrap()).unwrap()
}

/// Random problems on the walled room: `roadmaps` random roadmaps, `per_roadmap` queries
/// on each between random free samples, among `min + rng.below(span)` random bodies.
pub(crate) fn random_problems(
    rng: &mut Rng,
    roadmaps: u64,
    per_roadmap: usize,
    (min, span): (usize, usize),
    mut each: impl FnMut(&Roadmap, &Query, &Obstacles, &mut Rng),
) {
    for seed in 0..roadmaps {
        let rm = roadmap(planar_box(0.5, 0.25), 700, seed);
        let n = rm.complex.num_vertices();
        for _ in 0..per_roadmap {
            let (start, goal) = (rm.complex.vertex(rng.below(n)).to_vec(), rm.complex.vertex(rng.below(n)).to_vec());
            let q = Query::prepare(&rm, &start, &goal, &DiverseParams::new(6)).unwrap();
            let count = min + rng.below(span);
            let obstacles = Obstacles { bodies: (0..count).map(|i| random_body(&rm, rng, format!("b{i}"))).collect() };
            each(&rm, &q, &obstacles, rng);
        }
    }
}

/// The path a plan returns, checked by the space-time validator and by brute force: every
/// resolution sample of every edge, statically and against every body at the time the
/// robot is there.
fn assert_valid(rm: &Roadmap, q: &Query, obstacles: &Obstacles, plan: &Plan, timing: Timing) {
    let configs = rm.path_configs(&q.ov, &GraphPath { nodes: plan.nodes.clone(), edges: vec![], cost: plan.cost });
    assert_eq!(&configs[..3], &q.ov.start[..], "a path starts at the start");
    assert_eq!(&configs[configs.len() - 3..], &q.ov.goal[..], "and ends at the goal");
    let mut s = obstacles.scratch(&rm.checker);
    assert_eq!(obstacles.first_invalid_segment(&rm.checker, &configs, 0.0, timing, true, &mut s), None, "{:?} returned an invalid path", plan.strategy);
    let mut st = rm.checker.scratch();
    let (space, mut t, mut x) = (&rm.checker.space, 0.0, vec![0.0; 3]);
    for w in configs.chunks(3).collect::<Vec<_>>().windows(2) {
        assert!(rm.checker.motion_valid_brute_force(w[0], w[1], &mut st), "statically invalid edge {:?} -> {:?}", w[0], w[1]);
        let (n, motion) = (space.steps(w[0], w[1]), timing.profile(space, w[0], w[1]));
        for j in 0..=n {
            space.interpolate(w[0], w[1], j as f64 / n as f64, &mut x);
            let tj = t + motion.time_at(j as f64 / n as f64);
            assert_eq!(obstacles.hits_any(&rm.checker, &x, tj, &mut s), None, "{:?}: a body hits {x:?} at t = {tj}", plan.strategy);
        }
        t += motion.dur();
    }
}

/// No planner ever returns a path that fails validation, on random problems: random
/// roadmaps of the walled room, random start and goal among free samples, random moving
/// bodies of random sizes and repeat modes, random speeds.
#[test]
fn planners_never_return_invalid_paths() {
    let mut rng = Rng::new(77, 1);
    let (mut solved, mut deflected_or_fallback) = (0, 0);
    random_problems(&mut rng, 3, 6, (1, 6), |rm, q, obstacles, rng| {
        let params = PlanParams { speed: rng.range(0.5, 3.0), ..Default::default() };
        for planner in Planner::ALL {
            let (plan, _) = q.plan(rm, obstacles, planner, &params).unwrap();
            if plan.strategy == Strategy::Failed {
                continue;
            }
            assert_valid(rm, q, obstacles, &plan, params.timing());
            solved += 1;
            if matches!(plan.strategy, Strategy::Deflected | Strategy::Waited | Strategy::Fallback) {
                deflected_or_fallback += 1;
                assert!(plan.expansions > 0, "{:?} by {planner:?} settled nodes: expansions must count them", plan.strategy);
            }
        }
    });
    assert!(solved > 30, "the test needs solved problems, got {solved}");
    assert!(deflected_or_fallback > 3, "the test needs repairs, got {deflected_or_fallback}");
}

/// Under acceleration limits every planner, waiting or not, smoothed or not, returns paths
/// whose every motion is rest to rest within the limits (no DOF above its acceleration
/// limit, the metric speed never above `speed`, no motion faster than its fastest profile)
/// and free of every body at every resolution sample at the time the robot is there (brute
/// force, waits sampled every 0.01 s).
#[test]
fn planners_keep_acceleration_limits() {
    let mut rng = Rng::new(79, 2);
    let (mut solved, mut waited, mut smoothed) = (0, 0, 0);
    random_problems(&mut rng, 2, 6, (1, 6), |rm, q, obstacles, rng| {
        let acc: Arc<[f64]> = (0..3).map(|_| rng.range(0.2, 3.0)).collect::<Vec<_>>().into();
        let space = &rm.checker.space;
        for (wait, smooth) in [(false, false), (true, false), (true, true)] {
            let params = PlanParams { speed: rng.range(0.5, 3.0), acceleration: Some(acc.clone()), wait, smooth, ..Default::default() };
            let timing = params.timing();
            for planner in Planner::ALL {
                let (plan, _) = q.plan(rm, obstacles, planner, &params).unwrap();
                if plan.strategy == Strategy::Failed {
                    continue;
                }
                solved += 1;
                smoothed += plan.smoothing.as_ref().is_some_and(|m| m.shortcuts > 0) as usize;
                let configs =
                    plan.configs.clone().unwrap_or_else(|| rm.path_configs(&q.ov, &GraphPath { nodes: plan.nodes.clone(), edges: vec![], cost: plan.cost }));
                let point = |k: usize| &configs[k * 3..(k + 1) * 3];
                let (mut s, mut x) = (obstacles.scratch(&rm.checker), vec![0.0; 3]);
                for k in 0..plan.arrive.len() {
                    let (a, d) = (plan.arrive[k], plan.depart[k]);
                    waited += (d > a) as usize;
                    let waits = ((d - a) / 0.01).ceil() as usize;
                    for j in 0..=waits {
                        let t = a + (d - a) * j as f64 / waits.max(1) as f64;
                        assert_eq!(obstacles.hits_any(&rm.checker, point(k), t, &mut s), None, "{planner:?}: hit while standing at waypoint {k}, t = {t}");
                    }
                    if k + 1 == plan.arrive.len() {
                        continue;
                    }
                    let (qa, qb) = (point(k), point(k + 1));
                    let dur = plan.arrive[k + 1] - d;
                    let fastest = timing.profile(space, qa, qb);
                    assert!(
                        dur >= fastest.dur() * (1.0 - 1e-9) - 1e-12,
                        "{planner:?}: motion {k} takes {dur} s, faster than its fastest profile ({} s)",
                        fastest.dur()
                    );
                    let motion = timing.over(space, qa, qb, dur);
                    let (peak, alpha) = motion.peaks();
                    assert!(peak * space.distance(qa, qb) <= params.speed * (1.0 + 1e-6), "{planner:?}: motion {k} above the speed");
                    for i in 0..3 {
                        assert!(
                            alpha * space.diff(i, qa[i], qb[i]).abs() <= acc[i] * (1.0 + 1e-6),
                            "{planner:?}: DOF {i} above its acceleration limit on motion {k}"
                        );
                    }
                    let n = space.steps(qa, qb);
                    for j in 0..=n {
                        let f = j as f64 / n as f64;
                        space.interpolate(qa, qb, f, &mut x);
                        let t = d + motion.time_at(f);
                        assert_eq!(obstacles.hits_any(&rm.checker, &x, t, &mut s), None, "{planner:?}: a body hits motion {k} at t = {t}");
                    }
                }
            }
        }
    });
    assert!(solved > 30 && waited > 0 && smoothed > 0, "the test needs solved, waiting and smoothed plans: {solved} / {waited} / {smoothed}");
}

/// T2 with waiting at improvement effort 0 is T2 wherever T2 succeeds (the same path, with
/// its uniform timing, be it a repair or T2's fallback); more effort never arrives later
/// (the second pass with a budget is a prefix of the pass without); and at every effort it
/// solves whatever effort 0 solves.
#[test]
fn more_improvement_effort_never_arrives_later() {
    let mut rng = Rng::new(78, 1);
    let (mut compared, mut improved) = (0, 0);
    random_problems(&mut rng, 2, 8, (1, 6), |rm, q, obstacles, _| {
        let plan = |wait: bool, improve_effort: f64| q.plan(rm, obstacles, Planner::T2, &PlanParams { wait, improve_effort, ..Default::default() }).unwrap().0;
        let t2 = plan(false, 1.0);
        let [none, one, all] = [0.0, 1.0, f64::INFINITY].map(|e| plan(true, e));
        if t2.strategy != Strategy::Failed {
            assert_eq!(none.nodes, t2.nodes, "effort 0 is T2's own repair (or fallback)");
            assert_eq!(none.arrive, t2.arrive);
        }
        if none.strategy == Strategy::Failed {
            return;
        }
        assert!(one.strategy != Strategy::Failed && all.strategy != Strategy::Failed);
        let arrival = |p: &Plan| *p.arrive.last().unwrap();
        assert!(arrival(&all) <= arrival(&one) + 1e-9 && arrival(&one) <= arrival(&none) + 1e-9, "{} {} {}", arrival(&all), arrival(&one), arrival(&none));
        compared += 1;
        improved += (arrival(&all) < arrival(&none) - 1e-9) as usize;
    });
    assert!(compared > 8 && improved > 0, "{compared} compared, {improved} improved by waiting");
}

/// Where T2 with waiting repairs nothing within deflection's congestion budget, it tries
/// again at growing budgets, up to the space-time search's (`Problem::rescue`): so with
/// that budget cut to one validation (and no fallback), it still solves what it solves
/// with the default.
#[test]
fn waiting_rescues_do_not_depend_on_the_congestion_budget() {
    let mut rng = Rng::new(79, 3);
    let (mut rescued, mut cases) = (0, 0);
    random_problems(&mut rng, 3, 10, (3, 8), |rm, q, obstacles, _| {
        let plan = |wait: bool, deflect_budget: usize| {
            q.plan(rm, obstacles, Planner::T2, &PlanParams { wait, deflect_budget, fallback: false, ..Default::default() }).unwrap().0
        };
        if plan(false, 2_000).strategy != Strategy::Failed {
            return; // T2 repairs it: not a rescue
        }
        cases += 1;
        let (default, starved) = (plan(true, 2_000), plan(true, 1));
        assert_eq!(default.strategy == Strategy::Failed, starved.strategy == Strategy::Failed, "the congestion budget decided a rescue");
        rescued += matches!(starved.strategy, Strategy::Deflected | Strategy::Waited) as usize;
    });
    assert!(rescued > 0, "{cases} cases T2 fails, none rescued by waiting");
}

/// T1's traffic estimate looks at a few hundred configurations of a path: a small parked
/// body between two of them has density 0 but blocks the path. T1 must still refuse it.
#[test]
fn t1_validates_paths_whose_traffic_estimate_is_zero() {
    // A robot thin along its motion (y): one resolution sample of the path touches the body.
    let rm = roadmap(planar_box(0.5, 0.005), 400, 5);
    let (start, goal) = (vec![-9.0, -9.0, 0.0], vec![-9.0, 9.0, 0.0]);
    let q = Query::prepare(&rm, &start, &goal, &DiverseParams::new(4)).unwrap();
    assert_eq!(q.diverse[0].path.nodes.len(), 2, "the shortest path is the direct motion");
    let direct = rm.path_configs(&q.ov, &q.diverse[0].path);
    let speck = planar_box(0.001, 0.001);
    let space = speck.space(&rm.checker.world.bounds, 0.02, 0.05);
    let n = rm.checker.space.steps(&start, &goal);
    let found = (1..n).find_map(|j| {
        let y = -9.0 + 18.0 * j as f64 / n as f64;
        let traj = Trajectory::new(3, vec![-9.0, y, 0.0], vec![0.0], Repeat::Hold, "speck").unwrap();
        let obstacles = Obstacles { bodies: vec![MovingBody::new("speck".into(), speck.clone(), space.clone(), traj).unwrap()] };
        let mut s = obstacles.scratch(&rm.checker);
        let (hit, _) = obstacles.traffic_sampled(&rm.checker, &direct, TRAFFIC_SAMPLES, &mut s);
        let blocked = obstacles.first_invalid_segment(&rm.checker, &direct, 0.0, Timing::uniform(1.0), true, &mut s).is_some();
        (hit == 0 && blocked).then_some(obstacles)
    });
    let obstacles = found.expect("a parked speck that the estimate misses");
    let (plan, _) = q.plan(&rm, &obstacles, Planner::T1, &PlanParams::default()).unwrap();
    assert_ne!(plan.strategy, Strategy::Failed, "{}", plan.reason);
    assert_valid(&rm, &q, &obstacles, &plan, Timing::uniform(1.0));
}

/// A plan cancelled at any poll is the "interrupted" error, never a partial plan.
#[test]
fn cancelled_plans_return_interrupted() {
    let rm = roadmap(planar_box(0.5, 0.25), 700, 4);
    let q = Query::prepare(&rm, &[-8.0, -8.0, 0.0], &[8.0, 8.0, 0.0], &DiverseParams::new(6)).unwrap();
    let mut rng = Rng::new(3, 3);
    let obstacles = Obstacles { bodies: (0..6).map(|i| random_body(&rm, &mut rng, format!("b{i}"))).collect() };
    for planner in Planner::ALL {
        let params = PlanParams { cancel: Cancel::trip_after(0), ..Default::default() };
        let e = q.plan(&rm, &obstacles, planner, &params).unwrap_err();
        assert!(e.is_interrupted(), "{planner:?}: {e}");
    }
    let mut p = DiverseParams::new(6);
    p.cancel = Cancel::trip_after(0);
    assert!(Query::prepare(&rm, &[-8.0, -8.0, 0.0], &[8.0, 8.0, 0.0], &p).err().unwrap().is_interrupted());
}
