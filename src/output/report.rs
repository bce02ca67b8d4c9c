//! `report.html`: one static, self-contained page per run folder — no script, no network, every
//! image embedded as a `data:` URI — that a person opens to read the result: the tables, the
//! plots, the contact sheet and a strip of saved frames. The page frame and the embedding are
//! shared with a study's report (`study::report`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::error::OutputError;
use super::files::write_atomic;
use crate::run::summary::TrackerSummary;

/// The report's file name.
pub const REPORT_HTML: &str = "report.html";

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Text made safe for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:1400px;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:13px}\
th,td{border:1px solid #bbb;padding:3px 7px;text-align:right}\
th{background:#eee}td.l,th.l{text-align:left}\
img{max-width:100%;border:1px solid #ccc;margin:0.5em 0}\
.better{color:#0a6d0a}.worse{color:#b00}.none{color:#777}\
.strip img{max-width:24%;margin-right:0.5%}p.note{color:#555;font-size:13px}";

pub(crate) fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\
         <style>{STYLE}</style></head><body>\n<h1>{}</h1>\n{body}</body></html>\n",
        escape(title),
        escape(title)
    )
}

pub(crate) fn img(path: &Path, alt: &str) -> Result<String, OutputError> {
    let bytes = std::fs::read(path).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(format!(
        "<img alt=\"{}\" src=\"data:image/png;base64,{}\">\n",
        escape(alt),
        base64(&bytes)
    ))
}

/// The report of one run in `dir`: the summary table, the plots and contact sheet found there,
/// and a strip of up to eight saved frames of the first UAV.
pub fn run(
    path: &Path,
    title: &str,
    summaries: &[TrackerSummary],
    dir: &Path,
) -> Result<(), OutputError> {
    let mut body = String::new();
    body.push_str(
        "<table><tr><th>uav</th><th class=l>measurement</th><th class=l>tracker</th>\
         <th>mean d [m]</th><th>rms d [m]</th><th>max d [m]</th><th>mean d, k ≥ m [m]</th>\
         <th>η vs lqr</th><th>measured</th><th>gaps</th></tr>\n",
    );
    for t in summaries {
        let _ = writeln!(
            body,
            "<tr><td>{}</td><td class=l>{}</td><td class=l>{}</td><td>{:.2}</td><td>{:.2}</td>\
             <td>{:.2}</td><td>{}</td><td>{}</td><td>{:.0}%</td><td>{}</td></tr>",
            t.uav,
            escape(t.gating.unwrap_or("analytic")),
            escape(&t.name),
            t.error.mean_m,
            t.error.rms_m,
            t.error.max_m,
            t.error_after_transient
                .map_or("–".into(), |e| format!("{:.2}", e.mean_m)),
            t.eta_vs_lqr.map_or("–".into(), |e| format!("{e:+.3}")),
            t.measurements.measured_share * 100.0,
            t.measurements.count
        );
    }
    body.push_str("</table>\n<p class=note>d is the planar distance UAV–target; η (3.26) is the realised-cost saving against the LQR copy of the same UAV and measurement model.</p>\n");
    for (file, caption) in [
        ("trajectories.png", "Trajectories"),
        ("error.png", "Tracking error"),
        (
            "contact_sheet.png",
            "Contact sheet: rendered frames with what the vision found",
        ),
    ] {
        let p = dir.join(file);
        if p.exists() {
            let _ = writeln!(body, "<h2>{caption}</h2>");
            body.push_str(&img(&p, caption)?);
        }
    }
    let frames = dir.join("frames").join("uav0");
    if let Ok(entries) = std::fs::read_dir(&frames) {
        let mut pngs: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "png"))
            .collect();
        pngs.sort();
        if !pngs.is_empty() {
            body.push_str("<h2>Saved frames, UAV 0</h2>\n<div class=strip>\n");
            let n = pngs.len().min(8);
            for i in 0..n {
                let p = &pngs[i * (pngs.len() - 1) / (n - 1).max(1)];
                let name = p
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                body.push_str(&img(p, &name)?);
            }
            body.push_str("</div>\n");
        }
    }
    write_atomic(path, page(title, &body).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        // RFC 4648 §10 test vectors.
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
        assert_eq!(
            escape("<a href=\"x\">&</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"
        );
    }
}
