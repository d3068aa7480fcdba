//! The recovery planner (paper, Algorithms 1 and 2), the T1 baseline (traffic density ordering,
//! after Wang et al., as adapted in the paper's Table 1) and the default planner: a space-time
//! search over the whole roadmap, also offered alone as "replan from scratch".
//!
//! Time: the robot moves at its speed along the path's segments. In the paper's model it never
//! waits (a configuration's time is its arc length divided by the speed); with `wait` it may
//! also stand still at roadmap vertices, and the searches become safe-interval searches
//! (`sipp`) whose cost is the arrival time.

mod deflect;
mod hausdorff;
mod homotopy;
mod params;
mod plan;
mod problem;
pub mod query;
mod replan;
mod report;
pub mod sipp;
pub mod smooth;
mod t1;
mod t2;
#[cfg(test)]
pub(crate) mod tests;

pub use hausdorff::{directed_hausdorff, max_deflection};
pub use params::{PlanParams, Planner, SMOOTH_BY_DEFAULT, WAIT_BY_DEFAULT};
pub use plan::{Failure, Plan, Strategy, Timed, Tried};
pub use problem::{Problem, MAX_BODY_CYCLES, MAX_TIME_STEPS};
pub use report::PlanReport;

/// Configurations per path on which T1 estimates traffic density.
pub const TRAFFIC_SAMPLES: usize = 400;
