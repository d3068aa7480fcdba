//! Re-recovery from where the robot is: the paper's Algorithms 1 and 2 run from the robot's
//! current configuration and time (waiting allowed), on the prepared query's diverse paths,
//! then the space-time search from there when no repair works.
//!
//! The robot stands at a node of its plan or moves along one of its edges. It is joined to the
//! roadmap as the start of a fresh overlay: standing at a vertex, by that vertex's edges;
//! between two nodes, by the two parts of the edge it is on (it may go on or turn back; both
//! are parts of a statically valid edge, so nothing is checked). The goal keeps the prepared
//! query's links, and every node keeps its exact static distance to the goal (the goal tree of
//! diverse-path generation), so the searches keep their heuristic.
//!
//! Candidates, in order: the rest of the plan in hand (its homotopy class, and the FC sets its
//! diverse path was made to avoid), then every diverse path the rest of the plan meets, taken
//! from the first node they share ("switch" to another diverse path there), cheapest first.
//! Each is kept when valid as it is from the current state at full speed, else deflected
//! (Algorithm 2 from the current state: segments kept when valid at the time the robot reaches
//! them, blocked ones replaced inside their regions, waiting allowed). As in Algorithm 1 (line
//! 12), once a repair is found only candidates whose static arrival beats it are examined.

use super::timed::{TimedPath, Where};
use crate::graph::search::{GraphPath, Overlay, QueryGraph, SearchWs};
use crate::planning::query::Query;
use crate::planning::sipp::Intervals;
use crate::planning::{Failure, Plan, PlanParams, Planner, Problem, Strategy, Timed, Tried};
use crate::roadmap::Roadmap;
use crate::spacetime::Obstacles;
use crate::topology::diverse::DiversePath;
use std::time::Instant;

/// Where a re-recovery's path comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The rest of the plan in hand, kept or deflected.
    Remainder,
    /// The plan in hand up to a node it shares with this diverse path, then that path.
    Diverse(usize),
    /// The space-time search (the fallback, or replanning from scratch).
    Search,
    None,
}

impl Source {
    pub fn name(self) -> String {
        match self {
            Source::Remainder => "remainder".into(),
            Source::Diverse(i) => format!("diverse {i}"),
            Source::Search => "search".into(),
            Source::None => "none".into(),
        }
    }
}

/// The robot's state: the plan it follows (nodes of `ov`, and their timing) and the time.
pub struct State<'a> {
    pub ov: &'a Overlay,
    pub nodes: &'a [u32],
    pub path: &'a TimedPath,
    /// The diverse path the plan comes from, if any.
    pub original: Option<usize>,
    pub t: f64,
}

/// A re-recovery's outcome: the plan (nodes of `ov`) and what it took.
pub struct Resumed {
    pub ov: Overlay,
    pub plan: Plan,
    pub source: Source,
    pub elapsed: f64,
}

