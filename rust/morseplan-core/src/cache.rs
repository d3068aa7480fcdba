//! An on-disk cache of load-time results that depend only on their input bytes and are slow to
//! compute: the convex pieces of a mesh (`geometry::Piece::from_mesh_cached`) and a link's
//! sphere cover (`robot::Cover`). A robot loaded again (the next Python session, another
//! worker of a cluster) reads them back instead of decomposing its meshes again.
//!
//! An entry is keyed by the XXH64 of its input, and holds a second hash of the input (so two
//! inputs sharing a key are told apart), the value and the value's own XXH64. Entries are
//! written atomically (a temporary file renamed into place), so concurrent writers of the same
//! entry are harmless; a missing, truncated, corrupt or foreign entry is a miss, and a cache
//! that cannot be written is simply not used: the cache can change how long a load takes,
//! never what it gives (the value is the same bytes either way, see the users).
//!
//! The cache is off in the core unless `set_global` turns it on; the Python module does at
//! import, at `MORSEPLAN_CACHE_DIR` (empty or "off", any case: no cache; a relative folder is
//! made absolute then), else `$XDG_CACHE_HOME/morseplan`,
//! else `$HOME/.cache/morseplan`.

use crate::hash::Xxh64;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Version of the entries' layout and of the values' encodings: bumped when either changes, so
/// that old entries are misses rather than misread.
pub const CACHE_VERSION: u32 = 1;
const MAGIC: &[u8; 8] = b"MPCACHE\0";

/// Where the cache lives (None: off).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cache {
    pub dir: Option<PathBuf>,
}

static GLOBAL: OnceLock<Cache> = OnceLock::new();

/// Turn the process-wide cache on at `cache` (first call wins; later calls are ignored).
pub fn set_global(cache: Cache) {
    let _ = GLOBAL.set(cache);
}

/// The process-wide cache (off unless `set_global` was called).
pub fn global() -> &'static Cache {
    GLOBAL.get_or_init(Cache::default)
}

impl Cache {
    /// A cache in `dir`.
    pub fn at(dir: impl Into<PathBuf>) -> Cache {
        Cache { dir: Some(dir.into()) }
    }

    /// The cache the environment names (see the module).
    pub fn from_env() -> Cache {
        let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
        let dir = match std::env::var_os("MORSEPLAN_CACHE_DIR") {
            Some(v) if v.is_empty() || v.to_str().is_some_and(|t| t.trim().eq_ignore_ascii_case("off")) => None,
            // A relative folder is taken from where the process started, not wherever it is
            // when it loads a robot.
            Some(v) => std::path::absolute(PathBuf::from(v)).ok(),
            None => var("XDG_CACHE_HOME")
                .map(|x| PathBuf::from(x).join("morseplan"))
                .or_else(|| var("HOME").map(|h| PathBuf::from(h).join(".cache").join("morseplan"))),
        };
        Cache { dir }
    }

    /// The value stored for `input` under `kind` (a file-name prefix), if a sound entry exists.
    pub fn get(&self, kind: &str, input: &[u8]) -> Option<Vec<u8>> {
        let bytes = std::fs::read(self.path(kind, input)?).ok()?;
        let header = MAGIC.len() + 4 + 8;
        if bytes.len() < header + 8 || &bytes[..MAGIC.len()] != MAGIC {
            return None;
        }
        let word = |at: usize, n: usize| bytes[at..at + n].iter().rev().fold(0u64, |acc, &b| (acc << 8) | b as u64);
        let value = &bytes[header..bytes.len() - 8];
        let ok = word(MAGIC.len(), 4) == CACHE_VERSION as u64 && word(MAGIC.len() + 4, 8) == check(input) && word(bytes.len() - 8, 8) == digest(value);
        ok.then(|| value.to_vec())
    }

    /// Store `value` for `input` under `kind`; best effort (a cache that cannot be written is
    /// not used).
    pub fn put(&self, kind: &str, input: &[u8], value: &[u8]) {
        let Some(path) = self.path(kind, input) else { return };
        let mut bytes = Vec::with_capacity(value.len() + 28);
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&CACHE_VERSION.to_le_bytes());
        bytes.extend_from_slice(&check(input).to_le_bytes());
        bytes.extend_from_slice(value);
        bytes.extend_from_slice(&digest(value).to_le_bytes());
        let _ = write_atomically(&path, &bytes);
    }

    fn path(&self, kind: &str, input: &[u8]) -> Option<PathBuf> {
        Some(self.dir.as_ref()?.join(format!("{kind}-{:016x}.bin", digest(input))))
    }
}

