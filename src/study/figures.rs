//! A study's figures (`plots/*.png`): each headline metric against each axis, the mean over the
//! seeds with its 95 % t-interval as a band, one line per tracker and one panel per measurement
//! model, UAV and combination of the other axes' values (nothing is pooled); for a study of
//! two dimensions, a heatmap of the mean per tracker; and for a study with Q-learning copies,
//! log₁₀ ‖K_j − K*‖/‖K*‖ of the gain in the loop after each estimation interval j.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::runs::GAIN_ERROR_INTERVALS;
use super::spec::{PlanEcho, value_text};
use super::stats::StudyStats;
use crate::output::OutputError;
use crate::output::error::{MAX_EXTENT, PlotError, err};
use crate::output::plot::{FONT_FAMILY, colour, draw_png, register};

/// The metrics drawn, with their axis labels.
pub const PLOTTED: [(&str, &str); 5] = [
    ("mean_error_m", "mean tracking error d [m]"),
    (
        "late_mean_error_m",
        "mean d after the transient (k ≥ m) [m]",
    ),
    ("measured_share", "share of steps measured"),
    ("eta_vs_lqr", "η vs LQR (3.26), realised cost"),
    (
        "fov_visible_los_blocked_share",
        "share: in ideal FOV, line of sight blocked",
    ),
];

/// Most panels in one figure; further panels are left out and the caption says so.
const MAX_PANELS: usize = 12;

/// One line of a panel: a tracker's (x, mean, low, high) per axis value.
struct Line {
    label: String,
    points: Vec<(f64, f64, f64, f64)>,
}

struct Panel {
    title: String,
    lines: Vec<Line>,
}

/// A copy's identity across points.
#[derive(Clone, PartialEq)]
struct CopyKey {
    tracker: String,
    uav: usize,
    measurement: String,
}