/// The robot joined to the roadmap where it is: a fresh overlay whose start is the robot's
/// configuration, and the rest of its plan as nodes of that overlay (None when the rest of the
/// plan goes through the previous overlay's start, which is no node of the new one).
pub fn join(rm: &Roadmap, query: &Query, st: &State) -> (Overlay, Option<Vec<u32>>) {
    let cx = &rm.complex;
    let (start, goal) = (st.ov.start_node(), st.ov.goal_node());
    let mut q = vec![0.0; cx.dof];
    st.path.config_at(&rm.checker.space, st.t, &mut q);
    let space = &rm.checker.space;
    let old = QueryGraph::new(cx, st.ov);
    // Local nodes (a local tree's, `crate::grow`) are joined by local edges: links name roadmap
    // vertices only.
    let mut local_edges: Vec<(u32, u32, f64)> = Vec::new();
    let new_start = st.ov.start_node();
    let (links, direct, rest): (Vec<(u32, f64)>, Option<f64>, &[u32]) = match st.path.locate(st.t) {
        Where::At(k) if st.nodes[k] == start => return (st.ov.clone(), Some(st.nodes[k..].to_vec())),
        Where::At(k) => {
            // The robot stands at node v (a vertex or a local node): the new start takes over
            // v's edges, whatever their kind (the old start's aside).
            let mut links = Vec::new();
            let mut direct = None;
            old.for_each_neighbour(st.nodes[k], |u, w, _| {
                if u == goal {
                    direct = Some(w);
                } else if st.ov.is_vertex(u) {
                    links.push((u, w));
                } else if u != start {
                    local_edges.push((new_start, u, w));
                }
            });
            (links, direct, &st.nodes[k + 1..])
        }
        Where::Moving(k, _) => {
            let mut links = Vec::new();
            let mut direct = None;
            for e in [st.nodes[k + 1], st.nodes[k]] {
                if e == goal {
                    direct = Some(space.distance(&q, &query.ov.goal));
                } else if st.ov.is_vertex(e) {
                    links.push((e, space.distance(&q, cx.vertex(e as usize))));
                } else if e != start {
                    local_edges.push((new_start, e, space.distance(&q, old.config(e))));
                }
            }
            (links, direct, &st.nodes[k + 1..])
        }
    };
    let ov = Overlay::new(cx, q, query.ov.goal.clone(), links, query.ov.goal_links.clone(), direct).with_local_of(st.ov, cx.dof, local_edges);
    let usable = !rest.contains(&start) && !rest.is_empty();
    let remainder = usable.then(|| std::iter::once(ov.start_node()).chain(rest.iter().copied()).collect());
    (ov, remainder)
}

/// The prepared query's exact static distances to the goal, with the new start's.
fn distances(cx: &crate::graph::complex::Complex, query: &Query, ov: &Overlay) -> Vec<f64> {
    if query.to_goal.is_empty() {
        return Vec::new();
    }
    let mut d = query.to_goal.clone();
    // Over every edge of the new start: its links, the direct edge (the goal's distance is 0)
    // and local edges.
    let s = ov.start_node();
    let mut best = f64::INFINITY;
    QueryGraph::new(cx, ov).for_each_neighbour(s, |u, w, _| best = best.min(w + query.to_goal.get(u as usize).copied().unwrap_or(f64::INFINITY)));
    d[s as usize] = best;
    d
}

/// Re-recover from the state `st` against `obstacles` with `planner` (T2: Algorithms 1 and 2
/// from the state, then the fallback; Replan: the space-time search from the state, with its
/// own heuristic). `params.start_time` is set to the state's time.
pub fn resume(rm: &Roadmap, query: &Query, st: &State, obstacles: &Obstacles, planner: Planner, params: &PlanParams) -> Resumed {
    let t0 = Instant::now();
    let (ov, remainder) = join(rm, query, st);
    resume_joined(rm, query, Joined { ov, remainder, original: st.original, t: st.t }, obstacles, planner, params, t0)
}

/// Re-recover a robot that is at configuration `q` at time `t`, not where its plan (`st`, if
/// it has one) says: it is joined to the roadmap there (`join_config`), then planned for as by
/// `resume`. A `q` in collision with the static scene fails without planning.
#[allow(clippy::too_many_arguments)]
pub fn resume_at(rm: &Roadmap, query: &Query, st: Option<&State>, q: &[f64], t: f64, obstacles: &Obstacles, planner: Planner, params: &PlanParams) -> Resumed {
    let t0 = Instant::now();
    let mut s = rm.checker.scratch();
    if !rm.checker.is_valid(q, &mut s) {
        let ov = Overlay::new(&rm.complex, q.to_vec(), query.ov.goal.clone(), Vec::new(), query.ov.goal_links.clone(), None).with_local_of(
            &query.ov,
            rm.complex.dof,
            Vec::new(),
        );
        let plan = Plan::failed(Failure::InCollision, format!("the robot's configuration at t = {t} is in collision with the static scene"));
        return Resumed { ov, plan, source: Source::None, elapsed: t0.elapsed().as_secs_f64() };
    }
    let joined = join_config(rm, query, st, q, t);
    resume_joined(rm, query, joined, obstacles, planner, params, t0)
}

