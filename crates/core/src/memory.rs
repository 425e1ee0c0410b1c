//! Memory checks for sizes that come from user input or files: a request is refused with
//! [`Error::OutOfMemory`] (Python: `MemoryError`), naming what was asked for and how many
//! bytes, before anything is allocated, instead of aborting the process when the allocator
//! fails (Rust aborts on a failed infallible allocation).
//!
//! Two checks, since either alone misses cases: [`check`] compares an estimate of the total
//! with the memory the machine can still give (Linux: `MemAvailable` plus free swap, read
//! from `/proc/meminfo`; elsewhere no estimate, so only the second check); [`reserve`] asks
//! the allocator fallibly (`Vec::try_reserve_exact`), which also catches sizes that overflow.

use crate::error::{Error, Result};

/// Bytes the machine can still allocate, as far as the system says (`None`: unknown).
pub fn available_bytes() -> Option<u128> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let field = |name: &str| -> Option<u128> {
        let line = text.lines().find(|l| l.starts_with(name))?;
        let kib: u128 = line[name.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
        Some(kib * 1024)
    };
    Some(field("MemAvailable:")? + field("SwapFree:").unwrap_or(0))
}

/// Refuses `bytes` for `what` when they exceed what the machine can give. `what` is built
/// only on failure ("a cloth of 40000 x 40000 particles").
pub fn check(bytes: u128, what: impl FnOnce() -> String) -> Result<()> {
    match available_bytes() {
        Some(free) if bytes > free => Err(Error::OutOfMemory { what: what(), bytes, available: Some(free) }),
        _ if bytes > isize::MAX as u128 => Err(Error::OutOfMemory { what: what(), bytes, available: None }),
        _ => Ok(()),
    }
}

/// Reserves room for `additional` more elements in `v`, fallibly.
pub fn reserve<T>(v: &mut Vec<T>, additional: usize, what: impl FnOnce() -> String) -> Result<()> {
    v.try_reserve_exact(additional).map_err(|_| Error::OutOfMemory {
        what: what(),
        bytes: additional as u128 * std::mem::size_of::<T>() as u128,
        available: available_bytes(),
    })
}

/// A `Vec` with room for `n` elements, allocated fallibly.
pub fn vec_with_capacity<T>(n: usize, what: impl FnOnce() -> String) -> Result<Vec<T>> {
    let mut v = Vec::new();
    reserve(&mut v, n, what)?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impossible_requests_are_errors_that_name_them() {
        let e = check(u128::MAX, || "the moon".into()).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("the moon") && text.contains("bytes"), "{text}");
        let mut v: Vec<[f64; 3]> = Vec::new();
        let e = reserve(&mut v, usize::MAX / 2, || "many points".into()).unwrap_err();
        assert!(matches!(e, Error::OutOfMemory { .. }) && e.to_string().contains("many points"));
        assert!(check(1024, || unreachable!()).is_ok());
        assert!(vec_with_capacity::<u8>(16, || unreachable!()).unwrap().capacity() >= 16);
    }

    #[test]
    fn available_memory_is_read_where_the_system_says() {
        if std::path::Path::new("/proc/meminfo").exists() {
            let free = available_bytes().expect("MemAvailable in /proc/meminfo");
            assert!(free > 1 << 20, "{free}");
        }
    }
}
