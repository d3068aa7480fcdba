//! The closed loop, entirely in the core: every control period the robot observes the true
//! bodies, predicts them (`Predictor`), checks the rest of its plan against the prediction and
//! re-recovers from where it is when it is no longer valid (`Replanning`). The executed motion
//! is then checked against the true bodies (`contacts`).

use super::online::{constant_velocity, copy_of, shifted, Online, Predicted};
use super::{contacts, Recovery};
use crate::collision::Checker;
use crate::error::{CoreError, Result};
use crate::planning::query::Query;
use crate::planning::{Plan, PlanParams, Planner};
use crate::roadmap::Roadmap;
use crate::spacetime::deviate::deviate;
use crate::spacetime::intervals::StandingMemo;
use crate::spacetime::{MovingBody, Obstacles};
use std::sync::Arc;

use super::timed::{Contact, TimedPath};

/// How the robot predicts a body from what it sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Predictor {
    /// The given trajectory re-timed from the observed configuration (`MovingBody::retimed`),
    /// its phase tracked from one observation to the next.
    Retimed,
    /// The velocity between the last two observations, held over the horizon.
    ConstantVelocity,
}

impl Predictor {
    pub const ALL: [Predictor; 2] = [Predictor::Retimed, Predictor::ConstantVelocity];
    pub fn name(self) -> &'static str {
        match self {
            Predictor::Retimed => "retimed",
            Predictor::ConstantVelocity => "constant-velocity",
        }
    }
    pub fn parse(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| CoreError::config("predictor", s, format!("must be one of {}", Self::ALL.map(|p| p.name()).join(", "))))
    }
    /// How far ahead it predicts by default (seconds): a re-timed trajectory is good for long,
    /// a constant velocity for a moment.
    pub fn default_horizon(self) -> f64 {
        match self {
            Predictor::Retimed => 60.0,
            Predictor::ConstantVelocity => 2.0,
        }
    }
}

/// What the robot does when the rest of its plan stops being valid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Replanning {
    /// Re-recovery: Algorithms 1 and 2 from the current state, then the fallback.
    T2,
    /// The space-time search (SIPP with waiting) from scratch, from the current state.
    Replan,
    /// Nothing: the plan made at the start is followed whatever happens.
    None,
}

impl Replanning {
    pub const ALL: [Replanning; 3] = [Replanning::T2, Replanning::Replan, Replanning::None];
    pub fn name(self) -> &'static str {
        match self {
            Replanning::T2 => "t2",
            Replanning::Replan => "replan",
            Replanning::None => "none",
        }
    }
    pub fn parse(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| CoreError::config("strategy", s, format!("must be one of {}", Self::ALL.map(|p| p.name()).join(", "))))
    }
    /// The planner of the first plan and of every re-recovery.
    pub fn planner(self) -> Planner {
        match self {
            Replanning::Replan => Planner::Replan,
            _ => Planner::T2,
        }
    }
}

/// The loop's settings.
#[derive(Clone, Debug)]
pub struct ExecParams {
    /// Seconds between two observations (and checks of the plan).
    pub control_period: f64,
    /// How far ahead bodies are predicted (None: the predictor's default).
    pub horizon: Option<f64>,
    pub predictor: Predictor,
    pub replanning: Replanning,
    /// The loop gives up (failure) when the robot has not arrived by then (None: ten times
    /// the first plan's arrival plus 60 s).
    pub max_time: Option<f64>,
    /// Seconds a body may be late or early on its prediction before the next observation: a
    /// re-recovery plans against each predicted body and two copies of it, one `margin` seconds
    /// behind and one ahead (both start where the body is seen), and against the prediction
    /// alone when that fails. None: twice the control period; 0: no copies.
    pub margin: Option<f64>,
    /// The search budget of a re-recovery (`PlanParams::max_expansions` of its deflections and
    /// fallback): a re-recovery must answer within about a control period, the first plan may
    /// take its time.
    pub recovery_expansions: usize,
    /// The collision checks one re-recovery attempt may make before it gives up
    /// (`PlanParams::max_checks`): the expansion budget does not bound an edge's validations
    /// against many bodies (on Tabletop a failing attempt took 30 s within its expansions).
    pub recovery_checks: u64,
}

