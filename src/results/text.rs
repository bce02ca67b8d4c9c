//! How values and numbers read on the page: strings unquoted, numbers to a precision that fits
//! their size, intervals as mean [low, high].

use crate::study::stats::Interval;

/// Text of a value for a table (strings unquoted).
pub(super) fn text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

pub(super) fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.abs() < 1e-3 {
        format!("{x:.1e}")
    } else if x.abs() >= 100.0 {
        format!("{x:.1}")
    } else if x.abs() >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

pub(super) fn interval_text(i: &Interval) -> String {
    match i.ci95 {
        Some([lo, hi]) => format!("{} [{}, {}]", num(i.mean), num(lo), num(hi)),
        None => num(i.mean),
    }
}
