//! Process memory policy of the binaries that plan: they allocate buffers of several MB per
//! query. This is process-wide policy, so it lives here and not in the pure core.

/// Keeps freed memory in the process instead of handing it back to the kernel, so that the
/// large buffers of each query (a model's tensors, guidance maps and their wire form: several MB
/// each on large maps) are reused rather than mapped again and paid for in page faults.
///
/// glibc serves allocations over its mmap threshold (128 KiB, rising up to 32 MiB as such blocks
/// are freed) with `mmap` and returns them with `munmap`, and trims the top of the heap once
/// 128 KiB of it is free. This sets the mmap threshold to 32 MiB, the trim threshold to 256 MiB
/// and the top pad to 16 MiB. The cost is a resident set that stays near its peak between
/// queries.
///
/// Call it once at the start of a binary. Process-wide; a no-op (returning false) where the C
/// library is not glibc. Returns true when every setting was accepted.
pub fn keep_heap_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes allocator parameters; it is called with valid
        // parameter numbers and values in their documented ranges.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20) == 1
                && libc::mallopt(libc::M_TOP_PAD, 16 << 20) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_accepts_the_settings() {
        assert!(super::keep_heap_memory());
        // Idempotent: a second call is accepted too.
        assert!(super::keep_heap_memory());
    }
}
