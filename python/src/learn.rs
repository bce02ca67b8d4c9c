//! The native side of `skytrack.envs` and `skytrack.vector`: a learning task
//! (`skytrack::learn::Task`) and a batch of them, with observations, rewards and infos built
//! straight into numpy arrays and dicts. The gymnasium and PettingZoo classes are Python
//! (`skytrack/envs.py`, `skytrack/vector.py`) around these.

use std::sync::{Mutex, MutexGuard, PoisonError};

use nalgebra::Vector2;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use skytrack::learn::{
    AgentInfo, AgentObservation, AgentStep, BatchOutcome, Observe, RewardKind, Task, TaskBatch,
    TaskError, TaskSpec,
};
use skytrack::run::RunInput;
use skytrack_render::{AdapterChoice, Frame};

use crate::errors::{Kind, no_panic, raise, to_py};
use crate::run::{Interrupts, adapter_choice, run_error};
use crate::scenario::PyScenario;
use crate::values::type_name;

/// A task error as the Python exception it is.
fn task_error(py: Python<'_>, e: &TaskError) -> PyErr {
    match e {
        TaskError::Run(r) => run_error(py, r, &Interrupts::default()),
        TaskError::Action { .. } | TaskError::ActionCount { .. } => to_py(py, Kind::Action, e),
        TaskError::Ended | TaskError::Render(_) => to_py(py, Kind::Run, e),
        _ => to_py(py, Kind::Scenario, e),
    }
}

/// What a task is made of — its input, spec and adapter — from the constructors' arguments.
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python constructors
fn task_parts(
    py: Python<'_>,
    scenario: &PyScenario,
    agents: Vec<usize>,
    observation: &str,
    image_size: (u32, u32),
    reward: &str,
    reward_scale: f64,
    lost_distance_m: Option<f64>,
    adapter: Option<&str>,
) -> PyResult<(RunInput, TaskSpec, AdapterChoice)> {
    let observe = Observe::parse(observation).ok_or_else(|| {
        raise(
            py,
            Kind::Scenario,
            format!("observation: expected \"state\", \"image\" or \"both\", got {observation:?}"),
            None,
        )
    })?;
    let reward = RewardKind::parse(reward).ok_or_else(|| {
        raise(
            py,
            Kind::Scenario,
            format!("reward: expected \"lq\" or \"distance\", got {reward:?}"),
            None,
        )
    })?;
    let spec = TaskSpec {
        agents,
        observe,
        image_size,
        reward,
        reward_scale,
        lost_distance_m,
    };
    Ok((scenario.input.clone(), spec, adapter_choice(py, adapter)?))
}

/// An action as two numbers: a float32 or float64 array of shape (2,), or a sequence.
fn action_of(py: Python<'_>, a: &Bound<'_, PyAny>, agent: usize) -> PyResult<Vector2<f64>> {
    if let Ok(x) = a.extract::<PyReadonlyArray1<'_, f32>>()
        && let Ok([x0, x1]) = x.as_slice()
    {
        return Ok(Vector2::new(f64::from(*x0), f64::from(*x1)));
    }
    if let Ok(x) = a.extract::<PyReadonlyArray1<'_, f64>>()
        && let Ok([x0, x1]) = x.as_slice()
    {
        return Ok(Vector2::new(*x0, *x1));
    }
    match a.extract::<Vec<f64>>() {
        Ok(v) if v.len() == 2 => Ok(Vector2::new(v[0], v[1])),
        _ => Err(raise(
            py,
            Kind::Action,
            format!(
                "action of agent {agent}: expected 2 numbers in [-1, 1] (an array of shape (2,)), \
                 got {}",
                describe(a)
            ),
            None,
        )),
    }
}

fn describe(v: &Bound<'_, PyAny>) -> String {
    match v.cast::<numpy::PyUntypedArray>() {
        Ok(a) => {
            use numpy::PyUntypedArrayMethods;
            format!("an array of shape {:?} and dtype {}", a.shape(), a.dtype())
        }
        Err(_) => type_name(v),
    }
}

