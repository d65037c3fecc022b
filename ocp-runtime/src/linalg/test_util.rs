//! Deterministic pseudo-random numbers for the unit tests of the solver's kernels.

/// The next number in [-1, 1) of a 64-bit linear congruential sequence (Knuth's MMIX
/// constants): reproducible without a dependency.
pub(crate) fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}