/// The robot joined to the roadmap: the overlay whose start is where it is, the path it
/// follows from there (nodes of that overlay, if any) and the diverse path that comes from.
pub struct Joined {
    pub ov: Overlay,
    pub remainder: Option<Vec<u32>>,
    pub original: Option<usize>,
    pub t: f64,
}

/// The robot at `q` (anywhere statically free) joined to the roadmap as a fresh start: linked
/// to the roadmap's vertices near it by statically valid motions (`Roadmap::links`, and the
/// goal when the straight motion to it is), the goal keeping the prepared query's links. The
/// path it follows from there is the cheapest way (static length) back onto the rest of its
/// plan or onto one of the diverse paths: through a linked node of it, then along it.
pub fn join_config(rm: &Roadmap, query: &Query, st: Option<&State>, q: &[f64], t: f64) -> Joined {
    let cx = &rm.complex;
    let space = &rm.checker.space;
    let goal = &query.ov.goal;
    let mut s = rm.checker.scratch();
    let direct = (rm.params.limits.motion_allowed(space, q, goal) && rm.checker.motion_valid(q, goal, false, &mut s)).then(|| space.distance(q, goal));
    let prior = st.map_or(&query.ov, |s| s.ov);
    // Local nodes (a local tree's) within the radius are joined too, by valid straight motions.
    let near_local: Vec<(u32, u32, f64)> = {
        let old = QueryGraph::new(cx, prior);
        (prior.n as u32 + 2..prior.num_nodes() as u32)
            .filter_map(|v| {
                let target = old.config(v);
                let d = space.distance(q, target);
                (d <= cx.radius && rm.params.limits.motion_allowed(space, q, target) && rm.checker.motion_valid(q, target, false, &mut s)).then_some((
                    prior.start_node(),
                    v,
                    d,
                ))
            })
            .collect()
    };
    let ov = Overlay::new(cx, q.to_vec(), goal.clone(), rm.links(q), query.ov.goal_links.clone(), direct).with_local_of(prior, cx.dof, near_local);
    let g = QueryGraph::new(cx, &ov);
    let link_to = |v: u32| -> Option<f64> {
        if v == ov.goal_node() {
            return ov.direct;
        }
        if !ov.is_vertex(v) {
            return ov.local().edges.iter().find(|e| e.0 == ov.start_node() && e.1 == v).map(|e| e.2);
        }
        ov.start_links.iter().find(|l| l.0 == v).map(|l| l.1)
    };
    // Rest of the plan in hand from the node the robot was last at (it may turn back to it).
    let plan_rest: Option<(&[u32], Option<usize>)> = st.map(|st| {
        let k = match st.path.locate(st.t) {
            Where::At(k) | Where::Moving(k, _) => k,
        };
        (&st.nodes[k..], st.original)
    });
    let diverse = query.diverse.iter().enumerate().map(|(j, dp)| (&dp.path.nodes[..], Some(j)));
    let mut best: Option<(f64, Vec<u32>, Option<usize>)> = None;
    for (nodes, original) in plan_rest.into_iter().chain(diverse) {
        if let Some((cost, entry)) = cheapest_entry(&g, nodes, &link_to) {
            if best.as_ref().is_none_or(|b| cost < b.0) {
                let path = std::iter::once(ov.start_node()).chain(nodes[entry..].iter().copied()).collect();
                best = Some((cost, path, original));
            }
        }
    }
    let (remainder, original) = match best {
        Some((_, path, original)) => (Some(path), original),
        None => (None, None),
    };
    Joined { ov, remainder, original, t }
}

