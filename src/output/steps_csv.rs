//! `steps.csv`: one row per step per UAV copy, in the record's order.

use std::fmt::Write as _;

use crate::run::RunRecord;

/// The columns of `steps.csv`, in order.
pub const HEADER: &str = "k,t_s,uav,tracker,gating,target,target_x,target_y,target_vx,target_vy,\
measured,meas_x,meas_y,uav_x,uav_y,uav_vx,uav_vy,cmd_ux,cmd_uy,ux,uy,accel_saturated,\
speed_saturated,estimate_x,estimate_y,error_m,ideal_fov,line_of_sight,rendered,los_fraction,\
target_pixels,centroid_u,centroid_v,cov_xx,cov_xy,cov_yy,gap_reason,truth_pixels,colour_blobs,\
associated,association_d2";

/// The CSV text of a run.
pub fn steps_csv(record: &RunRecord) -> String {
    let mut out = String::from(HEADER);
    out.push('\n');
    let opt = |v: Option<f64>| v.map(|x| format!("{x:.6}")).unwrap_or_default();
    let flag = |v: Option<bool>| v.map(|b| u8::from(b).to_string()).unwrap_or_default();
    for t in &record.copies {
        for (k, (s, r)) in record.truth[t.target].iter().zip(&t.steps).enumerate() {
            let m = r.measurement;
            let v = r.visibility;
            let d = r.detection;
            let cov = d.and_then(|d| d.covariance);
            let c = r.colour;
            let _ = writeln!(
                out,
                "{k},{:.3},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{},{},{},{:.6},{:.6},{:.6},{:.6},\
                 {:.6},{:.6},{:.6},{:.6},{},{},{},{},{:.6},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                s.t_s,
                t.uav,
                t.tracker.name(),
                t.gating.map_or("", |g| g.name()),
                t.target,
                s.position[0],
                s.position[1],
                s.velocity[0],
                s.velocity[1],
                u8::from(m.is_some()),
                opt(m.map(|p| p[0])),
                opt(m.map(|p| p[1])),
                r.uav[0],
                r.uav[1],
                r.uav[2],
                r.uav[3],
                r.commanded[0],
                r.commanded[1],
                r.applied[0],
                r.applied[1],
                u8::from(r.accel_saturated),
                u8::from(r.speed_saturated),
                opt(r.estimate.map(|p| p[0])),
                opt(r.estimate.map(|p| p[1])),
                r.error_m,
                flag(v.map(|v| v.ideal_fov)),
                flag(v.map(|v| v.line_of_sight)),
                flag(v.and_then(|v| v.rendered)),
                opt(v.map(|v| v.los_fraction)),
                d.map(|d| d.pixels.to_string()).unwrap_or_default(),
                opt(d.map(|d| d.centroid[0])),
                opt(d.map(|d| d.centroid[1])),
                opt(cov.map(|c| c[(0, 0)])),
                opt(cov.map(|c| c[(0, 1)])),
                opt(cov.map(|c| c[(1, 1)])),
                r.gap.map_or("", |g| g.name()),
                c.map(|c| c.truth_pixels.to_string()).unwrap_or_default(),
                c.map(|c| c.candidates.to_string()).unwrap_or_default(),
                c.and_then(|c| c.associated)
                    .map(|a| a.label())
                    .unwrap_or_default(),
                opt(c.and_then(|c| c.distance2)),
            );
        }
    }
    out
}
