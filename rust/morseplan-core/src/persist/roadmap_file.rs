//! The saved-roadmap file (`.mpmap`), format version 1: a fixed header, then tagged sections,
//! everything little-endian. docs/formats.md describes it byte by byte; in short:
//!
//! * header (48 bytes): magic, format version, section count, body length, XXH64 of the body,
//!   reserved flags, XXH64 of the header's first 40 bytes;
//! * body: sections `tag (4 ASCII bytes), payload length (u64), payload`, in the order META,
//!   FPRT, SPAC, PARM, STAT, VERT, EDGE, CMPX, then TOPO when the roadmap has a topology.
//!
//! Loading never trusts the file: magic, version, both checksums and every length are checked
//! before anything is decoded, the fingerprints must match the world, robot and space given,
//! and the decoded parts are checked for consistency (indices in range, components agreeing
//! with the edges) before the roadmap is assembled. Any failure is a typed error saying what is
//! wrong; nothing half-read is ever returned. Writes go to a temporary file in the target's
//! folder, renamed into place.
//!
//! One file (about 750 lines before its tests) on purpose: the writer and the checked reader
//! of each section sit side by side, so that an encoding and its decoding are read and changed
//! together (apart, formats drift).

use super::fingerprint::dof_code;
use super::hash::xxh64;
use crate::collision::{Checker, ValidationMode, World};
use crate::error::{CoreError, ErrorKind, Result};
use crate::graph::complex::Complex;
use crate::graph::search::NONE;
use crate::roadmap::{config_space, BuildParams, BuildStats, Roadmap};
use crate::robot::RobotModel;
use crate::space::{ConfigSpace, DofKind};
use crate::topology::morse::{Extremum, Topology, TopologyParts, TopologyTimings};
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// First 8 bytes of every roadmap file (PNG-style: a high byte, a name, CR LF, ^Z, so that
/// text-mode transfers that mangle bytes are caught at once).
pub const MAGIC: [u8; 8] = *b"\x89MPRM\r\n\x1a";
pub const FORMAT_VERSION: u32 = 1;
pub const HEADER_LEN: usize = 48;

/// Names carried for messages and for people inspecting a file; never checked.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Meta {
    pub scene: String,
    pub robot: String,
    pub creator: String,
}

// ------------------------------------------------------------------------------- writing

#[derive(Default)]
struct Out {
    buf: Vec<u8>,
}

impl Out {
    fn u8(&mut self, x: u8) {
        self.buf.push(x);
    }
    fn u32(&mut self, x: u32) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    fn u64(&mut self, x: u64) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    fn f64s(&mut self, xs: &[f64]) {
        self.buf.reserve(8 * xs.len());
        xs.iter().for_each(|&x| self.f64(x));
    }
    fn u32s(&mut self, xs: &[u32]) {
        self.buf.reserve(4 * xs.len());
        xs.iter().for_each(|&x| self.u32(x));
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.buf.extend_from_slice(s.as_bytes());
    }
    fn flag(&mut self, present: bool) -> bool {
        self.u8(present as u8);
        present
    }
    fn opt_f64(&mut self, x: Option<f64>) {
        if let Some(v) = x {
            self.flag(true);
            self.f64(v);
        } else {
            self.flag(false);
        }
    }
    fn opt_u64(&mut self, x: Option<usize>) {
        if let Some(v) = x {
            self.flag(true);
            self.u64(v as u64);
        } else {
            self.flag(false);
        }
    }
    /// Append a section: tag, payload length, payload written by `f`.
    fn section(&mut self, tag: &[u8; 4], f: impl FnOnce(&mut Out)) {
        self.buf.extend_from_slice(tag);
        let at = self.buf.len();
        self.u64(0);
        f(self);
        let len = (self.buf.len() - at - 8) as u64;
        self.buf[at..at + 8].copy_from_slice(&len.to_le_bytes());
    }
}

fn write_meta(o: &mut Out, m: &Meta) {
    o.str(&m.scene);
    o.str(&m.robot);
    o.str(&m.creator);
}

fn write_space(o: &mut Out, s: &ConfigSpace) {
    o.u32(s.dof() as u32);
    s.kinds.iter().for_each(|&k| o.u8(dof_code(k)));
    for v in [&s.lower, &s.upper, &s.weights, &s.resolution] {
        o.f64s(v);
    }
}

fn write_params(o: &mut Out, p: &BuildParams) {
    o.u64(p.samples as u64);
    o.u64(p.seed);
    o.opt_f64(p.radius);
    o.opt_u64(p.neighbours);
    o.u8(p.topology as u8);
    o.opt_f64(p.omega);
    o.opt_f64(p.critical_radius);
    o.opt_u64(p.obstacle_points);
    o.opt_f64(p.segment_length);
    o.flag(p.resolution.is_some());
    if let Some((pos, ang)) = p.resolution {
        o.f64(pos);
        o.f64(ang);
    }
    o.flag(p.weights.is_some());
    if let Some(w) = &p.weights {
        o.u64(w.len() as u64);
        o.f64s(w);
    }
    o.u8(match p.validation {
        ValidationMode::Resolution => 0,
        ValidationMode::Certified => 1,
    });
}

