//! Safe-interval path planning (Phillips and Likhachev, "SIPP", 2011) over the roadmap or a
//! sub-complex of it: the waiting planners' search.
//!
//! A state is (node, one of its safe intervals); its cost is the earliest arrival time in that
//! interval, which dominates every later arrival there since the robot may wait. From a state
//! the robot may leave at any time of its interval, move along an edge at full speed and arrive
//! in a safe interval of the neighbour; edges are validated against the moving bodies lazily,
//! when the search takes the state they lead to, at the earliest departure that the intervals
//! allow, then at later departures `wait_step` apart until the edge is free or the intervals
//! close. Best-first on arrival time plus an admissible lower bound on the time left, so the
//! first target taken is reached earliest (up to the departure step).
//!
//! Two kinds of state keep the search of a robot that never waits inside this one, so that
//! waiting never loses what the paper's robot finds: a robot may pass through a node between
//! two of its safe intervals without stopping (its intervals are rounded outwards to the
//! departure step, and a body may come near just after the robot has gone), and labels that
//! have not waited on the way are settled by their own key, once per node, as in the search
//! without waiting (a departure step would otherwise miss the exact instant they leave at).

use super::{Problem, Timed};
use crate::graph::search::{BitSet, NONE};
use crate::spacetime::intervals::Standing;
use crate::spacetime::validate::Hit;
use crate::spacetime::DynScratch;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, HashSet};

/// Safe intervals of the nodes a search reaches, computed on first use from the first arrival
/// there, a window (`Problem::wait_window`) at a time: later windows are added only when the
/// search wants the robot there later (a long wait, a late arrival), so the bodies'
/// trajectories are looked at only over the times that matter. Adding a window only extends
/// the last interval or appends new ones: an interval's index never changes within a search
/// (a search first asks for a node at its earliest arrival there; a later search that arrives
/// earlier gets the node's intervals computed afresh from then).
/// The times a node's interval list covers, and the list.
type Covered = (f64, f64, Vec<(f64, f64)>);

#[derive(Default)]
pub struct Intervals {
    /// Per node: the times the list covers, and the list.
    of: HashMap<u32, Covered>,
    /// Per node: what is known of the bodies around it (reused by every window).
    standing: HashMap<u32, Standing>,
}

impl Intervals {
    /// The safe intervals of `node`, known at least up to time `until` (or the horizon), first
    /// computed from time `from`.
    pub fn get(&mut self, p: &Problem, node: u32, from: f64, until: f64, s: &mut DynScratch) -> &[(f64, f64)] {
        let horizon = p.horizon();
        let q = p.graph().config(node).to_vec();
        let known = self
            .standing
            .entry(node)
            .or_insert_with(|| Standing::with_grain(p.wait_step()).with_memo(p.params.standing_memo.clone().filter(|m| m.is_for(p.rm))));
        let mut fresh = |s: &mut DynScratch| {
            let to = horizon.min(from + p.wait_window());
            (from, to, p.obstacles.safe_intervals_known(&p.rm.checker, &q, from, to, known, s))
        };
        if self.of.get(&node).is_some_and(|e| from < e.0) {
            let e = fresh(s);
            self.of.insert(node, e);
        }
        let entry = self.of.entry(node).or_insert_with(|| fresh(s));
        let mut step = p.wait_window();
        while entry.1 < until.min(horizon) {
            let (lo, hi) = (entry.1, horizon.min(entry.1 + step));
            let more = p.obstacles.safe_intervals_known(&p.rm.checker, &q, lo, hi, self.standing.get_mut(&node).expect("made above"), s);
            let mut more = more.into_iter();
            if let (Some(last), Some(first)) = (entry.2.last_mut(), more.clone().next()) {
                if last.1 >= lo && first.0 <= lo {
                    last.1 = first.1; // the interval cut by the window goes on
                    more.next();
                }
            }
            entry.2.extend(more);
            entry.1 = hi;
            step *= 2.0;
        }
        &entry.2
    }

