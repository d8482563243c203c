//! What the unit tests share.

/// Marsaglia's xorshift64 from `seed` (not 0): the tests' reproducible noise.
pub(crate) fn xorshift(mut seed: u64) -> impl FnMut() -> u64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    }
}
