//! Stage 6 of a scenario step: what each copy's measurement model gives — truth + noise when
//! its gating model says visible, or detection in the rendered frame and flat-Earth geolocation
//! (2.7) — all through one chokepoint (`checked`); anything else is a gap with its reason.

use nalgebra::{Matrix2, Point2, Vector2, Vector3};
use skytrack_control::Measurement;
use skytrack_render::Frame;
use skytrack_sim::motion::TargetState;
use skytrack_vision::associate::{Association, TrackGate};
use skytrack_vision::camera::GimbalAngles;
use skytrack_vision::detect::{ColourBlob, ColourTest, Detection, colour_blobs, detect_id};
use skytrack_vision::geolocate::geolocate_with_covariance;

use skytrack_sim::visibility::Camera;

use super::contact_sheet::ContactSheet;
use super::error::RunError;
use super::external::{ExternalDetection, ExternalDetector, ExternalFault};
use super::fleet::{CameraCopy, Fleet, NoiseDraw, Rendering, TargetNow};
use super::record::{Associated, ColourOutcome, DetectionRecord, GapReason};
use super::scene_render::{DISTRACTOR_ID_BASE, DISTRACTOR_ID_SPAN, TARGET_ID_BASE};
use crate::scenario::{DetectorKind, MeasurementModel, Scenario, UavSetup};

/// What measuring gave one copy.
pub(super) struct Measured {
    pub(super) measurement: Result<Measurement, GapReason>,
    /// Rendered copies: what the detector found.
    pub(super) found: Option<Detection>,
    pub(super) detection: Option<DetectionRecord>,
    pub(super) rendered: Option<bool>,
    /// The colour detector's association, scored.
    pub(super) colour: Option<ColourOutcome>,
}

impl Measured {
    /// No detection in a rendered frame.
    pub(super) fn not_detected() -> Self {
        Self {
            measurement: Err(GapReason::NotDetected),
            found: None,
            detection: None,
            rendered: Some(false),
            colour: None,
        }
    }
}

/// The one chokepoint between sensors and trackers: a position with its covariance becomes a
/// [`Measurement`] or, if refused (non-finite, bad covariance), a gap with the reason.
pub(super) fn checked(
    position: Vector2<f64>,
    covariance: Matrix2<f64>,
) -> Result<Measurement, GapReason> {
    Measurement::new(position, covariance).map_err(GapReason::Refused)
}

/// Stage 6 for one copy: its measurement model's verdict.
pub(super) fn measure(
    model: MeasurementModel,
    c: &mut CameraCopy,
    u: &UavSetup,
    truth: &TargetState,
    noise: &NoiseDraw,
    frame: Option<&Frame>,
    ts_s: f64,
) -> Measured {
    let sensed = c.sensed.as_ref();
    let gated = |visible: bool| Measured {
        measurement: if visible {
            checked(
                truth.position + noise.geolocation,
                Matrix2::identity() * u.noise_var_m2,
            )
        } else {
            Err(GapReason::NotVisible)
        },
        found: None,
        detection: None,
        rendered: None,
        colour: None,
    };
    match model {
        MeasurementModel::IdealFov => gated(sensed.is_some_and(|v| v.ideal_fov)),
        MeasurementModel::LineOfSight => gated(sensed.is_some_and(|v| v.los.visible)),
        MeasurementModel::Always => gated(true),
        MeasurementModel::Rendered => {
            // The gate's clock runs every step, frame or not.
            if u.detector == DetectorKind::Colour {
                c.gate.predict(ts_s);
            }
            let (Some(frame), Some(position)) = (frame, sensed.map(|v| v.position)) else {
                return Measured::not_detected();
            };
            let target_id = TARGET_ID_BASE + c.copy.of().target as u32;
            let attitude = noisy_attitude(c.gimbal.angles, u, noise);
            match u.detector {
                DetectorKind::Ids => {
                    let found = detect_id(&frame.ids, frame.width, target_id, u.min_target_pixels);
                    geolocate(found, &attitude, position, u, noise)
                }
                DetectorKind::Colour => {
                    associate_colour(frame, &mut c.gate, &attitude, position, u, noise, target_id)
                }
            }
        }
    }
}

