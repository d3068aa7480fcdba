//! The online planner: what a robot's control loop calls every period with its state (time,
//! configuration) and the latest predictions of the bodies around it.
//!
//! Each update keeps the plan in hand when the rest of it is still valid against the new
//! predictions (one space-time check of the rest), and re-recovers from the robot's state
//! otherwise: Algorithms 1 and 2 from there (the rest of the plan and the diverse paths it
//! meets, deflected inside their regions, waiting allowed), then the space-time search, within
//! the re-recovery budgets of `PlanParams` (`max_expansions`, `max_checks`: counts, so answers
//! are reproducible; their cost per check is measured in docs/results.md). A robot found away
//! from its plan (further than `tolerance`) is joined to the roadmap where it is. Every plan
//! handed out has been validated against the predictions it answers. The closed-loop
//! simulation (`run::execute`) is a loop over this API.

use super::{Executor, Recovery};
use crate::error::{short_number, CoreError, Result};
use crate::planning::query::Query;
use crate::planning::{Failure, Plan, PlanParams, Planner, Strategy};
use crate::roadmap::Roadmap;
use crate::spacetime::{MovingBody, Obstacles, Repeat, Trajectory};
use std::sync::Arc;
use std::time::Instant;

use super::timed::TimedPath;

/// What an update did with the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Answer {
    /// The rest of the plan in hand is valid against the predictions: kept.
    Kept,
    /// The plan in hand was blocked (or the robot was away from it): a new plan from the
    /// robot's state replaces it.
    Recovered,
    /// No valid plan from the robot's state within the budget (the plan in hand, if any, is
    /// blocked and kept only to come back to).
    Failed,
    /// The robot is at the goal.
    Arrived,
}

impl Answer {
    pub fn name(self) -> &'static str {
        match self {
            Answer::Kept => "kept",
            Answer::Recovered => "recovered",
            Answer::Failed => "failed",
            Answer::Arrived => "arrived",
        }
    }
}

/// The predictions an update answers: the bodies as predicted, the copies a new plan should
/// also avoid when it can (`cautious`: e.g. each body late and early, `margin_copies`), and
/// copies that only make the plan in hand re-recovered when it meets them (`watched`).
pub struct Predicted<'a> {
    pub bodies: &'a Obstacles,
    pub cautious: Option<&'a Obstacles>,
    pub watched: Option<&'a Obstacles>,
    /// The rest of the plan is checked up to this time (infinity: all of it; bodies known
    /// only up to some time are ignored after it, `MovingBody::until`).
    pub until: f64,
}

/// One update's outcome.
#[derive(Clone, Debug)]
pub struct Update {
    pub answer: Answer,
    /// The robot's time.
    pub t: f64,
    /// When the rest of the plan in hand met a predicted body (None: it did not, or there was
    /// no plan in hand).
    pub conflict: Option<f64>,
    /// How far (configuration-space distance) the robot was from where its plan has it, when
    /// further than the tolerance.
    pub off_plan: Option<f64>,
    /// The re-recovery this update ran, if any.
    pub recovery: Option<Recovery>,
    pub reason: String,
    /// Why the update failed (None when it did not).
    pub failure: Option<Failure>,
    /// Seconds spent checking the plan in hand against the predictions.
    pub check_s: f64,
    /// Seconds the whole update took.
    pub time_s: f64,
}

/// After a failed re-recovery the next one is tried 1, 2, 4, ... up to this many updates
/// later (the situation has to change for it to succeed).
const MAX_BACKOFF: usize = 8;
/// After this many failed re-recoveries in a row the robot is taken to be blocked for long:
/// the back-off goes on doubling, up to `MAX_LONG_BACKOFF` updates, so that a robot blocked
/// for a whole run makes a few dozen futile re-recoveries, not one every `MAX_BACKOFF`
/// updates (on Tabletop, where one takes about half a second, several CPU-minutes). A success
/// resets it. Counts, not times: runs stay reproducible.
const PATIENT_FAILURES: usize = 16;
const MAX_LONG_BACKOFF: usize = 256;

/// The back-off (updates) after the `failures`-th failed re-recovery in a row, the last having
/// been `backoff`.
pub(crate) fn next_backoff(backoff: usize, failures: usize) -> usize {
    let cap = if failures > PATIENT_FAILURES { MAX_LONG_BACKOFF } else { MAX_BACKOFF };
    (2 * backoff).clamp(1, cap)
}

/// The default `tolerance`: a hundredth of the roadmap's connection radius, far below the
/// distance at which the static validation of an edge could miss anything.
pub fn default_tolerance(rm: &Roadmap) -> f64 {
    0.01 * rm.complex.radius
}