    /// Have `node`'s intervals been computed?
    pub fn known(&self, node: u32) -> bool {
        self.of.contains_key(&node)
    }

    /// The end of interval `iv` of `node`, followed past window ends up to the horizon.
    fn end(&mut self, p: &Problem, node: u32, iv: usize, s: &mut DynScratch) -> f64 {
        loop {
            let (from, to, end) = match self.of.get(&node) {
                Some((from, to, list)) => (*from, *to, list[iv].1),
                None => unreachable!("intervals are computed before their ends are asked"),
            };
            if end < to || to >= p.horizon() {
                return end;
            }
            self.get(p, node, from, to + p.wait_window(), s);
        }
    }
}

/// States at or above `PASS` are passages through a node between two of its safe intervals
/// (`PASS + j`: before interval j), where the robot may not stop.
const PASS: u32 = 1 << 31;

/// The settled-state key of a node reached without waiting (never a label's interval).
const DIRECT: u32 = u32::MAX - 1;

/// The safe interval holding time `t`, or the index of the first interval after it.
fn interval_or_gap(ivs: &[(f64, f64)], t: f64) -> Result<usize, usize> {
    match ivs.iter().position(|&(_, b)| t <= b) {
        Some(j) if ivs[j].0 <= t => Ok(j),
        Some(j) => Err(j),
        None => Err(ivs.len()),
    }
}

/// The search state of arriving at a node at time `t`, given its safe intervals.
fn state_key(ivs: &[(f64, f64)], t: f64) -> u32 {
    match interval_or_gap(ivs, t) {
        Ok(j) => j as u32,
        Err(gap) => PASS + gap as u32,
    }
}

/// What one search is asked.
pub struct Search<'a> {
    /// Where the robot is, and when it arrived there.
    pub from: u32,
    pub t0: f64,
    pub targets: &'a BitSet,
    /// The nodes it may use (None: the whole roadmap).
    pub allowed: Option<&'a BitSet>,
    /// Nodes it may not use, even if allowed.
    pub blocked: Option<&'a BitSet>,
    /// A lower bound on the time from a node to a target (admissible, consistent): the order.
    pub h: &'a dyn Fn(u32) -> f64,
    /// A lower bound on the time from a node to the query's goal: arrivals that cannot reach
    /// it before `budget` are not explored.
    pub to_goal: &'a dyn Fn(u32) -> f64,
    pub budget: f64,
    /// Edge validations before the search gives up (congestion).
    pub max_validations: usize,
    /// The search gives up when the scratch's collision-check count passes this (an effort
    /// budget of the caller's; u64::MAX: none).
    pub max_checks: u64,
    /// The same for the scratch's count of edge validations.
    pub max_edges: u64,
}

/// What a waiting repair may spend: collision checks and edge validations in all (limits on
/// the scratch's counts; u64::MAX: none) and edge validations per safe-interval search (past
/// them a segment is congested).
#[derive(Clone, Copy, Debug)]
pub struct Effort {
    pub checks: u64,
    pub edges: u64,
    pub validations: usize,
}

impl Problem<'_> {
    /// Deflection's budget (`deflect_budget` validations per search), up to `checks`.
    pub(crate) fn deflection_effort(&self, checks: u64) -> Effort {
        Effort { checks, edges: u64::MAX, validations: self.params.deflect_budget }
    }
}

struct Label {
    node: u32,
    /// The node's safe interval, or NONE before the node's intervals are looked at.
    iv: u32,
    arrive: f64,
    /// Departure from the parent, and the latest departure the intervals allow.
    depart: f64,
    depart_max: f64,
    parent: usize,
    edge: u32,
    /// The edge from the parent still needs validating at `depart`.
    pending: bool,
    /// The robot has not waited on the way here: such labels are the search of a robot that
    /// never waits, which is kept whole inside this one (settled once per node, by its own key),
    /// so that waiting never loses a path a non-waiting robot finds, whatever the departure step.
    direct: bool,
    /// Where the edge from the parent met a body at an earlier departure (tested first).
    hint: Option<Hit>,
}

