//! Seeded random streams: one PCG stream per (run seed, purpose), so no two uses of
//! randomness share a stream and results never depend on the order of their use.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// What a random stream is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Purpose {
    /// The initial displacement of every vertex.
    InitialNoise,
    /// Ornstein–Uhlenbeck noise of the junction tensions.
    Tension,
    /// Tensions drawn for junctions created by T1 transitions.
    T1,
}

impl Purpose {
    fn id(self) -> u64 {
        match self {
            Purpose::InitialNoise => 1,
            Purpose::Tension => 2,
            Purpose::T1 => 3,
        }
    }
}

/// SplitMix64 finaliser: a bijective mixer with good avalanche.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream of `purpose` for the run seeded with `seed`.
pub fn stream(seed: u64, purpose: Purpose) -> Pcg64 {
    let s = mix64(seed ^ mix64(purpose.id()));
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&s.to_le_bytes());
    bytes[8..16].copy_from_slice(&mix64(s).to_le_bytes());
    bytes[16..24].copy_from_slice(&mix64(purpose.id()).to_le_bytes());
    bytes[24..].copy_from_slice(&mix64(s ^ purpose.id()).to_le_bytes());
    Pcg64::from_seed(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_by_purpose_and_seed_and_repeat() {
        let draw = |seed, p| -> Vec<u64> {
            let mut r = stream(seed, p);
            (0..4).map(|_| r.random()).collect()
        };
        assert_eq!(draw(7, Purpose::Tension), draw(7, Purpose::Tension));
        assert_ne!(draw(7, Purpose::Tension), draw(7, Purpose::T1));
        assert_ne!(draw(7, Purpose::Tension), draw(8, Purpose::Tension));
    }
}
