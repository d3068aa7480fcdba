//! XXH64 (seed 0), the checksum of roadmap files and the hash behind fingerprints. Written out
//! here rather than taken from a crate: the algorithm is small, fixed by its specification, and
//! a reader of docs/formats.md in another language can verify a file with any XXH64 library.

const P1: u64 = 0x9E37_79B1_85EB_CA87;
const P2: u64 = 0xC2B2_AE3D_27D4_EB4F;
const P3: u64 = 0x1656_67B1_9E37_79F9;
const P4: u64 = 0x85EB_CA77_C2B2_AE63;
const P5: u64 = 0x27D4_EB2F_1656_67C5;

#[inline]
fn round(acc: u64, input: u64) -> u64 {
    acc.wrapping_add(input.wrapping_mul(P2)).rotate_left(31).wrapping_mul(P1)
}

#[inline]
fn merge(acc: u64, v: u64) -> u64 {
    (acc ^ round(0, v)).wrapping_mul(P1).wrapping_add(P4)
}

#[inline]
fn read_u64(b: &[u8]) -> u64 {
    u64::from_le_bytes(b[..8].try_into().expect("8 bytes"))
}

/// A streaming XXH64 hasher: feed bytes with `update`, read the digest with `finish`.
#[derive(Clone)]
pub struct Xxh64 {
    v: [u64; 4],
    buf: [u8; 32],
    buffered: usize,
    total: u64,
}

impl Default for Xxh64 {
    fn default() -> Self {
        Self::new()
    }
}

impl Xxh64 {
    pub fn new() -> Self {
        Xxh64 { v: [P1.wrapping_add(P2), P2, 0, P1.wrapping_neg()], buf: [0; 32], buffered: 0, total: 0 }
    }

    fn stripe(&mut self, s: &[u8]) {
        for (k, v) in self.v.iter_mut().enumerate() {
            *v = round(*v, read_u64(&s[8 * k..]));
        }
    }

    pub fn update(&mut self, mut data: &[u8]) {
        self.total += data.len() as u64;
        if self.buffered > 0 {
            let take = (32 - self.buffered).min(data.len());
            self.buf[self.buffered..self.buffered + take].copy_from_slice(&data[..take]);
            self.buffered += take;
            data = &data[take..];
            if self.buffered < 32 {
                return;
            }
            let block = self.buf;
            self.stripe(&block);
            self.buffered = 0;
        }
        let mut chunks = data.chunks_exact(32);
        for s in &mut chunks {
            self.stripe(s);
        }
        let rest = chunks.remainder();
        self.buf[..rest.len()].copy_from_slice(rest);
        self.buffered = rest.len();
    }

    pub fn finish(&self) -> u64 {
        let mut h = if self.total >= 32 {
            let [v1, v2, v3, v4] = self.v;
            let h = v1.rotate_left(1).wrapping_add(v2.rotate_left(7)).wrapping_add(v3.rotate_left(12)).wrapping_add(v4.rotate_left(18));
            self.v.iter().fold(h, |h, &v| merge(h, v))
        } else {
            P5
        };
        h = h.wrapping_add(self.total);
        let mut rest = &self.buf[..self.buffered];
        while rest.len() >= 8 {
            h = (h ^ round(0, read_u64(rest))).rotate_left(27).wrapping_mul(P1).wrapping_add(P4);
            rest = &rest[8..];
        }
        if rest.len() >= 4 {
            let k = u32::from_le_bytes(rest[..4].try_into().expect("4 bytes")) as u64;
            h = (h ^ k.wrapping_mul(P1)).rotate_left(23).wrapping_mul(P2).wrapping_add(P3);
            rest = &rest[4..];
        }
        for &b in rest {
            h = (h ^ (b as u64).wrapping_mul(P5)).rotate_left(11).wrapping_mul(P1);
        }
        h ^= h >> 33;
        h = h.wrapping_mul(P2);
        h ^= h >> 29;
        h = h.wrapping_mul(P3);
        h ^ (h >> 32)
    }

    // Typed feeds for fingerprints: fixed widths, little-endian, so that a value hashes the
    // same on every machine.
    pub fn u8(&mut self, x: u8) {
        self.update(&[x]);
    }
    pub fn u64(&mut self, x: u64) {
        self.update(&x.to_le_bytes());
    }
    /// A float by its bits, with -0.0 taken as 0.0 and every NaN as one NaN: equal values
    /// hash equal.
    pub fn f64(&mut self, x: f64) {
        let x = if x == 0.0 {
            0.0
        } else if x.is_nan() {
            f64::NAN
        } else {
            x
        };
        self.u64(x.to_bits());
    }
    pub fn f64s(&mut self, xs: &[f64]) {
        self.u64(xs.len() as u64);
        for &x in xs {
            self.f64(x);
        }
    }
}

/// XXH64 of a byte string.
pub fn xxh64(data: &[u8]) -> u64 {
    let mut h = Xxh64::new();
    h.update(data);
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xxh64_matches_the_reference_vectors() {
        assert_eq!(xxh64(b""), 0xEF46_DB37_51D8_E999);
        assert_eq!(xxh64(b"a"), 0xD24E_C4F1_A98C_6E5B);
        assert_eq!(xxh64(b"abc"), 0x44BC_2CF5_AD77_0999);
        assert_eq!(xxh64(b"message digest"), 0x066E_D728_FCEE_B3BE);
        let seq: Vec<u8> = (0..768u32).map(|k| (k & 255) as u8).collect();
        assert_eq!(xxh64(&seq[..100]), 0x6AC1_E580_3216_6597);
        assert_eq!(xxh64(&seq), 0x8E03_C838_C596_036F);
    }

    #[test]
    fn streaming_in_pieces_equals_one_shot() {
        let data: Vec<u8> = (0..1000u32).map(|k| (k * 31 + 7) as u8).collect();
        for split in [0, 1, 7, 31, 32, 33, 64, 500, 999] {
            let mut h = Xxh64::new();
            h.update(&data[..split]);
            for c in data[split..].chunks(13) {
                h.update(c);
            }
            assert_eq!(h.finish(), xxh64(&data), "split at {split}");
        }
    }

    #[test]
    fn floats_hash_by_value() {
        let one = |x: f64| {
            let mut h = Xxh64::new();
            h.f64(x);
            h.finish()
        };
        assert_eq!(one(0.0), one(-0.0));
        assert_eq!(one(f64::NAN), one(-f64::NAN));
        assert_ne!(one(1.0), one(1.0 + f64::EPSILON));
    }
}
