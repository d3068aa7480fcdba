//! The robot's side of the closed loop: the plan in hand (nodes of an overlay of the prepared
//! query, with their timing), the clock, the motion executed so far, and re-recovery from the
//! current state (`resume`).

use super::resume::{resume, resume_at, Resumed, Source, State};
use super::timed::{Contact, TimedPath, Where};
use crate::error::{CoreError, Result};
use crate::graph::search::{Overlay, QueryGraph};
use crate::planning::query::Query;
use crate::planning::{Failure, Plan, PlanParams, Planner, Strategy};
use crate::roadmap::Roadmap;
use crate::spacetime::Obstacles;
use std::sync::Arc;

/// What one re-recovery did.
#[derive(Clone, Debug)]
pub struct Recovery {
    /// When (the robot's time), and from where.
    pub t: f64,
    pub strategy: Strategy,
    pub source: Source,
    pub reason: String,
    /// Why it failed (None when it did not).
    pub failure: Option<Failure>,
    /// Seconds the re-recovery took (joining the state to the roadmap and planning).
    pub time_s: f64,
    pub checks: u64,
    /// Arrival time of the new plan (NaN when it failed: the plan in hand is kept).
    pub arrival: f64,
    /// Diverse paths (and the rest of the plan) examined.
    pub tried: usize,
}

impl Recovery {
    /// This attempt, made after `first` failed in the same re-recovery: their times, checks
    /// and candidates add up.
    pub fn after(mut self, first: &Recovery) -> Recovery {
        self.time_s += first.time_s;
        self.checks += first.checks;
        self.tried += first.tried;
        self
    }
}

pub struct Executor {
    rm: Arc<Roadmap>,
    query: Arc<Query>,
    /// The plan in hand: nodes of `ov` and their timing.
    pub(super) ov: Overlay,
    pub(super) nodes: Vec<u32>,
    pub(super) plan: TimedPath,
    pub(super) original: Option<usize>,
    t: f64,
    /// The motion executed before the plan in hand was adopted, and when it was.
    before: TimedPath,
    adopted: f64,
}

impl Executor {
    /// A robot about to follow `plan` (a plan of `query`, leaving its start at its first
    /// arrival time).
    pub fn new(rm: Arc<Roadmap>, query: Arc<Query>, plan: &Plan) -> Result<Self> {
        if plan.strategy == Strategy::Failed || plan.nodes.is_empty() {
            return Err(CoreError::query("plan", plan.strategy.name(), format!("a failed plan cannot be executed: {}", plan.reason)));
        }
        if let Some((u, v)) = invalid_edge(&rm, &query.ov, &plan.nodes) {
            return Err(CoreError::new(
                crate::error::ErrorKind::RoadmapFile,
                "roadmap",
                format!("edge {u}-{v}"),
                "its motion is not valid in this scene (the file does not hold the roadmap its fingerprints name: modified after it was written?)",
            ));
        }
        if plan.smoothing.is_some() {
            // Re-recovery deflects the rest of the plan along roadmap edges: a smoothed plan's
            // chords are none.
            return Err(CoreError::query("plan", "smoothed", "an executed plan must be a roadmap path (plan it with smoothing off)"));
        }
        let ov = query.ov.clone();
        let path = timed_configs(&rm, &ov, &plan.nodes, &plan.arrive, &plan.depart)?;
        let t = path.start_time();
        Ok(Executor { rm, query, ov, nodes: plan.nodes.clone(), plan: path, original: plan.original, t, before: TimedPath::default(), adopted: t })
    }

    pub fn time(&self) -> f64 {
        self.t
    }

    /// When the plan in hand reaches the goal.
    pub fn arrival(&self) -> f64 {
        self.plan.arrival()
    }

    pub fn arrived(&self) -> bool {
        self.t >= self.plan.arrival()
    }

