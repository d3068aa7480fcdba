//! Moving obstacles and space-time validation: bodies of any robot model following timed
//! trajectories (`trajectory`, `body`), validation of a robot moving along a path among them
//! (`validate`), the traffic a path meets whatever its timing (`traffic`, the T1 baseline), and
//! the paper's random-walk obstacles (`walks`); for a robot executing its plan in closed loop,
//! predictions from observations (`predict`) and true motion that deviates from the given
//! trajectories (`deviate`).

pub mod body;
pub mod deviate;
pub mod intervals;
pub mod predict;
pub mod traffic;
pub mod trajectory;
pub mod validate;
pub mod walks;

pub use body::{DynScratch, MovingBody, Obstacles};
pub use trajectory::{Repeat, Trajectory};