/// Default `ExecParams::recovery_expansions`.
pub const RECOVERY_EXPANSIONS: usize = 20_000;
/// Default `ExecParams::recovery_checks` (about 1.5 s of checks against Tabletop's 54
/// predicted bodies with their copies; far above what a 2D re-recovery makes).
pub const RECOVERY_CHECKS: u64 = 1_000_000;
impl Default for ExecParams {
    fn default() -> Self {
        ExecParams {
            control_period: 0.1,
            horizon: None,
            predictor: Predictor::Retimed,
            replanning: Replanning::T2,
            max_time: None,
            margin: None,
            recovery_expansions: RECOVERY_EXPANSIONS,
            recovery_checks: RECOVERY_CHECKS,
        }
    }
}

impl ExecParams {
    pub fn check(&self) -> Result<()> {
        crate::error::require_positive("control_period", self.control_period)?;
        if let Some(h) = self.horizon {
            crate::error::require_positive("horizon", h)?;
        }
        if let Some(m) = self.max_time {
            crate::error::require_positive("max_time", m)?;
        }
        if self.recovery_expansions == 0 {
            return Err(CoreError::config("recovery_expansions", 0, "must be > 0"));
        }
        if self.recovery_checks == 0 {
            return Err(CoreError::config("recovery_checks", 0, "must be > 0"));
        }
        if let Some(m) = self.margin {
            if !(m.is_finite() && m >= 0.0) {
                return Err(CoreError::config("margin", crate::error::short_number(m), "must be a finite number >= 0"));
            }
        }
        Ok(())
    }
    pub fn margin(&self) -> f64 {
        self.margin.unwrap_or(2.0 * self.control_period)
    }
    pub fn horizon(&self) -> f64 {
        self.horizon.unwrap_or(self.predictor.default_horizon())
    }
}

/// The true bodies: every body of `given` deviating from its trajectory by `deviation`
/// (`spacetime::deviate`), over world times [0, until]; detours stay clear of the roadmap's
/// static scene.
pub fn deviated(rm: &Roadmap, given: &Obstacles, deviation: f64, seed: u64, until: f64) -> Result<Obstacles> {
    let mut bodies = Vec::with_capacity(given.bodies.len());
    for (i, b) in given.bodies.iter().enumerate() {
        let checker = Checker::new(rm.checker.world.clone(), b.model.clone(), b.space.clone());
        let traj = deviate(b, i as u64, &checker, deviation, seed, until)?;
        bodies.push(MovingBody::new(b.name.clone(), b.model.clone(), b.space.clone(), traj)?);
    }
    Ok(Obstacles { bodies })
}

/// The robot's predictions of the bodies: what it saw last of each.
struct Predictions<'a> {
    given: &'a Obstacles,
    truth: &'a Obstacles,
    kind: Predictor,
    horizon: f64,
    period: f64,
    margin: f64,
    /// Per body: the last observation (time, configuration) and phase.
    last: Vec<(f64, Vec<f64>, f64)>,
}

impl<'a> Predictions<'a> {
    fn new(given: &'a Obstacles, truth: &'a Obstacles, kind: Predictor, horizon: f64, period: f64, margin: f64) -> Self {
        // Before it starts, the robot has seen each body one period earlier (its sensors run
        // before it moves): a first velocity for the constant-velocity predictor.
        let last = truth.bodies.iter().map(|b| (-period, observe(b, -period), -period)).collect();
        Predictions { given, truth, kind, horizon, period, margin, last }
    }