/// Rows of actions from an array (n, 2) of floats.
fn action_rows(py: Python<'_>, a: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<Vector2<f64>>> {
    let rows = |get: &dyn Fn(usize, usize) -> f64| {
        (0..n).map(|i| Vector2::new(get(i, 0), get(i, 1))).collect()
    };
    if let Ok(x) = a.extract::<PyReadonlyArray2<'_, f32>>() {
        let v = x.as_array();
        if v.shape() == [n, 2] {
            return Ok(rows(&|i, j| f64::from(v[[i, j]])));
        }
    }
    if let Ok(x) = a.extract::<PyReadonlyArray2<'_, f64>>() {
        let v = x.as_array();
        if v.shape() == [n, 2] {
            return Ok(rows(&|i, j| v[[i, j]]));
        }
    }
    Err(raise(
        py,
        Kind::Action,
        format!(
            "actions: expected a float array of shape ({n}, 2), got {}",
            describe(a)
        ),
        None,
    ))
}

/// The state part of an observation into `d`.
fn put_state(py: Python<'_>, d: &Bound<'_, PyDict>, o: &AgentObservation) -> PyResult<()> {
    let x = o.uav.map(|v| v as f32);
    d.set_item(intern!(py, "uav"), PyArray1::from_slice(py, x.as_slice()))?;
    let m = o.measurement.unwrap_or_default().map(|v| v as f32);
    d.set_item(
        intern!(py, "measurement"),
        PyArray1::from_slice(py, m.as_slice()),
    )?;
    d.set_item(intern!(py, "measured"), i64::from(o.measurement.is_some()))?;
    d.set_item(
        intern!(py, "time_since_measured_s"),
        PyArray1::from_slice(py, &[o.time_since_measured_s as f32]),
    )?;
    Ok(())
}

/// A frame's RGB as H×W×3 uint8.
fn rgb<'py>(py: Python<'py>, frame: &Frame) -> PyResult<Bound<'py, PyAny>> {
    crate::detector::rgb_image(py, frame)
}

/// The observation dict of one agent.
fn observation<'py>(
    py: Python<'py>,
    observe: Observe,
    o: &AgentObservation,
    image: Option<&Frame>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    if observe != Observe::Image {
        put_state(py, &d, o)?;
    }
    if let Some(f) = image {
        d.set_item(intern!(py, "image"), rgb(py, f)?)?;
    }
    Ok(d)
}

/// The info dict of one agent.
fn info<'py>(py: Python<'py>, i: &AgentInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(intern!(py, "k"), i.k)?;
    d.set_item(intern!(py, "t_s"), i.t_s)?;
    d.set_item(
        intern!(py, "truth_position_m"),
        PyArray1::from_slice(py, i.truth.position.as_slice()),
    )?;
    d.set_item(
        intern!(py, "truth_velocity_mps"),
        PyArray1::from_slice(py, i.truth.velocity.as_slice()),
    )?;
    d.set_item(intern!(py, "distance_m"), i.distance_m)?;
    d.set_item(intern!(py, "gap_reason"), i.gap.map(|g| g.name()))?;
    if let Some(v) = i.visibility {
        d.set_item(intern!(py, "ideal_fov"), v.ideal_fov)?;
        d.set_item(intern!(py, "line_of_sight"), v.line_of_sight)?;
    }
    d.set_item(intern!(py, "action_clipped"), i.action_clipped)?;
    d.set_item(intern!(py, "accel_saturated"), i.accel_saturated)?;
    d.set_item(intern!(py, "speed_saturated"), i.speed_saturated)?;
    d.set_item(
        "applied_accel_mps2",
        PyArray1::from_slice(py, i.applied_accel_mps2.as_slice()),
    )?;
    d.set_item(intern!(py, "stage_cost"), i.stage_cost)?;
    Ok(d)
}

/// One learning task: `reset`/`step` return what gymnasium's do, for one agent (`reset_one`,
/// `step_one`) or for every agent (lists).
#[pyclass(name = "TaskCore", module = "skytrack._native")]
pub struct PyTaskCore {
    /// Behind a mutex only to be `Sync`; `&mut self` methods reach it without locking.
    task: Mutex<Task>,
}

impl PyTaskCore {
    fn task(&self) -> MutexGuard<'_, Task> {
        self.task.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn task_mut(&mut self) -> &mut Task {
        self.task.get_mut().unwrap_or_else(PoisonError::into_inner)
    }