/// The online planner of one query (see the module).
pub struct Online {
    rm: Arc<Roadmap>,
    query: Arc<Query>,
    ex: Option<Executor>,
    planner: Planner,
    /// The re-recoveries' parameters (budgets; `start_time` is set per re-recovery).
    params: PlanParams,
    tolerance: f64,
    /// The last update's time: time never goes back.
    last_t: f64,
    updates: usize,
    backoff: usize,
    next_try: usize,
    failures: usize,
}

impl Online {
    /// The planners it re-recovers with, its default first.
    pub const PLANNERS: [Planner; 2] = [Planner::T2, Planner::Replan];

    /// An online planner for `query` re-recovering with `planner` (T2 or Replan) and `params`;
    /// `tolerance` (>= 0, None: `default_tolerance`) is how far from its plan the robot may be
    /// found and still be taken to follow it. It has no plan yet: see `start` and `follow`.
    pub fn new(rm: Arc<Roadmap>, query: Arc<Query>, planner: Planner, params: PlanParams, tolerance: Option<f64>) -> Result<Self> {
        let tolerance = tolerance.unwrap_or_else(|| default_tolerance(&rm));
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(CoreError::config("tolerance", short_number(tolerance), "must be a finite number >= 0"));
        }
        if !Self::PLANNERS.contains(&planner) {
            return Err(CoreError::config("planner", planner.name(), "the online planner re-recovers with t2 or replan"));
        }
        Ok(Online { rm, query, ex: None, planner, params, tolerance, last_t: f64::NEG_INFINITY, updates: 0, backoff: 0, next_try: 0, failures: 0 })
    }

    /// Plan from the query's start at time `t0` against `obstacles` with `params` (the first
    /// plan may take a larger budget than the re-recoveries) and follow it when there is one.
    pub fn start(&mut self, t0: f64, obstacles: &Obstacles, params: &PlanParams) -> Result<(Plan, f64)> {
        self.check_time(t0)?;
        // Unsmoothed: re-recovery deflects the plan in hand along roadmap edges.
        let params = PlanParams { start_time: t0, smooth: false, ..params.clone() };
        let (plan, elapsed) = self.query.plan(&self.rm, obstacles, self.planner, &params)?;
        self.follow(&plan)?;
        self.last_t = t0;
        Ok((plan, elapsed))
    }

    /// Follow `plan` (a plan of the query; a failed one leaves the planner without a plan).
    pub fn follow(&mut self, plan: &Plan) -> Result<()> {
        self.ex = if plan.strategy == Strategy::Failed { None } else { Some(Executor::new(self.rm.clone(), self.query.clone(), plan)?) };
        if let Some(ex) = &self.ex {
            self.last_t = self.last_t.max(ex.time());
        }
        Ok(())
    }

    /// The plan being followed, if any.
    pub fn executor(&self) -> Option<&Executor> {
        self.ex.as_ref()
    }

    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Has the robot arrived (its plan in hand reached the goal)?
    pub fn arrived(&self) -> bool {
        self.ex.as_ref().is_some_and(|e| e.arrived())
    }

    /// A time an update may be given: finite, not before the last update's.
    pub fn check_time(&self, t: f64) -> Result<()> {
        if !t.is_finite() {
            return Err(CoreError::config("t", short_number(t), "must be a finite time (seconds)"));
        }
        if t < self.last_t {
            return Err(CoreError::config("t", short_number(t), format!("time never goes back: the last update was at t = {}", short_number(self.last_t))));
        }
        Ok(())
    }

    /// The robot is at time `t` (>= the last update's) at configuration `q` (None: where its
    /// plan has it) and the bodies are predicted as `pred`: keep the plan or re-recover (see
    /// the module). Errors: a bad `t` or `q` (typed, naming the field).
    pub fn update(&mut self, t: f64, q: Option<&[f64]>, pred: &Predicted) -> Result<Update> {
        let t0 = Instant::now();
        self.check_time(t)?;
        if let Some(q) = q {
            self.rm.checker.space.check_config("q", q)?;
        }
        self.last_t = t;
        self.updates += 1;
        let mut u =
            Update { answer: Answer::Kept, t, conflict: None, off_plan: None, recovery: None, reason: String::new(), failure: None, check_s: 0.0, time_s: 0.0 };
        match self.ex.as_mut() {
            None => self.recover_without_plan(t, q, pred, &mut u),
            Some(ex) => {
                ex.advance(t);
                let here = ex.config();
                let off = q.map(|q| self.rm.checker.space.distance(q, &here)).filter(|&d| d > self.tolerance);
                if let (Some(q), Some(d)) = (q, off) {
                    u.off_plan = Some(d);
                    if self.updates > self.next_try {
                        self.recover(pred, &mut u, Some(q));
                    } else {
                        u.answer = Answer::Failed;
                        u.failure = Some(Failure::BackingOff);
                        u.reason = format!(
                            "the robot is {d} away from its plan; the last re-recovery failed, the next is tried in {} update(s)",
                            self.next_try + 1 - self.updates
                        );
                    }
                } else if ex.arrived() {
                    u.answer = Answer::Arrived;
                } else {
                    let c0 = Instant::now();
                    // The plan is re-recovered when the prediction itself blocks it, or when
                    // it meets a watched copy; the new plan keeps the cautious copies' margin
                    // when it can.
                    let watched = pred.watched.filter(|w| !w.bodies.is_empty());
                    u.conflict = ex.conflict(pred.bodies, pred.until).or_else(|| watched.and_then(|w| ex.conflict(w, pred.until)));
                    u.check_s = c0.elapsed().as_secs_f64();
                    if let Some(c) = u.conflict {
                        if self.updates > self.next_try {
                            self.recover(pred, &mut u, None);
                        } else {
                            u.answer = Answer::Failed;
                            u.failure = Some(Failure::BackingOff);
                            u.reason = format!(
                                "the plan meets a predicted body at t = {c}; the last re-recovery failed, the next is tried in {} update(s)",
                                self.next_try + 1 - self.updates
                            );
                        }
                    }
                }
            }
        }
        u.time_s = t0.elapsed().as_secs_f64();
        Ok(u)
    }

    /// Re-recover the robot following its plan (from where the plan has it, or from `q`):
    /// against the cautious predictions first, the predictions alone when that fails.
    fn recover(&mut self, pred: &Predicted, u: &mut Update, q: Option<&[f64]>) {
        let Some(ex) = self.ex.as_mut() else { return };
        let (planner, params) = (self.planner, &self.params);
        let t = u.t;
        let mut attempt = |obstacles: &Obstacles| match q {
            Some(q) => ex.recover_at(q, t, obstacles, planner, params),
            None => ex.recover(obstacles, planner, params),
        };
        let mut r = attempt(pred.cautious.unwrap_or(pred.bodies));
        if r.strategy == Strategy::Failed && pred.cautious.is_some() {
            r = attempt(pred.bodies).after(&r);
        }
        self.record(r, u);
    }

    /// No plan in hand (the first failed, or none was made): plan from the robot's state, the
    /// query's start by default (all of Algorithm 1 from there), else joined where it is.
    fn recover_without_plan(&mut self, t: f64, q: Option<&[f64]>, pred: &Predicted, u: &mut Update) {
        if self.updates <= self.next_try {
            u.answer = Answer::Failed;
            u.failure = Some(Failure::BackingOff);
            u.reason = format!("no plan; the last attempt failed, the next is tried in {} update(s)", self.next_try + 1 - self.updates);
            return;
        }
        let start = &self.query.ov.start;
        let at_start = q.is_none_or(|q| self.rm.checker.space.distance(q, start) <= self.tolerance);
        let attempt = |obstacles: &Obstacles| -> (Option<Executor>, Recovery) {
            if at_start {
                self.plan_from_start(t, obstacles)
            } else {
                Executor::recovered_at(self.rm.clone(), self.query.clone(), q.unwrap_or(start), t, obstacles, self.planner, &self.params)
            }
        };
        let (mut ex, mut r) = attempt(pred.cautious.unwrap_or(pred.bodies));
        if ex.is_none() && pred.cautious.is_some() {
            let first = r;
            (ex, r) = attempt(pred.bodies);
            r = r.after(&first);
        }
        if ex.is_some() {
            self.ex = ex;
        }
        self.record(r, u);
    }

    /// Algorithm 1 from the query's start at time t, within the re-recovery budgets.
    fn plan_from_start(&self, t: f64, obstacles: &Obstacles) -> (Option<Executor>, Recovery) {
        let params = PlanParams { start_time: t, smooth: false, ..self.params.clone() };
        let c0 = Instant::now();
        let plan = match self.query.plan(&self.rm, obstacles, self.planner, &params) {
            Ok((p, _)) => p,
            Err(e) => Plan::failed(Failure::Error, e.to_string()),
        };
        let ex = if plan.strategy == Strategy::Failed { None } else { Executor::new(self.rm.clone(), self.query.clone(), &plan).ok() };
        let arrival = ex.as_ref().map_or(f64::NAN, |e| e.arrival());
        let source =
            if ex.is_some() { plan.original.map_or(super::resume::Source::Search, super::resume::Source::Diverse) } else { super::resume::Source::None };
        let r = Recovery {
            t,
            strategy: plan.strategy,
            source,
            reason: plan.reason.clone(),
            failure: plan.failure.clone(),
            time_s: c0.elapsed().as_secs_f64(),
            checks: plan.checks,
            arrival,
            tried: plan.tried.len(),
        };
        (ex, r)
    }

    /// Count a re-recovery's outcome (the back-off) and report it.
    fn record(&mut self, r: Recovery, u: &mut Update) {
        if r.strategy == Strategy::Failed {
            self.failures += 1;
            self.backoff = next_backoff(self.backoff, self.failures);
            self.next_try = self.updates + self.backoff - 1;
            u.answer = Answer::Failed;
            u.reason = r.reason.clone();
            u.failure = r.failure.clone();
        } else {
            (self.backoff, self.failures) = (0, 0);
            u.answer = Answer::Recovered;
        }
        u.recovery = Some(r);
    }

    /// Follow the plan in hand up to time t without an update (a simulated robot between two
    /// control periods).
    pub fn advance(&mut self, t: f64) {
        if let Some(ex) = self.ex.as_mut() {
            ex.advance(t);
        }
    }

    /// The rest of the plan in hand from the last update's time (see `Executor::remainder`).
    pub fn remainder(&self) -> Option<(TimedPath, Vec<i64>)> {
        self.ex.as_ref().map(|e| e.remainder())
    }
}

