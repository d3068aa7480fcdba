//! The discrete Morse topology of a roadmap (`morse`: the function f = D x Gamma, critical
//! points, feasible critical points, regions), the topologically diverse paths of a query with
//! their ranking (`diverse`), and homotopy: the visibility-deformation check (`homotopy`), the
//! winding-number labels of planar paths (`winding`) and the cheapest classes of a planar
//! query (`classes`).

pub mod classes;
pub mod diverse;
pub mod homotopy;
pub mod morse;
pub mod winding;

pub use morse::Topology;
