//! The memory budget: the most memory one dense computation or one generated mesh may ask
//! for before softgrasp refuses it with a [`BudgetError`] naming the bytes it would need.
//!
//! Dense matrices grow with the square of the problem (the 2m × 2m boundary compliance, the
//! BEM H, G and LU matrices, the spectral engine's K, U and Uᵀ); a large mesh or a fine size
//! would otherwise abort the process inside the allocator, or swap the machine to a halt.
//! Every such allocation is estimated first and compared with the budget:
//!
//! - the default is [`DEFAULT_MEMORY_BUDGET`] (4 GiB);
//! - the environment variable [`BUDGET_ENV`] (`SOFTGRASP_MEMORY_BUDGET`) overrides it for a
//!   process, in bytes with an optional `K`, `M`, `G` or `T` suffix (powers of 1024), e.g.
//!   `SOFTGRASP_MEMORY_BUDGET=16G`; it is read once, on the first check;
//! - [`set_memory_budget`] overrides both from code (a program embedding the library, tests).
//!
//! The budget bounds each computation on its own (it is not a running total of the process).

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

/// The budget when nothing overrides it: 4 GiB.
pub const DEFAULT_MEMORY_BUDGET: u64 = 4 << 30;

/// The environment variable that overrides the default budget (bytes, optional K/M/G/T).
pub const BUDGET_ENV: &str = "SOFTGRASP_MEMORY_BUDGET";

/// 0 means "no override from code".
static OVERRIDE: AtomicU64 = AtomicU64::new(0);
static FROM_ENV: OnceLock<Option<u64>> = OnceLock::new();

/// A computation that would need more memory than the budget allows.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{what} needs about {} ({elements} entries of 8 bytes or equivalent), more than the memory budget of {}; \
     use a coarser mesh or size, or raise the budget with {BUDGET_ENV} (bytes, e.g. 16G)",
    human_bytes(*bytes),
    human_bytes(*budget)
)]
pub struct BudgetError {
    /// What was refused ("the boundary compliance (2m × 2m)", …).
    pub what: &'static str,
    /// Number of 8-byte entries (or their equivalent) it needs.
    pub elements: u64,
    /// Bytes it needs.
    pub bytes: u64,
    /// The budget in force (bytes).
    pub budget: u64,
}

/// The budget in force (bytes): [`set_memory_budget`], else [`BUDGET_ENV`], else the default.
pub fn memory_budget() -> u64 {
    match OVERRIDE.load(Ordering::Relaxed) {
        0 => env_budget().unwrap_or(DEFAULT_MEMORY_BUDGET),
        b => b,
    }
}

/// The budget [`BUDGET_ENV`] sets, if it is set and readable.
pub fn env_budget() -> Option<u64> {
    *FROM_ENV.get_or_init(|| std::env::var(BUDGET_ENV).ok().and_then(|s| parse_bytes(&s)))
}

/// Overrides the budget for the whole process (`None` returns to the environment or default).
/// A budget of 0 bytes is treated as `None`.
pub fn set_memory_budget(bytes: Option<u64>) {
    OVERRIDE.store(bytes.unwrap_or(0), Ordering::Relaxed);
}

/// Reads a byte count: an integer or decimal number with an optional suffix `K`, `M`, `G`,
/// `T` (powers of 1024; `KiB`, `MB`, … are accepted too). `None` for anything else, for 0 and
/// for counts beyond `u64`.
pub fn parse_bytes(s: &str) -> Option<u64> {
    let t = s.trim();
    let digits = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == 'E' || c == '+'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(digits);
    let value: f64 = num.parse().ok()?;
    let scale = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 1.0,
        "K" | "KB" | "KIB" => 1024.0,
        "M" | "MB" | "MIB" => 1024.0 * 1024.0,
        "G" | "GB" | "GIB" => 1024.0 * 1024.0 * 1024.0,
        "T" | "TB" | "TIB" => 1024.0 * 1024.0 * 1024.0 * 1024.0,
        _ => return None,
    };
    let bytes = value * scale;
    (bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64).then_some(bytes as u64)
}

/// `n` bytes for people: "1.5 GiB".
pub fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["bytes", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} bytes")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Entries of `copies` dense `rows` × `cols` matrices (saturating: never overflows).
pub fn dense_entries(rows: usize, cols: usize, copies: usize) -> u64 {
    (rows as u64)
        .saturating_mul(cols as u64)
        .saturating_mul(copies as u64)
}

/// Checks that `elements` entries of 8 bytes fit in the budget.
pub fn check_entries(what: &'static str, elements: u64) -> Result<(), BudgetError> {
    check_bytes(what, elements, elements.saturating_mul(8))
}

/// Checks that `bytes` (for `elements` entries or items) fit in the budget.
pub fn check_bytes(what: &'static str, elements: u64, bytes: u64) -> Result<(), BudgetError> {
    let budget = memory_budget();
    if bytes > budget {
        return Err(BudgetError {
            what,
            elements,
            bytes,
            budget,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_counts_parse_with_binary_suffixes() {
        assert_eq!(parse_bytes("4096"), Some(4096));
        assert_eq!(parse_bytes("16G"), Some(16 << 30));
        assert_eq!(parse_bytes(" 512 MiB "), Some(512 << 20));
        assert_eq!(parse_bytes("1.5k"), Some(1536));
        assert_eq!(parse_bytes("2e9"), Some(2_000_000_000));
        for bad in ["", "0", "-1", "G", "12 parsecs", "1e300", "NaN", "inf"] {
            assert_eq!(parse_bytes(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn entry_counts_saturate_instead_of_overflowing() {
        assert_eq!(dense_entries(usize::MAX, usize::MAX, 3), u64::MAX);
        assert_eq!(dense_entries(1000, 2000, 3), 6_000_000);
        let e = check_entries("a test matrix", u64::MAX).unwrap_err();
        assert_eq!(e.bytes, u64::MAX);
        assert!(e.to_string().contains("a test matrix"), "{e}");
        assert!(check_entries("a small matrix", 1000).is_ok());
        assert_eq!(human_bytes(3 << 30), "3.0 GiB");
        assert_eq!(human_bytes(12), "12 bytes");
    }
}