/// The default `margin` of the online planner's predictions: 0.2 s, two periods of a 10 Hz
/// control loop (a body may be that far off its prediction before the next update).
pub const DEFAULT_MARGIN: f64 = 0.2;

/// The predictions an update is given, as it answers them: every body known only up to
/// t + `horizon` (when given: the planners ignore it after), and, with a `margin` > 0, the
/// cautious set (`margin_copies`). Errors name `horizon` or `margin`.
pub fn prepare_predictions(given: &Obstacles, t: f64, horizon: Option<f64>, margin: f64) -> Result<(Obstacles, Option<Obstacles>)> {
    check_prediction_params(horizon, margin)?;
    let bodies = given.bodies.iter().map(|b| {
        let until = horizon.map_or(b.until, |h| b.until.min(t + h));
        b.clone().known_until(until)
    });
    let predicted = Obstacles { bodies: bodies.collect() };
    let cautious = if margin > 0.0 { Some(margin_copies(&predicted, t, margin)?) } else { None };
    Ok((predicted, cautious))
}

/// How an update takes its predictions: known up to `horizon` seconds ahead (> 0 when
/// given), each also `margin` seconds late and early (>= 0).
pub fn check_prediction_params(horizon: Option<f64>, margin: f64) -> Result<()> {
    if let Some(h) = horizon {
        crate::error::require_positive("horizon", h)?;
    }
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(CoreError::config("margin", short_number(margin), "must be a finite number >= 0 (seconds)"));
    }
    Ok(())
}