    /// The bodies as predicted from their observation at time t: with their late and early
    /// copies and their drifting ones (when there is a margin), alone, and the copies that
    /// also trigger a re-recovery when the plan meets them (`Watched`).
    fn at(&mut self, t: f64) -> Result<(Option<Obstacles>, Obstacles, Obstacles)> {
        let mut bodies = Vec::with_capacity(self.truth.bodies.len());
        let mut with_margin = Vec::new();
        let mut drift = Vec::new();
        let mut standing = Vec::new();
        for (i, b) in self.truth.bodies.iter().enumerate() {
            let c = observe(b, t);
            let g = &self.given.bodies[i];
            let (t_last, phase_last) = (self.last[i].0, self.last[i].2);
            let c_last = self.last[i].1.clone();
            let p = match self.kind {
                Predictor::Retimed => {
                    // A body moves on along its trajectory: its phase is searched from the last
                    // one, up to twice the time elapsed (and a period) ahead.
                    let dt = (t - t_last).max(0.0);
                    // On schedule (the trajectory is where it was seen at the phase the time
                    // elapsed predicts) the phase is that one: a body standing still by its
                    // trajectory (before it starts, at a hold) is not taken for a late one.
                    let expected = phase_last + dt;
                    let mut q = vec![0.0; c.len()];
                    g.traj.config_at(&g.space, expected, &mut q);
                    let on_schedule = g.space.distance(&q, &c) <= 1e-9;
                    let (phase, off) = if on_schedule { (expected, 0.0) } else { g.phase(&c, phase_last, phase_last + 2.0 * dt + self.period) };
                    self.last[i].2 = phase;
                    if !on_schedule && self.margin > 0.0 {
                        standing.push(stands(g, &c, t, self.margin)?);
                    }
                    if off > OFF_TRACK && self.margin > 0.0 && dt > 0.0 {
                        drift.push(drifting(g, &c_last, &c, dt, t, DRIFT_MARGINS * self.margin)?);
                    }
                    g.retimed(&c, t, phase, t + self.horizon)?
                }
                Predictor::ConstantVelocity => constant_velocity(g, &c_last, &c, t - t_last, t, self.horizon)?,
            };
            self.last[i].0 = t;
            self.last[i].1 = c;
            if self.margin > 0.0 {
                with_margin.extend(shifted(&p, t, self.margin)?);
                with_margin.push(p.clone());
            }
            bodies.push(p);
        }
        let with_margin = (self.margin > 0.0).then(|| Obstacles { bodies: with_margin.into_iter().chain(drift.iter().cloned()).collect() });
        Ok((with_margin, Obstacles { bodies }, Obstacles { bodies: drift.into_iter().chain(standing).collect() }))
    }
}

/// A body seen off its schedule (late, paused, early) may stay where it is seen: the re-timed
/// prediction has it leave at once, so a plan that enters where it stands within `margin`
/// seconds is re-recovered (the late copy, which stands there that long, is what the new plan
/// avoids). Known only over those seconds.
fn stands(g: &MovingBody, c: &[f64], t: f64, margin: f64) -> Result<MovingBody> {
    copy_of(g, [c, c].concat(), vec![t, t + margin], t + margin, "standing copy of")
}

/// A body seen this far (configuration-space distance) from every point of its trajectory is
/// off its track (a detour): the re-timed prediction, which heads back to the track, is then
/// doubled by a drifting copy.
const OFF_TRACK: f64 = 1e-6;
/// A drifting copy is predicted over this many margins.
const DRIFT_MARGINS: f64 = 5.0;

/// A body seen off its track, predicted to drift on at the velocity between its last two
/// observations (`c_last`, `dt` seconds before, and `c` at time t) for `horizon` seconds, and
/// unknown after: the re-timed prediction heads straight back to the track, while a body on a
/// detour goes on sideways for a while, which a time margin does not cover.
fn drifting(g: &MovingBody, c_last: &[f64], c: &[f64], dt: f64, t: f64, horizon: f64) -> Result<MovingBody> {
    let space = &g.space;
    let end: Vec<f64> = (0..c.len()).map(|k| (c[k] + space.diff(k, c_last[k], c[k]) / dt * horizon).clamp(space.lower[k], space.upper[k])).collect();
    copy_of(g, [c.to_vec(), end].concat(), vec![t, t + horizon], t + horizon, "drifting copy of")
}

fn observe(b: &MovingBody, t: f64) -> Vec<f64> {
    let mut c = vec![0.0; b.model.dof()];
    b.traj.config_at(&b.space, t.max(0.0), &mut c);
    c
}

/// What an execution did.
pub struct Outcome {
    /// Arrived at the goal without touching a true body.
    pub success: bool,
    pub arrived: bool,
    pub reason: String,
    /// The first plan (made against the given trajectories).
    pub initial: Plan,
    pub initial_time_s: f64,
    pub executed: TimedPath,
    pub recoveries: Vec<Recovery>,
    /// Contacts of the executed motion with the true bodies.
    pub contacts: Vec<Contact>,
    /// When the robot reached the goal (NaN if it did not).
    pub arrival: f64,
    /// Control periods run.
    pub steps: usize,
    /// Seconds spent checking the rest of the plan against the predictions.
    pub check_time_s: f64,
}