    /// Renders the observed images (when images are observed): what is observed, and the
    /// frames, one per agent.
    fn observed_images(&mut self, py: Python<'_>) -> PyResult<(Observe, &[Frame])> {
        let task = self.task_mut();
        let observe = task.spec().observe;
        if !observe.image() {
            return Ok((observe, &[]));
        }
        py.detach(|| task.render_images().map(drop))
            .map_err(|e| task_error(py, &e))?;
        Ok((observe, task.frames()))
    }
}

/// One agent's step as gymnasium's step returns it: (obs, reward, terminated, truncated, info).
fn step_tuple<'py>(
    py: Python<'py>,
    observe: Observe,
    s: &AgentStep,
    image: Option<&Frame>,
) -> PyResult<Bound<'py, PyTuple>> {
    let obs = observation(py, observe, &s.observation, image)?;
    (obs, s.reward, s.terminated, s.truncated, info(py, &s.info)?).into_pyobject(py)
}

#[pymethods]
impl PyTaskCore {
    /// A task over `scenario` whose agents fly UAVs `agents`.
    #[new]
    #[pyo3(signature = (scenario, agents=vec![0], observation="state", image_size=(48, 64), reward="lq", reward_scale=1.0, lost_distance_m=None, adapter=None))]
    #[allow(clippy::too_many_arguments)] // the constructor's keyword arguments
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        agents: Vec<usize>,
        observation: &str,
        image_size: (u32, u32),
        reward: &str,
        reward_scale: f64,
        lost_distance_m: Option<f64>,
        adapter: Option<&str>,
    ) -> PyResult<Self> {
        no_panic(py, || {
            let (input, spec, adapter) = task_parts(
                py,
                scenario,
                agents,
                observation,
                image_size,
                reward,
                reward_scale,
                lost_distance_m,
                adapter,
            )?;
            let task = py
                .detach(|| Task::new(input, spec, adapter))
                .map_err(|e| task_error(py, &e))?;
            Ok(Self {
                task: Mutex::new(task),
            })
        })
    }

    /// Steps in the scenario's run.
    #[getter]
    fn steps(&self) -> usize {
        self.task().steps()
    }

    /// The control period (s).
    #[getter]
    fn ts_s(&self) -> f64 {
        self.task().input().ts_s()
    }

    /// The number of agents.
    #[getter]
    fn agents(&self) -> usize {
        self.task().spec().agents.len()
    }

    /// Whether the run is in the physics world (has cameras).
    #[getter]
    fn has_cameras(&self) -> bool {
        self.task().run().scenario_run().is_some()
    }

    /// Agent `agent`'s acceleration limit ū (m/s²).
    fn max_accel_mps2(&self, agent: usize) -> Option<f64> {
        self.task().max_accel_mps2(agent)
    }

    /// Agent `agent`'s speed limit (m/s).
    fn max_speed_mps(&self, agent: usize) -> Option<f64> {
        self.task().max_speed_mps(agent)
    }

    /// Agent `agent`'s camera's own image size (height, width), `None` without cameras.
    fn camera_size(&self, agent: usize) -> Option<(u32, u32)> {
        self.task().camera_size(agent)
    }

    /// A new episode (`seed`: its seed; `None`: the one after the last); (obs, info) of agent 0.
    #[pyo3(signature = (seed=None))]
    fn reset_one<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let list = self.reset(py, seed)?;
        Ok(list.get_item(0)?.cast_into::<PyTuple>()?)
    }

    /// A new episode; a list of (obs, info), one per agent.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyList>> {
        no_panic(py, || {
            let task = self.task_mut();
            let firsts = py
                .detach(|| task.reset(seed))
                .map_err(|e| task_error(py, &e))?;
            let (observe, images) = self.observed_images(py)?;
            let items = firsts
                .iter()
                .enumerate()
                .map(|(a, (o, i))| {
                    (observation(py, observe, o, images.get(a))?, info(py, i)?).into_pyobject(py)
                })
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)
        })
    }

    /// One step of agent 0 with `action`: (obs, reward, terminated, truncated, info).
    fn step_one<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        no_panic(py, || {
            let a = action_of(py, action, 0)?;
            let task = self.task_mut();
            // A physics step (≥ 50 µs) lets other Python threads run; an analytic one (≈ 1 µs)
            // is cheaper than releasing the GIL.
            let steps = if task.run().scenario_run().is_some() {
                py.detach(|| task.step(&[a]))
            } else {
                task.step(&[a])
            }
            .map_err(|e| task_error(py, &e))?;
            let (observe, images) = self.observed_images(py)?;
            match steps.first() {
                Some(s) => step_tuple(py, observe, s, images.first()),
                None => Err(raise(py, Kind::Run, "the task has no agents".into(), None)),
            }
        })
    }

    /// One step of every agent, `actions` an array (agents, 2); a list of (obs, reward,
    /// terminated, truncated, info), one per agent (terminated agents' actions are ignored).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyList>> {
        no_panic(py, || {
            let rows = action_rows(py, actions, self.agents())?;
            let task = self.task_mut();
            let steps = py
                .detach(|| task.step(&rows))
                .map_err(|e| task_error(py, &e))?;
            let (observe, images) = self.observed_images(py)?;
            let items = steps
                .iter()
                .enumerate()
                .map(|(a, s)| step_tuple(py, observe, s, images.get(a)))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)
        })
    }

    /// Every agent's camera image now at `size` (height, width; the camera's own by default),
    /// H×W×3 uint8 each.
    #[pyo3(signature = (size=None))]
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        size: Option<(u32, u32)>,
    ) -> PyResult<Vec<Bound<'py, PyAny>>> {
        no_panic(py, || {
            let task = self.task_mut();
            let size = size.or_else(|| task.camera_size(0)).ok_or_else(|| {
                raise(
                    py,
                    Kind::Run,
                    "the analytic loop has no cameras to render".into(),
                    None,
                )
            })?;
            py.detach(|| task.images_at(size).map(drop))
                .map_err(|e| task_error(py, &e))?;
            task.frames().iter().map(|f| rgb(py, f)).collect()
        })
    }
}

