//! morseplan-core: topology-driven recovery path planning among moving obstacles.
//!
//! Pipeline (one direction of dependency):
//! `space <- robot <- collision <- sampling/complex <- morse <- diverse <- dynamic <- recovery`.

pub mod bvh;
pub mod collision;
pub mod complex;
pub mod diverse;
pub mod dynamic;
pub mod error;
pub mod geometry;
pub mod kdtree;
pub mod morse;
pub mod progress;
pub mod rng;
pub mod recovery;
pub mod roadmap;
pub mod robot;
pub mod sampling;
pub mod search;
pub mod space;

pub use error::{CoreError, ErrorKind, Result};
