//! The range checks every spec uses as it converts into its domain type: each names the key it
//! checks (relative to the spec's own table) and says what was expected and what it got.

use std::collections::HashSet;

use super::error::Invalid;

/// The result of one check.
pub type Check = Result<(), Invalid>;

/// `ok`, or a refusal of `key` saying what was expected.
pub fn need(ok: bool, key: &str, expected: impl Into<String>) -> Check {
    if ok {
        Ok(())
    } else {
        Err(Invalid::at(key, expected))
    }
}

/// `v` finite and in [lo, hi].
pub fn within(v: f64, [lo, hi]: [f64; 2]) -> bool {
    v.is_finite() && (lo..=hi).contains(&v)
}

/// `v` finite and in [lo, hi].
pub fn range(key: &str, v: f64, [lo, hi]: [f64; 2], what: &str) -> Check {
    need(
        within(v, [lo, hi]),
        key,
        format!("expected {what} in [{lo}, {hi}], got {v}"),
    )
}

/// `v` finite, above `lo` (exclusive) and at most `hi`.
pub fn above(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Check {
    need(
        v.is_finite() && v > lo && v <= hi,
        key,
        format!("expected {what} in ({lo}, {hi}], got {v}"),
    )
}

/// Every entry of `v` in [lo, hi].
pub fn each(key: &str, v: &[f64], bounds: [f64; 2], what: &str) -> Check {
    let [lo, hi] = bounds;
    need(
        v.iter().all(|x| within(*x, bounds)),
        key,
        format!("expected {what} in [{lo}, {hi}] each, got {v:?}"),
    )
}

/// No item twice.
pub fn distinct<T: Eq + std::hash::Hash>(key: &str, items: &[T], what: &str) -> Check {
    let mut seen = HashSet::new();
    need(
        items.iter().all(|i| seen.insert(i)),
        key,
        format!("each {what} may appear once"),
    )
}

/// A whole number in [lo, hi].
pub fn count(key: &str, v: usize, [lo, hi]: [usize; 2], what: &str) -> Check {
    need(
        (lo..=hi).contains(&v),
        key,
        format!("expected {what} in [{lo}, {hi}], got {v}"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_key_the_range_and_the_value() {
        assert!(range("ts_s", 2.0, [0.01, 600.0], "a period (s)").is_ok());
        let e = range("ts_s", f64::NAN, [0.01, 600.0], "a period (s)").unwrap_err();
        assert_eq!(
            e.to_string(),
            "ts_s: expected a period (s) in [0.01, 600], got NaN"
        );
        let e = above("rho", 0.0, 0.0, 1.0, "ρ").unwrap_err();
        assert_eq!(e.to_string(), "rho: expected ρ in (0, 1], got 0");
        assert!(above("rho", 1.0, 0.0, 1.0, "ρ").is_ok());
        let e = each("q_diag", &[1.0, -1.0], [0.0, 1e6], "weights").unwrap_err();
        assert_eq!(e.key.to_string(), "q_diag");
        assert!(distinct("trackers", &["a", "b", "a"], "tracker").is_err());
        assert!(count("rounds", 0, [1, 1000], "rounds").is_err());
        let e = need(false, "uavs[0].start", "x").unwrap_err();
        assert_eq!(e.key.to_string(), "uavs[0].start");
    }
}