impl Problem<'_> {
    /// The earliest-arriving timed path from `q.from` (at `q.t0`) to a target that `accept`
    /// accepts, waiting where it must; None when none exists within the budget.
    pub(crate) fn sipp(&self, q: &Search, iv: &mut Intervals, s: &mut DynScratch, accept: &mut dyn FnMut(&Timed, &mut DynScratch) -> bool) -> Option<Timed> {
        let step = self.wait_step();
        let (start_iv, start_end) = match interval_or_gap(iv.get(self, q.from, q.t0, q.t0, s), q.t0) {
            Ok(j) => (j as u32, iv.end(self, q.from, j, s)),
            Err(gap) => (PASS + gap as u32, q.t0),
        };
        let mut labels = vec![Label {
            node: q.from,
            iv: start_iv,
            arrive: q.t0,
            depart: q.t0,
            depart_max: q.t0,
            parent: usize::MAX,
            edge: NONE,
            pending: false,
            direct: true,
            hint: None,
        }];
        let mut heap: BinaryHeap<Reverse<(u64, usize)>> = BinaryHeap::new();
        let mut settled: HashSet<(u32, u32)> = HashSet::new();
        settled.insert((q.from, start_iv));
        settled.insert((q.from, DIRECT));
        // Nodes first reached by a valid edge before their intervals were needed: reached once,
        // expanded once, their intervals computed only if the search comes back to them.
        let mut blind: HashMap<u32, usize> = HashMap::new();
        let mut validated = 0usize;
        let max_checks = q.max_checks.min(self.params.max_checks);
        self.push_successors(q, &mut labels, &mut heap, 0, start_end);
        while let Some(Reverse((_, li))) = heap.pop() {
            if self.cancelled() {
                return None;
            }
            let v = labels[li].node;
            if labels[li].iv == NONE {
                if !iv.known(v) && !blind.contains_key(&v) {
                    // First arrival at v: try the earliest departure before looking at v's
                    // intervals at all (the robot is safe at v on arrival: the edge's end is
                    // checked with it).
                    validated += 1;
                    if validated > q.max_validations || s.checks > max_checks || s.edges > q.max_edges {
                        s.gave_up += 1;
                        return None;
                    }
                    let hit = self.label_edge_hit(&labels, li, s);
                    labels[li].hint = hit;
                    if hit.is_none() {
                        labels[li].pending = false;
                        blind.insert(v, li);
                        self.count_expansion();
                        if labels[li].direct {
                            settled.insert((v, DIRECT));
                        }
                        if q.targets.contains(v as usize) {
                            let path = self.timed_path(&labels, li);
                            if accept(&path, s) {
                                return Some(path);
                            }
                            continue;
                        }
                        self.push_successors(q, &mut labels, &mut heap, li, f64::NAN);
                        continue;
                    }
                }
                // The intervals are needed now: make one label per interval the robot can reach.
                let from = blind.get(&v).map_or(labels[li].arrive, |&first| labels[first].arrive.min(labels[li].arrive));
                let ivs = iv.get(self, v, from, f64::NEG_INFINITY, s).to_vec();
                if let Some(&first) = blind.get(&v) {
                    settled.insert((v, state_key(&ivs, labels[first].arrive)));
                }
                let (dep0, dur) = (labels[li].depart, labels[li].arrive - labels[li].depart);
                let dep1 = self.departure_limit(&labels, li, iv, s);
                let ivs = iv.get(self, v, from, dep1 + dur, s).to_vec();
                let (hv, gv) = ((q.h)(v), (q.to_goal)(v));
                if let Err(gap) = interval_or_gap(&ivs, labels[li].arrive) {
                    // Arriving between safe intervals (a body comes near v around then, though
                    // the edge's end at that instant is free): the robot may pass through
                    // without stopping, as it does when it never waits.
                    let key = (v, PASS + gap as u32);
                    if !settled.contains(&key) && labels[li].arrive + gv < q.budget {
                        let l = &labels[li];
                        let pass = Label {
                            node: v,
                            iv: key.1,
                            arrive: l.arrive,
                            depart: dep0,
                            depart_max: dep0,
                            parent: l.parent,
                            edge: l.edge,
                            pending: true,
                            direct: l.direct,
                            hint: l.hint,
                        };
                        labels.push(pass);
                        heap.push(Reverse(((labels[li].arrive + hv).to_bits(), labels.len() - 1)));
                    }
                }
                for (j, &(a, _)) in ivs.iter().enumerate() {
                    if a - dur > dep1 {
                        break; // this interval and the later ones open after the parent's closes
                    }
                    let b = iv.end(self, v, j, s);
                    let (dep, dep_max) = (dep0.max(a - dur), dep1.min(b - dur));
                    let l = &labels[li];
                    let direct = l.direct && dep == dep0;
                    let key = (v, if direct { DIRECT } else { j as u32 });
                    if dep > dep_max || settled.contains(&key) || dep + dur + gv >= q.budget {
                        continue;
                    }
                    let next = Label {
                        node: v,
                        iv: j as u32,
                        arrive: dep + dur,
                        depart: dep,
                        depart_max: dep_max,
                        parent: l.parent,
                        edge: l.edge,
                        pending: true,
                        direct,
                        hint: l.hint,
                    };
                    labels.push(next);
                    heap.push(Reverse(((dep + dur + hv).to_bits(), labels.len() - 1)));
                }
                continue;
            }
            let vi = labels[li].iv;
            let direct = labels[li].direct;
            if settled.contains(&(v, if direct { DIRECT } else { vi })) {
                continue;
            }
            if labels[li].pending {
                validated += 1;
                if validated > q.max_validations || s.checks > max_checks || s.edges > q.max_edges {
                    s.gave_up += 1;
                    return None;
                }
                if let Some(hit) = self.label_edge_hit(&labels, li, s) {
                    // Leave later, if the intervals allow it.
                    let later = labels[li].depart + step;
                    if later <= labels[li].depart_max {
                        let l = &labels[li];
                        let dur = l.arrive - l.depart;
                        let retry = Label {
                            node: l.node,
                            iv: l.iv,
                            arrive: later + dur,
                            depart: later,
                            depart_max: l.depart_max,
                            parent: l.parent,
                            edge: l.edge,
                            pending: true,
                            direct: false,
                            hint: Some(hit),
                        };
                        labels.push(retry);
                        let k = labels.len() - 1;
                        heap.push(Reverse(((labels[k].arrive + (q.h)(v)).to_bits(), k)));
                    }
                    continue;
                }
                labels[li].pending = false;
            }
            settled.insert((v, vi));
            self.count_expansion();
            if direct {
                settled.insert((v, DIRECT));
            }
            if q.targets.contains(v as usize) {
                let path = self.timed_path(&labels, li);
                if accept(&path, s) {
                    return Some(path);
                }
                continue;
            }
            let end = if vi >= PASS { labels[li].arrive } else { iv.end(self, v, vi as usize, s) };
            self.push_successors(q, &mut labels, &mut heap, li, end);
        }
        None
    }

    /// Labels for the neighbours of label `li`'s node, leaving as soon as it arrived; `end` the
    /// end of its safe interval (NaN when not yet known).
    fn push_successors(&self, q: &Search, labels: &mut Vec<Label>, heap: &mut BinaryHeap<Reverse<(u64, usize)>>, li: usize, end: f64) {
        let g = self.graph();
        let (v, arrive, direct) = (labels[li].node, labels[li].arrive, labels[li].direct);
        let timing = self.params.timing();
        g.for_each_neighbour(v, |u, w, e| {
            if !q.allowed.is_none_or(|a| a.contains(u as usize)) || q.blocked.is_some_and(|b| b.contains(u as usize)) {
                return;
            }
            let dur = if timing.is_rest_to_rest() { timing.duration(&g.cx.space, g.config(v), g.config(u)) } else { w / timing.speed };
            if arrive + dur + (q.to_goal)(u) >= q.budget {
                return;
            }
            labels.push(Label {
                node: u,
                iv: NONE,
                arrive: arrive + dur,
                depart: arrive,
                depart_max: end,
                parent: li,
                edge: e,
                pending: true,
                direct,
                hint: None,
            });
            heap.push(Reverse(((arrive + dur + (q.h)(u)).to_bits(), labels.len() - 1)));
        });
    }

    /// Where the edge into label `li`, leaving its parent at its departure time, meets a body
    /// (None: it is free).
    fn label_edge_hit(&self, labels: &[Label], li: usize, s: &mut DynScratch) -> Option<Hit> {
        let g = self.graph();
        let l = &labels[li];
        let (a, b) = (g.config(labels[l.parent].node), g.config(l.node));
        let motion = self.params.timing().over(&self.rm.checker.space, a, b, (l.arrive - l.depart).max(0.0));
        self.obstacles.edge_hit(&self.rm.checker, a, b, l.depart, motion, false, l.hint, s)
    }

    /// The latest departure from label `li`'s parent: the end of the parent's safe interval,
    /// looked up now if the parent was reached before its intervals were known.
    fn departure_limit(&self, labels: &[Label], li: usize, iv: &mut Intervals, s: &mut DynScratch) -> f64 {
        let l = &labels[li];
        if !l.depart_max.is_nan() {
            return l.depart_max;
        }
        let p = &labels[l.parent];
        let ivs = iv.get(self, p.node, p.arrive, p.arrive, s);
        match ivs.iter().position(|&(a, b)| a <= p.arrive && p.arrive <= b) {
            Some(j) => iv.end(self, p.node, j, s),
            // Safe at the sample of its arrival but not provably around it: no waiting there.
            None => p.arrive,
        }
    }

    /// The timed path ending with label `last`.
    fn timed_path(&self, labels: &[Label], last: usize) -> Timed {
        let g = self.graph();
        let mut chain = Vec::new();
        let mut k = last;
        while k != usize::MAX {
            chain.push(k);
            k = labels[k].parent;
        }
        chain.reverse();
        let nodes: Vec<u32> = chain.iter().map(|&k| labels[k].node).collect();
        let edges: Vec<u32> = chain.iter().skip(1).map(|&k| labels[k].edge).collect();
        let arrive: Vec<f64> = chain.iter().map(|&k| labels[k].arrive).collect();
        let mut depart: Vec<f64> = chain.iter().skip(1).map(|&k| labels[k].depart).collect();
        depart.push(*arrive.last().unwrap());
        let length = nodes.windows(2).map(|w| g.cx.space.distance(g.config(w[0]), g.config(w[1]))).sum();
        Timed { nodes, edges, arrive, depart, length }
    }
}

