//! A scenario spec and its scene become a [`Scenario`]: each table converts into its domain
//! type (its keys put under their place in the file), then the checks that need more than one
//! table — a target inside a building or on another target, a UAV's target, the teams.

use skytrack_render::Look;
use skytrack_sim::motion::TargetMotion;
use skytrack_sim::scene::Scene;
use skytrack_sim::world::VEHICLE_SIZE_M;

use super::consensus::{Consensus, Team};
use super::kinds::TrackerKind;
use super::setup::{Scenario, Timing};
use super::spec::ScenarioSpec;
use super::target::{start_footprint, target_motion};
use super::tracking::Tuning;
use super::traffic::Traffic;
use super::uav::{UavInput, UavSetup};
use crate::config::check::need;
use crate::config::{Invalid, KeyPath};
use crate::streams::Streams;

/// What a [`Scenario`] is made from: the spec as read (defaults filled in) and its scene.
#[derive(Debug, Clone)]
pub struct ScenarioInput {
    /// Where the spec came from, for messages and the echo.
    pub source_name: String,
    /// The spec.
    pub spec: ScenarioSpec,
    /// The scene it names, validated.
    pub scene: Scene,
}

fn under(key: &str) -> impl Fn(Invalid) -> Invalid {
    let parent = KeyPath::root().key(key);
    move |e| e.within(&parent)
}

fn at_index(key: &str, i: usize) -> impl Fn(Invalid) -> Invalid {
    let parent = KeyPath::root().key(key).index(i);
    move |e| e.within(&parent)
}

impl TryFrom<ScenarioInput> for Scenario {
    type Error = Invalid;

    fn try_from(input: ScenarioInput) -> Result<Self, Invalid> {
        let ScenarioInput {
            source_name,
            spec,
            scene,
        } = input;
        spec.check()?;
        let look = Look::try_from(&spec.render).map_err(under("render"))?;
        let traffic = Traffic::try_from(&spec.distractors).map_err(under("distractors"))?;
        let tuning = Tuning::try_from(&spec.tracking).map_err(under("tracking"))?;
        tuning
            .check_samples(&spec.trackers)
            .map_err(under("tracking"))?;
        let consensus = Consensus::of(&spec.consensus, spec.ts_s).map_err(under("consensus"))?;
        let targets = spec
            .targets
            .iter()
            .enumerate()
            .map(|(i, t)| target_motion(t, &scene).map_err(at_index("targets", i)))
            .collect::<Result<Vec<_>, _>>()?;
        check_starts(&scene, &targets)?;
        let speeds: Vec<f64> = targets.iter().map(|t| t.max_speed_mps).collect();
        let uavs = spec
            .uavs
            .iter()
            .enumerate()
            .map(|(j, u)| {
                let input = UavInput {
                    spec: u,
                    ts_s: spec.ts_s,
                    tuning: &tuning,
                    target_max_speeds_mps: &speeds,
                };
                UavSetup::try_from(input).map_err(at_index("uavs", j))
            })
            .collect::<Result<Vec<_>, _>>()?;
        consensus
            .check_leave(uavs.len())
            .map_err(under("consensus"))?;
        let teams = if spec.trackers.contains(&TrackerKind::Dg2Team) {
            teams(&consensus, &uavs, targets.len(), tuning.affine())?
        } else {
            Vec::new()
        };
        let distractors = traffic
            .place(&scene, &targets, spec.seed)
            .map_err(under("distractors"))?;
        Ok(Scenario {
            source_name,
            timing: Timing {
                ts_s: spec.ts_s,
                duration_s: spec.duration_s,
                physics_dt_s: spec.physics_dt_s,
            },
            streams: Streams::new(spec.seed),
            models: spec.measurement.clone(),
            trackers: spec.trackers.clone(),
            look,
            transient_steps: tuning.snapshots(),
            scene,
            targets,
            distractors,
            uavs,
            teams,
            consensus,
            echo: spec,
        })
    }
}

/// How far above the ground a target's start box is tested against meshes (m).
const START_CLEARANCE_M: f64 = 0.05;

/// Nobody starts inside a building, against a mesh, or on another vehicle.
fn check_starts(scene: &Scene, targets: &[TargetMotion]) -> Result<(), Invalid> {
    let buildings = scene.all_buildings();
    let half = [VEHICLE_SIZE_M[0] / 2.0, VEHICLE_SIZE_M[1] / 2.0];
    for (i, m) in targets.iter().enumerate() {
        let footprint = start_footprint(m);
        let yaw = footprint.yaw_ccw_from_east_deg.to_radians();
        let key = format!("targets[{i}].motion");
        if let Some(b) = buildings
            .iter()
            .position(|b| b.overlaps_rectangle(m.start, half, yaw))
        {
            need(
                false,
                &key,
                format!(
                    "the target starts at ({}, {}) m inside building {b} of the scene (footprint \
                     centre ({}, {}) m); start it on a street",
                    m.start[0], m.start[1], buildings[b].centre_m[0], buildings[b].centre_m[1]
                ),
            )?;
        }
        let corners = footprint.corners();
        if let Some(b) = scene
            .prisms
            .iter()
            .position(|p| p.footprint.overlaps_convex(&corners))
        {
            let c = scene.prisms[b].footprint.outer()[0];
            need(
                false,
                &key,
                format!(
                    "the target starts at ({}, {}) m inside building {b} of the scene's GeoJSON \
                     file (its first corner ({:.1}, {:.1}) m); start it on a street",
                    m.start[0], m.start[1], c[0], c[1]
                ),
            )?;
        }
        // The vehicle's box from 5 cm up, so that a mesh's ground under it does not count.
        let (clear, h) = (START_CLEARANCE_M, VEHICLE_SIZE_M[2]);
        let centre = [m.start[0], m.start[1], (clear + h) / 2.0];
        if let Some(j) = (scene.mesh_models.iter())
            .position(|mesh| mesh.meets_box(centre, [half[0], half[1], (h - clear) / 2.0], yaw))
        {
            need(
                false,
                &key,
                format!(
                    "the target starts at ({}, {}) m against mesh {j} of the scene \
                     (meshes[{j}].file); start it clear of the mesh",
                    m.start[0], m.start[1]
                ),
            )?;
        }
        if let Some(o) = targets[..i]
            .iter()
            .position(|o| start_footprint(o).overlaps_rectangle(m.start, half, yaw))
        {
            need(
                false,
                &key,
                format!("the target starts on top of target {o}; give each its own start"),
            )?;
        }
    }
    Ok(())
}

/// Each target's team, one per target that UAVs track: its graph, weights and step must work.
fn teams(
    consensus: &Consensus,
    uavs: &[UavSetup],
    targets: usize,
    affine: bool,
) -> Result<Vec<Team>, Invalid> {
    let mut teams = Vec::new();
    for t in 0..targets {
        let members: Vec<usize> = (0..uavs.len()).filter(|&j| uavs[j].target == t).collect();
        if members.is_empty() {
            continue;
        }
        let vars: Vec<f64> = members.iter().map(|&j| uavs[j].noise_var_m2).collect();
        let team = consensus
            .team(t, members, &vars, affine)
            .map_err(|e| Invalid {
                problem: format!("the team of target {t}: {}", e.problem),
                ..e
            })
            .map_err(under("consensus"))?;
        teams.push(team);
    }
    Ok(teams)
}
