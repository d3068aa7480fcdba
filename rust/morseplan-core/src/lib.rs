//! morseplan-core: topology-driven recovery path planning among moving obstacles.
//!
//! The modules follow the pipeline, each depending only on those before it:
//!
//! * foundations: `error`, `rng`, `progress`, `space` (configuration space and metric),
//!   `timing` (where the robot is along a straight motion at each instant), `hash` (XXH64),
//!   `cache` (the on-disk cache of slow load-time results);
//! * `geometry`: solid shapes (primitives, meshes) and the static BVH;
//! * `robot`: kinematic models and forward kinematics;
//! * `collision`: the static world and the robot checked against it and itself;
//! * `sampling`: free configurations and UOBPRM obstacle-surface samples;
//! * `graph`: kd-tree, the Vietoris-Rips complex, searches over it;
//! * `topology`: the discrete Morse function, critical points, regions, diverse paths;
//! * `roadmap`: the roadmap a user builds once per scene and queries many times;
//! * `spacetime`: moving bodies, their trajectories, space-time validation, traffic;
//! * `planning`: the recovery planner (Algorithms 1 and 2), T1, replanning;
//! * `execution`: closed-loop execution, re-recovery from the robot's current state;
//! * `persist`: fingerprints and the saved-roadmap file format;
//! * `replay`: configurations of a timed path at any time (animations, viewers).

pub mod cache;
pub mod collision;
pub mod error;
pub mod execution;
pub mod geometry;
pub mod graph;
pub mod grow;
pub mod hash;
pub mod limits;
pub mod persist;
pub mod planning;
pub mod progress;
pub mod replay;
pub mod rng;
pub mod roadmap;
pub mod robot;
pub mod sampling;
pub mod space;
pub mod spacetime;
pub mod timing;
pub mod topology;

pub use error::{CoreError, ErrorKind, Result};
