//! A run's folder: written as `NAME.incomplete/`, renamed to `NAME/` only once every output is
//! in it ([`RunFolder`]), and filled all or nothing ([`write_run`]).

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::Serialize;

use super::error::OutputError;
use super::files::{encode_rgb_png, write_atomic};
use super::{plot, report, steps_csv};
use crate::run::RunRecord;
use crate::run::summary::TrackerSummary;

fn io_error(path: &Path) -> impl FnOnce(io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Name of the marker file in a folder left by a failed or interrupted run.
pub const INCOMPLETE_MARKER: &str = "INCOMPLETE.txt";
/// Suffix of a run folder that is being written or was left by a failed run.
pub const INCOMPLETE_SUFFIX: &str = ".incomplete";

/// The folder of one run, written as `NAME.incomplete/` and renamed to `NAME/` when complete.
#[derive(Debug)]
pub struct RunFolder {
    work: PathBuf,
    done: PathBuf,
}

impl RunFolder {
    /// Reserves `base/{stem}-{YYYYMMDD-HHMMSS}` (UTC), adding `-2`, `-3`, … while that name or
    /// its `.incomplete` working folder exists, and creates the working folder. `create_dir` is
    /// atomic, so two runs started in the same second still get distinct folders.
    pub fn create(base: &Path, stem: &str) -> Result<Self, OutputError> {
        fs::create_dir_all(base).map_err(io_error(base))?;
        let secs = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        let name = format!("{stem}-{}", utc_timestamp(secs));
        let mut n = 1u64;
        loop {
            let done = if n == 1 {
                base.join(&name)
            } else {
                base.join(format!("{name}-{n}"))
            };
            let mut work = done.clone().into_os_string();
            work.push(INCOMPLETE_SUFFIX);
            let work = PathBuf::from(work);
            n += 1;
            if done.exists() {
                continue;
            }
            match fs::create_dir(&work) {
                Ok(()) => return Ok(Self { work, done }),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(source) => return Err(OutputError::Io { path: work, source }),
            }
        }
    }

    /// The working folder files are written into.
    pub fn path(&self) -> &Path {
        &self.work
    }

    /// The folder's name once complete.
    pub fn final_path(&self) -> &Path {
        &self.done
    }

    /// Renames the working folder to its final name; returns the final path.
    pub fn complete(self) -> Result<PathBuf, OutputError> {
        fs::rename(&self.work, &self.done).map_err(io_error(&self.work))?;
        Ok(self.done)
    }

    /// Leaves the folder of a run that failed: removed if nothing was written into it, else
    /// kept as `NAME.incomplete/` with [`INCOMPLETE_MARKER`] saying `why`. Returns the folder
    /// kept, if any. Best effort: a disk too full for the marker still leaves the folder, whose
    /// name says it is incomplete.
    pub fn abandon(self, why: &str) -> Option<PathBuf> {
        if !holds_files(&self.work) && fs::remove_dir_all(&self.work).is_ok() {
            return None;
        }
        let text = format!(
            "This run did not finish: {why}\nEvery file here is complete (saved frames), but the run's \
             outputs are not: steps.csv, summary.json and the plots exist only in the folder of a \
             run that finished.\n"
        );
        let _ = write_atomic(&self.work.join(INCOMPLETE_MARKER), text.as_bytes());
        Some(self.work)
    }
}

/// Whether `dir` or a folder below it holds a file.
fn holds_files(dir: &Path) -> bool {
    fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_type().is_ok_and(|t| !t.is_dir()) || holds_files(&e.path()))
    })
}

/// Writes a run's `steps.csv`, `summary.json` (the given summary; `trackers` are its copies'
/// metrics, for the report), `trajectories.png`,
/// `error.png`, for rendered runs `contact_sheet.png`, and `report.html` (with the frames saved
/// under `dir/frames/`) into `dir`; returns the files written.
/// If one fails, those already written are removed again: a folder holds all of a run's outputs
/// or none of them.
pub fn write_run(
    dir: &Path,
    record: &RunRecord,
    summary: &impl Serialize,
    trackers: &[TrackerSummary],
    title: &str,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut files = Vec::new();
    let written = write_outputs(dir, record, summary, trackers, title, &mut files);
    if written.is_err() {
        for f in &files {
            let _ = fs::remove_file(f);
        }
    }
    written.map(|()| files)
}

