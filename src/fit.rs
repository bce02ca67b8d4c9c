//! `skytrack fit`: learn a target's operator from a recorded track.
//!
//! The track is CSV with header `t,x,y` (seconds; metres east and north); a row whose `x` and
//! `y` are both empty is a missing measurement. The sampling period is the smallest time step of
//! the track unless given. Pairs and weights follow docs/design.md, "Learning the operator"
//! (see `skytrack_control::dmd`).

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use nalgebra::Vector2;
use serde::Serialize;
use skytrack_control::ControlError;
use skytrack_control::dmd::{
    DmdOptions, LearnedOperator, Observable, OnlineDmd, fit_batch, snapshot_pairs,
    weighted_residual,
};

use crate::config::source::{ReadError, clip, open_limited};

/// Largest track file read (bytes): about a million rows.
pub const MAX_TRACK_BYTES: u64 = 64 << 20;

/// A recorded track: time stamps with optional positions.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// (t, position) per data row, in file order (strictly increasing t).
    pub samples: Vec<(f64, Option<Vector2<f64>>)>,
}

/// What can be wrong with a track or a fit.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The file's content is malformed at a line.
    #[error("{source_name}:{line}: {reason}")]
    Malformed {
        /// File name as given.
        source_name: String,
        /// 1-based line number.
        line: usize,
        /// What was wrong and what was expected.
        reason: String,
    },
    /// The track is well formed but cannot be fitted.
    #[error("{source_name}: {reason}")]
    Unfittable {
        /// File name as given.
        source_name: String,
        /// Why.
        reason: String,
    },
    /// The file itself cannot be used (missing, not a regular file, too large).
    #[error("{source_name}")]
    Read {
        /// File name as given.
        source_name: String,
        /// Why.
        #[source]
        source: ReadError,
    },
    /// An option is out of range.
    #[error("--{option}: {reason}")]
    Option {
        /// The option.
        option: &'static str,
        /// What was expected.
        reason: String,
    },
}

impl Track {
    /// Reads and parses a track file (a regular UTF-8 file of at most [`MAX_TRACK_BYTES`]) one
    /// line at a time, so that memory grows with the rows, not the text; `source_name` is used
    /// in error messages.
    pub fn read(path: &Path, source_name: &str) -> Result<Self, FitError> {
        let unreadable = |source| FitError::Read {
            source_name: source_name.to_string(),
            source,
        };
        let (file, _) = open_limited(path, MAX_TRACK_BYTES).map_err(unreadable)?;
        let mut reader = BufReader::new(file.take(MAX_TRACK_BYTES + 1));
        let mut parser = TrackParser::new(source_name);
        let (mut bytes, mut line, mut read) = (Vec::new(), 0, 0u64);
        loop {
            bytes.clear();
            let n = reader
                .read_until(b'\n', &mut bytes)
                .map_err(|e| unreadable(ReadError::Io(e)))?;
            if n == 0 {
                return parser.finish();
            }
            (line, read) = (line + 1, read + n as u64);
            if read > MAX_TRACK_BYTES {
                return Err(unreadable(ReadError::TooLarge {
                    size: read,
                    limit: MAX_TRACK_BYTES,
                }));
            }
            let row = std::str::from_utf8(&bytes).map_err(|_| FitError::Malformed {
                source_name: source_name.to_string(),
                line,
                reason: "not UTF-8 text".into(),
            })?;
            parser.line(line, row)?;
        }
    }

    /// Parses the CSV text of a track; `source_name` is used in error messages.
    pub fn parse(text: &str, source_name: &str) -> Result<Self, FitError> {
        let mut parser = TrackParser::new(source_name);
        for (i, row) in text.lines().enumerate() {
            parser.line(i + 1, row)?;
        }
        parser.finish()
    }

    /// The smallest time step between rows (s).
    pub fn smallest_step_s(&self) -> f64 {
        self.samples
            .windows(2)
            .map(|w| w[1].0 - w[0].0)
            .fold(f64::INFINITY, f64::min)
    }
}

/// A track parsed line by line: the header `t,x,y` on the first non-blank line, then one row
/// per line.
struct TrackParser<'a> {
    source_name: &'a str,
    header_seen: bool,
    samples: Vec<(f64, Option<Vector2<f64>>)>,
}

impl<'a> TrackParser<'a> {
    fn new(source_name: &'a str) -> Self {
        Self {
            source_name,
            header_seen: false,
            samples: Vec::new(),
        }
    }

    fn bad(&self, line: usize, reason: String) -> FitError {
        FitError::Malformed {
            source_name: self.source_name.to_string(),
            line,
            reason,
        }
    }

