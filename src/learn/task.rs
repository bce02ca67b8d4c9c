//! One learning task: episodes of one run, the agents' UAVs flown by their actions.

use std::sync::{Arc, Mutex};

use nalgebra::{Vector2, Vector4};
use skytrack_render::{AdapterChoice, CameraView, Frame, Renderer};
use skytrack_sim::motion::TargetState;

use super::spec::{LOST_FOOTPRINTS, Observe, RewardKind, TaskError, TaskSpec};
use crate::run::copy::stage_cost;
use crate::run::record::Visibility;
use crate::run::{
    Action, Actions, AnyRun, CommandedFactory, GapReason, RunInput, RunOptions, TrackerChoice,
};

/// What one agent observes at the step just sensed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentObservation {
    /// Its UAV's state x = [p, v] (m, m/s).
    pub uav: Vector4<f64>,
    /// The geolocated target (m); `None` in a gap.
    pub measurement: Option<Vector2<f64>>,
    /// Seconds since the last measurement (0 when measured now; since the episode's start
    /// when there has been none).
    pub time_since_measured_s: f64,
}

/// The ground truth and bookkeeping beside an observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentInfo {
    /// The step sensed.
    pub k: usize,
    /// Its time (s).
    pub t_s: f64,
    /// The agent's target's true state.
    pub truth: TargetState,
    /// d_k, the planar UAV–target distance (m).
    pub distance_m: f64,
    /// Why there is no measurement (`None` when there is one).
    pub gap: Option<GapReason>,
    /// Visibility under the ideal FOV and the ray-traced line of sight (physics world only).
    pub visibility: Option<Visibility>,
    /// The last action had a component outside [−1, 1] and was clipped.
    pub action_clipped: bool,
    /// The UAV model limited the last acceleration.
    pub accel_saturated: bool,
    /// The UAV model limited the speed after the last step.
    pub speed_saturated: bool,
    /// The acceleration applied in the last step (m/s²).
    pub applied_accel_mps2: Vector2<f64>,
    /// The realised LQ stage cost of the last transition, e_{k}ᵀQe_{k} + u_{k−1}ᵀRu_{k−1}.
    pub stage_cost: f64,
}

/// One agent's step: what `gymnasium.Env.step` returns for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentStep {
    /// The observation after the step.
    pub observation: AgentObservation,
    /// The reward of the transition.
    pub reward: f64,
    /// The target is lost (d beyond the lost distance).
    pub terminated: bool,
    /// The run's last step was reached.
    pub truncated: bool,
    /// Truth and bookkeeping.
    pub info: AgentInfo,
}

/// One agent's standing.
#[derive(Debug, Clone, Copy)]
struct Agent {
    uav: usize,
    target: usize,
    copy: usize,
    lost_distance_m: f64,
    max_accel_mps2: f64,
    /// The last step with a measurement.
    last_measured: Option<usize>,
    /// Still flying (not terminated).
    alive: bool,
}

/// Episodes of one run, flown by the agents' actions.
pub struct Task {
    input: RunInput,
    spec: TaskSpec,
    adapter: AdapterChoice,
    actions: Actions,
    run: AnyRun,
    agents: Vec<Agent>,
    next_seed: u64,
    /// The step sensed and not yet acted on.
    k: usize,
    ended: bool,
    renderer: Option<Renderer>,
    frames: Vec<Frame>,
}