fn copy_keys(stats: &StudyStats) -> Vec<CopyKey> {
    let mut keys: Vec<CopyKey> = Vec::new();
    for p in &stats.points {
        for c in &p.copies {
            let k = CopyKey {
                tracker: c.tracker.clone(),
                uav: c.uav,
                measurement: c.measurement.clone(),
            };
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    keys
}

/// x positions of an axis's values: the numbers when all are numbers, else 0, 1, 2, ….
fn x_positions(values: &[serde_json::Value]) -> (Vec<f64>, bool) {
    let nums: Option<Vec<f64>> = values.iter().map(serde_json::Value::as_f64).collect();
    match nums {
        Some(n) => (n, true),
        None => ((0..values.len()).map(|i| i as f64).collect(), false),
    }
}

/// Writes the figures into `dir` (made if missing); returns the files.
pub fn plots(dir: &Path, echo: &PlanEcho, stats: &StudyStats) -> Result<Vec<PathBuf>, OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let keys = copy_keys(stats);
    let present = |metric: &str| {
        stats
            .points
            .iter()
            .any(|p| p.copies.iter().any(|c| c.metrics.contains_key(metric)))
    };
    // Dimensions with one value are settings, not sweeps: they get no figure of their own.
    let swept: Vec<Vec<usize>> = echo
        .dimensions()
        .into_iter()
        .filter(|d| echo.axes[d[0]].values.len() > 1)
        .collect();
    let mut files = Vec::new();
    for (metric, label) in PLOTTED.iter().filter(|(m, _)| present(m)) {
        // One figure per dimension, against its first axis (a zipped axis varies with it).
        for dim in &swept {
            let a = dim[0];
            let axis = &echo.axes[a];
            let (xs, numeric) = x_positions(&axis.values);
            let panels = line_panels(echo, stats, &keys, metric, a, &xs);
            let path = dir.join(format!("{metric}-vs-{}.png", slug(&axis.key)));
            let shown = panels.len().min(MAX_PANELS);
            let title = if shown < panels.len() {
                format!(
                    "{label} vs {} (first {shown} of {} panels)",
                    axis.key,
                    panels.len()
                )
            } else {
                format!("{label} vs {}", axis.key)
            };
            let ticks: Vec<String> = axis.values.iter().map(value_text).collect();
            let drawn = draw_lines(
                &path,
                &title,
                &axis.key,
                label,
                &panels[..shown],
                &xs,
                numeric,
                &ticks,
            );
            let drawn = match drawn {
                Ok(()) => true,
                Err(e) => beyond_a_plot(e)?,
            };
            if drawn {
                files.push(path);
            }
        }
        if swept.len() == 2 {
            let path = dir.join(format!("{metric}-heatmap.png"));
            let drawn = match heatmap(&path, echo, stats, &keys, metric, label, &swept) {
                Ok(drawn) => drawn,
                Err(e) => beyond_a_plot(e)?,
            };
            if drawn {
                files.push(path);
            }
        }
    }
    if present("qlearning_log10_gain_error_after_1") {
        let path = dir.join("qlearning_gain_error-by-interval.png");
        let panels = gain_error_panels(echo, stats, &keys, &swept);
        let shown = panels.len().min(MAX_PANELS);
        let mut title = "Q-learning: log10 ‖K_j − K*‖/‖K*‖ after j intervals".to_string();
        if shown < panels.len() {
            title = format!("{title} (first {shown} of {} panels)", panels.len());
        }
        let xs: Vec<f64> = (1..=GAIN_ERROR_INTERVALS).map(|j| j as f64).collect();
        let label = "log10 ‖K − K*‖/‖K*‖, mean over seeds";
        let drawn = match draw_lines(
            &path,
            &title,
            "estimation intervals j",
            label,
            &panels[..shown],
            &xs,
            true,
            &[],
        ) {
            Ok(()) => true,
            Err(e) => beyond_a_plot(e)?,
        };
        if drawn && shown > 0 {
            files.push(path);
        }
    }
    Ok(files)
}

/// Panels of the Q-learning gain error against the interval j: one per Q-learning copy and
/// combination of the other dimensions' values, one line per value of the first swept
/// dimension.
fn gain_error_panels(
    echo: &PlanEcho,
    stats: &StudyStats,
    keys: &[CopyKey],
    swept: &[Vec<usize>],
) -> Vec<Panel> {
    let lined = swept.first().map(|d| d[0]);
    let others: Vec<usize> = swept.iter().skip(1).map(|d| d[0]).collect();
    let mut combos: Vec<Vec<usize>> = Vec::new();
    for values in &echo.points {
        let c: Vec<usize> = others.iter().map(|&a| values[a]).collect();
        if !combos.contains(&c) {
            combos.push(c);
        }
    }
    let mut panels = Vec::new();
    for k in keys.iter().filter(|k| k.tracker.starts_with("qlearning")) {
        for combo in &combos {
            let mut title = format!("{} · {}", k.tracker, k.measurement);
            let rest: Vec<String> = others
                .iter()
                .zip(combo)
                .map(|(&a, &j)| {
                    let axis = &echo.axes[a];
                    format!("{} = {}", axis.key, value_text(&axis.values[j]))
                })
                .collect();
            if !rest.is_empty() {
                title = format!("{title} · {}", rest.join(", "));
            }
            let mut lines = Vec::new();
            for ps in &stats.points {
                let values = &echo.points[ps.point];
                if others.iter().map(|&a| values[a]).collect::<Vec<_>>() != *combo {
                    continue;
                }
                let Some(c) = ps.copies.iter().find(|c| {
                    c.tracker == k.tracker && c.uav == k.uav && c.measurement == k.measurement
                }) else {
                    continue;
                };
                let points: Vec<(f64, f64, f64, f64)> = (1..=GAIN_ERROR_INTERVALS)
                    .filter_map(|j| {
                        let iv = c
                            .metrics
                            .get(&format!("qlearning_log10_gain_error_after_{j}"))?;
                        let [lo, hi] = iv.ci95.unwrap_or([iv.mean, iv.mean]);
                        Some((j as f64, iv.mean, lo, hi))
                    })
                    .collect();
                if points.is_empty() {
                    continue;
                }
                let label = match lined {
                    Some(a) => format!(
                        "{} = {}",
                        echo.axes[a].key,
                        value_text(&echo.axes[a].values[values[a]])
                    ),
                    None => k.tracker.clone(),
                };
                lines.push(Line { label, points });
            }
            if !lines.is_empty() {
                panels.push(Panel { title, lines });
            }
        }
    }
    panels
}

/// A figure that failed: a metric whose values span more than an axis can show (a run that
/// diverged, η of 10⁹) gets no figure (`Ok(false)`) rather than failing the study — its
/// numbers are in study.json; any other failure stands.
fn beyond_a_plot(e: OutputError) -> Result<bool, OutputError> {
    match e {
        OutputError::Plot {
            source: PlotError::Extent { .. },
            ..
        } => Ok(false),
        e => Err(e),
    }
}

/// File-name form of a key path.
fn slug(key: &str) -> String {
    key.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect::<String>()
        .trim_matches('_')
        .to_string()
}

/// Panels for `metric` against axis `a` (its values at `xs`): one per measurement model, UAV and combination of the
/// other dimensions' values.
fn line_panels(
    echo: &PlanEcho,
    stats: &StudyStats,
    keys: &[CopyKey],
    metric: &str,
    a: usize,
    xs: &[f64],
) -> Vec<Panel> {
    let dims = echo.dimensions();
    let d = dims.iter().position(|dim| dim.contains(&a)).unwrap_or(0);
    // The other dimensions' value index of each point.
    let other = |point: usize| -> Vec<usize> {
        dims.iter()
            .enumerate()
            .filter(|(e, _)| *e != d)
            .map(|(_, dim)| echo.points[point][dim[0]])
            .collect()
    };
    let mut combos: Vec<Vec<usize>> = Vec::new();
    for p in 0..echo.points.len() {
        let o = other(p);
        if !combos.contains(&o) {
            combos.push(o);
        }
    }
    let mut groups: Vec<(String, usize)> = Vec::new();
    for k in keys {
        if !groups.contains(&(k.measurement.clone(), k.uav)) {
            groups.push((k.measurement.clone(), k.uav));
        }
    }
    let several_uavs = groups.iter().any(|g| g.1 != 0);
    let mut panels = Vec::new();
    for (measurement, uav) in &groups {
        for combo in &combos {
            let mut title = measurement.clone();
            if several_uavs {
                title = format!("uav{uav} · {title}");
            }
            let rest: Vec<String> = dims
                .iter()
                .enumerate()
                .filter(|(e, _)| *e != d)
                .zip(combo)
                .map(|((_, dim), &j)| {
                    format!(
                        "{} = {}",
                        echo.axes[dim[0]].key,
                        value_text(&echo.axes[dim[0]].values[j])
                    )
                })
                .collect();
            if !rest.is_empty() {
                title = format!("{title} · {}", rest.join(", "));
            }
            let mut lines = Vec::new();
            for k in keys
                .iter()
                .filter(|k| &k.measurement == measurement && k.uav == *uav)
            {
                let mut pts = Vec::new();
                for ps in &stats.points {
                    if other(ps.point) != *combo {
                        continue;
                    }
                    let x = xs[echo.points[ps.point][a]];
                    let c = ps.copies.iter().find(|c| {
                        c.tracker == k.tracker && c.uav == k.uav && c.measurement == k.measurement
                    });
                    if let Some(iv) = c.and_then(|c| c.metrics.get(metric)) {
                        let [lo, hi] = iv.ci95.unwrap_or([iv.mean, iv.mean]);
                        pts.push((x, iv.mean, lo, hi));
                    }
                }
                pts.sort_by(|p, q| p.0.total_cmp(&q.0));
                if !pts.is_empty() {
                    lines.push(Line {
                        label: k.tracker.clone(),
                        points: pts,
                    });
                }
            }
            if !lines.is_empty() {
                panels.push(Panel { title, lines });
            }
        }
    }
    panels
}

fn grid(n: usize) -> (usize, usize) {
    let cols = match n {
        0 | 1 => 1,
        2 | 4 => 2,
        _ => 3,
    };
    (n.div_ceil(cols).max(1), cols)
}

#[allow(clippy::too_many_arguments)]
fn draw_lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    panels: &[Panel],
    xs: &[f64],
    numeric: bool,
    ticks: &[String],
) -> Result<(), OutputError> {
    let (rows, cols) = grid(panels.len());
    let size = (cols as u32 * 560, rows as u32 * 380 + 50);
    draw_png(path, size, |root| {
        register();
        root.fill(&WHITE).map_err(err)?;
        let (top, body) = root.split_vertically(50);
        top.titled(title, (FONT_FAMILY, 22)).map_err(err)?;
        let areas = body.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas) {
            draw_panel(&area, panel, x_label, y_label, xs, numeric, ticks)?;
        }
        root.present().map_err(err)
    })
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    panel: &Panel,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    numeric: bool,
    ticks: &[String],
) -> Result<(), PlotError> {
    let finite = |v: f64| v.is_finite();
    let ys: Vec<f64> = panel
        .lines
        .iter()
        .flat_map(|l| l.points.iter().flat_map(|p| [p.2, p.3]))
        .filter(|v| finite(*v))
        .collect();
    let (mut y0, mut y1) = ys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !y0.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    if (y1 - y0).abs() > MAX_EXTENT {
        return Err(PlotError::Extent { extent: y1 - y0 });
    }
    let pad = ((y1 - y0) * 0.08).max(1e-6);
    let (x0, x1) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let xpad = ((x1 - x0) * 0.05).max(0.5);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT_FAMILY, 15))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(x0 - xpad..x1 + xpad, y0 - pad..y1 + pad)
        .map_err(err)?;
    let tick_text = |x: &f64| {
        if numeric {
            format!("{x}")
        } else {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < ticks.len() {
                ticks[i as usize].clone()
            } else {
                String::new()
            }
        }
    };
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(if numeric { 8 } else { ticks.len() * 4 + 1 })
        .x_label_formatter(&tick_text)
        .label_style((FONT_FAMILY, 12))
        .draw()
        .map_err(err)?;
    for (i, line) in panel.lines.iter().enumerate() {
        let c = colour(i);
        let band: Vec<(f64, f64)> = line
            .points
            .iter()
            .map(|p| (p.0, p.3))
            .chain(line.points.iter().rev().map(|p| (p.0, p.2)))
            .filter(|p| finite(p.1))
            .collect();
        if line.points.len() > 1 {
            chart
                .draw_series(std::iter::once(Polygon::new(band, c.mix(0.18).filled())))
                .map_err(err)?;
        }
        chart
            .draw_series(
                line.points
                    .iter()
                    .filter(|p| finite(p.2) && finite(p.3))
                    .map(|p| PathElement::new(vec![(p.0, p.2), (p.0, p.3)], c.stroke_width(1))),
            )
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                line.points
                    .iter()
                    .filter(|p| finite(p.1))
                    .map(|p| (p.0, p.1)),
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(line.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(
                line.points
                    .iter()
                    .filter(|p| finite(p.1))
                    .map(|p| Circle::new((p.0, p.1), 3, c.filled())),
            )
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .label_font((FONT_FAMILY, 12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// A colour from dark blue (0) through green to yellow (1): a viridis-like ramp.
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let i = STOPS.iter().position(|s| s.0 >= t).unwrap_or(4).max(1);
    let (a, b) = (STOPS[i - 1], STOPS[i]);
    let f = (t - a.0) / (b.0 - a.0);
    let mix = |k: usize| (a.1[k] + f * (b.1[k] - a.1[k])).round() as u8;
    RGBColor(mix(0), mix(1), mix(2))
}

/// The mean of `metric` over a grid of the two dimensions' first axes, one panel per copy, on
/// one colour scale; `false` when there is nothing to draw.
fn heatmap(
    path: &Path,
    echo: &PlanEcho,
    stats: &StudyStats,
    keys: &[CopyKey],
    metric: &str,
    label: &str,
    dims: &[Vec<usize>],
) -> Result<bool, OutputError> {
    let (ax, ay) = (dims[0][0], dims[1][0]);
    let (nx, ny) = (echo.axes[ax].values.len(), echo.axes[ay].values.len());
    if nx < 2 || ny < 2 {
        return Ok(false);
    }
    let several_uavs = keys.iter().any(|k| k.uav != 0);
    let cells: Vec<(String, Vec<Option<f64>>)> = keys
        .iter()
        .take(MAX_PANELS)
        .map(|k| {
            let mut grid = vec![None; nx * ny];
            for ps in &stats.points {
                let (i, j) = (echo.points[ps.point][ax], echo.points[ps.point][ay]);
                grid[j * nx + i] = ps
                    .copies
                    .iter()
                    .find(|c| {
                        c.tracker == k.tracker && c.uav == k.uav && c.measurement == k.measurement
                    })
                    .and_then(|c| c.metrics.get(metric))
                    .map(|iv| iv.mean);
            }
            let name = if several_uavs {
                format!("uav{} · {} · {}", k.uav, k.measurement, k.tracker)
            } else {
                format!("{} · {}", k.measurement, k.tracker)
            };
            (name, grid)
        })
        .filter(|(_, g)| g.iter().any(Option::is_some))
        .collect();
    if cells.is_empty() {
        return Ok(false);
    }
    let all: Vec<f64> = cells
        .iter()
        .flat_map(|(_, g)| g.iter().flatten().copied())
        .filter(|v| v.is_finite())
        .collect();
    let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = (hi - lo).max(1e-12);
    let (rows, cols) = grid(cells.len());
    let size = (cols as u32 * 420, rows as u32 * 340 + 50);
    let title = format!(
        "{label} — mean over seeds, scale {lo:.3} … {hi:.3} ({} of {} copies)",
        cells.len(),
        keys.len()
    );
    let xt: Vec<String> = echo.axes[ax].values.iter().map(value_text).collect();
    let yt: Vec<String> = echo.axes[ay].values.iter().map(value_text).collect();
    draw_png(path, size, |root| {
        register();
        root.fill(&WHITE).map_err(err)?;
        let (top, body) = root.split_vertically(50);
        top.titled(&title, (FONT_FAMILY, 15)).map_err(err)?;
        for ((name, grid), area) in cells.iter().zip(body.split_evenly((rows, cols))) {
            let mut chart = ChartBuilder::on(&area)
                .caption(name, (FONT_FAMILY, 14))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(70)
                .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)
                .map_err(err)?;
            let fmt = |t: &[String], v: &f64| {
                let i = v.round();
                if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < t.len() {
                    t[i as usize].clone()
                } else {
                    String::new()
                }
            };
            let fx = |v: &f64| fmt(&xt, v);
            let fy = |v: &f64| fmt(&yt, v);
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(echo.axes[ax].key.as_str())
                .y_desc(echo.axes[ay].key.as_str())
                .x_labels(nx * 4 + 1)
                .y_labels(ny * 4 + 1)
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style((FONT_FAMILY, 11))
                .draw()
                .map_err(err)?;
            for j in 0..ny {
                for i in 0..nx {
                    let (x, y) = (i as f64, j as f64);
                    let Some(v) = grid[j * nx + i] else { continue };
                    let c = ramp((v - lo) / span);
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                            c.filled(),
                        )))
                        .map_err(err)?;
                    let text_colour = if (v - lo) / span > 0.6 { BLACK } else { WHITE };
                    chart
                        .draw_series(std::iter::once(Text::new(
                            format!("{v:.3}"),
                            (x - 0.25, y),
                            (FONT_FAMILY, 12).into_font().color(&text_colour),
                        )))
                        .map_err(err)?;
                }
            }
        }
        root.present().map_err(err)
    })?;
    Ok(true)
}