/// Execute the query's plan in closed loop: the robot plans once against the `given`
/// trajectories with the strategy's planner, then follows the plan among the `truth` bodies
/// (the same bodies, deviating), re-recovering as `ep` says.
pub fn execute(rm: &Arc<Roadmap>, query: &Arc<Query>, given: &Obstacles, truth: &Obstacles, params: &PlanParams, ep: &ExecParams) -> Result<Outcome> {
    ep.check()?;
    if given.bodies.len() != truth.bodies.len() {
        return Err(CoreError::obstacle("truth", truth.bodies.len(), format!("the true bodies must be the {} given ones", given.bodies.len())));
    }
    let planner = ep.replanning.planner();
    // Unsmoothed: re-recovery deflects the plan in hand along roadmap edges.
    let params = &PlanParams { smooth: false, ..params.clone() };
    let (initial, initial_time_s) = query.plan(rm, given, planner, params)?;
    let wait_dt = rm.complex.radius / params.speed / 8.0;
    let fail = |reason: String, initial: Plan| Outcome {
        success: false,
        arrived: false,
        reason,
        initial,
        initial_time_s,
        executed: TimedPath::default(),
        recoveries: vec![],
        contacts: vec![],
        arrival: f64::NAN,
        steps: 0,
        check_time_s: 0.0,
    };
    if initial.strategy == crate::planning::Strategy::Failed {
        let why = format!("no first plan: {}", initial.reason);
        return Ok(fail(why, initial));
    }
    // Re-recoveries meet the same vertices and the same predicted segments period after
    // period: what one finds of them, the next reuses.
    let memo = Arc::new(StandingMemo::new(rm.clone()));
    let recovery_params = PlanParams { max_expansions: ep.recovery_expansions, max_checks: ep.recovery_checks, standing_memo: Some(memo), ..params.clone() };
    let mut online = Online::new(rm.clone(), query.clone(), planner, recovery_params, None)?;
    online.follow(&initial)?;
    let max_time = ep.max_time.unwrap_or(10.0 * online.executor().map_or(0.0, |e| e.arrival()) + 60.0);
    let horizon = ep.horizon();
    let mut predictions = Predictions::new(given, truth, ep.predictor, horizon, ep.control_period, ep.margin());
    let mut recoveries = Vec::new();
    let mut steps = 0;
    let mut check_time_s = 0.0;
    let mut t = online.executor().map_or(0.0, |e| e.time());
    let mut reason = String::new();
    while !online.arrived() {
        params.cancel.check()?;
        if t > max_time {
            reason = format!("not at the goal by t = {} s (max_time)", crate::error::short_number(max_time));
            break;
        }
        if ep.replanning != Replanning::None {
            let (with_margin, predicted, watched) = predictions.at(t)?;
            let pred = Predicted { bodies: &predicted, cautious: with_margin.as_ref(), watched: Some(&watched), until: t + horizon };
            let u = online.update(t, None, &pred)?;
            check_time_s += u.check_s;
            recoveries.extend(u.recovery);
        }
        steps += 1;
        t += ep.control_period;
        online.advance(t);
    }
    let ex = online.executor().ok_or_else(|| CoreError::query("plan", "none", "the first plan was lost"))?;
    let executed = ex.executed();
    let arrived = ex.arrived();
    let contacts = contacts(rm, &executed, truth, wait_dt);
    let success = arrived && contacts.is_empty();
    if reason.is_empty() && !contacts.is_empty() {
        reason = format!("{} contact(s) with the true bodies", contacts.len());
    }
    Ok(Outcome {
        success,
        arrived,
        reason,
        initial,
        initial_time_s,
        arrival: if arrived { executed.arrival() } else { f64::NAN },
        executed,
        recoveries,
        contacts,
        steps,
        check_time_s,
    })
}

#[cfg(test)]
mod tests {
    use super::super::resume::{resume, State};
    use super::super::Executor;
    use super::*;
    use crate::planning::tests::{planar_box, random_body, roadmap};
    use crate::rng::Rng;
    use crate::spacetime::{Repeat, Trajectory};
    use crate::topology::diverse::DiverseParams;

