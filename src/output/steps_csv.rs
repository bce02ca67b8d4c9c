//! `steps.csv`: one row per step per UAV copy, in the record's order, written from one table of
//! columns — a name and the function that writes its value — so the header and the values
//! cannot drift apart. Numbers have fixed decimals; an empty cell is a value the step does not
//! have (no measurement, no detection, an analytic run's visibility).

use std::fmt::Write as _;

use skytrack_sim::motion::TargetState;

use crate::run::{CopyRecord, RunRecord, StepRecord};

/// What one row is about: step `k` of `copy`, and its target's true state then.
struct Row<'a> {
    k: usize,
    truth: &'a TargetState,
    copy: &'a CopyRecord,
    step: &'a StepRecord,
}

/// Writes one cell.
type Cell = fn(&mut String, &Row);

fn fixed(out: &mut String, v: f64) {
    let _ = write!(out, "{v:.6}");
}

fn maybe(out: &mut String, v: Option<f64>) {
    if let Some(v) = v {
        fixed(out, v);
    }
}

fn flag(out: &mut String, v: Option<bool>) {
    if let Some(b) = v {
        let _ = write!(out, "{}", u8::from(b));
    }
}

fn count(out: &mut String, v: Option<usize>) {
    if let Some(n) = v {
        let _ = write!(out, "{n}");
    }
}

/// Every column of `steps.csv`, in order.
const COLUMNS: [(&str, Cell); 41] = [
    ("k", |o, r| count(o, Some(r.k))),
    ("t_s", |o, r| {
        let _ = write!(o, "{:.3}", r.truth.t_s);
    }),
    ("uav", |o, r| count(o, Some(r.copy.uav))),
    ("tracker", |o, r| o.push_str(r.copy.tracker.name())),
    ("gating", |o, r| {
        o.push_str(r.copy.gating.map_or("", |g| g.name()));
    }),
    ("target", |o, r| count(o, Some(r.copy.target))),
    ("target_x", |o, r| fixed(o, r.truth.position[0])),
    ("target_y", |o, r| fixed(o, r.truth.position[1])),
    ("target_vx", |o, r| fixed(o, r.truth.velocity[0])),
    ("target_vy", |o, r| fixed(o, r.truth.velocity[1])),
    ("measured", |o, r| {
        flag(o, Some(r.step.measurement.is_some()))
    }),
    ("meas_x", |o, r| maybe(o, r.step.measurement.map(|p| p[0]))),
    ("meas_y", |o, r| maybe(o, r.step.measurement.map(|p| p[1]))),
    ("uav_x", |o, r| fixed(o, r.step.uav[0])),
    ("uav_y", |o, r| fixed(o, r.step.uav[1])),
    ("uav_vx", |o, r| fixed(o, r.step.uav[2])),
    ("uav_vy", |o, r| fixed(o, r.step.uav[3])),
    ("cmd_ux", |o, r| fixed(o, r.step.commanded[0])),
    ("cmd_uy", |o, r| fixed(o, r.step.commanded[1])),
    ("ux", |o, r| fixed(o, r.step.applied[0])),
    ("uy", |o, r| fixed(o, r.step.applied[1])),
    ("accel_saturated", |o, r| {
        flag(o, Some(r.step.accel_saturated))
    }),
    ("speed_saturated", |o, r| {
        flag(o, Some(r.step.speed_saturated))
    }),
    ("estimate_x", |o, r| maybe(o, r.step.estimate.map(|p| p[0]))),
    ("estimate_y", |o, r| maybe(o, r.step.estimate.map(|p| p[1]))),
    ("error_m", |o, r| fixed(o, r.step.error_m)),
    ("ideal_fov", |o, r| {
        flag(o, r.step.visibility.map(|v| v.ideal_fov))
    }),
    ("line_of_sight", |o, r| {
        flag(o, r.step.visibility.map(|v| v.line_of_sight));
    }),
    ("rendered", |o, r| {
        flag(o, r.step.visibility.and_then(|v| v.rendered));
    }),
    ("los_fraction", |o, r| {
        maybe(o, r.step.visibility.map(|v| v.los_fraction));
    }),
    ("target_pixels", |o, r| {
        count(o, r.step.detection.map(|d| d.pixels))
    }),
    ("centroid_u", |o, r| {
        maybe(o, r.step.detection.map(|d| d.centroid[0]))
    }),
    ("centroid_v", |o, r| {
        maybe(o, r.step.detection.map(|d| d.centroid[1]))
    }),
    ("cov_xx", |o, r| maybe(o, covariance(r, 0, 0))),
    ("cov_xy", |o, r| maybe(o, covariance(r, 0, 1))),
    ("cov_yy", |o, r| maybe(o, covariance(r, 1, 1))),
    ("gap_reason", |o, r| {
        o.push_str(r.step.gap.map_or("", |g| g.name()))
    }),
    ("truth_pixels", |o, r| {
        count(o, r.step.colour.map(|c| c.truth_pixels))
    }),
    ("colour_blobs", |o, r| {
        count(o, r.step.colour.map(|c| c.candidates))
    }),
    ("associated", |o, r| {
        if let Some(a) = r.step.colour.and_then(|c| c.associated) {
            o.push_str(&a.label());
        }
    }),
    ("association_d2", |o, r| {
        maybe(o, r.step.colour.and_then(|c| c.distance2));
    }),
];

/// An entry of the geolocated position's covariance, when the detection reached the ground.
fn covariance(r: &Row, i: usize, j: usize) -> Option<f64> {
    r.step
        .detection
        .and_then(|d| d.covariance)
        .map(|c| c[(i, j)])
}

/// The header line (without its line break).
pub fn header() -> String {
    COLUMNS.map(|(name, _)| name).join(",")
}

/// The CSV text of a run.
pub fn steps_csv(record: &RunRecord) -> String {
    let mut out = header();
    out.push('\n');
    for copy in &record.copies {
        for (k, (truth, step)) in record.truth[copy.target]
            .iter()
            .zip(&copy.steps)
            .enumerate()
        {
            let row = Row {
                k,
                truth,
                copy,
                step,
            };
            for (i, (_, cell)) in COLUMNS.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                cell(&mut out, &row);
            }
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_is_the_one_users_parse() {
        // Written out by hand: a column renamed, dropped or moved is a change users see.
        assert_eq!(
            header(),
            "k,t_s,uav,tracker,gating,target,target_x,target_y,target_vx,target_vy,measured,\
             meas_x,meas_y,uav_x,uav_y,uav_vx,uav_vy,cmd_ux,cmd_uy,ux,uy,accel_saturated,\
             speed_saturated,estimate_x,estimate_y,error_m,ideal_fov,line_of_sight,rendered,\
             los_fraction,target_pixels,centroid_u,centroid_v,cov_xx,cov_xy,cov_yy,gap_reason,\
             truth_pixels,colour_blobs,associated,association_d2"
        );
    }
}
