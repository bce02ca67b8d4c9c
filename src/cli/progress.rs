//! Progress on stderr: a line per tenth of a run; for a study, a bar with rate and ETA on a
//! terminal, else a line per 5 %.

use std::sync::atomic::{AtomicUsize, Ordering};

use skytrack::study::Progress;

/// A line per tenth of the run.
pub fn run_lines() -> skytrack::run::options::ProgressFn {
    let last_tenth = AtomicUsize::new(0);
    std::sync::Arc::new(move |k: usize, n: usize| {
        let tenth = k * 10 / n.max(1);
        if tenth > last_tenth.load(Ordering::Relaxed) {
            last_tenth.store(tenth, Ordering::Relaxed);
            eprintln!("  step {k}/{n}");
        }
    })
}

/// A bar on a terminal, else a line per 5 % with the rate and the time left.
pub fn study() -> Box<dyn Fn(Progress) + Sync> {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        return study_bar();
    }
    let last = AtomicUsize::new(usize::MAX);
    let start: std::sync::Mutex<Option<(std::time::Instant, usize)>> = Default::default();
    Box::new(move |p: Progress| {
        let Ok(mut start) = start.lock() else { return };
        let (t0, done0) = *start.get_or_insert((std::time::Instant::now(), p.done));
        let bucket = p.done * 20 / p.total.max(1);
        if last.swap(bucket, Ordering::Relaxed) == bucket {
            return;
        }
        let rate = (p.done - done0) as f64 / t0.elapsed().as_secs_f64().max(1e-9);
        let eta = if rate > 0.0 {
            format!(", ETA {:.0} s", (p.total - p.done) as f64 / rate)
        } else {
            String::new()
        };
        let failed = if p.failed > 0 {
            format!(", {} failed", p.failed)
        } else {
            String::new()
        };
        eprintln!(
            "  runs {}/{} ({}%){failed}, {rate:.1} runs/s{eta}",
            p.done,
            p.total,
            p.done * 100 / p.total.max(1),
        );
    })
}

fn study_bar() -> Box<dyn Fn(Progress) + Sync> {
    let bar = indicatif::ProgressBar::new(0);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} runs · {per_sec} · ETA {eta} {msg}",
    ) {
        bar.set_style(style);
    }
    Box::new(move |p: Progress| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        if p.failed > 0 {
            bar.set_message(format!("· {} failed", p.failed));
        }
        if p.done == p.total {
            bar.finish();
        }
    })
}