fn write_stats(o: &mut Out, s: &BuildStats) {
    o.f64s(&[s.sampling_s, s.complex_s, s.obstacle_points_s, s.morse_s, s.regions_s, s.total_s]);
    for x in [s.attempts as u64, s.candidates as u64, s.collision_checks] {
        o.u64(x);
    }
    o.f64(s.radius);
    o.u8(s.radius_auto as u8);
}

fn write_topology(o: &mut Out, t: &Topology) {
    o.f64(t.omega);
    o.f64(t.critical_radius);
    o.u64(t.segments as u64);
    o.u64(t.d.len() as u64);
    o.f64s(&t.obstacle_points);
    o.f64s(&t.d);
    o.u32s(&t.gamma);
    o.f64s(&t.f);
    o.u64(t.critical.len() as u64);
    o.u32s(&t.critical);
    t.kind.iter().for_each(|&k| o.u8((k == Extremum::Maximum) as u8));
    t.feasible.iter().for_each(|s| o.u32(s.len() as u32));
    o.u64(t.feasible.iter().map(Vec::len).sum::<usize>() as u64);
    t.feasible.iter().for_each(|s| o.u32s(s));
    o.u32s(&t.region);
    o.f64s(&[t.timings.obstacle_points_s, t.timings.morse_s, t.timings.regions_s]);
}

/// The roadmap as the bytes of a version-1 file.
pub fn encode(rm: &Roadmap, meta: &Meta) -> Vec<u8> {
    let cx = &rm.complex;
    let space = &rm.checker.space;
    let mut o = Out::default();
    o.section(b"META", |o| write_meta(o, meta));
    o.section(b"FPRT", |o| {
        o.u64(rm.checker.world.fingerprint());
        o.u64(rm.checker.robot.fingerprint());
        o.u64(space.fingerprint());
    });
    o.section(b"SPAC", |o| write_space(o, space));
    o.section(b"PARM", |o| write_params(o, &rm.params));
    o.section(b"STAT", |o| write_stats(o, &rm.stats));
    o.section(b"VERT", |o| {
        o.u64(cx.num_vertices() as u64);
        o.f64s(&cx.vertices);
    });
    o.section(b"EDGE", |o| {
        o.u64(cx.num_edges() as u64);
        cx.edges.iter().for_each(|&(u, v)| o.u32s(&[u, v]));
        o.f64s(&cx.edge_len);
    });
    o.section(b"CMPX", |o| {
        o.f64(cx.radius);
        o.u64(cx.num_components as u64);
        o.u32s(&cx.component);
        o.f64s(&cx.shortest_rejected);
    });
    let mut sections = 8;
    if let Some(t) = &rm.topology {
        o.section(b"TOPO", |o| write_topology(o, t));
        sections += 1;
    }
    let body = o.buf;
    let mut h = Out::default();
    h.buf.extend_from_slice(&MAGIC);
    h.u32(FORMAT_VERSION);
    h.u32(sections);
    h.u64(body.len() as u64);
    h.u64(xxh64(&body));
    h.u64(0);
    let hc = xxh64(&h.buf);
    h.u64(hc);
    let mut out = h.buf;
    out.extend_from_slice(&body);
    out
}

/// Write the roadmap to `path` atomically: a temporary file beside it, flushed to disk, then
/// renamed over the target, so that a reader never sees a partly written file.
pub fn save(rm: &Roadmap, meta: &Meta, path: &Path) -> Result<()> {
    write_atomic(path, &encode(rm, meta))
}

fn io_error(path: &Path, what: &str, e: std::io::Error) -> CoreError {
    CoreError::roadmap_file(path.display(), format!("{what}: {e}"))
}

pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    if !folder.is_dir() {
        return Err(CoreError::config("output", path.display(), "folder does not exist"));
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = folder.join(format!(".{name}.{}.{}.tmp", std::process::id(), unique()));
    let written = (|| {
        let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_error(path, "cannot be written", e));
    }
    // Make the rename itself durable where the platform allows it; a failure here loses nothing.
    if let Ok(dir) = std::fs::File::open(&folder) {
        let _ = dir.sync_all();
    }
    Ok(())
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

// ------------------------------------------------------------------------------- reading

/// A bounds-checked cursor over one section's payload: every read that would run past the end
/// is an error naming the section, never a panic.
struct In<'a> {
    data: &'a [u8],
    pos: usize,
    section: &'static str,
    source: &'a str,
}

