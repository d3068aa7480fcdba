//! Saving and loading roadmaps: fingerprints of what a roadmap was built for (`fingerprint`),
//! the XXH64 checksum behind them (`hash`) and the versioned binary file format
//! (`roadmap_file`, documented byte by byte in docs/formats.md).

pub mod fingerprint;
pub mod hash;
pub mod roadmap_file;

pub use roadmap_file::{decode, encode, load, save, Meta, FORMAT_VERSION, MAGIC};