    /// Random problems of the walled room: a roadmap, queries, bodies that can deviate.
    fn problems(seed: u64, queries: usize) -> Vec<(Arc<Roadmap>, Arc<Query>, Obstacles)> {
        let mut rng = Rng::new(seed, 9);
        let rm = Arc::new(roadmap(planar_box(0.5, 0.25), 600, seed));
        let n = rm.complex.num_vertices();
        (0..queries)
            .map(|_| {
                let (start, goal) = (rm.complex.vertex(rng.below(n)).to_vec(), rm.complex.vertex(rng.below(n)).to_vec());
                let q = Arc::new(Query::prepare(&rm, &start, &goal, &DiverseParams::new(4)).unwrap());
                let mut bodies = Vec::new();
                while bodies.len() < 4 {
                    let b = random_body(&rm, &mut rng, format!("b{}", bodies.len()));
                    if !b.traj.restarts_with_a_jump(&b.space) {
                        bodies.push(b);
                    }
                }
                (rm.clone(), q, Obstacles { bodies })
            })
            .collect()
    }

    fn wait_params() -> PlanParams {
        PlanParams { wait: true, ..Default::default() }
    }

    /// With bodies that follow their trajectories (D = 0) and the re-timed predictor, the plan
    /// made at the start stays valid: no re-recovery, and the executed motion is the plan.
    #[test]
    fn exact_predictions_need_no_re_recovery() {
        let mut executed = 0;
        for (rm, q, given) in problems(3, 6) {
            let truth = deviated(&rm, &given, 0.0, 1, 500.0).unwrap();
            let out = execute(&rm, &q, &given, &truth, &wait_params(), &ExecParams::default()).unwrap();
            if out.initial.strategy == crate::planning::Strategy::Failed {
                continue;
            }
            executed += 1;
            assert!(out.recoveries.is_empty(), "{:?}", out.recoveries);
            assert!(out.success, "{}", out.reason);
            assert!((out.arrival - out.initial.arrive.last().unwrap()).abs() < 1e-9);
        }
        assert!(executed >= 3, "{executed}");
    }

    /// A re-recovery from a state in the middle of an edge starts where the robot is, when it
    /// is there, and is valid against the bodies it was made for (never an unvalidated path);
    /// for T2 and for SIPP from scratch.
    #[test]
    fn re_recovery_starts_at_the_state_and_is_valid() {
        let mut rng = Rng::new(5, 2);
        let mut found = 0;
        for (rm, q, given) in problems(4, 6) {
            let (plan, _) = q.plan(&rm, &Obstacles { bodies: vec![] }, Planner::T2, &wait_params()).unwrap();
            if plan.strategy == crate::planning::Strategy::Failed || plan.nodes.len() < 2 {
                continue;
            }
            let ex = Executor::new(rm.clone(), q.clone(), &plan).unwrap();
            let t = rng.range(0.0, ex.arrival());
            let mut ex = ex;
            ex.advance(t);
            let here = ex.config();
            for planner in [Planner::T2, Planner::Replan] {
                let st = State { ov: &ex.ov, nodes: &ex.nodes, path: &ex.plan, original: ex.original, t };
                let r = resume(&rm, &q, &st, &given, planner, &wait_params());
                if r.plan.strategy == crate::planning::Strategy::Failed {
                    continue;
                }
                found += 1;
                let path = super::super::executor::timed_configs(&rm, &r.ov, &r.plan.nodes, &r.plan.arrive, &r.plan.depart).unwrap();
                assert!((path.start_time() - t).abs() < 1e-9, "{planner:?} starts at {} not {t}", path.start_time());
                assert!(rm.checker.space.distance(path.waypoint(0), &here) < 1e-9);
                assert_eq!(path.waypoint(path.len() - 1), &q.ov.goal[..]);
                let mut s = given.scratch(&rm.checker);
                assert_eq!(given.first_conflict(&rm.checker, &path, &mut s), None, "{planner:?} returned a path it did not validate");
            }
        }
        assert!(found >= 4, "{found}");
    }