impl<'a> In<'a> {
    fn corrupt(&self, what: impl std::fmt::Display) -> CoreError {
        corrupted(self.source, format!("section {}: {what}", self.section))
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        if n > self.data.len() - self.pos {
            return Err(self.corrupt(format!("ends early ({} bytes left, {n} needed at offset {})", self.data.len() - self.pos, self.pos)));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    /// A count that must fit in what is left when each item takes `size` bytes (so that a
    /// damaged count can never ask for a huge allocation).
    fn count(&mut self, size: usize) -> Result<usize> {
        let n = self.u64()?;
        let left = (self.data.len() - self.pos) as u64;
        if n.checked_mul(size as u64).is_none_or(|b| b > left) {
            return Err(self.corrupt(format!("count {n} does not fit in the {left} bytes left")));
        }
        Ok(n as usize)
    }
    fn f64s(&mut self, n: usize) -> Result<Vec<f64>> {
        let bytes = self.take(n.checked_mul(8).ok_or_else(|| self.corrupt("array too long"))?)?;
        Ok(bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
    }
    fn u32s(&mut self, n: usize) -> Result<Vec<u32>> {
        let bytes = self.take(n.checked_mul(4).ok_or_else(|| self.corrupt("array too long"))?)?;
        Ok(bytes.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes"))).collect())
    }
    fn str(&mut self) -> Result<String> {
        let n = self.u32()? as usize;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| self.corrupt("a name is not UTF-8"))
    }
    fn flag(&mut self) -> Result<bool> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            x => Err(self.corrupt(format!("flag byte {x} (must be 0 or 1)"))),
        }
    }
    fn opt_f64(&mut self) -> Result<Option<f64>> {
        Ok(if self.flag()? { Some(self.f64()?) } else { None })
    }
    fn opt_u64(&mut self) -> Result<Option<usize>> {
        Ok(if self.flag()? { Some(self.u64()? as usize) } else { None })
    }
    fn done(&self) -> Result<()> {
        if self.pos != self.data.len() {
            return Err(self.corrupt(format!("{} unexpected bytes at its end", self.data.len() - self.pos)));
        }
        Ok(())
    }
}

fn corrupted(source: &str, what: impl std::fmt::Display) -> CoreError {
    CoreError::roadmap_file(source, format!("corrupted: {what}"))
}

fn truncated(source: &str, have: usize, want: u64) -> CoreError {
    CoreError::roadmap_file(source, format!("truncated: the file has {have} bytes, its header announces {want}"))
}

/// Header fields after magic, version and header checksum have been checked.
struct Header {
    sections: u32,
    body_len: u64,
    body_sum: u64,
}

fn le_u32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}
fn le_u64(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

fn read_header(bytes: &[u8], source: &str) -> Result<Header> {
    let head = &bytes[..bytes.len().min(MAGIC.len())];
    if head != &MAGIC[..head.len()] {
        return Err(CoreError::roadmap_file(source, "not a morseplan roadmap file (wrong magic bytes)"));
    }
    if bytes.len() < HEADER_LEN {
        return Err(CoreError::roadmap_file(source, format!("truncated: {} bytes, shorter than the {HEADER_LEN}-byte header", bytes.len())));
    }
    let version = le_u32(bytes, 8);
    if version != FORMAT_VERSION {
        return Err(CoreError::roadmap_file(
            source,
            format!("format version {version} is not supported (this morseplan reads version {FORMAT_VERSION}); rebuild the roadmap"),
        ));
    }
    let (stored, computed) = (le_u64(bytes, 40), xxh64(&bytes[..40]));
    if stored != computed {
        return Err(corrupted(source, format!("header checksum mismatch (stored {stored:#018x}, computed {computed:#018x})")));
    }
    Ok(Header { sections: le_u32(bytes, 12), body_len: le_u64(bytes, 16), body_sum: le_u64(bytes, 24) })
}

/// The body after length and checksum checks.
fn checked_body<'a>(bytes: &'a [u8], h: &Header, source: &str) -> Result<&'a [u8]> {
    let have = bytes.len() - HEADER_LEN;
    if (have as u64) < h.body_len {
        return Err(truncated(source, bytes.len(), HEADER_LEN as u64 + h.body_len));
    }
    if (have as u64) > h.body_len {
        return Err(corrupted(source, format!("{} bytes after the announced end of the file", have as u64 - h.body_len)));
    }
    let body = &bytes[HEADER_LEN..];
    let computed = xxh64(body);
    if computed != h.body_sum {
        return Err(corrupted(source, format!("checksum mismatch (stored {:#018x}, computed {computed:#018x})", h.body_sum)));
    }
    Ok(body)
}

/// Split the body into (tag, payload) pairs, checking every length.
fn split_sections<'a>(body: &'a [u8], h: &Header, source: &str) -> Result<Vec<([u8; 4], &'a [u8])>> {
    let mut out = Vec::new();
    let mut pos = 0usize;
    while pos < body.len() {
        if body.len() - pos < 12 {
            return Err(corrupted(source, format!("a section header at offset {pos} is cut short")));
        }
        let tag: [u8; 4] = body[pos..pos + 4].try_into().expect("4 bytes");
        let len = le_u64(body, pos + 4);
        pos += 12;
        if len > (body.len() - pos) as u64 {
            return Err(corrupted(source, format!("section {} announces {len} bytes, {} are left", String::from_utf8_lossy(&tag), body.len() - pos)));
        }
        out.push((tag, &body[pos..pos + len as usize]));
        pos += len as usize;
    }
    if out.len() as u64 != h.sections as u64 {
        return Err(corrupted(source, format!("{} sections found, the header announces {}", out.len(), h.sections)));
    }
    Ok(out)
}