#[cfg(test)]
mod tests {
    use crate::collision::tests::{planar_box_robot, room_checker};
    use crate::graph::search::SearchWs;
    use crate::planning::{PlanParams, Problem, Strategy};
    use crate::rng::Rng;
    use crate::roadmap::{BuildParams, Roadmap};
    use crate::spacetime::intervals::Standing;
    use crate::spacetime::{MovingBody, Obstacles, Repeat, Trajectory};
    use crate::timing::Profile;
    use std::cmp::Reverse;
    use std::collections::{BinaryHeap, HashMap};
    use std::sync::Arc;

    /// Bodies sweeping back and forth across the room at random.
    fn bodies(rm: &Roadmap, rng: &mut Rng, n: usize) -> Obstacles {
        let model = Arc::new(planar_box_robot());
        let space = model.space(&rm.checker.world.bounds, 0.05, 0.05);
        let bodies = (0..n)
            .map(|i| {
                let x = rng.range(-9.0, -2.0);
                let configs = vec![x, -9.0, 0.0, x + rng.range(-1.0, 1.0), 9.0, rng.range(-1.0, 1.0)];
                let traj = Trajectory::new(3, configs, vec![rng.range(0.0, 3.0), rng.range(6.0, 14.0)], Repeat::PingPong, "b").unwrap();
                MovingBody::new(format!("b{i}"), model.clone(), space.clone(), traj).unwrap()
            })
            .collect();
        Obstacles { bodies }
    }

