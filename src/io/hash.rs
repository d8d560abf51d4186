//! The catalog's content hash: what the lock file records of every input and output, what
//! `poecal.lock` compares to decide a skip, and what a Parquet table's stamp holds
//! ([`crate::table::stamp`]). Four independent lanes keep it near memory speed (FNV-1a, the
//! hash before, went byte by byte: skipping every stage of the 1-hour bench session, which
//! hashes its 1 GB of logs and tables, took 2.5–2.7 s with it and 0.72–0.75 s with this).

use std::io::{Read, Write};
use std::path::Path;

/// Odd multiplier of the lanes (2⁶⁴ / φ).
const P: u64 = 0x9e37_79b9_7f4a_7c15;

/// A 64-bit content hash: four lanes over consecutive 8-byte words, each
/// h ← rotl((h ⊕ w)·P, 29), then the lanes and the length mixed the same way. Each step is a
/// bijection of the lane for a given word and injective in the word for a given lane, so
/// changing any one word always changes the hash; other changes collide with probability
/// about 2⁻⁶⁴. Not cryptographic.
#[derive(Clone, Debug)]
pub struct Hasher {
    lanes: [u64; 4],
    tail: [u8; 32],
    n_tail: usize,
    len: u64,
}

impl Default for Hasher {
    fn default() -> Self {
        Hasher {
            lanes: [
                0x243f_6a88_85a3_08d3,
                0x1319_8a2e_0370_7344,
                0xa409_3822_299f_31d0,
                0x082e_fa98_ec4e_6c89,
            ],
            tail: [0; 32],
            n_tail: 0,
            len: 0,
        }
    }
}

fn mix(h: u64, w: u64) -> u64 {
    (h ^ w).wrapping_mul(P).rotate_left(29)
}

impl Hasher {
    fn block(lanes: &mut [u64; 4], b: &[u8]) {
        for (i, lane) in lanes.iter_mut().enumerate() {
            let mut w = [0u8; 8];
            w.copy_from_slice(&b[8 * i..8 * i + 8]);
            *lane = mix(*lane, u64::from_le_bytes(w));
        }
    }

    /// Adds bytes (any split of the same bytes gives the same hash).
    pub fn update(&mut self, mut data: &[u8]) {
        self.len += data.len() as u64;
        if self.n_tail > 0 {
            let take = (32 - self.n_tail).min(data.len());
            self.tail[self.n_tail..self.n_tail + take].copy_from_slice(&data[..take]);
            self.n_tail += take;
            data = &data[take..];
            if self.n_tail < 32 {
                return;
            }
            let tail = self.tail;
            Self::block(&mut self.lanes, &tail);
            self.n_tail = 0;
        }
        let mut blocks = data.chunks_exact(32);
        for b in &mut blocks {
            Self::block(&mut self.lanes, b);
        }
        let rest = blocks.remainder();
        self.tail[..rest.len()].copy_from_slice(rest);
        self.n_tail = rest.len();
    }

    /// The hash of the bytes so far, and their number.
    pub fn finish(&self) -> (u64, u64) {
        let mut lanes = self.lanes;
        if self.n_tail > 0 {
            let mut last = [0u8; 32];
            last[..self.n_tail].copy_from_slice(&self.tail[..self.n_tail]);
            Self::block(&mut lanes, &last);
        }
        let h = lanes.iter().fold(mix(0, self.len), |h, &l| mix(h, l));
        (h ^ (h >> 32), self.len)
    }
}

/// A writer that hashes what goes through it.
pub struct HashingWriter<W> {
    inner: W,
    hasher: Hasher,
}

impl<W: Write> HashingWriter<W> {
    pub fn new(inner: W) -> Self {
        HashingWriter {
            inner,
            hasher: Hasher::default(),
        }
    }

    /// The hash and length of everything written.
    pub fn finish(&self) -> (u64, u64) {
        self.hasher.finish()
    }
}

impl<W: Write> Write for HashingWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The hash and length of everything `r` yields.
pub fn hash_reader(mut r: impl Read) -> std::io::Result<(u64, u64)> {
    let mut h = Hasher::default();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        match r.read(&mut buf) {
            Ok(0) => return Ok(h.finish()),
            Ok(n) => h.update(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// FNV-1a (64 bit) of bytes, continuing from `h`. Not cryptographic: it detects changes.
pub fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The FNV-1a offset basis (the hash of no bytes).
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a of a string as 16 hex digits.
pub fn hash_str(text: &str) -> String {
    format!("{:016x}", fnv1a(text.as_bytes(), FNV_OFFSET))
}

/// The content hash the lock file records ([`Hasher`]); a lock written with another one
/// (FNV-1a, before) is stale as a whole.
pub const CONTENT_HASH: &str = "poecal-lanes64-v1";

/// Content hash of a file ([`Hasher`]), as 16 hex digits.
pub fn hash_file(path: &Path) -> std::io::Result<String> {
    let (h, _) = hash_reader(std::fs::File::open(path)?)?;
    Ok(hex(h))
}

/// A content hash as 16 hex digits.
pub fn hex(h: u64) -> String {
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(n: usize) -> Vec<u8> {
        (0..n).map(|i| ((i * 7919 + i / 13) % 251) as u8).collect()
    }

    #[test]
    fn any_split_gives_the_same_hash_and_every_byte_counts() {
        let data = bytes(10_007);
        let mut whole = Hasher::default();
        whole.update(&data);
        let want = whole.finish();
        for split in [1, 3, 31, 32, 33, 64, 1000, 4096] {
            let mut h = Hasher::default();
            data.chunks(split).for_each(|c| h.update(c));
            assert_eq!(h.finish(), want, "split {split}");
        }
        // one bit anywhere, a byte less, a zero byte more: all different
        for i in [0, 1, 31, 32, 5000, 10_006] {
            let mut d = data.clone();
            d[i] ^= 1;
            let mut h = Hasher::default();
            h.update(&d);
            assert_ne!(h.finish().0, want.0, "bit flip at {i}");
        }
        let mut h = Hasher::default();
        h.update(&data[..data.len() - 1]);
        assert_ne!(h.finish().0, want.0);
        let mut h = Hasher::default();
        h.update(&data);
        h.update(&[0]);
        assert_ne!(h.finish().0, want.0);
    }
}
