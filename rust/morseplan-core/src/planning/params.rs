//! What a plan is asked for: the planner that answers it and the parameters it runs with.

use crate::error::{CoreError, Result};
use crate::progress::Cancel;
use crate::spacetime::intervals::StandingMemo;
use crate::timing::Timing;
use std::sync::Arc;

/// Whether the robot may wait when a caller of the API does not say (the Python default):
/// yes. `PlanParams::default()` keeps the paper's model (never waiting) for the core's own
/// callers and tests.
pub const WAIT_BY_DEFAULT: bool = true;

#[derive(Clone, Debug)]
pub struct PlanParams {
    /// Robot speed (metric units per second).
    pub speed: f64,
    /// Each DOF's acceleration limit (DOF units per second squared; infinite: unlimited), one
    /// per DOF (`timing::check_acceleration`). None: the paper's uniform speed, every motion at
    /// `speed` from its first instant; given: every motion rest to rest (`timing`).
    pub acceleration: Option<Arc<[f64]>>,
    /// Call the default planner when no diverse path can be used.
    pub fallback: bool,
    /// Arrival times kept per node by the default planner's space-time search, and a cap on
    /// its expansions.
    pub labels_per_node: usize,
    /// Arrival times kept per node by deflection's search (1: earliest arrival only, which
    /// measured as fast and as good as more on the House and Office benchmarks).
    pub deflect_labels: usize,
    /// Edges a segment's deflection may validate before it declares the segment congested.
    pub deflect_budget: usize,
    pub max_expansions: usize,
    /// Algorithm 1's cost-based early stop (off: scan every diverse path; same cost, slower).
    pub early_stop: bool,
    /// May the robot wait at roadmap vertices? (false: the paper's model.)
    pub wait: bool,
    /// Waiting planners plan arrivals up to this time (None: automatic, see `Problem::horizon`).
    pub horizon: Option<f64>,
    /// Departures a waiting planner tries along one edge are this far apart (None: automatic,
    /// see `Problem::wait_step`).
    pub wait_step: Option<f64>,
    /// The longest wait at one vertex (None: automatic, see `Problem::wait_window`).
    pub wait_window: Option<f64>,
    /// Polled by every search of the planners: a set flag stops the call (Query::plan then
    /// returns the "interrupted" error, never a partial plan).
    pub cancel: Cancel,
    /// When the robot leaves its start: 0 for a fresh query; the current time when it
    /// re-recovers from where it is in the middle of its motion (`execution`).
    pub start_time: f64,
    /// What earlier problems on the same roadmap found of the bodies' segments around standing
    /// configurations (the closed loop's re-recoveries share one); None: nothing shared.
    pub standing_memo: Option<Arc<StandingMemo>>,
    /// T2 with waiting: the search for an earlier arrival than a repair found without waiting
    /// may make this many times the collision checks that finding it made (its first pass; see
    /// `Problem::recover_waiting`). INFINITY: unbounded, the earliest arrival the deflections
    /// can find; 0: waiting only where a path cannot be repaired without it. The default, 0.5,
    /// keeps T2 with waiting within about 1.5x T2's time where no earlier arrival exists (a
    /// waiting check costs more than a plain one) and finds most earlier arrivals that effort
    /// 1 finds (docs/decisions.md, "Waiting, third round").
    pub improve_effort: f64,
    /// The planners give up (fail) once they have made this many collision checks (u64::MAX:
    /// no limit; the closed loop's re-recoveries set one, since a re-recovery must answer
    /// within about a control period). Counts, not time: plans stay reproducible.
    pub max_checks: u64,
    /// Smooth the plan found (`smooth`): shortcuts that keep it valid among the bodies, in its
    /// homotopy class, at the robot's speed. Off by default here (the paper's planners); the
    /// Python API turns it on (`SMOOTH_BY_DEFAULT`), its paper experiments off.
    pub smooth: bool,
}

impl PlanParams {
    /// The parameters a plan can run with, or a typed error naming the first that cannot:
    /// `speed` finite > 0; `labels_per_node` and `deflect_labels` in 1..=255 (a node's label
    /// count is a byte); `max_expansions` and `deflect_budget` > 0; `horizon`, `wait_step` and
    /// `wait_window` finite > 0 when given; `improve_effort` >= 0 (infinite: unbounded); every
    /// acceleration limit > 0 (`timing::check_acceleration`, which the caller gives the DOF).
    pub fn validate(&self) -> Result<()> {
        crate::error::require_positive("speed", self.speed)?;
        for (name, v) in [("labels_per_node", self.labels_per_node), ("deflect_labels", self.deflect_labels)] {
            if v == 0 {
                return Err(CoreError::config(name, 0, "must be > 0"));
            }
            if v > 255 {
                return Err(CoreError::config(name, v, "must be <= 255"));
            }
        }
        for (name, v) in [("max_expansions", self.max_expansions), ("deflect_budget", self.deflect_budget)] {
            if v == 0 {
                return Err(CoreError::config(name, 0, "must be > 0"));
            }
        }
        for (name, v) in [("horizon", self.horizon), ("wait_step", self.wait_step), ("wait_window", self.wait_window)] {
            if let Some(v) = v {
                crate::error::require_positive(name, v)?;
            }
        }
        if self.improve_effort.is_nan() || self.improve_effort < 0.0 {
            return Err(CoreError::config("improve_effort", crate::error::short_number(self.improve_effort), "must be a number >= 0 (inf: unbounded)"));
        }
        if let Some(acc) = &self.acceleration {
            crate::timing::check_acceleration(acc.len(), acc)?;
        }
        Ok(())
    }

    /// The timing rule of the plans (speed, acceleration limits).
    pub fn timing(&self) -> Timing<'_> {
        Timing { speed: self.speed, acceleration: self.acceleration.as_deref() }
    }
}

/// Whether the Python API smooths the plans it returns when not told.
pub const SMOOTH_BY_DEFAULT: bool = true;

impl Default for PlanParams {
    fn default() -> Self {
        PlanParams {
            speed: 1.0,
            acceleration: None,
            fallback: true,
            labels_per_node: 3,
            deflect_labels: 1,
            deflect_budget: 2_000,
            max_expansions: 200_000,
            early_stop: true,
            wait: false,
            horizon: None,
            wait_step: None,
            wait_window: None,
            cancel: Cancel::default(),
            start_time: 0.0,
            standing_memo: None,
            improve_effort: 0.5,
            max_checks: u64::MAX,
            smooth: false,
        }
    }
}

/// Which planner answers a query among moving obstacles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Planner {
    /// The paper's recovery planner (Algorithms 1 and 2).
    T2,
    /// The traffic-density baseline of the paper's Table 1.
    T1,
    /// A space-time search over the whole roadmap, from scratch.
    Replan,
}

impl Planner {
    pub const ALL: [Planner; 3] = [Planner::T2, Planner::T1, Planner::Replan];

    pub fn name(self) -> &'static str {
        match self {
            Planner::T2 => "t2",
            Planner::T1 => "t1",
            Planner::Replan => "replan",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| {
            let valid: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
            CoreError::config("planner", s, format!("unknown planner (valid: {})", valid.join(", ")))
        })
    }
}
