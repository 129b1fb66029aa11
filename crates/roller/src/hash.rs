//! Stateless integer-lattice hashing for the O(1) tiling.
//!
//! A 64-bit analogue of Perlin's nested permutation `P[P[x] + y]`: nesting two SplitMix64
//! finalisers gives no practical period (a permutation table of size N would repeat every N
//! tiles, which is visible on large surfaces).

/// The SplitMix64 finaliser: a bijection on `u64` with full avalanche.
#[inline(always)]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Spreads consecutive integers before the second mix so that neighbouring rows differ.
const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// Key derived from a user seed; pre-mixed so that seed 0 is as good as any other.
#[inline]
pub fn seed_key(seed: u64) -> u64 {
    mix64(seed ^ 0x6a09_e667_f3bc_c908)
}

/// First (column) stage of [`lattice_hash`]; lets a caller reuse it for two rows.
#[inline(always)]
pub fn column_hash(key: u64, i: i64) -> u64 {
    mix64(key ^ (i as u64))
}

/// Second (row) stage of [`lattice_hash`].
#[inline(always)]
pub fn row_hash(column: u64, j: i64) -> u64 {
    mix64(column ^ (j as u64).wrapping_mul(GOLDEN))
}

/// Hash of lattice point (i, j) under `key` (see [`seed_key`]).
#[inline(always)]
pub fn lattice_hash(key: u64, i: i64, j: i64) -> u64 {
    row_hash(column_hash(key, i), j)
}

/// Odd multipliers (from the golden ratio and √3) for [`corner_hash`].
const KX: u64 = 0x9e37_79b9_7f4a_7c15;
const KY: u64 = 0xbb67_ae85_84ca_a73b;

/// Hash of lattice point (i, j) with a single mix: the lattice is first folded linearly,
/// `key + i·KX + j·KY (mod 2⁶⁴)`, which two points share only if their difference (a, b)
/// solves `a·KX + b·KY ≡ 0`; for these constants the shortest such vector (Gauss lattice
/// reduction) is (−537236379, −3506656843), about 2³¹·⁷ tiles, so there is no period on any
/// surface one could render. The finaliser then
/// makes nearby points independent. One mix instead of two halves the lookup's critical path.
#[inline(always)]
pub fn corner_hash(key: u64, i: i64, j: i64) -> u64 {
    mix64(
        key.wrapping_add((i as u64).wrapping_mul(KX))
            .wrapping_add((j as u64).wrapping_mul(KY)),
    )
}

/// Maps a hash uniformly onto `0..n` by multiply-shift range reduction (no modulo bias worth
/// speaking of, and no division).
#[inline(always)]
pub fn pick(h: u64, n: u32) -> u32 {
    (((h >> 32) * n as u64) >> 32) as u32
}

/// FNV-1a, 64 bit: a stable (platform- and version-independent) checksum for fingerprints
/// and file bodies. Not cryptographic; it guards against accidents, not attacks.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a64::new();
    h.write(bytes);
    h.finish()
}

/// [`fnv1a64`] fed in pieces, for data that is not one contiguous slice (equal to
/// [`fnv1a64`] of the concatenation).
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a64(u64);

impl Fnv1a64 {
    /// The empty hash (FNV offset basis).
    pub fn new() -> Self {
        Fnv1a64(0xcbf2_9ce4_8422_2325)
    }

    /// Feeds `bytes`.
    #[inline]
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// The hash of everything fed so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

impl Default for Fnv1a64 {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pick_stays_in_range_and_covers_it() {
        let mut seen = [0u32; 5];
        for k in 0..10_000i64 {
            let c = pick(lattice_hash(seed_key(3), k, -k), 5);
            assert!(c < 5);
            seen[c as usize] += 1;
        }
        for s in seen {
            assert!((1800..2200).contains(&s), "{seen:?}");
        }
    }

    #[test]
    fn fnv_matches_reference_vectors() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn fnv_in_pieces_equals_fnv_of_the_whole() {
        let seed = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_nanos() as u64);
        for round in 0..64u64 {
            let key = mix64(seed ^ round);
            let len = (key % 300) as usize;
            let bytes: Vec<u8> = (0..len).map(|i| mix64(key ^ i as u64) as u8).collect();
            let mut h = Fnv1a64::new();
            let mut rest = &bytes[..];
            let mut k = key;
            while !rest.is_empty() {
                k = mix64(k);
                let (a, b) = rest.split_at((k % 17) as usize % (rest.len() + 1));
                h.write(a);
                rest = b;
            }
            assert_eq!(h.finish(), fnv1a64(&bytes), "seed {seed} round {round}");
        }
    }
}