fn digest(data: &[u8]) -> u64 {
    let mut h = Xxh64::new();
    h.update(data);
    h.finish()
}

/// A second hash of the input, independent of the key's (the input behind a prefix).
fn check(input: &[u8]) -> u64 {
    let mut h = Xxh64::new();
    h.update(b"morseplan cache check");
    h.update(input);
    h.finish()
}

/// Write `bytes` to `path` through a temporary file in the same folder, renamed into place.
fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    // One temporary file per writer (process and write), so that concurrent writers of the
    // same entry never share one.
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{}.{}.{n}.tmp", path.file_name().and_then(|n| n.to_str()).unwrap_or("entry"), std::process::id()));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// Little-endian writing and reading of the values' fields.
pub(crate) struct Writer(pub Vec<u8>);

impl Writer {
    pub fn u32(&mut self, x: u32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub fn f64(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub fn f64s(&mut self, xs: &[f64]) {
        self.u32(xs.len() as u32);
        xs.iter().for_each(|&x| self.f64(x));
    }
}

pub(crate) struct Reader<'a>(pub &'a [u8]);

impl Reader<'_> {
    pub fn u32(&mut self) -> Option<u32> {
        let (head, rest) = self.0.split_at_checked(4)?;
        self.0 = rest;
        Some(u32::from_le_bytes(head.try_into().ok()?))
    }
    pub fn f64(&mut self) -> Option<f64> {
        let (head, rest) = self.0.split_at_checked(8)?;
        self.0 = rest;
        Some(f64::from_le_bytes(head.try_into().ok()?))
    }
    pub fn f64s(&mut self) -> Option<Vec<f64>> {
        let n = self.u32()? as usize;
        if n > self.0.len() / 8 {
            return None;
        }
        (0..n).map(|_| self.f64()).collect()
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("morseplan-cache-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn entries_round_trip_and_damaged_ones_are_misses() {
        let dir = temp_dir("roundtrip");
        let c = Cache::at(&dir);
        assert_eq!(c.get("k", b"input"), None, "empty cache");
        c.put("k", b"input", b"value bytes");
        assert_eq!(c.get("k", b"input").as_deref(), Some(&b"value bytes"[..]));
        assert_eq!(c.get("k", b"other input"), None);
        assert_eq!(c.get("j", b"input"), None, "kinds are apart");
        // Every truncation and every flipped byte of the entry is a miss, never a wrong value.
        let path = c.path("k", b"input").unwrap();
        let good = std::fs::read(&path).unwrap();
        for cut in 0..good.len() {
            std::fs::write(&path, &good[..cut]).unwrap();
            assert_eq!(c.get("k", b"input"), None, "truncated at {cut}");
        }
        for at in 0..good.len() {
            let mut bad = good.clone();
            bad[at] ^= 0x5a;
            std::fs::write(&path, &bad).unwrap();
            assert_eq!(c.get("k", b"input"), None, "byte {at} flipped");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_unwritable_or_absent_cache_is_not_used() {
        let off = Cache::default();
        off.put("k", b"x", b"y");
        assert_eq!(off.get("k", b"x"), None);
        // A "folder" that is a file: nothing is written, nothing breaks.
        let f = temp_dir("file");
        std::fs::write(&f, b"not a folder").unwrap();
        let c = Cache::at(&f);
        c.put("k", b"x", b"y");
        assert_eq!(c.get("k", b"x"), None);
        let _ = std::fs::remove_file(&f);
    }

    #[test]
    fn readers_refuse_short_input() {
        let mut w = Writer(Vec::new());
        w.f64s(&[1.0, 2.0]);
        let bytes = w.0;
        assert_eq!(Reader(&bytes).f64s(), Some(vec![1.0, 2.0]));
        for cut in 0..bytes.len() {
            assert_eq!(Reader(&bytes[..cut]).f64s(), None);
        }
        // A count larger than the bytes left is refused before allocating.
        assert_eq!(Reader(&[255, 255, 255, 255]).f64s(), None);
    }
}
