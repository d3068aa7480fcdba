//! Closed-loop execution: a robot following its timed plan among bodies that do not follow
//! their prediction, re-recovering from where it is when the rest of its plan stops being
//! valid under the latest prediction.
//!
//! By role: `executor` (the robot's side of the loop: the plan in hand, the clock, the motion
//! executed so far, re-recovery from the current state), `resume` (joining a state to the
//! roadmap and planning from it), `timed` (timed motions and their checks against bodies),
//! `online` (what a control loop calls every period: keep the plan or re-recover) and `run`
//! (the simulated closed loop, a loop over `online` with its predictors).

pub mod online;
pub mod resume;
pub mod run;
pub mod timed;

mod executor;

pub use executor::{contacts, Executor, Recovery};