/// The times of two observations and a prediction's horizon: `t` a finite time, `dt` and
/// `horizon` finite numbers > 0 (ObstacleError naming the one at fault).
pub fn check_observation_times(t: f64, dt: f64, horizon: f64) -> Result<()> {
    if !t.is_finite() {
        return Err(CoreError::obstacle("t", short_number(t), "must be a finite time"));
    }
    for (name, v) in [("dt", dt), ("horizon", horizon)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(CoreError::obstacle(name, short_number(v), "must be a finite number > 0"));
        }
    }
    Ok(())
}

/// Body `g` predicted from two observations, `c_last` then `c` `dt` seconds later at time t:
/// the velocity between them held for `horizon` seconds (angles by their shortest turn),
/// known over those seconds only.
pub fn constant_velocity(g: &MovingBody, c_last: &[f64], c: &[f64], dt: f64, t: f64, horizon: f64) -> Result<MovingBody> {
    check_observation_times(t, dt, horizon)?;
    let space = &g.space;
    let rate: Vec<f64> = (0..c.len()).map(|k| space.diff(k, c_last[k], c[k]) / dt).collect();
    // Said of the argument at fault, not of the prediction it would make.
    if t + horizon <= t {
        return Err(CoreError::obstacle(
            "horizon",
            short_number(horizon),
            format!("is lost in the rounding of t = {t} (t + horizon == t): give a longer horizon"),
        ));
    }
    if let Some(k) = rate.iter().position(|r| !r.is_finite()) {
        return Err(CoreError::obstacle(
            "dt",
            short_number(dt),
            format!("gives body '{}' a velocity that is not a finite number (DOF {k}): give the seconds between the two observations", g.name),
        ));
    }
    if let Some(k) = (0..c.len()).find(|&k| !(c[k] + rate[k] * horizon).is_finite()) {
        return Err(CoreError::obstacle(
            "horizon",
            short_number(horizon),
            format!("predicts body '{}' at a position that is not a finite number (DOF {k}): give a shorter horizon", g.name),
        ));
    }
    // Waypoints a quarter turn apart at most: the trajectory turns the short way between two,
    // so a body spinning more than half a turn over the horizon keeps its sense of rotation.
    let turn = rate.iter().map(|r| (r * horizon).abs()).fold(0.0, f64::max);
    let pieces = ((turn / std::f64::consts::FRAC_PI_2).ceil() as usize).clamp(1, MAX_PREDICTION_PIECES);
    // The body's own limit on a segment (`MovingBody::new`), said of the horizon that makes it.
    let end: Vec<f64> = (0..c.len()).map(|k| c[k] + rate[k] * horizon).collect();
    let steps = (0..c.len()).map(|k| (end[k] - c[k]).abs() / space.resolution[k]).fold(0.0, f64::max);
    let limit = crate::limits::Limits::default().max_steps_per_edge;
    if steps / pieces as f64 > limit as f64 {
        return Err(CoreError::obstacle(
            "horizon",
            short_number(horizon),
            format!("carries body '{}' {} resolution steps at its velocity, too far to check: give a shorter horizon", g.name, short_number(steps)),
        ));
    }
    let mut configs = Vec::with_capacity((pieces + 1) * c.len());
    let mut times = Vec::with_capacity(pieces + 1);
    for j in 0..=pieces {
        let tau = horizon * (j as f64 / pieces as f64);
        configs.extend(c.iter().zip(&rate).map(|(x, r)| x + r * tau));
        times.push(t + tau);
    }
    copy_of(g, configs, times, t + horizon, "prediction of")
}