/// The gimbal angles the vision reports: the true ones plus this step's attitude noise.
pub(super) fn noisy_attitude(
    attitude: GimbalAngles,
    u: &UavSetup,
    noise: &NoiseDraw,
) -> GimbalAngles {
    let sd = u.sensor.attitude_std_rad;
    GimbalAngles {
        yaw_cw_from_north_rad: attitude.yaw_cw_from_north_rad + noise.attitude[0] * sd,
        pitch_rad: attitude.pitch_rad + noise.attitude[1] * sd,
        roll_rad: attitude.roll_rad + noise.attitude[2] * sd,
    }
}

/// A measured ground position and its covariance.
pub(super) type Located = (Vector2<f64>, Matrix2<f64>);

/// A detection's centroid, with this step's pixel noise, geolocated by (2.7): the measured
/// position and its covariance (first order plus the geolocation-level σ² I).
pub(super) fn locate(
    d: &Detection,
    attitude: &GimbalAngles,
    position: Vector3<f64>,
    u: &UavSetup,
    noise: &NoiseDraw,
) -> Option<Located> {
    let px = d.centroid + noise.pixel * u.sensor.pixel_std_px;
    let g = geolocate_with_covariance(
        &position,
        attitude,
        &u.intrinsics,
        &Point2::from(px.coords),
        u.target_height_m,
        &u.sensor,
    )?;
    Some((
        g.position + noise.geolocation,
        g.covariance + Matrix2::identity() * u.noise_var_m2,
    ))
}

/// A detection geolocated ([`locate`]), or the gap it leaves.
pub(super) fn geolocate(
    found: Option<Detection>,
    attitude: &GimbalAngles,
    position: Vector3<f64>,
    u: &UavSetup,
    noise: &NoiseDraw,
) -> Measured {
    let Some(d) = found else {
        return Measured::not_detected();
    };
    let located = locate(&d, attitude, position, u, noise);
    Measured {
        measurement: match located {
            Some((z, r)) => checked(z, r),
            None => Err(GapReason::MissesGround),
        },
        found: Some(d),
        detection: Some(DetectionRecord {
            pixels: d.pixel_count,
            centroid: d.centroid.coords,
            covariance: located.map(|(_, r)| r),
        }),
        rendered: Some(true),
        colour: None,
    }
}

/// The colour detector with association: every blob of the target's colour is geolocated,
/// and the one nearest the gate's prediction inside its gate is the measurement (the largest
/// before there is a prediction). The choice is scored against the id image: what the chosen
/// blob's pixels mostly are, and whether the target was there to be found.
pub(super) fn associate_colour(
    frame: &Frame,
    gate: &mut TrackGate,
    attitude: &GimbalAngles,
    position: Vector3<f64>,
    u: &UavSetup,
    noise: &NoiseDraw,
    target_id: u32,
) -> Measured {
    let blobs = colour_blobs(
        &frame.colour,
        frame.width,
        frame.height,
        &ColourTest::default(),
        u.min_target_pixels,
    );
    let truth_pixels = frame.ids.iter().filter(|&&id| id == target_id).count();
    let located: Vec<(usize, Located)> = blobs
        .iter()
        .enumerate()
        .filter_map(|(i, b)| Some((i, locate(&b.detection, attitude, position, u, noise)?)))
        .collect();
    let candidates: Vec<_> = located.iter().map(|(_, zr)| *zr).collect();
    let association = gate.associate(&candidates);
    let chosen = association.index().map(|k| (located[k].0, candidates[k]));
    if let Some((_, (z, r))) = &chosen {
        gate.update(z, r);
    }
    let colour = Some(ColourOutcome {
        truth_pixels,
        truth_visible: truth_pixels >= u.min_target_pixels.max(1),
        candidates: blobs.len(),
        associated: chosen.map(|(b, _)| what_is(&blobs[b], &frame.ids, target_id)),
        distance2: match association {
            Association::Gated { distance2, .. } => Some(distance2),
            _ => None,
        },
    });
    let Some((b, (z, r))) = chosen else {
        return Measured {
            measurement: Err(if blobs.is_empty() {
                GapReason::NotDetected
            } else if located.is_empty() {
                GapReason::MissesGround
            } else {
                GapReason::OutsideGate
            }),
            found: None,
            detection: None,
            rendered: Some(false),
            colour,
        };
    };
    let d = blobs[b].detection;
    Measured {
        measurement: checked(z, r),
        found: Some(d),
        detection: Some(DetectionRecord {
            pixels: d.pixel_count,
            centroid: d.centroid.coords,
            covariance: Some(r),
        }),
        rendered: Some(true),
        colour,
    }
}