/// The node of `nodes` (a path ending at the goal) through which a robot linked to the nodes
/// `link_to` knows gets to the goal soonest along the path (link plus the rest of the path),
/// with that static length; start nodes (of this or an earlier overlay) are never entries.
fn cheapest_entry(g: &QueryGraph, nodes: &[u32], link_to: &impl Fn(u32) -> Option<f64>) -> Option<(f64, usize)> {
    let start = g.ov.start_node();
    let mut rest = 0.0;
    let mut best: Option<(f64, usize)> = None;
    for i in (0..nodes.len()).rev() {
        if i + 1 < nodes.len() {
            rest += g.cx.space.distance(g.config(nodes[i]), g.config(nodes[i + 1]));
        }
        if nodes[i] == start {
            break; // the nodes before it belong to another start
        }
        if let Some(w) = link_to(nodes[i]) {
            if best.is_none_or(|b| w + rest < b.0) {
                best = Some((w + rest, i));
            }
        }
    }
    best
}

/// Plan from a joined robot (see `resume`).
fn resume_joined(rm: &Roadmap, query: &Query, joined: Joined, obstacles: &Obstacles, planner: Planner, params: &PlanParams, t0: Instant) -> Resumed {
    let Joined { ov, remainder, original, t } = joined;
    let to_goal = distances(&rm.complex, query, &ov);
    let params = PlanParams { start_time: t, ..params.clone() };
    let heuristic = (!to_goal.is_empty() && planner != Planner::Replan).then_some(&to_goal[..]);
    let problem = Problem::new(rm, &ov, obstacles, &params, heuristic);
    let mut ws = SearchWs::default();
    let (plan, source) = match planner {
        Planner::Replan => {
            let p = problem.replan(&mut ws);
            let src = if p.strategy == Strategy::Failed { Source::None } else { Source::Search };
            (p, src)
        }
        _ => problem.recover_from_state(query, remainder, original, &mut ws),
    };
    Resumed { ov, plan, source, elapsed: t0.elapsed().as_secs_f64() }
}

/// One candidate of a re-recovery: a path of the new overlay from the robot's state.
struct Candidate {
    path: DiversePath,
    source: Source,
    original: Option<usize>,
}

