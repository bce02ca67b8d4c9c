//! `report.html` opened in a real browser: headless Chromium (Debian's `chromium`, which
//! `.ci/run` installs) renders the page of a run and of a study; the screenshot must not be
//! blank and the dumped DOM must hold the table rows and the embedded images. On a machine
//! without Chromium the browser half is skipped with a message; the page's self-containment is
//! checked either way.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test failure

mod common;

use std::path::Path;
use std::process::Command;

use common::{run, skytrack_in, temp_dir};

fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| {
            Command::new(b)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
}

/// Checks what holds without a browser: one file, nothing fetched from anywhere.
fn self_contained(html: &str) {
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "no network"
    );
    assert!(!html.contains("<script"), "no script");
    for src in html.split("src=\"").skip(1) {
        assert!(
            src.starts_with("data:image/png;base64,"),
            "every image is embedded"
        );
    }
}

/// Renders `page` in headless Chromium; returns the DOM and the share of non-white pixels of
/// the screenshot.
fn render(browser: &str, page: &Path, work: &Path) -> (String, f64) {
    let url = format!("file://{}", page.display());
    let profile = work.join("profile");
    let common = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-dev-shm-usage",
        "--window-size=1280,1600",
    ];
    let user = format!("--user-data-dir={}", profile.display());
    let dom = Command::new(browser)
        .args(common)
        .arg(&user)
        .args(["--dump-dom", &url])
        .output()
        .unwrap();
    assert!(
        dom.status.success(),
        "{}",
        String::from_utf8_lossy(&dom.stderr)
    );
    let shot = work.join("shot.png");
    let _ = std::fs::remove_file(&shot);
    let out = Command::new(browser)
        .args(common)
        .arg(&user)
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    let inked = img
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c < 200))
        .count();
    (
        String::from_utf8_lossy(&dom.stdout).into_owned(),
        inked as f64 / (img.width() * img.height()) as f64,
    )
}

#[test]
fn run_and_study_reports_render_in_a_browser() {
    let dir = temp_dir("report");
    let run_dir = run(&dir, &["run", "--analytic", "--out", "runs"]);
    let run_page = run_dir.join("report.html");
    let html = std::fs::read_to_string(&run_page).unwrap();
    self_contained(&html);
    // Five default trackers: five rows of the summary table, and the two plots.
    assert_eq!(html.matches("<tr><td>").count(), 5, "{html}");
    assert_eq!(html.matches("data:image/png;base64,").count(), 2);

    std::fs::write(
        dir.join("s.toml"),
        "seeds = 3\n[analytic]\n[[axes]]\nkey = \"noise_var_m2\"\nvalues = [0.5, 2.0]\n",
    )
    .unwrap();
    let out = skytrack_in(&dir, &["study", "s.toml", "--out", "study"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let study_page = dir.join("study/report.html");
    let html = std::fs::read_to_string(&study_page).unwrap();
    self_contained(&html);
    // Two points × five copies.
    assert_eq!(html.matches("<tr><td>").count(), 10);
    assert!(html.matches("data:image/png;base64,").count() >= 4);

    let Some(browser) = chromium() else {
        eprintln!("chromium is not installed: the browser check is skipped (.ci/run installs it)");
        return;
    };
    for (page, rows) in [(&run_page, 5), (&study_page, 10)] {
        let (dom, inked) = render(browser, page, &dir);
        assert_eq!(dom.matches("<tr><td>").count(), rows, "{dom}");
        assert!(dom.contains("<img"), "{dom}");
        assert!(inked > 0.02, "the screenshot is blank ({inked:.4} inked)");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