const TAGS: [(&[u8; 4], &str); 9] = [
    (b"META", "META"),
    (b"FPRT", "FPRT"),
    (b"SPAC", "SPAC"),
    (b"PARM", "PARM"),
    (b"STAT", "STAT"),
    (b"VERT", "VERT"),
    (b"EDGE", "EDGE"),
    (b"CMPX", "CMPX"),
    (b"TOPO", "TOPO"),
];

/// A cursor over the payload of section `name` (None if absent; unknown tags are skipped, so
/// that later minor additions stay readable).
fn section<'a>(secs: &[([u8; 4], &'a [u8])], name: &'static str, source: &'a str) -> Result<Option<In<'a>>> {
    let tag = TAGS.iter().find(|t| t.1 == name).expect("known tag").0;
    let mut found = secs.iter().filter(|s| &s.0 == tag);
    let first = found.next();
    if found.next().is_some() {
        return Err(corrupted(source, format!("section {name} appears twice")));
    }
    Ok(first.map(|s| In { data: s.1, pos: 0, section: name, source }))
}

fn required<'a>(secs: &[([u8; 4], &'a [u8])], name: &'static str, source: &'a str) -> Result<In<'a>> {
    section(secs, name, source)?.ok_or_else(|| corrupted(source, format!("section {name} is missing")))
}

fn read_meta(r: &mut In) -> Result<Meta> {
    Ok(Meta { scene: r.str()?, robot: r.str()?, creator: r.str()? })
}

fn read_space(r: &mut In) -> Result<ConfigSpace> {
    let dof = r.u32()? as usize;
    let mut kinds = Vec::with_capacity(dof.min(4096));
    for _ in 0..dof {
        kinds.push(match r.u8()? {
            0 => DofKind::Linear,
            1 => DofKind::Angular { wrap: false },
            2 => DofKind::Angular { wrap: true },
            x => return Err(r.corrupt(format!("DOF kind {x}"))),
        });
    }
    Ok(ConfigSpace { kinds, lower: r.f64s(dof)?, upper: r.f64s(dof)?, weights: r.f64s(dof)?, resolution: r.f64s(dof)? })
}

fn read_params(r: &mut In) -> Result<BuildParams> {
    let mut p = BuildParams::new(r.u64()? as usize, r.u64()?);
    p.radius = r.opt_f64()?;
    p.neighbours = r.opt_u64()?;
    p.topology = r.flag()?;
    p.omega = r.opt_f64()?;
    p.critical_radius = r.opt_f64()?;
    p.obstacle_points = r.opt_u64()?;
    p.segment_length = r.opt_f64()?;
    if r.flag()? {
        p.resolution = Some((r.f64()?, r.f64()?));
    }
    if r.flag()? {
        let n = r.count(8)?;
        p.weights = Some(r.f64s(n)?);
    }
    p.validation = match r.u8()? {
        0 => ValidationMode::Resolution,
        1 => ValidationMode::Certified,
        _ => return Err(CoreError::new(ErrorKind::RoadmapFile, "roadmap file", "PARM", "unknown validation mode")),
    };
    Ok(p)
}

fn read_stats(r: &mut In) -> Result<BuildStats> {
    let t = r.f64s(6)?;
    Ok(BuildStats {
        sampling_s: t[0],
        complex_s: t[1],
        obstacle_points_s: t[2],
        morse_s: t[3],
        regions_s: t[4],
        total_s: t[5],
        attempts: r.u64()? as usize,
        candidates: r.u64()? as usize,
        collision_checks: r.u64()?,
        radius: r.f64()?,
        radius_auto: r.flag()?,
    })
}

/// The graph as stored: vertices, edges and lengths, components, shortest rejected edges.
struct GraphParts {
    vertices: Vec<f64>,
    edges: Vec<(u32, u32)>,
    edge_len: Vec<f64>,
    radius: f64,
    num_components: usize,
    component: Vec<u32>,
    shortest_rejected: Vec<f64>,
}

fn read_graph(secs: &[([u8; 4], &[u8])], dof: usize, source: &str) -> Result<GraphParts> {
    let mut r = required(secs, "VERT", source)?;
    let n = r.count(8 * dof.max(1))?;
    let vertices = r.f64s(n * dof)?;
    r.done()?;
    let mut r = required(secs, "EDGE", source)?;
    let m = r.count(16)?;
    let pairs = r.u32s(2 * m)?;
    let edges = pairs.chunks_exact(2).map(|p| (p[0], p[1])).collect();
    let edge_len = r.f64s(m)?;
    r.done()?;
    let mut r = required(secs, "CMPX", source)?;
    let radius = r.f64()?;
    let num_components = r.u64()? as usize;
    let component = r.u32s(n)?;
    let shortest_rejected = r.f64s(n)?;
    r.done()?;
    Ok(GraphParts { vertices, edges, edge_len, radius, num_components, component, shortest_rejected })
}