/// The seed after `seed`, for episodes reset without one (SplitMix64's output function).
pub fn next_seed(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Task {
    /// A task over `input`, its first episode started with the input's seed (so that a bad
    /// input fails here).
    pub fn new(input: RunInput, spec: TaskSpec, adapter: AdapterChoice) -> Result<Self, TaskError> {
        check_spec(&input, &spec)?;
        let actions: Actions = Arc::new(Mutex::new(vec![None; input.uavs()]));
        let seed = input.seed();
        let run = start(&input, &adapter, &actions)?;
        let mut task = Self {
            agents: Vec::new(),
            next_seed: seed,
            k: 0,
            ended: false,
            renderer: None,
            frames: Vec::new(),
            input,
            spec,
            adapter,
            actions,
            run,
        };
        task.agents = task.fresh_agents()?;
        task.begin()?;
        Ok(task)
    }

    /// The spec.
    pub fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    /// The input with the base seed.
    pub fn input(&self) -> &RunInput {
        &self.input
    }

    /// Steps in the run (an episode acts on at most `steps − 1`).
    pub fn steps(&self) -> usize {
        self.input.steps()
    }

    /// Agent `agent`'s acceleration limit ū (m/s²): an action of 1 commands ū.
    pub fn max_accel_mps2(&self, agent: usize) -> Option<f64> {
        self.agents.get(agent).map(|a| a.max_accel_mps2)
    }

    /// Agent `agent`'s speed limit (m/s); no velocity component exceeds it.
    pub fn max_speed_mps(&self, agent: usize) -> Option<f64> {
        let a = self.agents.get(agent)?;
        Some(self.run.copy(a.copy)?.design().model.max_speed_mps)
    }

    /// Whether the episode has ended (every agent terminated, or truncated).
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// The run in progress (for records, replays).
    pub fn run(&self) -> &AnyRun {
        &self.run
    }

    /// Starts an episode with `seed` (else the seed after the last episode's) and returns each
    /// agent's first observation and info.
    pub fn reset(
        &mut self,
        seed: Option<u64>,
    ) -> Result<Vec<(AgentObservation, AgentInfo)>, TaskError> {
        let seed = seed.unwrap_or(self.next_seed);
        self.next_seed = next_seed(seed);
        self.run = start(&self.input.with_seed(seed), &self.adapter, &self.actions)?;
        self.agents = self.fresh_agents()?;
        self.begin()?;
        Ok((0..self.agents.len())
            .map(|a| (self.observation(a), self.info(a, None)))
            .collect())
    }

    /// One transition: each live agent's action (in [−1, 1]², scaled by ū; clipped outside)
    /// flies its UAV through step k, and step k + 1 is sensed.
    pub fn step(&mut self, actions: &[Vector2<f64>]) -> Result<Vec<AgentStep>, TaskError> {
        if self.ended {
            return Err(TaskError::Ended);
        }
        if actions.len() != self.agents.len() {
            return Err(TaskError::ActionCount {
                expected: self.agents.len(),
                got: actions.len(),
            });
        }
        let clipped = self.write_actions(actions)?;
        self.run.act()?;
        self.k += 1;
        self.run.sense()?;
        self.note_measurements();
        let last = self.k + 1 >= self.steps();
        let steps: Vec<AgentStep> = (0..self.agents.len())
            .map(|a| self.agent_step(a, clipped[a], last))
            .collect();
        for (agent, s) in self.agents.iter_mut().zip(&steps) {
            agent.alive &= !s.terminated;
        }
        self.ended = last || self.agents.iter().all(|a| !a.alive);
        Ok(steps)
    }

    /// Agent `agent`'s observation now.
    pub fn observation(&self, agent: usize) -> AgentObservation {
        let a = &self.agents[agent];
        let sensed = self.run.sensed(a.copy);
        let measurement = sensed
            .and_then(|s| s.measurement.ok())
            .map(|m| m.position_m());
        let ts = self.input.ts_s();
        AgentObservation {
            uav: self.run.copy(a.copy).map(|c| c.state()).unwrap_or_default(),
            measurement,
            time_since_measured_s: (self.k - a.last_measured.unwrap_or(0)) as f64 * ts,
        }
    }

    /// The render views of the agents' cameras now, at the observed image size (`None` when no
    /// image is observed or the run has no cameras).
    pub fn views(&self) -> Option<Vec<CameraView>> {
        if !self.spec.observe.image() {
            return None;
        }
        self.views_at(self.spec.image_size)
    }

    /// The agents' cameras as render views of `(height, width)` px (`None` without cameras).
    fn views_at(&self, (h, w): (u32, u32)) -> Option<Vec<CameraView>> {
        let run = self.run.scenario_run()?;
        self.agents
            .iter()
            .map(|a| run.view_at(a.copy, w, h))
            .collect()
    }

    /// The vehicles' boxes now (for whoever renders the views).
    pub fn moving_boxes(&self) -> Vec<skytrack_render::BoxInstance> {
        self.run
            .scenario_run()
            .map(|r| r.moving_boxes())
            .unwrap_or_default()
    }

    /// A renderer for this task's scene (its static boxes set, the scenario's look).
    pub fn renderer(&self) -> Result<Option<Renderer>, TaskError> {
        let Some(run) = self.run.scenario_run() else {
            return Ok(None);
        };
        let mut r =
            Renderer::with_look(&self.adapter, run.scenario().look()).map_err(TaskError::Render)?;
        run.set_statics(&mut r);
        Ok(Some(r))
    }

    /// Renders the agents' observed camera images now with the task's own renderer (started on
    /// first use), one frame per agent; empty when no image is observed.
    pub fn render_images(&mut self) -> Result<&[Frame], TaskError> {
        if !self.spec.observe.image() {
            self.frames.clear();
            return Ok(&self.frames);
        }
        self.images_at(self.spec.image_size)
    }

    /// The frames the last `render_images` or `images_at` rendered, one per agent.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Renders the agents' camera images now at `size` (height, width in px) with the task's
    /// own renderer; empty when the run has no cameras.
    pub fn images_at(&mut self, size: (u32, u32)) -> Result<&[Frame], TaskError> {
        let Some(views) = self.views_at(size) else {
            self.frames.clear();
            return Ok(&self.frames);
        };
        if self.renderer.is_none() {
            self.renderer = self.renderer()?;
        }
        let boxes = self.moving_boxes();
        if let Some(r) = &mut self.renderer {
            r.render(&views, &boxes, &mut self.frames)
                .map_err(TaskError::Render)?;
        }
        Ok(&self.frames)
    }

    /// Agent `agent`'s camera's own image size (height, width in px); `None` without cameras.
    pub fn camera_size(&self, agent: usize) -> Option<(u32, u32)> {
        let a = self.agents.get(agent)?;
        let c = self.run.scenario_run()?.camera(a.copy)?;
        Some((c.intrinsics.height_px, c.intrinsics.width_px))
    }

    fn fresh_agents(&self) -> Result<Vec<Agent>, TaskError> {
        let copies = self.run.copies();
        self.spec
            .agents
            .iter()
            .map(|&uav| {
                let (copy, c) = copies
                    .iter()
                    .enumerate()
                    .find(|(_, c)| c.of().uav == uav)
                    .ok_or(TaskError::NoUav {
                        uav,
                        uavs: self.input.uavs(),
                    })?;
                let footprint_m = footprint_radius_m(&self.input, uav);
                let lost = self.spec.lost_distance_m.unwrap_or(if footprint_m > 0.0 {
                    LOST_FOOTPRINTS * footprint_m
                } else {
                    f64::INFINITY
                });
                Ok(Agent {
                    uav,
                    target: c.of().target,
                    copy,
                    lost_distance_m: lost,
                    max_accel_mps2: c.design().model.max_accel_mps2,
                    last_measured: None,
                    alive: true,
                })
            })
            .collect()
    }

    /// Senses step 0 of a new run.
    fn begin(&mut self) -> Result<(), TaskError> {
        self.k = 0;
        self.ended = false;
        self.run.sense()?;
        self.note_measurements();
        Ok(())
    }

    fn note_measurements(&mut self) {
        for a in &mut self.agents {
            if self
                .run
                .sensed(a.copy)
                .is_some_and(|s| s.measurement.is_ok())
            {
                a.last_measured = Some(self.k);
            }
        }
    }

    /// Writes every UAV's action (zero for the UAVs no live agent flies); returns which
    /// agents' actions were clipped.
    fn write_actions(&self, actions: &[Vector2<f64>]) -> Result<Vec<bool>, TaskError> {
        let mut all = vec![
            Some(Action {
                accel_mps2: Vector2::zeros(),
                aim_m: None,
            });
            self.input.uavs()
        ];
        let mut clipped = Vec::with_capacity(actions.len());
        for (i, (a, given)) in self.agents.iter().zip(actions).enumerate() {
            if !given.iter().all(|v| v.is_finite()) {
                return Err(TaskError::Action {
                    agent: i,
                    uav: a.uav,
                    x: given[0],
                    y: given[1],
                });
            }
            clipped.push(given.iter().any(|v| v.abs() > 1.0));
            if a.alive {
                all[a.uav] = Some(Action {
                    accel_mps2: given.map(|v| v.clamp(-1.0, 1.0)) * a.max_accel_mps2,
                    aim_m: None,
                });
            }
        }
        if let Ok(mut slot) = self.actions.lock() {
            *slot = all;
        }
        Ok(clipped)
    }

    fn agent_step(&self, agent: usize, clipped: bool, last: bool) -> AgentStep {
        let a = &self.agents[agent];
        let info = self.info(agent, Some(clipped));
        let reward = match self.spec.reward {
            RewardKind::Lq => -info.stage_cost,
            RewardKind::Distance => -info.distance_m,
        } * self.spec.reward_scale;
        let terminated = a.alive && info.distance_m > a.lost_distance_m;
        AgentStep {
            observation: self.observation(agent),
            reward: if a.alive { reward } else { 0.0 },
            terminated,
            truncated: last && !terminated,
            info,
        }
    }

    /// Agent `agent`'s info now; `clipped` is the last action's (`None` after a reset).
    fn info(&self, agent: usize, clipped: Option<bool>) -> AgentInfo {
        let a = &self.agents[agent];
        let truth = self.run.truth(a.target, self.k).unwrap_or(TargetState {
            t_s: self.k as f64 * self.input.ts_s(),
            position: Vector2::zeros(),
            velocity: Vector2::zeros(),
        });
        let copy = self.run.copy(a.copy);
        let x = copy.map(|c| c.state()).unwrap_or_default();
        let last = clipped.and_then(|_| copy.and_then(|c| c.steps().last()));
        let applied = last.map_or(Vector2::zeros(), |s| s.applied);
        let sensed = self.run.sensed(a.copy);
        AgentInfo {
            k: self.k,
            t_s: truth.t_s,
            distance_m: (Vector2::new(x[0], x[1]) - truth.position).norm(),
            gap: sensed.and_then(|s| s.measurement.err()),
            visibility: sensed.and_then(|s| s.visibility),
            action_clipped: clipped.unwrap_or(false),
            accel_saturated: last.is_some_and(|s| s.accel_saturated),
            speed_saturated: last.is_some_and(|s| s.speed_saturated),
            applied_accel_mps2: applied,
            // eq. (2.2)'s stage term at the new state with the input that led there.
            stage_cost: copy.map_or(0.0, |c| stage_cost(c.design(), &x, &truth, &applied)),
            truth,
        }
    }
}

/// The run of `input` flown by commanded copies reading `actions`, its step 0 not yet sensed.
fn start(
    input: &RunInput,
    adapter: &AdapterChoice,
    actions: &Actions,
) -> Result<AnyRun, TaskError> {
    let options = RunOptions {
        adapter: adapter.clone(),
        trackers: Some(vec![TrackerChoice::External(Arc::new(CommandedFactory {
            actions: Arc::clone(actions),
        }))]),
        ..RunOptions::default()
    };
    Ok(AnyRun::start(input, options)?)
}

/// The footprint radius c(h) (2.5) of UAV `uav` (m).
fn footprint_radius_m(input: &RunInput, uav: usize) -> f64 {
    match input {
        RunInput::Scenario(s) => s
            .uavs
            .get(uav)
            .map_or(0.0, |u| u.fov.footprint_radius_m(u.altitude_m)),
        RunInput::Analytic(a) => a.footprints_m.get(uav).copied().unwrap_or(0.0),
    }
}

fn check_spec(input: &RunInput, spec: &TaskSpec) -> Result<(), TaskError> {
    let mut seen = spec.agents.clone();
    seen.sort_unstable();
    seen.dedup();
    if spec.agents.is_empty() || seen.len() != spec.agents.len() {
        return Err(TaskError::Agents {
            given: spec.agents.clone(),
        });
    }
    if let Some(&uav) = spec.agents.iter().find(|&&u| u >= input.uavs()) {
        return Err(TaskError::NoUav {
            uav,
            uavs: input.uavs(),
        });
    }
    match input {
        RunInput::Scenario(s) if s.models().len() != 1 => {
            return Err(TaskError::Models {
                count: s.models().len(),
            });
        }
        RunInput::Analytic(_) if spec.observe != Observe::State => return Err(TaskError::NoCamera),
        _ => {}
    }
    let (height, width) = spec.image_size;
    if spec.observe.image() && !((1..=4096).contains(&height) && (1..=4096).contains(&width)) {
        return Err(TaskError::ImageSize { height, width });
    }
    for (key, value) in [
        ("lost_distance_m", spec.lost_distance_m.unwrap_or(1.0)),
        ("reward_scale", spec.reward_scale),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(TaskError::NotPositive { key, value });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use nalgebra::DVector;

    use super::*;
    use crate::run::analytic;
    use crate::scenario::TrackerKind;
    use crate::scenario::analytic::{AnalyticSetup, AnalyticSpec};

    fn input(spec: AnalyticSpec) -> RunInput {
        RunInput::Analytic(Arc::new(AnalyticSetup::try_from(spec).unwrap()))
    }

    fn gapped() -> AnalyticSpec {
        AnalyticSpec {
            noise_var_m2: 4.0,
            gaps: vec![(10, 14)],
            ..AnalyticSpec::default()
        }
    }

    fn task(input: &RunInput, reward: RewardKind) -> Task {
        let spec = TaskSpec {
            reward,
            lost_distance_m: Some(1e6),
            ..TaskSpec::default()
        };
        Task::new(input.clone(), spec, AdapterChoice::default()).unwrap()
    }

    /// u = −K (x − [ȳ; 0]) on the latest measurement, as a fraction of ū.
    fn lqr_action(
        setup: &AnalyticSetup,
        x: &Vector4<f64>,
        held: Option<Vector2<f64>>,
    ) -> Vector2<f64> {
        let Some(h) = held else {
            return Vector2::zeros();
        };
        let e = DVector::from_column_slice(&[x[0] - h[0], x[1] - h[1], x[2], x[3]]);
        let u = -(&setup.design.dare.k * e);
        Vector2::new(u[0], u[1]) / setup.design.model.max_accel_mps2
    }

    #[test]
    fn the_lqr_law_on_observations_flies_the_builtin_lqr_copy() {
        let input = input(gapped());
        let RunInput::Analytic(setup) = &input else {
            unreachable!()
        };
        let mut t = task(&input, RewardKind::Lq);
        let (mut obs, _) = t.reset(Some(5)).unwrap()[0];
        let (mut held, mut path) = (None, vec![obs.uav]);
        loop {
            held = obs.measurement.or(held);
            let s = t.step(&[lqr_action(setup, &obs.uav, held)]).unwrap()[0];
            obs = s.observation;
            path.push(obs.uav);
            if s.truncated || s.terminated {
                assert!(s.truncated);
                break;
            }
        }
        let options = RunOptions {
            trackers: Some(vec![TrackerChoice::Builtin(TrackerKind::Lqr)]),
            ..RunOptions::default()
        };
        let builtin = analytic(&setup.as_ref().clone().with_seed(5), &options).unwrap();
        let steps = &builtin.copies[0].steps;
        assert_eq!(path.len(), steps.len());
        for (x, s) in path.iter().zip(steps) {
            // The same law; only u / ū · ū rounds differently.
            assert!((x - s.uav).norm() < 1e-9, "{x} vs {}", s.uav);
        }
    }

    #[test]
    fn rewards_are_the_lq_stage_terms_at_the_new_state() {
        let spec = gapped();
        let (q, r) = (spec.tracking.q_diag, spec.tracking.r_diag);
        let input = input(spec);
        let mut t = task(&input, RewardKind::Lq);
        t.reset(Some(1)).unwrap();
        for k in 0..20 {
            let a = Vector2::new((k as f64).sin(), (0.7 * k as f64).cos()) * 0.8;
            let s = t.step(&[a]).unwrap()[0];
            let (x, i) = (s.observation.uav, s.info);
            let e = [
                x[0] - i.truth.position[0],
                x[1] - i.truth.position[1],
                x[2] - i.truth.velocity[0],
                x[3] - i.truth.velocity[1],
            ];
            let u = i.applied_accel_mps2;
            let cost: f64 = (0..4).map(|j| q[j] * e[j] * e[j]).sum::<f64>()
                + r[0] * u[0] * u[0]
                + r[1] * u[1] * u[1];
            assert!(
                (s.reward + cost).abs() <= 1e-9 * cost.max(1.0),
                "{} vs {cost}",
                s.reward
            );
        }
    }

    #[test]
    fn resets_without_a_seed_follow_a_fixed_sequence() {
        let input = input(gapped());
        let (mut a, mut b) = (
            task(&input, RewardKind::Distance),
            task(&input, RewardKind::Distance),
        );
        let first = |t: &mut Task| t.reset(None).unwrap()[0].0;
        assert_eq!(first(&mut a), first(&mut b));
        // The first unseeded episode is the input's own seed; the next is its successor.
        let seeded = task(&input, RewardKind::Distance)
            .reset(Some(next_seed(input.seed())))
            .unwrap();
        assert_eq!(first(&mut a), seeded[0].0);
    }

    #[test]
    fn bad_specs_are_refused() {
        let input = input(AnalyticSpec::default());
        let bad = |spec: TaskSpec| Task::new(input.clone(), spec, AdapterChoice::default()).err();
        assert!(matches!(
            bad(TaskSpec {
                agents: vec![],
                ..TaskSpec::default()
            }),
            Some(TaskError::Agents { .. })
        ));
        assert!(matches!(
            bad(TaskSpec {
                agents: vec![1],
                ..TaskSpec::default()
            }),
            Some(TaskError::NoUav { uav: 1, uavs: 1 })
        ));
        assert!(matches!(
            bad(TaskSpec {
                observe: Observe::Image,
                ..TaskSpec::default()
            }),
            Some(TaskError::NoCamera)
        ));
        assert!(matches!(
            bad(TaskSpec {
                reward_scale: 0.0,
                ..TaskSpec::default()
            }),
            Some(TaskError::NotPositive {
                key: "reward_scale",
                ..
            })
        ));
        let mut t = task(&input, RewardKind::Lq);
        let nan = t.step(&[Vector2::new(f64::NAN, 0.0)]).err();
        assert!(matches!(nan, Some(TaskError::Action { agent: 0, .. })));
    }
}
