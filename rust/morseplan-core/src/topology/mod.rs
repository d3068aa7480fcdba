//! The discrete Morse topology of a roadmap (`morse`: the function f = D x Gamma, critical
//! points, feasible critical points, regions) and the topologically diverse paths of a query
//! with their ranking (`diverse`).

pub mod diverse;
pub mod morse;

pub use morse::Topology;