    /// Earliest arrival by a search over (node, departure slot k * dt) with the same safe
    /// intervals and edge checks: the robot leaves a node only at multiples of dt.
    fn lattice_search(p: &Problem, dt: f64, horizon: f64) -> Option<f64> {
        let g = p.graph();
        let mut s = p.obstacles.scratch(&p.rm.checker);
        let mut iv: HashMap<u32, Vec<(f64, f64)>> = HashMap::new();
        // The same safe intervals as SIPP's (resolved to its departure step).
        let mut intervals = |v: u32, s: &mut _| {
            iv.entry(v).or_insert_with(|| p.obstacles.safe_intervals_known(&p.rm.checker, g.config(v), 0.0, horizon, &mut Standing::with_grain(dt), s)).clone()
        };
        let safe_over = |ivs: &[(f64, f64)], a: f64, b: f64| ivs.iter().any(|&(x, y)| x <= a && b <= y);
        let (start, goal) = (p.ov.start_node(), p.ov.goal_node());
        let mut best: HashMap<(u32, u64), f64> = HashMap::new();
        let mut heap = BinaryHeap::new();
        heap.push(Reverse((0f64.to_bits(), start, 0u64)));
        while let Some(Reverse((tb, v, k))) = heap.pop() {
            let t = f64::from_bits(tb);
            if v == goal {
                return Some(t);
            }
            if best.get(&(v, k)).is_some_and(|&b| b < t) {
                continue;
            }
            let dep = k as f64 * dt;
            let ivs = intervals(v, &mut s);
            if !safe_over(&ivs, t, dep) {
                continue;
            }
            // Wait one slot.
            if dep + dt <= horizon && safe_over(&ivs, dep, dep + dt) && best.get(&(v, k + 1)).is_none_or(|&b| dep + dt < b) {
                best.insert((v, k + 1), dep + dt);
                heap.push(Reverse(((dep + dt).to_bits(), v, k + 1)));
            }
            let mut next = Vec::new();
            g.for_each_neighbour(v, |u, w, _| next.push((u, w)));
            for (u, w) in next {
                let dur = w / p.params.speed;
                let arrive = dep + dur;
                if arrive > horizon || !p.obstacles.edge_valid(&p.rm.checker, g.config(v), g.config(u), dep, Profile::Uniform { dur }, false, &mut s) {
                    continue;
                }
                let ku = (arrive / dt).ceil() as u64;
                if best.get(&(u, ku)).is_none_or(|&b| arrive < b) {
                    best.insert((u, ku), arrive);
                    heap.push(Reverse((arrive.to_bits(), u, ku)));
                }
            }
        }
        None
    }