/// One env's row of a batch step: observation, info, reward, terminated, truncated.
type Row = (AgentObservation, AgentInfo, f64, bool, bool);

/// `n` learning tasks of one agent each, stepped together on Rust threads with the GIL released,
/// their cameras rendered through one renderer; results come as arrays with a leading axis of n.
#[pyclass(name = "TaskBatch", module = "skytrack._native")]
pub struct PyTaskBatch {
    /// Behind a mutex only to be `Sync`; `&mut self` methods reach it without locking.
    batch: Mutex<TaskBatch>,
    observe: Observe,
    image_size: (u32, u32),
}

impl PyTaskBatch {
    fn lock(&self) -> MutexGuard<'_, TaskBatch> {
        self.batch.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The observation arrays of `rows`, with the images rendered now.
    fn observations<'py>(&mut self, py: Python<'py>, rows: &[Row]) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let n = rows.len();
        if self.observe != Observe::Image {
            let uav: Vec<f32> = rows
                .iter()
                .flat_map(|r| r.0.uav.iter().map(|&v| v as f32))
                .collect();
            let m: Vec<f32> = rows
                .iter()
                .flat_map(|r| {
                    let m = r.0.measurement.unwrap_or_default();
                    [m[0] as f32, m[1] as f32]
                })
                .collect();
            let t: Vec<f32> = rows
                .iter()
                .map(|r| r.0.time_since_measured_s as f32)
                .collect();
            let measured: Vec<i64> = rows
                .iter()
                .map(|r| i64::from(r.0.measurement.is_some()))
                .collect();
            d.set_item(
                intern!(py, "uav"),
                PyArray1::from_vec(py, uav).reshape([n, 4])?,
            )?;
            d.set_item(
                intern!(py, "measurement"),
                PyArray1::from_vec(py, m).reshape([n, 2])?,
            )?;
            d.set_item(intern!(py, "measured"), PyArray1::from_vec(py, measured))?;
            d.set_item(
                intern!(py, "time_since_measured_s"),
                PyArray1::from_vec(py, t).reshape([n, 1])?,
            )?;
        }
        if self.observe.image() {
            let batch = self.batch.get_mut().unwrap_or_else(PoisonError::into_inner);
            let (h, w) = (self.image_size.0 as usize, self.image_size.1 as usize);
            let rgb = py
                .detach(|| {
                    batch.render_images().map(|frames| {
                        frames
                            .iter()
                            .flat_map(|f| f.colour.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]))
                            .collect::<Vec<u8>>()
                    })
                })
                .map_err(|e| task_error(py, &e))?;
            d.set_item(
                intern!(py, "image"),
                PyArray1::from_vec(py, rgb).reshape([n, h, w, 3])?,
            )?;
        }
        Ok(d)
    }

    /// The info arrays of `rows`, each key with its `_key` mask (gymnasium's vector layout).
    fn infos<'py>(py: Python<'py>, rows: &[Row]) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let n = rows.len();
        let put = |key: &str, value: Bound<'py, PyAny>| -> PyResult<()> {
            d.set_item(key, value)?;
            d.set_item(format!("_{key}"), PyArray1::from_vec(py, vec![true; n]))
        };
        let col =
            |f: &dyn Fn(&AgentInfo) -> f64| -> Vec<f64> { rows.iter().map(|r| f(&r.1)).collect() };
        let flag = |f: &dyn Fn(&AgentInfo) -> bool| -> Vec<bool> {
            rows.iter().map(|r| f(&r.1)).collect()
        };
        let pair = |f: &dyn Fn(&AgentInfo) -> Vector2<f64>| -> PyResult<Bound<'py, PyAny>> {
            let v: Vec<f64> = rows
                .iter()
                .flat_map(|r| {
                    let p = f(&r.1);
                    [p[0], p[1]]
                })
                .collect();
            Ok(PyArray1::from_vec(py, v).reshape([n, 2])?.into_any())
        };
        let ks: Vec<i64> = rows.iter().map(|r| r.1.k as i64).collect();
        put("k", PyArray1::from_vec(py, ks).into_any())?;
        put("t_s", PyArray1::from_vec(py, col(&|i| i.t_s)).into_any())?;
        put("truth_position_m", pair(&|i| i.truth.position)?)?;
        put("truth_velocity_mps", pair(&|i| i.truth.velocity)?)?;
        put(
            "distance_m",
            PyArray1::from_vec(py, col(&|i| i.distance_m)).into_any(),
        )?;
        let gaps: Vec<Option<&str>> = rows.iter().map(|r| r.1.gap.map(|g| g.name())).collect();
        let numpy = py.import("numpy")?;
        let object = numpy.getattr("object_")?;
        put("gap_reason", numpy.call_method1("array", (gaps, object))?)?;
        if rows.iter().all(|r| r.1.visibility.is_some()) {
            put(
                "ideal_fov",
                PyArray1::from_vec(py, flag(&|i| i.visibility.is_some_and(|v| v.ideal_fov)))
                    .into_any(),
            )?;
            put(
                "line_of_sight",
                PyArray1::from_vec(py, flag(&|i| i.visibility.is_some_and(|v| v.line_of_sight)))
                    .into_any(),
            )?;
        }
        put(
            "action_clipped",
            PyArray1::from_vec(py, flag(&|i| i.action_clipped)).into_any(),
        )?;
        put(
            "accel_saturated",
            PyArray1::from_vec(py, flag(&|i| i.accel_saturated)).into_any(),
        )?;
        put(
            "speed_saturated",
            PyArray1::from_vec(py, flag(&|i| i.speed_saturated)).into_any(),
        )?;
        put("applied_accel_mps2", pair(&|i| i.applied_accel_mps2)?)?;
        put(
            "stage_cost",
            PyArray1::from_vec(py, col(&|i| i.stage_cost)).into_any(),
        )?;
        Ok(d)
    }
}