impl Problem<'_> {
    /// Algorithm 1 from the state: the candidates (see the module) kept, or deflected, best
    /// arrival first examined by static arrival; the fallback when none works.
    fn recover_from_state(&self, query: &Query, remainder: Option<Vec<u32>>, original: Option<usize>, ws: &mut SearchWs) -> (Plan, Source) {
        let mut s = self.obstacles.scratch(&self.rm.checker);
        if let Some(p) = self.start_blocked(&mut s) {
            return (p, Source::None);
        }
        let (t, speed) = (self.t0(), self.params.speed);
        let g = self.graph();
        let candidates = match (&remainder, query.diverse.first()) {
            (Some(rest), Some(template)) => self.candidates(query, rest, original, template),
            _ => Vec::new(),
        };
        let mut intervals = Intervals::default();
        let mut best: Option<(Timed, Source, Option<usize>, Strategy)> = None;
        let mut tried = Vec::new();
        // Once a repair is in hand, looking for an earlier one may cost `improve_effort` times
        // what finding it did (as in T2 with waiting): a re-recovery must answer fast.
        let mut max_checks = u64::MAX;
        for c in &candidates {
            if best.is_some() && max_checks == u64::MAX {
                max_checks = self.improvement_limit(s.checks);
            }
            if s.checks >= max_checks.min(self.params.max_checks) {
                break;
            }
            let static_arrival = t + c.path.path.cost / speed;
            if best.as_ref().is_some_and(|b| static_arrival >= b.0.arrival()) {
                continue; // Algorithm 1, line 12: it cannot beat the repair in hand
            }
            let nodes = &c.path.path.nodes;
            let index = c.original.unwrap_or(usize::MAX);
            let found = if self.valid(nodes, t, &mut s) {
                tried.push(Tried { index, valid: true, deflected_cost: None, density: None });
                Some((Timed::without_waits(&g, nodes.clone(), c.path.path.edges.clone(), t, self.params.timing()), Strategy::Direct))
            } else {
                let bound = best.as_ref().map_or(f64::INFINITY, |b| b.0.arrival());
                let repaired = if self.params.wait {
                    // The rest of the plan as it is with waits (the robot lets the body pass:
                    // cheap), then deflected inside its regions if that arrives earlier.
                    let along = self.wait_along(&c.path, bound, self.deflection_effort(max_checks), &mut s, &mut intervals).filter(|w| w.arrival() < bound);
                    let bound = along.as_ref().map_or(bound, |w| w.arrival());
                    let limit = if along.is_some() && max_checks == u64::MAX { self.improvement_limit(s.checks) } else { max_checks };
                    self.deflect_waiting(&c.path, bound, self.deflection_effort(limit), &mut s, &mut intervals).filter(|w| w.arrival() < bound).or(along)
                } else {
                    None
                }
                .or_else(|| {
                    let p = self.deflect(&c.path, (bound - t) * speed, &mut s, ws)?;
                    Some(Timed::without_waits(&g, p.nodes, p.edges, t, self.params.timing()).with_length(p.cost))
                });
                tried.push(Tried { index, valid: false, deflected_cost: repaired.as_ref().map(|r| r.length), density: None });
                repaired.map(|r| (r, Strategy::Deflected))
            };
            if let Some((path, strategy)) = found {
                if best.as_ref().is_none_or(|b| path.arrival() < b.0.arrival()) {
                    best = Some((path, c.source, c.original, strategy));
                }
            }
        }
        match best {
            Some((path, source, original, strategy)) => (Plan::found(strategy, path, original, tried, s.checks, self.expanded.get()), source),
            None => {
                let why = if candidates.is_empty() { "no diverse path to follow from here" } else { "no candidate from here is valid or can be deflected" };
                let p = self.fallback(tried, why, &mut s, ws);
                let src = if p.strategy == Strategy::Failed { Source::None } else { Source::Search };
                (p, src)
            }
        }
    }

    /// The rest of the plan, then each diverse path it meets from their first shared node,
    /// cheapest first (duplicates dropped).
    fn candidates(&self, query: &Query, rest: &[u32], original: Option<usize>, template: &DiversePath) -> Vec<Candidate> {
        let g = self.graph();
        let blocked_of = |i: Option<usize>| i.map_or_else(Vec::new, |i| query.diverse[i].blocked.clone());
        let make = |nodes: Vec<u32>, blocked: Vec<u32>| -> DiversePath {
            let edges = self.edges_of(&nodes);
            let cost = path_length(&g, &nodes);
            DiversePath { path: GraphPath { nodes, edges, cost }, blocked, signature: Vec::new(), lower_bound: 0.0, ..template.clone() }
        };
        let mut out = vec![Candidate { path: make(rest.to_vec(), blocked_of(original)), source: Source::Remainder, original }];
        let mut switches: Vec<Candidate> = Vec::new();
        for (j, dp) in query.diverse.iter().enumerate() {
            let on_path = &dp.path.nodes;
            // The first node of the rest of the plan (after the robot's own) on diverse path j.
            let Some((i, k)) = rest.iter().enumerate().skip(1).find_map(|(i, v)| on_path.iter().skip(1).position(|u| u == v).map(|k| (i, k + 1))) else {
                continue;
            };
            let nodes: Vec<u32> = rest[..=i].iter().chain(&on_path[k + 1..]).copied().collect();
            if nodes == rest || out.iter().chain(&switches).any(|c| c.path.path.nodes == nodes) {
                continue;
            }
            switches.push(Candidate { path: make(nodes, dp.blocked.clone()), source: Source::Diverse(j), original: Some(j) });
        }
        switches.sort_by(|a, b| a.path.path.cost.total_cmp(&b.path.path.cost));
        out.extend(switches);
        out
    }
}

fn path_length(g: &QueryGraph, nodes: &[u32]) -> f64 {
    nodes.windows(2).map(|w| g.cx.space.distance(g.config(w[0]), g.config(w[1]))).sum()
}