fn read_topology(r: &mut In, dof: usize, n: usize) -> Result<TopologyParts> {
    let omega = r.f64()?;
    let critical_radius = r.f64()?;
    let segments = r.u64()? as usize;
    let m = r.count(8 * dof.max(1) + 20)?;
    let obstacle_points = r.f64s(m * dof)?;
    let (d, gamma, f) = (r.f64s(m)?, r.u32s(m)?, r.f64s(m)?);
    let c = r.count(4 + 1 + 4)?;
    let critical = r.u32s(c)?;
    let mut kind = Vec::with_capacity(c);
    for _ in 0..c {
        kind.push(if r.flag()? { Extremum::Maximum } else { Extremum::Minimum });
    }
    let sizes = r.u32s(c)?;
    let total = r.count(4)?;
    if sizes.iter().map(|&s| s as u64).sum::<u64>() != total as u64 {
        return Err(r.corrupt("FC set sizes do not add up to their total"));
    }
    let mut feasible = Vec::with_capacity(c);
    for &s in &sizes {
        feasible.push(r.u32s(s as usize)?);
    }
    let region = r.u32s(n)?;
    let t = r.f64s(3)?;
    r.done()?;
    let timings = TopologyTimings { obstacle_points_s: t[0], morse_s: t[1], regions_s: t[2] };
    Ok(TopologyParts { dof, omega, critical_radius, obstacle_points, segments, d, gamma, f, critical, kind, feasible, region, timings })
}

// ------------------------------------------------------------------------------- checks

fn fingerprint_mismatch(kind: ErrorKind, source: &str, what: &str, built_for: &str, stored: u64, given: u64) -> CoreError {
    let reason = format!(
        "was built for another {what} ({built_for}fingerprint {stored:#018x}; the {what} given has {given:#018x}): build a roadmap for this {what} ('morseplan build' or Roadmap.build)"
    );
    CoreError::new(kind, "roadmap file", source, reason)
}

fn check_fingerprints(r: &mut In, meta: &Meta, world: &World, robot: &RobotModel, source: &str) -> Result<u64> {
    let (fw, fr, fs) = (r.u64()?, r.u64()?, r.u64()?);
    r.done()?;
    let named = |n: &str| if n.is_empty() { String::new() } else { format!("'{n}', ") };
    if fw != world.fingerprint() {
        return Err(fingerprint_mismatch(ErrorKind::Scene, source, "scene", &named(&meta.scene), fw, world.fingerprint()));
    }
    if fr != robot.fingerprint() {
        return Err(fingerprint_mismatch(ErrorKind::Robot, source, "robot", &named(&meta.robot), fr, robot.fingerprint()));
    }
    Ok(fs)
}

/// The space this world and robot give with the saved parameters must be the saved space.
fn check_space(stored: &ConfigSpace, expected: &ConfigSpace, stored_fp: u64, source: &str) -> Result<()> {
    let mismatch = |what: String| CoreError::config("roadmap file", source, format!("was built for another configuration space ({what}); rebuild the roadmap"));
    if stored.dof() != expected.dof() {
        return Err(mismatch(format!("{} DOF, the robot has {}", stored.dof(), expected.dof())));
    }
    for (name, a, b) in [
        ("lower bound", &stored.lower, &expected.lower),
        ("upper bound", &stored.upper, &expected.upper),
        ("weight", &stored.weights, &expected.weights),
        ("resolution", &stored.resolution, &expected.resolution),
    ] {
        if let Some(i) = (0..a.len()).find(|&i| a[i].to_bits() != b[i].to_bits()) {
            return Err(mismatch(format!("{name} of DOF {i}: saved {}, now {}", a[i], b[i])));
        }
    }
    if stored.kinds != expected.kinds || stored_fp != expected.fingerprint() {
        return Err(mismatch(format!("fingerprint {stored_fp:#018x}, now {:#018x}", expected.fingerprint())));
    }
    Ok(())
}

fn check_graph(g: &GraphParts, dof: usize, source: &str) -> Result<()> {
    let bad = |what: String| corrupted(source, what);
    let n = g.vertices.len() / dof.max(1);
    if n == 0 {
        return Err(bad("the roadmap has no vertices".into()));
    }
    if g.vertices.iter().any(|x| !x.is_finite()) {
        return Err(bad("a vertex has a non-finite coordinate".into()));
    }
    if let Some((u, v)) = g.edges.iter().find(|&&(u, v)| !(u < v && (v as usize) < n)) {
        return Err(bad(format!("edge ({u}, {v}) is not a pair of distinct vertices below {n}")));
    }
    if g.edge_len.iter().any(|l| !(l.is_finite() && *l >= 0.0)) || g.shortest_rejected.iter().any(|x| x.is_nan()) {
        return Err(bad("an edge length is negative or not a number".into()));
    }
    if !(g.radius.is_finite() && g.radius > 0.0) {
        return Err(bad(format!("radius {}", g.radius)));
    }
    Ok(())
}