    /// Intervals computed a window at a time are those computed at once.
    #[test]
    fn windowed_intervals_equal_intervals_at_once() {
        let checker = Arc::new(room_checker());
        let mut bp = BuildParams::new(60, 5);
        bp.topology = false;
        let rm = Roadmap::build(checker, &bp).unwrap();
        let mut rng = Rng::new(5, 1);
        let obstacles = bodies(&rm, &mut rng, 4);
        let ov = rm.overlay(&[-8.0, 0.0, 0.0], &[8.0, 1.0, 0.0]).unwrap();
        let params = PlanParams { wait: true, horizon: Some(50.0), wait_window: Some(3.0), ..Default::default() };
        let p = Problem::new(&rm, &ov, &obstacles, &params, None);
        let mut s = obstacles.scratch(&rm.checker);
        let mut iv = super::Intervals::default();
        let mut cut = 0;
        for v in 0..40u32 {
            let from = rng.range(0.0, 10.0);
            let q = rm.complex.vertex(v as usize).to_vec();
            let whole = obstacles.safe_intervals_known(&rm.checker, &q, from, 50.0, &mut Standing::with_grain(p.wait_step()), &mut s);
            let parts = iv.get(&p, v, from, 50.0, &mut s).to_vec();
            assert_eq!(parts.len(), whole.len(), "node {v}: {parts:?} vs {whole:?}");
            for (a, b) in parts.iter().zip(&whole) {
                assert!((a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9, "node {v}: {parts:?} vs {whole:?}");
            }
            cut += whole.iter().filter(|x| x.1 - x.0 > 3.0).count();
        }
        assert!(cut > 5, "the test needs intervals longer than a window");
    }

    /// SIPP finds a path whenever the lattice search does, arrives no later (up to its
    /// departure step), and its path is valid: every edge free at its departure, every wait
    /// inside a safe interval and free at every checked instant.
    #[test]
    fn sipp_matches_a_lattice_search() {
        let mut compared = 0;
        let mut waited = 0;
        for seed in 0..8u64 {
            let checker = Arc::new(room_checker());
            let mut bp = BuildParams::new(150, seed);
            bp.topology = false;
            bp.radius = Some(4.0);
            let rm = Roadmap::build(checker, &bp).unwrap();
            let mut rng = Rng::new(seed, 77);
            let obstacles = bodies(&rm, &mut rng, 3);
            let (start, goal) = ([-8.0, 0.0, 0.0], [8.0, 1.0, 0.0]);
            let Ok(ov) = rm.overlay(&start, &goal) else { continue };
            let (dt, horizon) = (0.2, 40.0);
            let params = PlanParams {
                speed: 1.0,
                wait: true,
                wait_step: Some(dt),
                horizon: Some(horizon),
                wait_window: Some(horizon),
                max_expansions: 1_000_000,
                ..Default::default()
            };
            let p = Problem::new(&rm, &ov, &obstacles, &params, None);
            let plan = p.replan(&mut SearchWs::default());
            let lattice = lattice_search(&p, dt, horizon);
            match (plan.strategy, lattice) {
                (Strategy::Failed, None) => continue,
                (Strategy::Failed, Some(t)) => panic!("seed {seed}: the lattice search arrives at {t}, SIPP failed: {}", plan.reason),
                (_, None) => {}
                (_, Some(t)) => {
                    let arrival = *plan.arrive.last().unwrap();
                    assert!(arrival <= t + 2.0 * dt + 1e-9, "seed {seed}: SIPP {arrival} vs lattice {t}");
                    compared += 1;
                }
            }
            let g = p.graph();
            let mut s = obstacles.scratch(&rm.checker);
            for k in 0..plan.nodes.len() {
                let q = g.config(plan.nodes[k]);
                let (a, d) = (plan.arrive[k], plan.depart[k]);
                waited += (d > a) as usize;
                let steps = ((d - a) / 0.01).ceil() as usize;
                for j in 0..=steps {
                    let t = a + (d - a) * j as f64 / steps.max(1) as f64;
                    assert!(obstacles.hits_any(&rm.checker, q, t, &mut s).is_none(), "seed {seed}: hit while waiting at t = {t}");
                }
                if k + 1 < plan.nodes.len() {
                    let b = g.config(plan.nodes[k + 1]);
                    assert!(
                        obstacles.edge_valid(&rm.checker, q, b, d, Profile::Uniform { dur: plan.arrive[k + 1] - d }, k == 0, &mut s),
                        "seed {seed}: edge {k} collides"
                    );
                    assert!((plan.arrive[k + 1] - d - rm.checker.space.distance(q, b)).abs() < 1e-9, "edges are traversed at full speed");
                }
            }
        }
        eprintln!("sipp vs lattice: {compared} problems compared, {waited} waits");
        assert!(compared >= 4, "only {compared} problems compared");
        assert!(waited >= 2, "the problems must make the robot wait ({waited} waits)");
    }
}
