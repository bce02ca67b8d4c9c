//! PNG figures of a run: plotters draws into an RGB buffer, `image` encodes it (fast PNG
//! setting), and the file is written atomically. The font is DejaVu Sans, shipped in
//! `assets/fonts/` and embedded, so nothing is looked up on the machine. Points that are not
//! finite are left out, and a plot whose extent no axis can show is refused rather than drawn.

use std::path::Path;
use std::sync::Once;

use nalgebra::Vector2;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use super::error::{MAX_EXTENT, err};
use super::error::{OutputError, PlotError};
use super::files::{encode_rgb_png, write_atomic};
use crate::run::RunRecord;

pub(crate) const FONT_FAMILY: &str = "sans-serif";
const FONT_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static FONT: Once = Once::new();

/// Line colours of successive series (trackers).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(crate) fn register() {
    FONT.call_once(|| {
        // The embedded file is a valid TTF; should it ever fail, text is drawn with no glyphs.
        let _ = register_font(FONT_FAMILY, FontStyle::Normal, FONT_TTF);
    });
}

/// Draws a `size` figure with `draw` into an RGB buffer and writes it to `path` as PNG.
pub(crate) fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), PlotError>,
) -> Result<(), OutputError> {
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(&root).map_err(|source| OutputError::Plot {
            path: path.to_path_buf(),
            source,
        })?;
    }
    write_atomic(path, &encode_rgb_png(path, size.0, size.1, &buf)?)
}

/// One UAV copy's series for the plots.
struct UavSeries {
    /// Legend label.
    label: String,
    /// UAV planar positions per step.
    path: Vec<Vector2<f64>>,
    /// Whether the copy had a measurement at each step.
    measured: Vec<bool>,
    /// The measurements it had.
    measurements: Vec<Vector2<f64>>,
    /// d_k per step.
    errors: Vec<f64>,
}

/// Each copy's series, labelled by tracker, and by UAV and model where the run has several.
fn series(record: &RunRecord) -> Vec<UavSeries> {
    let several_uavs = record.copies.iter().any(|o| o.uav != 0);
    record
        .copies
        .iter()
        .map(|t| {
            let mut label = t.tracker.name().to_string();
            if several_uavs {
                label = format!("uav{} · {label}", t.uav);
            }
            if let Some(g) = t
                .gating
                .filter(|_| record.copies.iter().any(|o| o.gating != t.gating))
            {
                label = format!("{label} · {}", g.name());
            }
            UavSeries {
                label,
                path: t
                    .steps
                    .iter()
                    .map(|s| Vector2::new(s.uav[0], s.uav[1]))
                    .collect(),
                measured: t.steps.iter().map(|s| s.measurement.is_some()).collect(),
                measurements: t.steps.iter().filter_map(|s| s.measurement).collect(),
                errors: t.steps.iter().map(|s| s.error_m).collect(),
            }
        })
        .collect()
}

/// The target the plots show: the first copy's.
fn plotted_target(record: &RunRecord) -> usize {
    record.copies.first().map_or(0, |t| t.target)
}

fn finite(p: &Vector2<f64>) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

pub(crate) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Top-down view: buildings (grey, their courtyards white), the target's true path, the first copy's measurements, the
/// steps each copy had no measurement (× in its colour, on the target's path), and each UAV path.
pub fn trajectories(path: &Path, title: &str, record: &RunRecord) -> Result<(), OutputError> {
    draw_png(path, (900, 800), |root| {
        draw_trajectories(root, title, record)
    })
}

/// The view of every finite point of the target's path and the copies' paths and measurements:
/// equal scale on both axes, a 5 % margin.
fn square_bounds(
    target: &[Vector2<f64>],
    series: &[UavSeries],
) -> Result<(std::ops::Range<f64>, std::ops::Range<f64>), PlotError> {
    let all = target.iter().chain(
        series
            .iter()
            .flat_map(|s| s.path.iter().chain(&s.measurements)),
    );
    let (mut lo, mut hi) = (Vector2::repeat(0.0), Vector2::repeat(0.0));
    for (n, p) in all.filter(|p| finite(p)).enumerate() {
        (lo, hi) = if n == 0 {
            (*p, *p)
        } else {
            (lo.inf(p), hi.sup(p))
        };
    }
    let extent = (hi - lo).amax();
    if extent > MAX_EXTENT {
        return Err(PlotError::Extent { extent });
    }
    let centre = (lo + hi) / 2.0;
    let half = (extent / 2.0 * 1.05).max(1.0);
    Ok((
        centre[0] - half..centre[0] + half,
        centre[1] - half..centre[1] + half,
    ))
}