#[pymethods]
impl PyTaskBatch {
    /// `n` tasks over `scenario`, each flying UAV `uav`; `tiled_images`: their cameras in the
    /// tiles of one render pass.
    #[new]
    #[pyo3(signature = (n, scenario, uav=0, observation="state", image_size=(48, 64), reward="lq", reward_scale=1.0, lost_distance_m=None, adapter=None, tiled_images=false))]
    #[allow(clippy::too_many_arguments)] // the constructor's keyword arguments
    fn new(
        py: Python<'_>,
        n: usize,
        scenario: &PyScenario,
        uav: usize,
        observation: &str,
        image_size: (u32, u32),
        reward: &str,
        reward_scale: f64,
        lost_distance_m: Option<f64>,
        adapter: Option<&str>,
        tiled_images: bool,
    ) -> PyResult<Self> {
        no_panic(py, || {
            if n == 0 {
                return Err(raise(
                    py,
                    Kind::Scenario,
                    "n: expected at least 1 env, got 0".into(),
                    None,
                ));
            }
            let (input, spec, adapter) = task_parts(
                py,
                scenario,
                vec![uav],
                observation,
                image_size,
                reward,
                reward_scale,
                lost_distance_m,
                adapter,
            )?;
            let (observe, image_size) = (spec.observe, spec.image_size);
            let batch = py
                .detach(|| TaskBatch::new(n, &input, &spec, &adapter))
                .map_err(|e| task_error(py, &e))?
                .with_tiled_images(tiled_images);
            Ok(Self {
                batch: Mutex::new(batch),
                observe,
                image_size,
            })
        })
    }