/// What a blob is by the id image under its pixels: the target, a distractor, or clutter —
/// whichever has the most of its pixels.
pub(super) fn what_is(blob: &ColourBlob, ids: &[u32], target_id: u32) -> Associated {
    let mut counts: Vec<(u32, usize)> = Vec::new();
    for &i in &blob.pixels {
        let id = ids.get(i).copied().unwrap_or(0);
        match counts.iter_mut().find(|(k, _)| *k == id) {
            Some((_, n)) => *n += 1,
            None => counts.push((id, 1)),
        }
    }
    let most = counts
        .iter()
        .max_by_key(|(_, n)| *n)
        .map_or(0, |(id, _)| *id);
    if most == target_id {
        Associated::Target
    } else if (DISTRACTOR_ID_BASE..DISTRACTOR_ID_BASE + DISTRACTOR_ID_SPAN).contains(&most) {
        Associated::Distractor((most - DISTRACTOR_ID_BASE) as usize)
    } else {
        Associated::Clutter
    }
}

/// Stage 6: every copy's measurement (or gap), in record order; the first rendered copy's frame
/// goes on the contact sheet. An `external` detector replaces the scenario's on rendered copies.
#[allow(clippy::too_many_arguments)] // the step's state, passed by the loop that owns it
pub(super) fn measure_all(
    fleet: &mut Fleet,
    s: &Scenario,
    now: &[TargetNow],
    draws: &[NoiseDraw],
    rendering: Option<&Rendering>,
    mut sheet: Option<&mut ContactSheet>,
    external: Option<&dyn ExternalDetector>,
    k: usize,
) -> Result<Vec<Measured>, RunError> {
    let mut all = Vec::new();
    for (model, c) in fleet.copies_mut() {
        let of = c.copy.of();
        let u = &s.uavs[of.uav];
        let frame = c
            .sensed
            .as_ref()
            .and_then(|v| v.frame)
            .and_then(|i| rendering.and_then(|r| r.frames.get(i)));
        let measured = match external {
            Some(detector) if model == MeasurementModel::Rendered => {
                detect_external(detector, c, u, &draws[of.uav], frame).map_err(|source| {
                    RunError::Detector {
                        detector: detector.name().to_string(),
                        uav: of.uav,
                        step: k,
                        source,
                    }
                })?
            }
            _ => measure(
                model,
                c,
                u,
                &now[of.target].state,
                &draws[of.uav],
                frame,
                s.ts_s(),
            ),
        };
        if model == MeasurementModel::Rendered
            && let (Some(frame), Some(sheet)) = (frame, sheet.take())
        {
            sheet.offer(k, frame, measured.found.as_ref());
        }
        all.push(measured);
    }
    Ok(all)
}

/// Half the side of the square around a bare centroid that is scored against the id image (px).
pub(super) const CENTROID_SCORE_HALF_SIDE_PX: f64 = 2.0;