/// A chart with two real axes (the top-down view, the error against time).
type XyChart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Each copy's path and start, and — once per distinct gap mask — where it had no measurement.
fn draw_copies(
    chart: &mut XyChart,
    series: &[UavSeries],
    target: &[Vector2<f64>],
) -> Result<(), PlotError> {
    for (i, s) in series.iter().enumerate() {
        let c = colour(i);
        chart
            .draw_series(LineSeries::new(
                s.path.iter().filter(|q| finite(q)).map(|q| (q[0], q[1])),
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!("UAV · {}", s.label))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        if let Some(p) = s.path.first() {
            chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    (p[0], p[1]),
                    7,
                    c.filled(),
                )))
                .map_err(err)?;
        }
        // A mask already drawn by an earlier copy would only repeat its marks.
        if series[..i].iter().any(|o| o.measured == s.measured) {
            continue;
        }
        let missing: Vec<_> = target
            .iter()
            .zip(&s.measured)
            .filter(|(_, m)| !**m)
            .map(|(p, _)| (p[0], p[1]))
            .collect();
        if !missing.is_empty() {
            let label = if series.iter().all(|o| o.measured == s.measured) {
                "no measurement".to_string()
            } else {
                format!("no measurement · {}", s.label)
            };
            chart
                .draw_series(
                    missing
                        .iter()
                        .map(|&p| Cross::new(p, 5 + i as i32, c.stroke_width(2))),
                )
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| Cross::new((x + 10, y), 5, c.stroke_width(2)));
        }
    }
    Ok(())
}

fn draw_trajectories(
    root: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    record: &RunRecord,
) -> Result<(), PlotError> {
    register();
    let target: Vec<Vector2<f64>> = record.truth[plotted_target(record)]
        .iter()
        .map(|s| s.position)
        .collect();
    let series = series(record);
    let buildings = &record.buildings;
    {
        root.fill(&WHITE).map_err(err)?;
        let (xr, yr) = square_bounds(&target, &series)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT_FAMILY, 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(xr.clone(), yr.clone())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("east [m]")
            .y_desc("north [m]")
            .label_style((FONT_FAMILY, 14))
            .draw()
            .map_err(err)?;
        let inside =
            |c: &Vec<Vector2<f64>>| c.iter().any(|p| xr.contains(&p[0]) && yr.contains(&p[1]));
        let grey = RGBColor(170, 170, 170);
        let shown: Vec<_> = buildings.iter().filter(|c| inside(c)).collect();
        if !shown.is_empty() {
            chart
                .draw_series(shown.iter().map(|c| {
                    Polygon::new(
                        c.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                        grey.mix(0.6).filled(),
                    )
                }))
                .map_err(err)?
                .label("building")
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], grey.mix(0.6).filled())
                });
            let courtyards = record.courtyards.iter().filter(|c| inside(c));
            chart
                .draw_series(courtyards.map(|c| {
                    Polygon::new(
                        c.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                        WHITE.filled(),
                    )
                }))
                .map_err(err)?;
        }
        chart
            .draw_series(LineSeries::new(
                target.iter().filter(|p| finite(p)).map(|p| (p[0], p[1])),
                BLACK.stroke_width(2),
            ))
            .map_err(err)?
            .label("target (truth)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        if let Some(first) = series.first() {
            chart
                .draw_series(
                    first
                        .measurements
                        .iter()
                        .map(|p| Circle::new((p[0], p[1]), 3, RGBColor(110, 110, 110).filled())),
                )
                .map_err(err)?
                .label("measurement")
                .legend(|(x, y)| Circle::new((x + 10, y), 3, RGBColor(110, 110, 110).filled()));
        }
        draw_copies(&mut chart, &series, &target)?;
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(())
}

/// Tracking error d_k against time for each copy, with a × in the copy's colour on every step
/// it had no measurement.
pub fn errors(path: &Path, title: &str, record: &RunRecord) -> Result<(), OutputError> {
    draw_png(path, (1000, 560), |root| draw_errors(root, title, record))
}