    /// Executions are reproducible by seed; deviating bodies make the robot re-recover, and
    /// every executed motion that succeeds is free of the true bodies.
    #[test]
    fn executions_are_reproducible_and_re_recover() {
        let (mut recoveries, mut runs) = (0, 0);
        for (rm, q, given) in problems(6, 5) {
            for replanning in Replanning::ALL {
                let ep = ExecParams { replanning, control_period: 0.2, ..Default::default() };
                let truth = deviated(&rm, &given, 0.5, 2, 500.0).unwrap();
                let a = execute(&rm, &q, &given, &truth, &wait_params(), &ep).unwrap();
                let b = execute(&rm, &q, &given, &deviated(&rm, &given, 0.5, 2, 500.0).unwrap(), &wait_params(), &ep).unwrap();
                assert_eq!(a.executed, b.executed);
                assert_eq!(a.recoveries.len(), b.recoveries.len());
                if replanning == Replanning::None {
                    assert!(a.recoveries.is_empty());
                }
                recoveries += a.recoveries.len();
                runs += 1;
                if a.success {
                    let mut s = truth.scratch(&rm.checker);
                    assert_eq!(truth.first_conflict(&rm.checker, &a.executed, &mut s), None);
                }
            }
        }
        assert!(runs > 0 && recoveries > 0, "{runs} {recoveries}");
    }

    /// A body on its track and its schedule gets no watched copy (so exact predictions trigger
    /// nothing); one seen off its track (sideways of it, moving further off) gets a drifting
    /// copy, heading on the way it was seen going, known only over its short horizon, and a
    /// standing one (it is off its schedule too).
    #[test]
    fn bodies_off_their_track_get_a_drifting_copy() {
        use crate::spacetime::body::tests::zigzag;
        let given = Obstacles { bodies: vec![zigzag(Repeat::Hold)] };
        let on_track = Obstacles { bodies: vec![zigzag(Repeat::Hold)] };
        let mut p = Predictions::new(&given, &on_track, Predictor::Retimed, 60.0, 0.1, 0.2);
        for k in 0..20 {
            let (with_margin, alone, drift) = p.at(0.1 * k as f64).unwrap();
            assert!(drift.bodies.is_empty(), "step {k}");
            assert_eq!(with_margin.unwrap().bodies.len(), 3 * alone.bodies.len());
        }
        // The same body 0.5 further along y every second than its track (a detour).
        let b = &given.bodies[0];
        let times: Vec<f64> = b.traj.times.clone();
        let configs: Vec<f64> = b.traj.configs.chunks(3).zip(&times).flat_map(|(q, t)| [q[0], q[1] + 0.5 * t, q[2]]).collect();
        let off = MovingBody::new("z".into(), b.model.clone(), b.space.clone(), Trajectory::new(3, configs, times, Repeat::Hold, "b").unwrap()).unwrap();
        let truth = Obstacles { bodies: vec![off] };
        let mut p = Predictions::new(&given, &truth, Predictor::Retimed, 60.0, 0.1, 0.2);
        let (_, _, _) = p.at(1.0).unwrap();
        let (with_margin, _, watched) = p.at(1.1).unwrap();
        assert_eq!(watched.bodies.len(), 2);
        assert_eq!(with_margin.unwrap().bodies.len(), 4, "the drifting copy is planned against, the standing one is the late copy's start");
        let (d, st) = (&watched.bodies[0], &watched.bodies[1]);
        assert_eq!(st.traj.waypoint(0), st.traj.waypoint(1));
        assert!((st.until - 1.3).abs() < 1e-9);
        assert!((d.until - (1.1 + 1.0)).abs() < 1e-9, "{}", d.until);
        let (a, e) = (d.traj.waypoint(0), d.traj.waypoint(1));
        let mut seen = vec![0.0; 3];
        truth.bodies[0].traj.config_at(&truth.bodies[0].space, 1.1, &mut seen);
        assert!(b.space.distance(a, &seen) < 1e-9);
        assert!(e[1] > a[1], "drifts on the way it was going: {a:?} -> {e:?}");
    }

    #[test]
    fn bad_settings_are_typed_errors() {
        for (field, ep) in [
            ("control_period", ExecParams { control_period: 0.0, ..Default::default() }),
            ("control_period", ExecParams { control_period: f64::NAN, ..Default::default() }),
            ("horizon", ExecParams { horizon: Some(-1.0), ..Default::default() }),
        ] {
            let e = ep.check().unwrap_err();
            assert_eq!(e.field, field, "{e}");
        }
        assert!(Predictor::parse("psychic").is_err() && Replanning::parse("pray").is_err());
    }
}