/// An external detector on a rendered copy's frame: what it returns is geolocated like the
/// built-in detectors (with this step's pixel and attitude noise) and scored against the id
/// image like the colour detector.
fn detect_external(
    detector: &dyn ExternalDetector,
    c: &CameraCopy,
    u: &UavSetup,
    noise: &NoiseDraw,
    frame: Option<&Frame>,
) -> Result<Measured, ExternalFault> {
    let (Some(frame), Some(position)) = (frame, c.sensed.as_ref().map(|v| v.position)) else {
        return Ok(Measured::not_detected());
    };
    let attitude = noisy_attitude(c.gimbal.angles, u, noise);
    let camera = Camera {
        position,
        attitude,
        intrinsics: u.intrinsics,
    };
    let target_id = TARGET_ID_BASE + c.copy.of().target as u32;
    let truth_pixels = frame.ids.iter().filter(|&&id| id == target_id).count();
    let found = detector.detect(frame, &camera)?;
    let region = found.map(|d| match d {
        ExternalDetection::Centroid(p) => (
            p,
            p - Vector2::repeat(CENTROID_SCORE_HALF_SIDE_PX),
            p + Vector2::repeat(CENTROID_SCORE_HALF_SIDE_PX),
            0,
        ),
        ExternalDetection::Box { min, max } => {
            let area = ((max - min).x * (max - min).y).max(0.0).round() as usize;
            ((min + max) / 2.0, min, max, area)
        }
    });
    let colour = Some(ColourOutcome {
        truth_pixels,
        truth_visible: truth_pixels >= u.min_target_pixels.max(1),
        candidates: usize::from(region.is_some()),
        associated: region.map(|(_, min, max, _)| vehicle_in(frame, min, max, target_id)),
        distance2: None,
    });
    let Some((centroid, min, max, pixels)) = region else {
        return Ok(Measured {
            colour,
            ..Measured::not_detected()
        });
    };
    let corner = |v: f64| v.max(0.0) as u32;
    let detection = Detection {
        pixel_count: pixels,
        centroid: Point2::from(centroid),
        bbox: [corner(min.x), corner(min.y), corner(max.x), corner(max.y)],
    };
    Ok(Measured {
        colour,
        ..geolocate(Some(detection), &attitude, position, u, noise)
    })
}

/// What a detection's region of `frame` shows by its id image: the vehicle with the most pixels
/// there (the target, a distractor), or clutter where no vehicle is.
fn vehicle_in(frame: &Frame, min: Vector2<f64>, max: Vector2<f64>, target_id: u32) -> Associated {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n);
    // Pixel (i, j) spans [i, i + 1) × [j, j + 1); a region covers at least one pixel.
    let (x0, x1) = (
        clamp(min.x.floor(), w),
        clamp(max.x.ceil().max(min.x.floor() + 1.0), w),
    );
    let (y0, y1) = (
        clamp(min.y.floor(), h),
        clamp(max.y.ceil().max(min.y.floor() + 1.0), h),
    );
    let is_vehicle = |id: u32| {
        id == target_id
            || (DISTRACTOR_ID_BASE..DISTRACTOR_ID_BASE + DISTRACTOR_ID_SPAN).contains(&id)
    };
    let pixels: Vec<usize> = (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| y * w + x))
        .filter(|&i| frame.ids.get(i).is_some_and(|&id| is_vehicle(id)))
        .collect();
    if pixels.is_empty() {
        return Associated::Clutter;
    }
    what_is(
        &ColourBlob {
            detection: Detection {
                pixel_count: pixels.len(),
                centroid: Point2::origin(),
                bbox: [0, 0, 0, 0],
            },
            pixels,
        },
        &frame.ids,
        target_id,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    fn blob(pixels: Vec<usize>) -> ColourBlob {
        ColourBlob {
            detection: Detection {
                pixel_count: pixels.len(),
                centroid: Point2::origin(),
                bbox: [0, 0, 0, 0],
            },
            pixels,
        }
    }

    #[test]
    fn a_blob_is_what_most_of_its_pixels_are_in_the_id_image() {
        let target = TARGET_ID_BASE;
        let d3 = DISTRACTOR_ID_BASE + 3;
        let building = super::super::scene_render::BUILDING_ID_BASE;
        // Pixels 0–5: target, target, distractor 3, building, distractor 3, distractor 3.
        let ids = [target, target, d3, building, d3, d3];
        assert_eq!(
            what_is(&blob(vec![0, 1, 2, 3]), &ids, target),
            Associated::Target
        );
        assert_eq!(
            what_is(&blob(vec![0, 2, 4, 5]), &ids, target),
            Associated::Distractor(3)
        );
        assert_eq!(what_is(&blob(vec![3]), &ids, target), Associated::Clutter);
        // Another target's pixels are not this copy's target.
        assert_eq!(
            what_is(&blob(vec![0, 1]), &ids, target + 1),
            Associated::Clutter
        );
    }
}
