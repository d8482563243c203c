//! What the binary asks of the system: physical memory for the default
//! frame budget, and the allocator's settings.

/// Half of the machine's physical memory, bytes (8 GiB if it cannot be read).
pub(crate) fn half_of_memory() -> u64 {
    // SAFETY: sysconf takes no pointers and only reads a system value.
    let (pages, size) = unsafe { (libc::sysconf(libc::_SC_PHYS_PAGES), libc::sysconf(libc::_SC_PAGESIZE)) };
    if pages > 0 && size > 0 {
        (pages as u64).saturating_mul(size as u64) / 2
    } else {
        8 << 30
    }
}

/// Fixes glibc's mmap threshold at 1 MiB and its trim threshold at 64 MiB:
/// left to rise, frame-sized buffers fragment the heap and peak memory
/// creeps with sequence length; trimmed at 128 KiB, each worker's heap is
/// handed back and faulted in again every frame (docs/bench.md, "Memory and length").
pub(crate) fn fixed_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
    }
}

/// Panics say themselves once, in the error's own words: a panic inside a
/// stage is caught by the library and reported as that stage's error, with
/// the panic's text, naming the file and frame. So the default hook's text
/// and backtrace are printed only when `RUST_BACKTRACE` asks for them.
pub(crate) fn quiet_panics() {
    let wanted = std::env::var("RUST_BACKTRACE").is_ok_and(|v| !v.is_empty() && v != "0");
    if !wanted {
        std::panic::set_hook(Box::new(|_| {}));
    }
}
