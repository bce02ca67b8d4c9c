//! What a study's runs say, as `study.json`: per point and tracker copy, n, mean, standard
//! deviation and the Student-t 95 % interval of every metric over the seeds; the paired
//! difference to the baseline tracker (same point, UAV, measurement model and seed) and, where a
//! run compares measurement models, to the same tracker under the first model. No clock, host
//! or path is in it, so equivalent studies give the same bytes.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::runs::{METRICS, RunRow};
use super::spec::{Axis, PlanEcho};
use crate::scenario::TrackerKind;

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; |error| < 1e-13 on the arguments used here).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised incomplete beta function I_x(a, b) by its continued fraction (modified
/// Lentz), using the symmetry I_x(a, b) = 1 − I_{1−x}(b, a) where that converges faster.
fn incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - incomplete_beta(1.0 - x, b, a);
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp() / a;
    let tiny = 1e-300;
    let (mut c, mut d) = (1.0, 1.0 - (a + b) * x / (a + 1.0));
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut f = d;
    for m in 1..300 {
        let m = m as f64;
        for numerator in [
            m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + numerator * d;
            if d.abs() < tiny {
                d = tiny;
            }
            c = 1.0 + numerator / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            f *= c * d;
        }
        if (c * d - 1.0).abs() < 1e-15 {
            break;
        }
    }
    front * f
}

/// t such that P(|T| ≤ t) = 0.95 for Student's t with `df` degrees of freedom: the half-width
/// factor of a 95 % interval. Two-sided tail: I_{df/(df+t²)}(df/2, 1/2) = 0.05, solved by
/// bisection (the tail falls monotonically in t).
pub fn t_975(df: usize) -> f64 {
    // Each df is solved once per process: a study's summary asks for the same few thousands of
    // times, and 200 bisection steps of the continued fraction dominated it.
    static SOLVED: std::sync::Mutex<Vec<(usize, f64)>> = std::sync::Mutex::new(Vec::new());
    let df = df.max(1);
    let mut solved = SOLVED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(&(_, t)) = solved.iter().find(|(d, _)| *d == df) {
        return t;
    }
    let t = solve_t_975(df as f64);
    solved.push((df, t));
    t
}

fn solve_t_975(df: f64) -> f64 {
    let tail = |t: f64| incomplete_beta(df / (df + t * t), df / 2.0, 0.5);
    let (mut lo, mut hi) = (0.0, 1e3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if tail(mid) > 0.05 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// n, mean, sample standard deviation and 95 % t-interval of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Sample size.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1); `None` for n = 1.
    pub std: Option<f64>,
    /// Student-t 95 % interval of the mean, [low, high]; `None` for n = 1.
    pub ci95: Option<[f64; 2]>,
}

impl Interval {
    /// The interval of `xs`; `None` when empty.
    pub fn of(xs: &[f64]) -> Option<Self> {
        if xs.is_empty() {
            return None;
        }
        let n = xs.len();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let (std, ci95) = if n > 1 {
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let std = var.sqrt();
            let half = t_975(n - 1) * std / (n as f64).sqrt();
            (Some(std), Some([mean - half, mean + half]))
        } else {
            (None, None)
        };
        Some(Self { n, mean, std, ci95 })
    }

    /// Whether the interval lies wholly above (1) or below (−1) zero, or straddles it (0).
    pub fn sign(&self) -> i8 {
        match self.ci95 {
            Some([lo, _]) if lo > 0.0 => 1,
            Some([_, hi]) if hi < 0.0 => -1,
            _ => 0,
        }
    }
}

/// A run that failed, with why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailedRun {
    /// Point index.
    pub point: usize,
    /// Seed.
    pub seed: u64,
    /// The error.
    pub error: String,
}

/// Statistics of one tracker copy at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CopyStats {
    /// The copy's index in a run.
    pub copy: usize,
    /// Tracker.
    pub tracker: String,
    /// UAV.
    pub uav: usize,
    /// Target.
    pub target: usize,
    /// Measurement model.
    pub measurement: String,
    /// Every metric over the seeds (metrics the copy never has are left out).
    pub metrics: BTreeMap<String, Interval>,
    /// Paired difference, this copy − the baseline copy, per seed.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub vs_baseline: Option<BTreeMap<String, Interval>>,
    /// Paired difference, this copy − the same tracker and UAV under the first measurement
    /// model of the run, per seed.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub vs_first_model: Option<ModelDifference>,
}

/// A paired difference to the same tracker under another measurement model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelDifference {
    /// The model compared against.
    pub against: String,
    /// The differences.
    pub metrics: BTreeMap<String, Interval>,
}

/// One point's statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointStats {
    /// Point index.
    pub point: usize,
    /// Its axis values by key.
    pub values: BTreeMap<String, serde_json::Value>,
    /// Runs (seeds) it has.
    pub runs: usize,
    /// Per copy.
    pub copies: Vec<CopyStats>,
}

/// The whole of `study.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyStats {
    /// What the study shows.
    pub description: String,
    /// `scenario` or `analytic`.
    pub kind: String,
    /// The baseline tracker of the paired differences and η.
    pub baseline: String,
    /// What "late" metrics cover.
    pub late_window: String,
    /// Runs in the whole study.
    pub runs_planned: usize,
    /// Runs with rows here.
    pub runs_done: usize,
    /// Runs that failed.
    pub runs_failed: usize,
    /// Whether every planned run is done or failed.
    pub complete: bool,
    /// Which slice of the study this folder holds (`I/N`), when sharded.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shard: Option<String>,
    /// The axes.
    pub axes: Vec<Axis>,
    /// Seeds per point.
    pub seeds: usize,
    /// Per point.
    pub points: Vec<PointStats>,
    /// Failed runs.
    pub failed: Vec<FailedRun>,
}