    /// Takes line `line` (1-based) of the file.
    fn line(&mut self, line: usize, row: &str) -> Result<(), FitError> {
        let row = row.trim();
        if row.is_empty() {
            return Ok(());
        }
        if !self.header_seen {
            let header = row.trim_start_matches('\u{feff}');
            let names: Vec<String> = header
                .split(',')
                .map(|s| s.trim().to_ascii_lowercase())
                .collect();
            if names != ["t", "x", "y"] {
                return Err(self.bad(
                    line,
                    format!("expected the header `t,x,y`, found `{}`", clip(header)),
                ));
            }
            self.header_seen = true;
            return Ok(());
        }
        let sample = self.row(line, row)?;
        if let Some(&(prev, _)) = self.samples.last()
            && sample.0 <= prev
        {
            return Err(self.bad(
                line,
                format!(
                    "time {} s is not after the previous row's {prev} s",
                    sample.0
                ),
            ));
        }
        self.samples.push(sample);
        Ok(())
    }

    /// One data row `t,x,y` (`x` and `y` both empty: no measurement).
    fn row(&self, line: usize, row: &str) -> Result<(f64, Option<Vector2<f64>>), FitError> {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() != 3 {
            return Err(self.bad(
                line,
                format!(
                    "expected 3 fields `t,x,y`, found {} in `{}`",
                    fields.len(),
                    clip(row)
                ),
            ));
        }
        let number = |name: &str, s: &str| -> Result<f64, FitError> {
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(self.bad(
                    line,
                    format!(
                        "field `{name}`: expected a finite number, found `{}`",
                        clip(s)
                    ),
                )),
            }
        };
        let t = number("t", fields[0])?;
        let position = match (fields[1].is_empty(), fields[2].is_empty()) {
            (true, true) => None,
            (false, false) => Some(Vector2::new(
                number("x", fields[1])?,
                number("y", fields[2])?,
            )),
            _ => {
                return Err(self.bad(
                    line,
                    "`x` and `y` must both be given, or both be empty for a missing measurement"
                        .into(),
                ));
            }
        };
        Ok((t, position))
    }

    fn finish(self) -> Result<Track, FitError> {
        if !self.header_seen {
            return Err(self.bad(1, "the file is empty; expected a header `t,x,y`".into()));
        }
        if self.samples.len() < 2 {
            return Err(FitError::Unfittable {
                source_name: self.source_name.to_string(),
                reason: format!(
                    "{} data row(s); a track needs at least 2",
                    self.samples.len()
                ),
            });
        }
        Ok(Track {
            samples: self.samples,
        })
    }
}

/// Options of `skytrack fit`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Sampling period; default the track's smallest step.
    pub ts_s: Option<f64>,
    /// Forgetting factor ρ.
    pub rho: f64,
    /// Batch initialisation on the first M pairs, then rank-1 updates.
    pub online: Option<usize>,
    /// Noise variance for the correction (3.8).
    pub noise_var: Option<f64>,
    /// Stability-constrained fit.
    pub stable: bool,
    /// Affine observable.
    pub affine: bool,
}

/// The result of `skytrack fit`, also its `--json` output.
#[derive(Debug, Clone, Serialize)]
pub struct FitReport {
    /// The operator 𝒜, row-major.
    pub operator: Vec<Vec<f64>>,
    /// Eigenvalues [re, im].
    pub eigenvalues: Vec<[f64; 2]>,
    /// Spectral radius of 𝒜.
    pub spectral_radius: f64,
    /// Spectral radius of the 2×2 linear part (differs from `spectral_radius` when affine).
    pub linear_spectral_radius: f64,
    /// Snapshot pairs used.
    pub pairs: usize,
    /// Weighted Frobenius residual sqrt(Σ ρ^(n−1−j) ‖y_j − 𝒜 x_j‖²) (m).
    pub residual: f64,
    /// Sampling period used (s).
    pub ts_s: f64,
    /// Forgetting factor.
    pub rho: f64,
    /// "position" or "affine".
    pub observable: &'static str,
    /// "batch" or "online".
    pub method: &'static str,
    /// Pairs in the batch initialisation (online only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub online_init_pairs: Option<usize>,
    /// Noise variance used for the correction, if any.
    pub noise_var: Option<f64>,
    /// Whether the noise correction was applied (skipped when too noisy for first order).
    pub noise_corrected: bool,
    /// Whether the stability constraint was requested.
    pub stable: bool,
    /// Constraints (3.13) generated.
    pub stability_constraints: usize,
    /// Data rows in the track.
    pub samples: usize,
    /// Rows without a measurement.
    pub missing: usize,
}