fn write_outputs(
    dir: &Path,
    record: &RunRecord,
    summary: &impl Serialize,
    trackers: &[TrackerSummary],
    title: &str,
    files: &mut Vec<PathBuf>,
) -> Result<(), OutputError> {
    let csv = dir.join("steps.csv");
    write_atomic(&csv, steps_csv::steps_csv(record).as_bytes())?;
    files.push(csv);
    let json = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary).map_err(|source| OutputError::Json {
        path: json.clone(),
        source,
    })?;
    write_atomic(&json, text.as_bytes())?;
    files.push(json);
    let traj = dir.join("trajectories.png");
    plot::trajectories(&traj, title, record)?;
    files.push(traj);
    let err = dir.join("error.png");
    plot::errors(&err, title, record)?;
    files.push(err);
    if let Some(sheet) = &record.contact_sheet {
        let path = dir.join("contact_sheet.png");
        let (w, h, rgb) = sheet.image();
        write_atomic(&path, &encode_rgb_png(&path, w, h, &rgb)?)?;
        files.push(path);
    }
    let path = dir.join(report::REPORT_HTML);
    report::run(&path, title, trackers, dir)?;
    files.push(path);
    Ok(())
}

/// `YYYYMMDD-HHMMSS` for seconds since the Unix epoch (UTC, proleptic Gregorian).
fn utc_timestamp(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil-from-days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_match_known_dates() {
        assert_eq!(utc_timestamp(0), "19700101-000000");
        // 2000-02-29 12:34:56 UTC (a leap day) = 951827696.
        assert_eq!(utc_timestamp(951_827_696), "20000229-123456");
        // 2026-12-14 00:00:00 UTC = 1797206400.
        assert_eq!(utc_timestamp(1_797_206_400), "20261214-000000");
    }

    fn base(tag: &str) -> PathBuf {
        let b = std::env::temp_dir().join(format!("skytrack-out-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&b);
        b
    }

    #[test]
    fn run_folders_never_collide_and_become_final_only_when_complete() {
        let base = base("folders");
        let a = RunFolder::create(&base, "run").unwrap();
        let b = RunFolder::create(&base, "run").unwrap();
        assert_ne!(a.path(), b.path());
        assert!(a.path().to_string_lossy().ends_with(".incomplete"));
        assert!(!a.final_path().exists());
        let f = a.path().join("x.txt");
        write_atomic(&f, b"hello").unwrap();
        write_atomic(&f, b"again").unwrap();
        assert_eq!(fs::read(&f).unwrap(), b"again");
        let leftovers: Vec<_> = fs::read_dir(a.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "no temporary file is left behind");
        let done = a.complete().unwrap();
        assert_eq!(fs::read(done.join("x.txt")).unwrap(), b"again");
        // A third run does not take the finished run's name.
        let c = RunFolder::create(&base, "run").unwrap();
        assert_ne!(c.final_path(), done.as_path());
        // Abandoned: a working folder without files disappears, a used one is marked.
        let b_path = b.path().to_path_buf();
        fs::create_dir_all(b_path.join("frames/uav0")).unwrap();
        assert_eq!(b.abandon("test"), None);
        assert!(!b_path.exists());
        write_atomic(&c.path().join("frame.png"), b"png").unwrap();
        let kept = c.abandon("interrupted").unwrap();
        let marker = fs::read_to_string(kept.join(INCOMPLETE_MARKER)).unwrap();
        assert!(marker.contains("interrupted"), "{marker}");
        fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_no_temporary_file() {
        let base = base("failed");
        fs::create_dir_all(&base).unwrap();
        // The target is a folder: the rename fails after the temporary was written.
        let target = base.join("taken");
        fs::create_dir_all(target.join("inside")).unwrap();
        let e = write_atomic(&target, b"data").unwrap_err();
        assert!(e.to_string().contains("taken"), "{e}");
        let names: Vec<String> = fs::read_dir(&base)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["taken"]);
        fs::remove_dir_all(&base).unwrap();
    }
}