/// Mean/CI of each metric over `rows` (one copy's rows at one point).
fn metric_intervals(values: impl Fn(usize) -> Vec<f64>) -> BTreeMap<String, Interval> {
    METRICS
        .iter()
        .enumerate()
        .filter_map(|(i, name)| Interval::of(&values(i)).map(|iv| (name.to_string(), iv)))
        .collect()
}

/// Paired differences a − b over the seeds both have, per metric.
fn paired(a: &[&RunRow], b: &[&RunRow]) -> BTreeMap<String, Interval> {
    let by_seed: BTreeMap<u64, &RunRow> = b.iter().map(|r| (r.seed, *r)).collect();
    let pairs: Vec<(&RunRow, &RunRow)> = a
        .iter()
        .filter_map(|ra| by_seed.get(&ra.seed).map(|rb| (*ra, *rb)))
        .collect();
    metric_intervals(|i| {
        pairs
            .iter()
            .filter_map(|(ra, rb)| Some(ra.metrics[i]? - rb.metrics[i]?))
            .collect()
    })
}

/// The statistics of a study's rows (sorted into plan order) and failures.
pub fn study_stats(
    echo: &PlanEcho,
    rows: &[RunRow],
    failed: &[FailedRun],
    shard: Option<String>,
) -> StudyStats {
    let baseline = TrackerKind::BASELINE.name();
    // Rows by point, then by copy (BTreeMaps keep both in order).
    let mut grouped: BTreeMap<usize, BTreeMap<usize, Vec<&RunRow>>> = BTreeMap::new();
    for r in rows {
        grouped
            .entry(r.point)
            .or_default()
            .entry(r.copy)
            .or_default()
            .push(r);
    }
    let mut points = Vec::new();
    for (&p, copies) in &grouped {
        // Every group is non-empty: it was made by pushing a row.
        let first_model = copies
            .values()
            .next()
            .map(|rows| rows[0].measurement.clone());
        let find = |tracker: &str, uav: usize, measurement: &str| {
            copies.values().find(|rows| {
                let r = rows[0];
                r.tracker == tracker && r.uav == uav && r.measurement == measurement
            })
        };
        let mut stats = Vec::new();
        for (&c, mine) in copies {
            let r0 = mine[0];
            let vs_baseline = (r0.tracker != baseline)
                .then(|| find(baseline, r0.uav, &r0.measurement))
                .flatten()
                .map(|b| paired(mine, b));
            let vs_first_model = first_model
                .as_ref()
                .filter(|m| **m != r0.measurement)
                .and_then(|m| find(&r0.tracker, r0.uav, m).map(|o| (m.clone(), o)))
                .map(|(m, o)| ModelDifference {
                    against: m,
                    metrics: paired(mine, o),
                });
            stats.push(CopyStats {
                copy: c,
                tracker: r0.tracker.clone(),
                uav: r0.uav,
                target: r0.target,
                measurement: r0.measurement.clone(),
                metrics: metric_intervals(|i| mine.iter().filter_map(|r| r.metrics[i]).collect()),
                vs_baseline,
                vs_first_model,
            });
        }
        let idx = &echo.points[p];
        let mut seeds: Vec<u64> = copies.values().flatten().map(|r| r.seed).collect();
        seeds.sort_unstable();
        seeds.dedup();
        points.push(PointStats {
            point: p,
            values: echo
                .axes
                .iter()
                .zip(idx)
                .map(|(a, &j)| (a.key.clone(), a.values[j].clone()))
                .collect(),
            runs: seeds.len(),
            copies: stats,
        });
    }
    let mut runs: Vec<(usize, u64)> = rows.iter().map(RunRow::run).collect();
    runs.dedup();
    StudyStats {
        description: echo.description.clone(),
        kind: echo.kind.clone(),
        baseline: baseline.into(),
        late_window: "steps k ≥ m (t ≥ m·Ts), m = tracking.snapshots".into(),
        runs_planned: echo.runs(),
        runs_done: runs.len(),
        runs_failed: failed.len(),
        complete: runs.len() + failed.len() == echo.runs(),
        shard,
        axes: echo.axes.clone(),
        seeds: echo.seeds.len(),
        points,
        failed: failed.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        // Two-sided 95 % critical values of Student's t (any statistics table), to 4 decimals.
        for (df, t) in [
            (1, 12.7062),
            (2, 4.3027),
            (5, 2.5706),
            (10, 2.2281),
            (30, 2.0423),
            (49, 2.0096),
            (1000, 1.9623),
        ] {
            assert!(
                (t_975(df) - t).abs() < 5e-4,
                "df {df}: {} vs {t}",
                t_975(df)
            );
        }
    }

    #[test]
    fn intervals_by_hand() {
        // 1, 2, 3: mean 2, s = 1, half-width t(2)·1/√3 = 4.3027/1.7321 = 2.4841.
        let iv = Interval::of(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!((iv.n, iv.mean, iv.std), (3, 2.0, Some(1.0)));
        let [lo, hi] = iv.ci95.unwrap();
        assert!((hi - 2.0 - 2.4841).abs() < 1e-3 && (2.0 - lo - 2.4841).abs() < 1e-3);
        assert_eq!(iv.sign(), 0);
        assert_eq!(Interval::of(&[5.0]).unwrap().ci95, None);
        assert!(Interval::of(&[]).is_none());
    }
}
