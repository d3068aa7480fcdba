//! The roadmap's graph: a kd-tree over configurations in the space's metric, the Vietoris-Rips
//! complex over free samples, and shortest-path searches over it (with masks for sub-complexes).

pub mod complex;
pub mod kdtree;
pub mod overlay;
pub mod search;
