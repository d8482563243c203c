//! Wider vector instructions where the CPU has them, chosen at run time.
//!
//! The crate is built for baseline x86-64 (SSE2, four floats a vector, no
//! gather), so it runs on any x86-64 machine. A few measured hot loops are
//! compiled a second time with AVX2 enabled and called when the CPU has it
//! (`is_x86_feature_detected!`, a cached load): the row loops of rendering
//! (eight floats a vector) and the 8-bit quantiser (whose table lookups
//! become gathers). Both versions run the same operations in the same order
//! (AVX2 alone enables no fused multiply-add, and nothing is reassociated),
//! so they give the same bits; tests compare them. Calling a function
//! compiled for a feature the caller was not compiled for is the crate's
//! only `unsafe`: each call sits behind the detection, with its reason.

/// Whether this CPU runs AVX2 (always false off x86-64).
#[inline]
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