    pub fn config(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.plan.dof];
        self.plan.config_at(&self.rm.checker.space, self.t, &mut q);
        q
    }

    pub fn plan(&self) -> &TimedPath {
        &self.plan
    }

    /// The diverse path the plan in hand comes from, if any.
    pub fn original(&self) -> Option<usize> {
        self.original
    }

    /// Follow the plan up to time t (never past its arrival).
    pub fn advance(&mut self, t: f64) {
        self.t = t.max(self.t).min(self.plan.arrival());
    }

    /// The first time, up to `until`, at which the rest of the plan meets a body of
    /// `obstacles` (None: valid).
    pub fn conflict(&self, obstacles: &Obstacles, until: f64) -> Option<f64> {
        let rest = self.plan.slice(&self.rm.checker.space, self.t, until.min(self.plan.end_time()));
        let mut s = obstacles.scratch(&self.rm.checker);
        obstacles.first_conflict(&self.rm.checker, &rest, &mut s)
    }

    /// The body of `obstacles` that touches the robot now, if any.
    pub fn touching(&self, obstacles: &Obstacles) -> Option<usize> {
        let mut s = obstacles.scratch(&self.rm.checker);
        obstacles.hits_any(&self.rm.checker, &self.config(), self.t, &mut s)
    }

    /// Re-recover from the current state against `obstacles`: on success the new plan is
    /// adopted from now on; on failure the plan in hand is kept.
    pub fn recover(&mut self, obstacles: &Obstacles, planner: Planner, params: &PlanParams) -> Recovery {
        let st = State { ov: &self.ov, nodes: &self.nodes, path: &self.plan, original: self.original, t: self.t };
        let r = resume(&self.rm, &self.query, &st, obstacles, planner, params);
        self.take(r)
    }

    /// Re-recover a robot found at `q` (not where the plan in hand has it) against
    /// `obstacles`: joined to the roadmap there (`resume::join_config`); on success the new
    /// plan is adopted from now on, on failure the plan in hand is kept.
    /// `t` is the robot's time, which may be past the plan in hand's arrival (a robot that
    /// lags its plan): the new plan leaves q at t.
    pub fn recover_at(&mut self, q: &[f64], t: f64, obstacles: &Obstacles, planner: Planner, params: &PlanParams) -> Recovery {
        let st = State { ov: &self.ov, nodes: &self.nodes, path: &self.plan, original: self.original, t: self.t };
        let r = resume_at(&self.rm, &self.query, Some(&st), q, t, obstacles, planner, params);
        let before = self.t;
        self.t = t;
        let rec = self.take(r);
        if rec.strategy == Strategy::Failed {
            self.t = before; // the plan in hand is kept, at its own clock
        }
        rec
    }

    /// A robot without a plan, at `q` at time `t`, re-recovered as by `recover_at` (no plan in
    /// hand to come back to: the diverse paths only). The executor following the new plan, or
    /// None when there is none.
    pub fn recovered_at(
        rm: Arc<Roadmap>,
        query: Arc<Query>,
        q: &[f64],
        t: f64,
        obstacles: &Obstacles,
        planner: Planner,
        params: &PlanParams,
    ) -> (Option<Self>, Recovery) {
        let r = resume_at(&rm, &query, None, q, t, obstacles, planner, params);
        let (path, rec) = adoptable(&rm, &r, t);
        let ex = path.map(|path| Executor {
            rm,
            query,
            ov: r.ov,
            nodes: r.plan.nodes.clone(),
            plan: path,
            original: r.plan.original,
            t,
            before: TimedPath::default(),
            adopted: t,
        });
        (ex, rec)
    }

    /// Adopt a re-recovery's plan when it found one (and its roadmap edges are valid motions).
    fn take(&mut self, r: Resumed) -> Recovery {
        let (path, rec) = adoptable(&self.rm, &r, self.t);
        if let Some(path) = path {
            self.adopt(r.ov, &r.plan, path);
        }
        rec
    }

    /// The rest of the plan in hand from now: its timed motion, and the roadmap vertex of
    /// each of its waypoints (-1 for the robot's own place, the start and the goal).
    pub fn remainder(&self) -> (TimedPath, Vec<i64>) {
        let rest = self.plan.slice(&self.rm.checker.space, self.t, self.plan.end_time());
        let n = self.ov.n;
        let vertex = |v: u32| if (v as usize) < n { v as i64 } else { -1 };
        let mut ids: Vec<i64> = match self.plan.locate(self.t) {
            Where::At(k) => self.nodes[k..].iter().map(|&v| vertex(v)).collect(),
            Where::Moving(k, _) => std::iter::once(-1).chain(self.nodes[k + 1..].iter().map(|&v| vertex(v))).collect(),
        };
        ids.truncate(rest.len());
        (rest, ids)
    }

    fn adopt(&mut self, ov: Overlay, p: &Plan, path: TimedPath) {
        let done = self.plan.slice(&self.rm.checker.space, self.adopted, self.t);
        self.before.append(&done);
        self.ov = ov;
        self.nodes = p.nodes.clone();
        self.plan = path;
        self.original = p.original;
        self.adopted = self.t;
    }

    /// The motion executed so far.
    pub fn executed(&self) -> TimedPath {
        let mut out = self.before.clone();
        out.append(&self.plan.slice(&self.rm.checker.space, self.adopted, self.t));
        out
    }
}