/// Fits the track's operator.
pub fn fit_track(
    track: &Track,
    source_name: &str,
    options: &FitOptions,
) -> Result<FitReport, FitError> {
    let ts = match options.ts_s {
        Some(ts) if !(ts.is_finite() && ts > 0.0) => {
            return Err(FitError::Option {
                option: "ts",
                reason: format!("expected a positive period in seconds, got {ts}"),
            });
        }
        Some(ts) => ts,
        None => track.smallest_step_s(),
    };
    let observable = if options.affine {
        Observable::Affine
    } else {
        Observable::Position
    };
    let dmd = DmdOptions {
        rho: options.rho,
        observable,
        noise_var: options.noise_var,
        stable: options.stable,
    };
    dmd.validate().map_err(|e| match e {
        ControlError::InvalidParameter { name, reason } => FitError::Option {
            option: if name == "rho" { "rho" } else { "noise-var" },
            reason,
        },
        other => FitError::Option {
            option: "rho",
            reason: other.to_string(),
        },
    })?;
    let pairs = snapshot_pairs(&track.samples, ts);
    let need = observable.dim().max(2);
    let unfittable = |reason: String| FitError::Unfittable {
        source_name: source_name.to_string(),
        reason,
    };
    if pairs.len() < need {
        return Err(unfittable(format!(
            "{} usable snapshot pair(s) (two measurements exactly Ts = {ts} s apart); at least {need} \
             are needed{}",
            pairs.len(),
            if observable == Observable::Affine {
                " for the affine fit"
            } else {
                ""
            }
        )));
    }
    let control_err = |e: ControlError| unfittable(e.to_string());
    let op: LearnedOperator = match options.online {
        None => fit_batch(&pairs, &dmd).map_err(control_err)?,
        Some(m) => {
            if m < need || m > pairs.len() {
                return Err(FitError::Option {
                    option: "online",
                    reason: format!(
                        "the batch initialisation needs between {need} and the {} available pairs, got {m}",
                        pairs.len()
                    ),
                });
            }
            let mut online = OnlineDmd::new(dmd).map_err(control_err)?;
            for p in &pairs[..m] {
                online.push(p).map_err(control_err)?;
            }
            online.initialize().map_err(control_err)?;
            for p in &pairs[m..] {
                online.push(p).map_err(control_err)?;
            }
            online.operator().map_err(control_err)?
        }
    };
    Ok(FitReport {
        operator: op
            .matrix
            .row_iter()
            .map(|r| r.iter().copied().collect())
            .collect(),
        eigenvalues: op.eigenvalues.iter().map(|l| [l.re, l.im]).collect(),
        spectral_radius: op.spectral_radius,
        linear_spectral_radius: op.linear_spectral_radius,
        pairs: pairs.len(),
        residual: weighted_residual(&pairs, &op, options.rho),
        ts_s: ts,
        rho: options.rho,
        observable: match observable {
            Observable::Position => "position",
            Observable::Affine => "affine",
        },
        method: if options.online.is_some() {
            "online"
        } else {
            "batch"
        },
        online_init_pairs: options.online,
        noise_var: options.noise_var,
        noise_corrected: op.noise_corrected,
        stable: options.stable,
        stability_constraints: op.stability_constraints,
        samples: track.samples.len(),
        missing: track.samples.iter().filter(|(_, p)| p.is_none()).count(),
    })
}

impl FitReport {
    /// A human-readable account.
    pub fn text(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!(
            "{} fit ({} observable) on {} pairs, Ts = {} s, ρ = {}\noperator:\n",
            self.method, self.observable, self.pairs, self.ts_s, self.rho
        ));
        for row in &self.operator {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:>12.6}")).collect();
            s.push_str(&format!("  [{} ]\n", cells.join(" ")));
        }
        let eig: Vec<String> = self
            .eigenvalues
            .iter()
            .map(|[re, im]| format!("{re:.6}{im:+.6}i"))
            .collect();
        s.push_str(&format!(
            "eigenvalues: {}\nspectral radius: {:.6}\nweighted residual: {:.6} m\n",
            eig.join(", "),
            self.spectral_radius,
            self.residual
        ));
        if self.noise_var.is_some() && !self.noise_corrected {
            s.push_str(
                "noise correction skipped: the data are too noisy or too degenerate for (3.8)\n",
            );
        }
        if self.stable {
            s.push_str(&format!(
                "stability constraints generated: {}\n",
                self.stability_constraints
            ));
        }
        s.push_str(&format!(
            "rows: {} ({} missing)",
            self.samples, self.missing
        ));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_gaps_and_rejects_junk_with_the_line() {
        let t = Track::parse("t,x,y\n0,1,2\n0.5,,\n1.0,3,4\n", "a.csv").unwrap();
        assert_eq!(t.samples.len(), 3);
        assert_eq!(t.samples[1].1, None);
        assert_eq!(t.smallest_step_s(), 0.5);
        let e = Track::parse("t,x,y\n0,1,2\n1,abc,3\n", "a.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("a.csv:3:") && e.contains("`x`"), "{e}");
        let e = Track::parse("t,x,y\n0,1,2\n1,NaN,3\n", "a.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.csv:3:"), "{e}");
        let e = Track::parse("t,x,y\n0,1,2\n1,,3\n", "a.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.csv:3:") && e.contains("both"), "{e}");
        let e = Track::parse("time,x,y\n", "a.csv").unwrap_err().to_string();
        assert!(e.contains("a.csv:1:") && e.contains("header"), "{e}");
        let e = Track::parse("t,x,y\n1,0,0\n1,1,1\n", "a.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.csv:3:") && e.contains("not after"), "{e}");
        let e = Track::parse("t,x,y\n0,1,2,4\n", "a.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.csv:2:") && e.contains("3 fields"), "{e}");
    }
}