fn check_components(cx: &Complex, num_components: usize, component: &[u32], source: &str) -> Result<()> {
    if cx.num_components != num_components || cx.component != component {
        return Err(corrupted(source, "the stored connected components disagree with the edges"));
    }
    Ok(())
}

fn check_topology(t: &TopologyParts, n: usize, source: &str) -> Result<()> {
    let bad = |what: &str| corrupted(source, format!("topology: {what}"));
    let m = t.d.len();
    let c = t.critical.len();
    if t.obstacle_points.iter().chain(&t.f).any(|x| !x.is_finite()) || t.d.iter().any(|x| x.is_nan()) {
        return Err(bad("an obstacle point or Morse value is not finite"));
    }
    if t.critical.iter().any(|&i| i as usize >= m) {
        return Err(bad("a critical point is not an obstacle point"));
    }
    if t.feasible.iter().flatten().any(|&v| v as usize >= n) {
        return Err(bad("an FC set holds a vertex that does not exist"));
    }
    if t.region.len() != n || t.region.iter().any(|&r| r != NONE && r as usize >= c) {
        return Err(bad("regions do not give one critical point (or none) per vertex"));
    }
    if !(t.omega.is_finite() && t.omega > 0.0 && t.critical_radius.is_finite() && t.critical_radius > 0.0) {
        return Err(bad("omega and the critical radius must be finite and > 0"));
    }
    Ok(())
}

// ------------------------------------------------------------------------------- loading

/// Decode a roadmap file's bytes for `world` and `robot`. `source` names the file in errors.
pub fn decode(bytes: &[u8], source: &str, world: Arc<World>, robot: Arc<RobotModel>) -> Result<(Roadmap, Meta)> {
    let header = read_header(bytes, source)?;
    let body = checked_body(bytes, &header, source)?;
    let secs = split_sections(body, &header, source)?;
    let mut r = required(&secs, "META", source)?;
    let meta = read_meta(&mut r)?;
    r.done()?;
    let space_fp = check_fingerprints(&mut required(&secs, "FPRT", source)?, &meta, &world, &robot, source)?;
    let mut r = required(&secs, "SPAC", source)?;
    let stored_space = read_space(&mut r)?;
    r.done()?;
    let mut r = required(&secs, "PARM", source)?;
    let params = read_params(&mut r)?;
    r.done()?;
    let space = config_space(&world, &robot, params.resolution, params.weights.as_deref())
        .map_err(|e| CoreError::config("roadmap file", source, format!("its build parameters do not fit this robot: {e}")))?;
    check_space(&stored_space, &space, space_fp, source)?;
    let mut r = required(&secs, "STAT", source)?;
    let stats = read_stats(&mut r)?;
    r.done()?;
    let dof = space.dof();
    let g = read_graph(&secs, dof, source)?;
    check_graph(&g, dof, source)?;
    let n = g.vertices.len() / dof.max(1);
    let topology = match section(&secs, "TOPO", source)? {
        Some(mut r) => Some(read_topology(&mut r, dof, n)?),
        None => None,
    };
    if topology.is_some() != params.topology {
        return Err(corrupted(source, "the topology section does not match the build parameters"));
    }
    if let Some(t) = &topology {
        check_topology(t, n, source)?;
    }
    let GraphParts { vertices, edges, edge_len, radius, num_components, component, shortest_rejected } = g;
    let cx = Complex::from_parts(&space, vertices, radius, edges, edge_len, shortest_rejected, stats.candidates, stats.collision_checks);
    check_components(&cx, num_components, &component, source)?;
    let topology = topology.map(|t| Topology::from_parts(n, t));
    let checker = Arc::new(Checker::new(world, robot, space).with_mode(params.validation));
    check_contents(&cx, &checker, source)?;
    Ok((Roadmap { checker, complex: cx, topology, stats, params, verified: crate::roadmap::EdgeProof::none() }, meta))
}

