//! Run directories and atomic writes: a run never overwrites another, and an interrupted run
//! leaves only complete files.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// Creates `base/{stem}-{YYYYMMDD-HHMMSS}` (UTC), adding `-2`, `-3`, … if that exists, and returns
/// it. `create_dir` is atomic, so two runs started in the same second still get distinct folders.
pub fn create_run_dir(base: &Path, stem: &str) -> io::Result<PathBuf> {
    fs::create_dir_all(base)?;
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let name = format!("{stem}-{}", utc_timestamp(secs));
    for n in 1.. {
        let dir = if n == 1 {
            base.join(&name)
        } else {
            base.join(format!("{name}-{n}"))
        };
        match fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    unreachable!("an unbounded counter always finds a free name")
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "path has no file name"))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(".tmp");
    let tmp = path.with_file_name(tmp_name);
    fs::write(&tmp, bytes)?;
    fs::rename(&tmp, path).inspect_err(|_| {
        let _ = fs::remove_file(&tmp);
    })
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

    #[test]
    fn run_dirs_never_collide_and_writes_are_complete() {
        let base = std::env::temp_dir().join(format!("skytrack-out-test-{}", std::process::id()));
        let a = create_run_dir(&base, "run").unwrap();
        let b = create_run_dir(&base, "run").unwrap();
        assert_ne!(a, b);
        let f = a.join("x.txt");
        write_atomic(&f, b"hello").unwrap();
        write_atomic(&f, b"again").unwrap();
        assert_eq!(fs::read(&f).unwrap(), b"again");
        let leftovers: Vec<_> = fs::read_dir(&a).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "no temporary file is left behind");
        fs::remove_dir_all(&base).unwrap();
    }
}
