//! Sizes refused before anything is allocated, in one place.
//!
//! An argument or a model can ask for memory without bound (`votes=10**6`,
//! a model declaring a million points per segment), and an allocation that
//! fails aborts the process: no error reaches the caller. Every size that
//! an argument or a model controls is checked here first, against a fixed
//! limit and against the memory the system says is available, and an
//! oversized request is an [`Error::InvalidArgument`] naming the argument
//! and the limit.

use crate::error::{Error, Result};

/// Most points per preprocessed segment (`num_points`, a model's `P`): 64
/// times the paper's 1024.
pub const MAX_NUM_POINTS: usize = 1 << 16;

/// Most resamplings per segment (`votes`).
pub const MAX_VOTES: usize = 1 << 10;

/// Most floats in one preprocessed batch (1 GiB of f32): `preprocess`
/// refuses more, and `sample_batch` as many sampling indices.
pub const MAX_BATCH_FLOATS: usize = 1 << 28;

/// Most floats `segment` hands a scorer in one call (48 MiB of f32: 4096
/// segments of 1024 points), unless `batch_size` asks for fewer: memory
/// stays bounded whatever the cloud, and Ctrl-C is seen between calls.
pub const SCORER_BATCH_FLOATS: usize = 3 << 22;

/// Checks `value` of `argument` against `1..=max`.
pub fn check_count(argument: &str, value: usize, max: usize, what: &str) -> Result<()> {
    if value == 0 {
        return Err(Error::invalid(argument, format!("expected at least 1 {what}")));
    }
    if value > max {
        return Err(Error::invalid(argument, format!("expected at most {max} {what}, got {value}")));
    }
    Ok(())
}

/// Checks that `count` elements of `size` bytes each, for `what`, are no
/// more than `max` elements and fit in the memory available; errors name
/// `argument`. `count` is `None` when computing it overflowed.
pub fn check_alloc(argument: &str, what: &str, count: Option<usize>, size: usize, max: usize) -> Result<()> {
    let gib = |bytes: u128| bytes as f64 / (1u64 << 30) as f64;
    let Some(count) = count.filter(|&c| c <= max) else {
        let need =
            count.map_or_else(|| "more than 2^64".to_string(), |c| format!("{:.1} GiB", gib(c as u128 * size as u128)));
        return Err(Error::invalid(
            argument,
            format!("{what} needs {need}, above the limit of {:.1} GiB", gib(max as u128 * size as u128)),
        ));
    };
    let bytes = count as u128 * size as u128;
    if let Some(free) = available_memory() {
        if bytes > free as u128 {
            return Err(Error::invalid(
                argument,
                format!(
                    "{what} needs {:.1} GiB, more than the {:.1} GiB of memory available",
                    gib(bytes),
                    gib(free as u128)
                ),
            ));
        }
    }
    Ok(())
}

/// The memory this process may still allocate, where the system says:
/// `MemAvailable` of `/proc/meminfo`, less where a cgroup (v2) limit is
/// nearer. `None` elsewhere: then only the fixed limits apply.
pub fn available_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = meminfo
        .lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))?
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()?;
    let mut free = kib.saturating_mul(1024);
    let read = |name: &str| std::fs::read_to_string(format!("/sys/fs/cgroup/{name}")).ok()?.trim().parse::<u64>().ok();
    if let (Some(max), Some(current)) = (read("memory.max"), read("memory.current")) {
        free = free.min(max.saturating_sub(current));
    }
    Some(free)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_allocations_are_checked() {
        assert!(check_count("votes", 1, MAX_VOTES, "vote").is_ok());
        for bad in [0, MAX_VOTES + 1] {
            let msg = check_count("votes", bad, MAX_VOTES, "vote").unwrap_err().to_string();
            assert!(msg.starts_with("invalid votes: expected at"), "{msg}");
        }
        assert!(check_alloc("segments", "x", Some(1000), 4, MAX_BATCH_FLOATS).is_ok());
        let msg = check_alloc("segments", "preprocessing", Some(MAX_BATCH_FLOATS + 1), 4, MAX_BATCH_FLOATS)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("invalid segments: preprocessing needs 1.0 GiB, above the limit of 1.0 GiB"), "{msg}");
        let msg = check_alloc("segments", "x", None, 4, MAX_BATCH_FLOATS).unwrap_err().to_string();
        assert!(msg.contains("more than 2^64"), "{msg}");
        if let Some(free) = available_memory() {
            let msg = check_alloc("a", "x", Some((free / 4 + 1) as usize), 4, usize::MAX).unwrap_err().to_string();
            assert!(msg.contains("of memory available"), "{msg}");
        }
    }
}