fn draw_errors(
    root: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    record: &RunRecord,
) -> Result<(), PlotError> {
    register();
    let times_s: Vec<f64> = record.truth[plotted_target(record)]
        .iter()
        .map(|s| s.t_s)
        .collect();
    let series = series(record);
    {
        root.fill(&WHITE).map_err(err)?;
        let t_end = times_s.last().copied().unwrap_or(1.0).max(1e-9);
        let y_max = series
            .iter()
            .flat_map(|s| s.errors.iter().copied())
            .filter(|e| e.is_finite())
            .fold(0.0, f64::max)
            .max(1e-3)
            * 1.08;
        if y_max > MAX_EXTENT {
            return Err(PlotError::Extent { extent: y_max });
        }
        let mut chart = ChartBuilder::on(root)
            .caption(format!("tracking error — {title}"), (FONT_FAMILY, 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, 0.0..y_max)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc("d_k = |p_UAV − p_target| [m]")
            .label_style((FONT_FAMILY, 14))
            .draw()
            .map_err(err)?;
        for (i, s) in series.iter().enumerate() {
            let c = colour(i);
            chart
                .draw_series(LineSeries::new(
                    times_s
                        .iter()
                        .copied()
                        .zip(s.errors.iter().copied())
                        .filter(|(_, e)| e.is_finite()),
                    c.stroke_width(2),
                ))
                .map_err(err)?
                .label(s.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            draw_gap_marks(&mut chart, &times_s, s, c)?;
        }
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(())
}

/// A × on copy `s`'s error curve at each step without a measurement, labelled once if any.
fn draw_gap_marks(
    chart: &mut XyChart,
    times_s: &[f64],
    s: &UavSeries,
    c: RGBColor,
) -> Result<(), PlotError> {
    let gaps: Vec<(f64, f64)> = times_s
        .iter()
        .zip(&s.errors)
        .zip(&s.measured)
        .filter(|((_, e), m)| !**m && e.is_finite())
        .map(|((t, e), _)| (*t, *e))
        .collect();
    if gaps.is_empty() {
        return Ok(());
    }
    chart
        .draw_series(gaps.iter().map(|&p| Cross::new(p, 5, c.stroke_width(2))))
        .map_err(err)?
        .label(format!("no measurement · {}", s.label))
        .legend(move |(x, y)| Cross::new((x + 10, y), 5, c.stroke_width(2)));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use skytrack_sim::motion::TargetState;

    /// A record of a target driving round a 40 m square block with, or without, its 20 m
    /// square courtyard.
    fn block(courtyard: bool) -> RunRecord {
        let square = |half: f64| {
            [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
                .map(|[x, y]| Vector2::new(x * half, y * half))
                .to_vec()
        };
        let truth = square(30.0)
            .into_iter()
            .enumerate()
            .map(|(k, position)| TargetState {
                t_s: k as f64,
                position,
                velocity: Vector2::zeros(),
            })
            .collect();
        RunRecord {
            truth: vec![truth],
            copies: Vec::new(),
            buildings: vec![square(20.0)],
            courtyards: if courtyard {
                vec![square(10.0)]
            } else {
                Vec::new()
            },
            adapter: None,
            images_rendered: 0,
            frame_images: 0,
            contact_sheet: None,
            transient_steps: 0,
            teams: Vec::new(),
            external_detector: None,
            footprints_m: Vec::new(),
        }
    }

    /// Pixels of the buildings' grey in the plot of `record`.
    fn grey_pixels(record: &RunRecord) -> usize {
        register();
        let size = (900, 800);
        let mut buf = vec![0u8; 900 * 800 * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
            draw_trajectories(&root, "block", record).unwrap();
        }
        buf.chunks_exact(3)
            .filter(|p| p[0] == p[1] && p[1] == p[2] && (195..=210).contains(&p[0]))
            .count()
    }

    #[test]
    fn a_courtyard_is_left_out_of_its_building() {
        let (solid, open) = (grey_pixels(&block(false)), grey_pixels(&block(true)));
        // The courtyard is a quarter of the block's area.
        let kept = open as f64 / solid as f64;
        assert!(solid > 10_000, "{solid} grey pixels");
        assert!(
            (kept - 0.75).abs() < 0.03,
            "{open} of {solid} grey pixels kept"
        );
    }
}
