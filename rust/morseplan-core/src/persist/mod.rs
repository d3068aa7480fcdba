//! Saving and loading roadmaps: fingerprints of what a roadmap was built for (`fingerprint`),
//! the XXH64 checksum behind them (`crate::hash`) and the versioned binary file format
//! (`roadmap_file`, documented byte by byte in docs/formats.md).

pub mod fingerprint;
pub mod roadmap_file;

/// The checksum (a foundation module: the model cache uses it too).
pub use crate::hash;

pub use roadmap_file::{decode, encode, load, save, Meta, FORMAT_VERSION, MAGIC};