/// What the checksums cannot vouch for, since anyone can recompute them: every vertex inside
/// the bounds and free in this scene, and every edge as long as the distance between its ends
/// (the planners trust both). Parallel: a few ms for 10,000 vertices of a planar robot, tens
/// for a 14-DOF one. Whether each edge's motion is free is not re-checked (that is the build's
/// cost): a roadmap file vouches for its edges, as docs/formats.md says.
fn check_contents(cx: &Complex, checker: &Checker, source: &str) -> Result<()> {
    let space = &cx.space;
    let bad_vertex = (0..cx.num_vertices()).into_par_iter().find_first(|&i| space.check_config("vertex", cx.vertex(i)).is_err());
    if let Some(i) = bad_vertex {
        return Err(corrupted(source, format!("vertex {i} lies outside the configuration space's bounds")));
    }
    let colliding =
        (0..cx.num_vertices()).into_par_iter().map_init(|| checker.scratch(), |s, i| (i, checker.is_valid(cx.vertex(i), s))).find_first(|&(_, ok)| !ok);
    if let Some((i, _)) = colliding {
        return Err(corrupted(source, format!("vertex {i} is in collision in this scene")));
    }
    let wrong = cx.edges.par_iter().zip(cx.edge_len.par_iter()).position_first(|(&(u, v), &len)| {
        let d = space.distance(cx.vertex(u as usize), cx.vertex(v as usize));
        (len - d).abs() > 1e-9 * (1.0 + d)
    });
    if let Some(e) = wrong {
        let (u, v) = cx.edges[e];
        return Err(corrupted(
            source,
            format!("edge ({u}, {v}) has length {} but its ends are {} apart", cx.edge_len[e], space.distance(cx.vertex(u as usize), cx.vertex(v as usize))),
        ));
    }
    Ok(())
}

