//! Reproducible randomness: one ChaCha20 stream per (study seed, error source, trial).
//!
//! The 256-bit ChaCha20 key is built from the study seed and the error source:
//! three words of SplitMix64 output of the seed (each a bijection of the seed) and,
//! as the fourth word, the source tag. The 64-bit ChaCha stream (nonce) is the trial
//! index. Distinct (seed, source, trial) triples therefore give distinct
//! (key, nonce) pairs, which ChaCha20 turns into independent streams.
//!
//! Consequences the Monte Carlo relies on:
//! - a trial's draws depend only on (seed, trial), never on which thread or which
//!   shard runs it, nor on how many trials run before it;
//! - each error source has its own stream, so switching one source off or
//!   rescaling it leaves every other source's draws unchanged (common random
//!   numbers across sensitivity runs).
//!
//! The construction is spelled out here instead of relying on `seed_from_u64`, whose
//! seed expansion is an implementation detail of `rand_core`.

use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;

/// The independent random inputs of a trial; the discriminant is the key tag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RandomSource {
    /// Initial position/velocity offset.
    InitialState = 1,
    /// Drag coefficient bias.
    DragCoefficient = 2,
    /// Radiation pressure coefficient bias.
    RadiationCoefficient = 3,
    /// Maneuver magnitude error.
    ManeuverMagnitude = 4,
    /// Maneuver direction error (cone and azimuth angles).
    ManeuverDirection = 5,
    /// Stochastic acceleration kicks.
    StochasticAcceleration = 6,
    /// F10.7 and ap scale factors.
    SpaceWeather = 7,
}

/// SplitMix64 (Steele, Lea and Flood 2014): golden-ratio increment and the
/// `mix64variant13` finaliser, a bijection of the 64-bit state.
fn splitmix64(state: u64) -> u64 {
    let mut z = state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The generator for one error source of one trial of the single-burn study.
pub fn trial_rng(study_seed: u64, trial_index: u64, source: RandomSource) -> ChaCha20Rng {
    tagged_rng(study_seed, trial_index, source as u64)
}

/// The generator keyed by (study seed, `tag`) on stream `trial_index`: the one
/// construction behind every Monte Carlo stream. The single-burn study's tags are
/// the [`RandomSource`] discriminants (1-7); the campaign study's are 101 and up
/// (`campaign_mc`, one tag per source and burn), so the two never share a key.
pub fn tagged_rng(study_seed: u64, trial_index: u64, tag: u64) -> ChaCha20Rng {
    const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;
    let words = [
        splitmix64(study_seed.wrapping_add(GAMMA)),
        splitmix64(study_seed.wrapping_add(GAMMA.wrapping_mul(2))),
        splitmix64(study_seed.wrapping_add(GAMMA.wrapping_mul(3))),
        tag,
    ];
    let mut key = [0u8; 32];
    for (chunk, w) in key.chunks_exact_mut(8).zip(words) {
        chunk.copy_from_slice(&w.to_le_bytes());
    }
    let mut rng = ChaCha20Rng::from_seed(key);
    rng.set_stream(trial_index);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn splitmix_reference_value() {
        // First output of SplitMix64 seeded with 0 (state 0 + gamma), the value in the
        // reference implementation's test vectors (Vigna, prng.di.unimi.it splitmix64.c).
        assert_eq!(splitmix64(0x9e37_79b9_7f4a_7c15), 0xe220_a839_7b1d_cdaf);
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = {
            let mut r = trial_rng(1, 5, RandomSource::InitialState);
            (0..4).map(|_| r.random()).collect()
        };
        let b: Vec<u64> = {
            let mut r = trial_rng(1, 5, RandomSource::InitialState);
            (0..4).map(|_| r.random()).collect()
        };
        assert_eq!(a, b);
        for (seed, trial, src) in [
            (2, 5, RandomSource::InitialState),
            (1, 6, RandomSource::InitialState),
            (1, 5, RandomSource::DragCoefficient),
        ] {
            let mut r = trial_rng(seed, trial, src);
            let c: Vec<u64> = (0..4).map(|_| r.random()).collect();
            assert_ne!(a, c);
        }
    }
}