/// A constant-velocity prediction has at most this many pieces (a body spinning faster than
/// 16 turns over the horizon is predicted turning the short way between some of them).
const MAX_PREDICTION_PIECES: usize = 64;

/// Each predicted body `margin` seconds late and `margin` seconds early, from where it is
/// predicted at time `t` (`shifted`): the copies a plan keeps clear of so that a body a little
/// off its prediction until the next update does not meet it (for held predictions; a body on
/// a repeating trajectory gets none). With the bodies themselves.
pub fn margin_copies(predicted: &Obstacles, t: f64, margin: f64) -> Result<Obstacles> {
    let mut bodies = Vec::with_capacity(3 * predicted.bodies.len());
    for p in &predicted.bodies {
        // A repeating trajectory has no "a little late or early" copy as timed waypoints;
        // predictions are held (a tracker's are): only those get copies.
        if p.traj.repeat == Repeat::Hold {
            bodies.extend(shifted(p, t, margin)?);
        }
        bodies.push(p.clone());
    }
    Ok(Obstacles { bodies })
}

/// A predicted body `margin` seconds late and `margin` seconds early: both start where the
/// body is predicted at time t; the late one stands there `margin` seconds, then follows the
/// prediction that much later; the early one heads straight for the first waypoint the
/// prediction passes after t + margin and passes every later one `margin` seconds early.
pub(crate) fn shifted(p: &MovingBody, t: f64, margin: f64) -> Result<[MovingBody; 2]> {
    let tr = &p.traj;
    let mut c = vec![0.0; p.model.dof()];
    tr.config_at(&p.space, t, &mut c);
    let (mut late_q, mut late_t) = (c.clone(), vec![t]);
    let (mut early_q, mut early_t) = (c.clone(), vec![t]);
    for k in 0..tr.num_waypoints() {
        let tk = tr.times[k];
        if tk + margin > *late_t.last().unwrap() + 1e-9 {
            late_q.extend_from_slice(tr.waypoint(k));
            late_t.push(tk + margin);
        }
        if tk - margin > *early_t.last().unwrap() + 1e-9 {
            early_q.extend_from_slice(tr.waypoint(k));
            early_t.push(tk - margin);
        }
    }
    Ok([copy_of(p, late_q, late_t, p.until + margin, "late copy of")?, copy_of(p, early_q, early_t, p.until, "early copy of")?])
}