/// Read a roadmap file for `world` and `robot` (see `decode`).
pub fn load(path: &Path, world: Arc<World>, robot: Arc<RobotModel>) -> Result<(Roadmap, Meta)> {
    let source = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| io_error(path, "cannot be read", e))?;
    decode(&bytes, &source, world, robot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::{planar_box_robot, room_checker, walled_room};
    use crate::geometry::{Iso, Piece, V3};
    use nalgebra::Point3;
    use parry3d_f64::bounding_volume::Aabb;

    fn small_roadmap(topology: bool) -> Roadmap {
        let c = room_checker();
        let mut p = BuildParams::new(300, 5);
        p.topology = topology;
        p.resolution = Some((0.02, 0.05));
        Roadmap::build(Arc::new(c), &p).unwrap()
    }

    fn meta() -> Meta {
        Meta { scene: "room".into(), robot: "box".into(), creator: "test".into() }
    }

    fn reload(bytes: &[u8]) -> Result<(Roadmap, Meta)> {
        decode(bytes, "room.mpmap", Arc::new(walled_room()), Arc::new(planar_box_robot()))
    }

    #[test]
    fn a_decoded_roadmap_is_the_roadmap_saved() {
        for topology in [true, false] {
            let rm = small_roadmap(topology);
            let bytes = encode(&rm, &meta());
            let (back, m) = reload(&bytes).unwrap();
            assert_eq!(m, meta());
            let (a, b) = (&rm.complex, &back.complex);
            assert_eq!(a.vertices, b.vertices);
            assert_eq!((&a.edges, &a.edge_len, &a.targets, &a.adj_edge, &a.adj_len), (&b.edges, &b.edge_len, &b.targets, &b.adj_edge, &b.adj_len));
            assert_eq!((&a.component, a.num_components, a.radius), (&b.component, b.num_components, b.radius));
            assert_eq!(a.shortest_rejected, b.shortest_rejected);
            assert_eq!(rm.stats.total_s, back.stats.total_s);
            assert_eq!(encode(&back, &meta()), bytes, "saving the loaded roadmap gives the same bytes");
            if let (Some(s), Some(t)) = (&rm.topology, &back.topology) {
                assert_eq!((&s.obstacle_points, &s.d, &s.gamma, &s.f), (&t.obstacle_points, &t.d, &t.gamma, &t.f));
                assert_eq!((&s.critical, &s.kind, &s.feasible), (&t.critical, &t.kind, &t.feasible));
                assert_eq!((&s.fc_of, &s.region, &s.members), (&t.fc_of, &t.region, &t.members));
            }
            assert_eq!(rm.topology.is_some(), back.topology.is_some());
        }
    }

    fn expect_err(bytes: &[u8], kind: ErrorKind, words: &str) {
        match reload(bytes) {
            Ok(_) => panic!("accepted a bad file (expected '{words}')"),
            Err(e) => {
                assert_eq!(e.kind, kind, "{e}");
                assert!(e.to_string().contains(words), "'{e}' does not say '{words}'");
            }
        }
    }

    #[test]
    fn contents_the_checksums_cannot_vouch_for_are_checked() {
        let rm = small_roadmap(false);
        assert!(check_contents(&rm.complex, &rm.checker, "ok.mpmap").is_ok());
        // A shortcut: an edge claiming to be shorter than its ends are apart.
        let mut bad = small_roadmap(false);
        bad.complex.edge_len[0] *= 1e-9;
        let e = check_contents(&bad.complex, &rm.checker, "short.mpmap").unwrap_err();
        assert!(e.to_string().contains("has length"), "{e}");
        // A vertex moved into a wall, and one moved out of the bounds.
        let mut s = rm.checker.scratch();
        let dof = rm.complex.space.dof();
        let inside =
            (0..1000).map(|k| vec![k as f64 * 0.01, 2.5, 0.0]).find(|q| q.len() == dof && !rm.checker.is_valid(q, &mut s)).expect("a colliding configuration");
        let mut bad = small_roadmap(false);
        bad.complex.vertices[..dof].copy_from_slice(&inside);
        assert!(check_contents(&bad.complex, &rm.checker, "wall.mpmap").unwrap_err().to_string().contains("in collision"));
        let mut bad = small_roadmap(false);
        bad.complex.vertices[0] = 1e6;
        assert!(check_contents(&bad.complex, &rm.checker, "far.mpmap").unwrap_err().to_string().contains("outside"));
    }

    #[test]
    fn truncated_and_damaged_files_are_refused() {
        let bytes = encode(&small_roadmap(true), &meta());
        for cut in [0, 5, 47, 48, 100, bytes.len() / 2, bytes.len() - 1] {
            expect_err(&bytes[..cut], ErrorKind::RoadmapFile, "truncated");
        }
        for at in [0, 3, 8, 13, 20, 30, 44, 60, bytes.len() / 3, bytes.len() - 1] {
            let mut b = bytes.clone();
            b[at] ^= 0x10;
            let words = match at {
                0..=7 => "magic",
                8..=11 => "version",
                _ => "corrupted",
            };
            expect_err(&b, ErrorKind::RoadmapFile, words);
        }
        let mut longer = bytes.clone();
        longer.push(0);
        expect_err(&longer, ErrorKind::RoadmapFile, "after the announced end");
        expect_err(b"hello world, not a roadmap at all.............................", ErrorKind::RoadmapFile, "not a morseplan roadmap");
    }

    /// A well-formed file (valid checksums) whose contents lie is refused too.
    #[test]
    fn inconsistent_contents_are_refused_even_with_valid_checksums() {
        let mut rm = small_roadmap(true);
        rm.complex.edges[0] = (5, 5);
        expect_err(&encode(&rm, &meta()), ErrorKind::RoadmapFile, "not a pair of distinct vertices");
        let mut rm = small_roadmap(true);
        rm.complex.component[0] += 1;
        expect_err(&encode(&rm, &meta()), ErrorKind::RoadmapFile, "components disagree");
        let mut rm = small_roadmap(true);
        rm.topology.as_mut().unwrap().critical[0] = u32::MAX - 1;
        expect_err(&encode(&rm, &meta()), ErrorKind::RoadmapFile, "critical point");
    }

    #[test]
    fn a_roadmap_of_another_scene_robot_or_space_is_refused() {
        let bytes = encode(&small_roadmap(true), &meta());
        let bounds = Aabb::new(Point3::new(-10.0, -10.0, -1.0), Point3::new(10.0, 10.0, 1.0));
        let other_world =
            World::new(bounds, vec![("wall".into(), Iso::identity(), vec![Piece::cuboid(V3::new(0.5, 4.0, 1.0), Iso::translation(0.0, 6.0, 0.0)).unwrap()])]);
        let e = decode(&bytes, "f", Arc::new(other_world), Arc::new(planar_box_robot())).err().unwrap();
        assert_eq!(e.kind, ErrorKind::Scene);
        assert!(e.to_string().contains("another scene ('room'"), "{e}");
        let other_robot = RobotModel::new(
            "box",
            crate::robot::BaseKind::Planar3,
            Iso::identity(),
            vec![crate::robot::tests::box_link("body", 1.0, 0.6, 0.5, V3::zeros())],
            vec![],
            &[],
        )
        .unwrap();
        let e = decode(&bytes, "f", Arc::new(walled_room()), Arc::new(other_robot)).err().unwrap();
        assert_eq!(e.kind, ErrorKind::Robot);
        assert!(e.to_string().contains("another robot"), "{e}");
        let mut rm = small_roadmap(false);
        rm.params.resolution = Some((0.03, 0.05));
        let e = reload(&encode(&rm, &meta())).err().unwrap();
        assert_eq!(e.kind, ErrorKind::Config);
        assert!(e.to_string().contains("resolution of DOF 0: saved 0.02, now 0.03"), "{e}");
    }

    #[test]
    fn saving_is_atomic_and_loading_reads_it_back() {
        let dir = std::env::temp_dir().join(format!("morseplan-save-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("room.mpmap");
        let rm = small_roadmap(true);
        save(&rm, &meta(), &path).unwrap();
        save(&rm, &meta(), &path).unwrap();
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left.len(), 1, "no temporary file is left behind: {left:?}");
        let (back, _) = load(&path, Arc::new(walled_room()), Arc::new(planar_box_robot())).unwrap();
        assert_eq!(back.complex.edges, rm.complex.edges);
        let e = load(&dir.join("missing.mpmap"), Arc::new(walled_room()), Arc::new(planar_box_robot())).err().unwrap();
        assert_eq!(e.kind, ErrorKind::RoadmapFile);
        let e = save(&rm, &meta(), &dir.join("no-such-folder").join("x.mpmap")).err().unwrap();
        assert_eq!(e.kind, ErrorKind::Config);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
