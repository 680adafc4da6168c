//! Fallible allocation of every table whose size depends on the input.
//!
//! `Vec::with_capacity` aborts the process when the allocator refuses; these
//! helpers go through `try_reserve_exact` and report
//! [`CoreError::Capacity`] instead. With Linux overcommit a huge reservation
//! may succeed and the first touch then gets the process killed, so a table
//! is also refused when it is larger than the memory the system reports
//! available ([`memory_limit`]).

use std::mem::size_of;

use crate::{CoreError, Result};

/// Tables below this size are never checked against [`memory_limit`]
/// (reading `/proc/meminfo` costs more than they do).
const GUARD_THRESHOLD: u128 = 1 << 24;

/// Environment variable that can lower the memory limit (bytes), e.g. to
/// test the guard or to share a machine.
pub const LIMIT_ENV: &str = "CONTEXT_DISCOVERY_MEMORY_LIMIT";

/// The bytes of `count` elements of `elem_size` bytes (no overflow: u128).
pub fn bytes_of(count: usize, elem_size: usize) -> u128 {
    count as u128 * elem_size as u128
}

/// `a * b` or a [`CoreError::Capacity`] naming `what` if it overflows `usize`.
pub fn checked_len(a: usize, b: usize, what: &str, elem_size: usize) -> Result<usize> {
    a.checked_mul(b).ok_or_else(|| CoreError::Capacity {
        what: what.to_string(),
        bytes: a as u128 * b as u128 * elem_size as u128,
    })
}

/// The value of `key` (in kB) in a `/proc/meminfo` text, in bytes.
fn meminfo_bytes(text: &str, key: &str) -> Option<u128> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: u128 = line[key.len()..]
        .trim_start_matches(':')
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// The memory a single table may take: the least of `MemAvailable` in
/// `/proc/meminfo`, the room left under a cgroup v2 limit, and
/// [`LIMIT_ENV`]; `None` (no guard) when none of them is known.
pub fn memory_limit() -> Option<u128> {
    let mut limit: Option<u128> = None;
    let mut lower = |v: u128| limit = Some(limit.map_or(v, |l| l.min(v)));
    if let Ok(text) = std::fs::read_to_string("/proc/meminfo") {
        if let Some(v) = meminfo_bytes(&text, "MemAvailable") {
            lower(v);
        }
    }
    let read = |p: &str| std::fs::read_to_string(p).ok();
    if let (Some(max), Some(cur)) = (
        read("/sys/fs/cgroup/memory.max"),
        read("/sys/fs/cgroup/memory.current"),
    ) {
        if let (Ok(max), Ok(cur)) = (max.trim().parse::<u128>(), cur.trim().parse::<u128>()) {
            lower(max.saturating_sub(cur));
        }
    }
    if let Some(v) = std::env::var(LIMIT_ENV)
        .ok()
        .and_then(|s| s.trim().parse().ok())
    {
        lower(v);
    }
    limit
}

/// Refuse `bytes` for `what` when it cannot plausibly be had: more than
/// `isize::MAX` or (for large requests) more than [`memory_limit`].
pub fn ensure_available(bytes: u128, what: &str) -> Result<()> {
    let refuse = || CoreError::Capacity {
        what: what.to_string(),
        bytes,
    };
    if bytes > isize::MAX as u128 {
        return Err(refuse());
    }
    if bytes >= GUARD_THRESHOLD && memory_limit().is_some_and(|limit| bytes > limit) {
        return Err(refuse());
    }
    Ok(())
}

/// An empty vector with room for exactly `len` elements.
pub fn vec_with_capacity<T>(len: usize, what: &str) -> Result<Vec<T>> {
    let bytes = bytes_of(len, size_of::<T>());
    ensure_available(bytes, what)?;
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| CoreError::Capacity {
        what: what.to_string(),
        bytes,
    })?;
    Ok(v)
}

/// `vec![value; len]`, fallibly.
pub fn vec_filled<T: Clone>(len: usize, value: T, what: &str) -> Result<Vec<T>> {
    let mut v = vec_with_capacity(len, what)?;
    v.resize(len, value);
    Ok(v)
}

/// `v.push(x)`, growing fallibly.
pub fn try_push<T>(v: &mut Vec<T>, x: T, what: &str) -> Result<()> {
    if v.len() == v.capacity() {
        v.try_reserve(1).map_err(|_| CoreError::Capacity {
            what: what.to_string(),
            bytes: bytes_of(v.len().saturating_mul(2).max(1), size_of::<T>()),
        })?;
    }
    v.push(x);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meminfo_is_parsed_in_bytes() {
        let text = "MemTotal:       24683612 kB\nMemAvailable:   1000 kB\n";
        assert_eq!(meminfo_bytes(text, "MemAvailable"), Some(1_024_000));
        assert_eq!(meminfo_bytes(text, "SwapTotal"), None);
    }

    #[test]
    fn impossible_sizes_are_capacity_errors() {
        let err = vec_with_capacity::<u64>(usize::MAX / 4, "a test table").unwrap_err();
        assert!(
            matches!(&err, CoreError::Capacity { what, bytes }
                if what == "a test table" && *bytes == (usize::MAX / 4) as u128 * 8),
            "{err}"
        );
        assert!(checked_len(usize::MAX, 2, "t", 1).is_err());
        assert_eq!(vec_filled(3, 7u8, "t").unwrap(), vec![7, 7, 7]);
    }

    #[test]
    fn tables_larger_than_the_machine_are_refused() {
        // Larger than any MemAvailable (1 PiB) but below isize::MAX: only the guard refuses it.
        if memory_limit().is_some() {
            assert!(ensure_available(1 << 50, "a huge table").is_err());
        }
        assert!(ensure_available(1 << 20, "a small table").is_ok());
    }
}
