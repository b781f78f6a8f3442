//! Named random streams: one ChaCha8 generator per (scenario seed, robot index, purpose).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream for `purpose` (e.g. `"lidar"`) of robot `index` in a run seeded with `seed`.
/// Streams never share state, so adding a robot, a sensor or a thread never shifts another
/// stream's draws. The 256-bit ChaCha key is four splitmix64 outputs of a mix of the seed, the
/// index and the FNV-1a hash of the purpose.
pub fn stream_rng(seed: u64, index: u64, purpose: &str) -> ChaCha8Rng {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in purpose.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    let base = splitmix64(seed) ^ splitmix64(index.wrapping_add(0x5851_F42D_4C95_7F2D)).rotate_left(17) ^ h;
    let mut key = [0u8; 32];
    let mut s = base;
    for chunk in key.chunks_mut(8) {
        s = splitmix64(s);
        chunk.copy_from_slice(&s.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}