/// Body `g` (its model and space) on the waypoints `configs` at `times`, held at the last,
/// known up to `until`: predictions and their copies.
pub(crate) fn copy_of(g: &MovingBody, configs: Vec<f64>, times: Vec<f64>, until: f64, what: &str) -> Result<MovingBody> {
    let traj = Trajectory::new(g.model.dof(), configs, times, Repeat::Hold, &format!("{what} '{}'", g.name))?;
    Ok(MovingBody::new(g.name.clone(), g.model.clone(), g.space.clone(), traj)?.known_until(until))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::tests::{planar_box, random_body, roadmap};
    use crate::rng::Rng;
    use crate::topology::diverse::DiverseParams;

    /// Queries on the walled room among random bodies, each with an online planner holding
    /// its first plan (made against no body).
    fn planners(seed: u64, queries: usize) -> Vec<(Arc<Roadmap>, Online, Obstacles)> {
        let mut rng = Rng::new(seed, 11);
        let rm = Arc::new(roadmap(planar_box(0.5, 0.25), 600, seed));
        let n = rm.complex.num_vertices();
        let mut out = Vec::new();
        while out.len() < queries {
            let (start, goal) = (rm.complex.vertex(rng.below(n)).to_vec(), rm.complex.vertex(rng.below(n)).to_vec());
            let q = Arc::new(Query::prepare(&rm, &start, &goal, &DiverseParams::new(4)).unwrap());
            let bodies = Obstacles { bodies: (0..4).map(|i| random_body(&rm, &mut rng, format!("b{i}"))).collect() };
            let mut online = Online::new(rm.clone(), q, Planner::T2, waiting(), None).unwrap();
            let (plan, _) = online.start(0.0, &Obstacles::default(), &waiting()).unwrap();
            if plan.strategy != Strategy::Failed && plan.nodes.len() > 2 {
                out.push((rm.clone(), online, bodies));
            }
        }
        out
    }

    fn waiting() -> PlanParams {
        PlanParams { wait: true, max_checks: 200_000, ..Default::default() }
    }

    fn predicted(o: &Obstacles) -> Predicted<'_> {
        Predicted { bodies: o, cautious: None, watched: None, until: f64::INFINITY }
    }

    /// The rest of the plan in hand starts where the robot is, when it is there, and is valid
    /// against `obstacles`.
    fn assert_valid_from(rm: &Roadmap, online: &Online, q: &[f64], t: f64, obstacles: &Obstacles) {
        let (rest, ids) = online.remainder().unwrap();
        assert_eq!(rest.len(), ids.len());
        assert!((rest.start_time() - t).abs() < 1e-9, "starts at {} not {t}", rest.start_time());
        assert!(rm.checker.space.distance(rest.waypoint(0), q) < 1e-9);
        let mut s = obstacles.scratch(&rm.checker);
        assert_eq!(obstacles.first_conflict(&rm.checker, &rest, &mut s), None, "an online answer that was not validated");
    }

    /// With no body the plan is kept at every update, and the robot arrives.
    #[test]
    fn a_free_plan_is_kept_until_arrival() {
        for (_, mut online, _) in planners(1, 3) {
            let none = Obstacles::default();
            let arrival = online.executor().unwrap().arrival();
            let mut t = 0.0;
            loop {
                let u = online.update(t, None, &predicted(&none)).unwrap();
                if u.answer == Answer::Arrived {
                    break;
                }
                assert_eq!(u.answer, Answer::Kept, "{u:?}");
                assert!(u.recovery.is_none());
                t += 0.25;
                assert!(t < arrival + 1.0, "never arrived");
            }
        }
    }

    /// Bodies that block the plan in hand make it re-recovered from the robot's state, in the
    /// middle of its motion; the new plan is valid against them and adopted.
    #[test]
    fn a_blocked_plan_is_re_recovered_from_the_state() {
        let mut rng = Rng::new(2, 5);
        let (mut recovered, mut updates) = (0, 0);
        for (rm, mut online, bodies) in planners(3, 8) {
            let t = rng.range(0.0, 0.9 * online.executor().unwrap().arrival());
            online.advance(t);
            let q = online.executor().unwrap().config();
            let u = online.update(t, Some(&q), &predicted(&bodies)).unwrap();
            updates += 1;
            match u.answer {
                Answer::Kept => assert!(u.conflict.is_none()),
                Answer::Recovered => {
                    recovered += 1;
                    assert!(u.conflict.is_some());
                    assert_valid_from(&rm, &online, &q, t, &bodies);
                }
                Answer::Failed => assert!(u.recovery.is_some() && !u.reason.is_empty()),
                Answer::Arrived => panic!("not at the goal yet"),
            }
            if u.answer != Answer::Failed {
                assert_valid_from(&rm, &online, &q, t, &bodies);
            }
        }
        assert!(updates == 8 && recovered >= 2, "{recovered} of {updates}");
    }

    /// A robot found away from its plan (at another free configuration) is joined to the
    /// roadmap there: the new plan starts where it is and is valid.
    #[test]
    fn a_robot_off_its_plan_is_joined_where_it_is() {
        let mut rng = Rng::new(4, 1);
        let mut joined = 0;
        for (rm, mut online, bodies) in planners(5, 6) {
            let here = online.executor().unwrap().config();
            // A free configuration a little away from the plan.
            let mut q = here.clone();
            let mut s = rm.checker.scratch();
            for _ in 0..100 {
                q = here.iter().map(|x| x + rng.range(-0.3, 0.3)).collect();
                if rm.checker.space.check_config("q", &q).is_ok() && rm.checker.is_valid(&q, &mut s) && rm.checker.motion_valid(&here, &q, false, &mut s) {
                    break;
                }
            }
            let u = online.update(0.0, Some(&q), &predicted(&bodies)).unwrap();
            assert!(u.off_plan.is_some_and(|d| d > online.tolerance()), "{u:?}");
            if u.answer == Answer::Recovered {
                joined += 1;
                assert_valid_from(&rm, &online, &q, 0.0, &bodies);
            }
        }
        assert!(joined >= 3, "{joined}");
    }

    /// A roadmap that vouches for none of its edges (as one read from a file does) has the
    /// roadmap edges of every plan a robot adopts validated first.
    #[test]
    fn adopted_plans_have_their_edges_validated() {
        let mut rm = roadmap(planar_box(0.5, 0.25), 400, 21);
        rm.verified = crate::roadmap::EdgeProof::none();
        let rm = Arc::new(rm);
        let n = rm.complex.num_vertices();
        let mut rng = Rng::new(21, 1);
        let mut adopted = 0;
        for _ in 0..10 {
            let (start, goal) = (rm.complex.vertex(rng.below(n)).to_vec(), rm.complex.vertex(rng.below(n)).to_vec());
            let q = Arc::new(Query::prepare(&rm, &start, &goal, &DiverseParams::new(4)).unwrap());
            let mut online = Online::new(rm.clone(), q, Planner::T2, waiting(), None).unwrap();
            let (plan, _) = online.start(0.0, &Obstacles::default(), &waiting()).unwrap();
            let inner: Vec<(u32, u32)> = plan.nodes.windows(2).filter(|w| (w[0] as usize) < n && (w[1] as usize) < n).map(|w| (w[0], w[1])).collect();
            if plan.strategy != Strategy::Failed && !inner.is_empty() {
                adopted += 1;
                assert!(inner.iter().all(|&(u, v)| rm.verified.has_checked(u, v)), "the plan's edges were not validated");
            }
        }
        assert!(adopted >= 3, "{adopted}");
    }

    /// A robot that lags its plan, found off it after the plan's arrival time, gets a plan
    /// that leaves where it is at the time it is there (not at the plan's clock).
    #[test]
    fn a_lagging_robot_is_planned_for_at_its_own_time() {
        let mut planned = 0;
        for (rm, mut online, bodies) in planners(9, 4) {
            let arrival = online.executor().unwrap().arrival();
            let mut behind = vec![0.0; 3];
            online.executor().unwrap().plan().config_at(&rm.checker.space, arrival - 1.0, &mut behind);
            let t = arrival + 1.0;
            let u = online.update(t, Some(&behind), &predicted(&bodies)).unwrap();
            assert!(u.off_plan.is_some(), "{u:?}");
            if u.answer == Answer::Recovered {
                planned += 1;
                assert_valid_from(&rm, &online, &behind, t, &bodies);
            }
        }
        assert!(planned >= 2, "{planned}");
    }

    /// A body seen spinning keeps spinning the same way over the whole horizon, even past a
    /// half turn (the prediction's waypoints are at most a quarter turn apart).
    #[test]
    fn a_spinning_body_is_predicted_turning_on() {
        let (rm, _, bodies) = planners(8, 1).pop().unwrap();
        let _ = rm;
        let b = &bodies.bodies[0];
        let (before, now) = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.2]); // 2 rad/s about z
        let p = constant_velocity(b, &before, &now, 0.1, 5.0, 2.0).unwrap();
        let mut q = vec![0.0; 3];
        for (tau, turned) in [(0.5, 1.0), (1.0, 2.0), (1.5, 3.0)] {
            p.traj.config_at(&p.space, 5.0 + tau, &mut q);
            let want = 0.2 + turned;
            assert!(b.space.distance(&q, &[0.0, 0.0, want]) < 1e-9, "at +{tau} s: {q:?}, want yaw {want} (mod 2 pi)");
        }
    }

    /// Without a plan in hand (the first one failed: the start was hit) an update plans from
    /// the start at its time.
    #[test]
    fn without_a_plan_an_update_plans_from_the_start() {
        let (rm, online, bodies) = planners(6, 1).pop().unwrap();
        let query = online.query.clone();
        let mut fresh = Online::new(rm.clone(), query.clone(), Planner::T2, waiting(), None).unwrap();
        let failed = Plan::failed(Failure::NoPath, "the start was hit");
        fresh.follow(&failed).unwrap();
        assert!(fresh.executor().is_none());
        let u = fresh.update(1.5, None, &predicted(&bodies)).unwrap();
        if u.answer == Answer::Recovered {
            assert_valid_from(&rm, &fresh, &query.ov.start, 1.5, &bodies);
        } else {
            assert_eq!(u.answer, Answer::Failed);
        }
    }

    /// Times that go back and configurations of the wrong size or outside the bounds are typed
    /// errors naming the field.
    #[test]
    fn bad_updates_are_typed_errors() {
        let (_, mut online, bodies) = planners(7, 1).pop().unwrap();
        online.update(1.0, None, &predicted(&bodies)).unwrap();
        assert_eq!(online.update(0.5, None, &predicted(&bodies)).unwrap_err().field, "t");
        assert_eq!(online.update(f64::NAN, None, &predicted(&bodies)).unwrap_err().field, "t");
        assert_eq!(online.update(1.0, Some(&[0.0]), &predicted(&bodies)).unwrap_err().field, "q");
        assert_eq!(online.update(1.0, Some(&[1e9, 0.0, 0.0]), &predicted(&bodies)).unwrap_err().field, "q[0]");
    }

    /// The margin copies: each held body, one late and one early, both starting where the body
    /// is predicted at t; bodies on repeating trajectories get none.
    #[test]
    fn margin_copies_start_where_the_body_is() {
        let (_, _, mut bodies) = planners(8, 1).pop().unwrap();
        for b in &mut bodies.bodies {
            let traj = Trajectory::new(3, b.traj.configs.clone(), b.traj.times.clone(), Repeat::Hold, "b").unwrap();
            *b = MovingBody::new(b.name.clone(), b.model.clone(), b.space.clone(), traj).unwrap();
        }
        let copies = margin_copies(&bodies, 2.0, 0.3).unwrap();
        assert_eq!(copies.bodies.len(), 3 * bodies.bodies.len());
        for (i, b) in bodies.bodies.iter().enumerate() {
            let mut at = vec![0.0; 3];
            b.traj.config_at(&b.space, 2.0, &mut at);
            for c in &copies.bodies[3 * i..3 * i + 2] {
                let mut x = vec![0.0; 3];
                c.traj.config_at(&c.space, 2.0, &mut x);
                assert!(b.space.distance(&x, &at) < 1e-9);
            }
        }
        let looping = Obstacles {
            bodies: bodies
                .bodies
                .iter()
                .map(|b| {
                    let traj = Trajectory::new(3, b.traj.configs.clone(), b.traj.times.clone(), Repeat::Loop, "b").unwrap();
                    MovingBody::new(b.name.clone(), b.model.clone(), b.space.clone(), traj).unwrap()
                })
                .collect(),
        };
        assert_eq!(margin_copies(&looping, 2.0, 0.3).unwrap().bodies.len(), looping.bodies.len());
    }

    /// The back-off: 1, 2, 4, 8, 8, ... updates, then doubling up to 256 once the robot has
    /// failed `PATIENT_FAILURES` times in a row.
    #[test]
    fn back_off_grows_when_blocked_for_long() {
        let mut b = 0;
        let seq: Vec<usize> = (1..=24)
            .map(|f| {
                b = next_backoff(b, f);
                b
            })
            .collect();
        assert_eq!(&seq[..5], &[1, 2, 4, 8, 8]);
        assert!(seq[..PATIENT_FAILURES].iter().all(|&x| x <= MAX_BACKOFF));
        assert_eq!(&seq[PATIENT_FAILURES..PATIENT_FAILURES + 6], &[16, 32, 64, 128, 256, 256]);
    }
}