    /// The number of envs.
    #[getter]
    fn n(&self) -> usize {
        self.batch
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .tasks()
            .len()
    }

    /// Steps in the scenario's run.
    #[getter]
    fn steps(&self) -> usize {
        self.lock().tasks().first().map_or(0, Task::steps)
    }

    /// The control period (s).
    #[getter]
    fn ts_s(&self) -> f64 {
        self.lock()
            .tasks()
            .first()
            .map_or(0.0, |t| t.input().ts_s())
    }

    /// The agent's speed limit (m/s).
    fn max_speed_mps(&self, agent: usize) -> Option<f64> {
        self.lock().tasks().first()?.max_speed_mps(agent)
    }

    /// Resets every env, env i with `seeds[i]` (`None`: its next seed): (obs, infos).
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        no_panic(py, || {
            let batch = self.batch.get_mut().unwrap_or_else(PoisonError::into_inner);
            let firsts = py
                .detach(|| batch.reset(&seeds))
                .map_err(|e| task_error(py, &e))?;
            let rows: Vec<Row> = firsts
                .iter()
                .map(|f| f.first().map(|(o, i)| (*o, *i, 0.0, false, false)))
                .collect::<Option<_>>()
                .ok_or_else(|| raise(py, Kind::Run, "a task has no agents".into(), None))?;
            (self.observations(py, &rows)?, Self::infos(py, &rows)?).into_pyobject(py)
        })
    }

    /// One step of every env with `actions` (n, 2); an env whose episode ended at the last step
    /// is reset instead (its action ignored, reward 0, not terminated nor truncated).
    /// (obs, rewards, terminated, truncated, infos).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        no_panic(py, || {
            let rows_in = action_rows(py, actions, self.n())?;
            let per_env: Vec<Vec<Vector2<f64>>> = rows_in.into_iter().map(|a| vec![a]).collect();
            let batch = self.batch.get_mut().unwrap_or_else(PoisonError::into_inner);
            let outcomes = py
                .detach(|| batch.step(&per_env))
                .map_err(|e| task_error(py, &e))?;
            let rows: Vec<Row> = outcomes
                .iter()
                .map(|o| match o {
                    BatchOutcome::Stepped(s) => s
                        .first()
                        .map(|s| (s.observation, s.info, s.reward, s.terminated, s.truncated)),
                    BatchOutcome::Reset(f) => f.first().map(|(o, i)| (*o, *i, 0.0, false, false)),
                })
                .collect::<Option<_>>()
                .ok_or_else(|| raise(py, Kind::Run, "a task has no agents".into(), None))?;
            let rewards = PyArray1::from_vec(py, rows.iter().map(|r| r.2).collect::<Vec<f64>>());
            let terminated =
                PyArray1::from_vec(py, rows.iter().map(|r| r.3).collect::<Vec<bool>>());
            let truncated = PyArray1::from_vec(py, rows.iter().map(|r| r.4).collect::<Vec<bool>>());
            (
                self.observations(py, &rows)?,
                rewards,
                terminated,
                truncated,
                Self::infos(py, &rows)?,
            )
                .into_pyobject(py)
        })
    }
}