/// A re-recovery's outcome at time t, and its plan as a timed path when the robot can adopt it:
/// a plan was found, its roadmap edges are valid motions (`invalid_edge`), its timing is well
/// formed (never expected otherwise: the planners make it). Else the outcome says why not.
fn adoptable(rm: &Roadmap, r: &Resumed, t: f64) -> (Option<TimedPath>, Recovery) {
    let p = &r.plan;
    let mut rec = Recovery {
        t,
        strategy: p.strategy,
        source: r.source,
        reason: p.reason.clone(),
        failure: p.failure.clone(),
        time_s: r.elapsed,
        checks: p.checks,
        arrival: f64::NAN,
        tried: p.tried.len(),
    };
    if p.strategy == Strategy::Failed {
        return (None, rec);
    }
    let why = match invalid_edge(rm, &r.ov, &p.nodes) {
        Some((u, v)) => format!("roadmap edge {u}-{v} is not a valid motion in this scene (a roadmap file modified after it was written?)"),
        None => match timed_configs(rm, &r.ov, &p.nodes, &p.arrive, &p.depart) {
            Ok(path) => {
                rec.arrival = path.arrival();
                return (Some(path), rec);
            }
            Err(e) => format!("the new plan's timing is malformed: {e}"),
        },
    };
    rec.strategy = Strategy::Failed;
    rec.reason = why;
    rec.failure = Some(Failure::Error);
    (None, rec)
}

/// The first roadmap edge of a plan (consecutive roadmap vertices) whose motion is not valid,
/// checked once per edge (`Roadmap::verify_motions`: a no-op for a roadmap built in this
/// process; a roadmap read from a file vouches for none of its edges): every plan a robot
/// adopts goes through it, so a forged file cannot make it move through a wall.
fn invalid_edge(rm: &Roadmap, ov: &Overlay, nodes: &[u32]) -> Option<(u32, u32)> {
    let n = ov.n as u32;
    let pairs: Vec<(u32, u32)> = nodes.windows(2).filter(|w| w[0] < n && w[1] < n && w[0] != w[1]).map(|w| (w[0], w[1])).collect();
    rm.verify_motions(&pairs)
}

/// A plan's nodes as a timed path of configurations.
pub(super) fn timed_configs(rm: &Roadmap, ov: &Overlay, nodes: &[u32], arrive: &[f64], depart: &[f64]) -> Result<TimedPath> {
    let g = QueryGraph::new(&rm.complex, ov);
    let configs = nodes.iter().flat_map(|&v| g.config(v).iter().copied()).collect();
    TimedPath::new(rm.complex.dof, configs, arrive.to_vec(), depart.to_vec())
}

/// Every contact of a motion with `obstacles` (the bodies that really move): see
/// `Obstacles::contacts`.
pub fn contacts(rm: &Roadmap, path: &TimedPath, obstacles: &Obstacles, wait_dt: f64) -> Vec<Contact> {
    let mut s = obstacles.scratch(&rm.checker);
    obstacles.contacts(&rm.checker, path, wait_dt, &mut s)
}
