//! `skytrack.Sim`: the closed loop one control period at a time — read the truth, every copy's
//! state, measurement and gap reason; render a UAV's camera; geolocate a pixel; fly UAVs from
//! Python (`"commanded"` copies) by the actions given to `step`. The same scenario, seed and
//! trackers step through exactly the numbers `run` gives.

use std::sync::{Arc, Mutex, MutexGuard};

use nalgebra::Vector2;
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use skytrack::run::scenario::ScenarioRun;
use skytrack::run::{AnyRun, RunOptions, TrackerChoice, UavCopy};
use skytrack::scenario::Scenario;
use skytrack_render::{AdapterChoice, Images};

use crate::detector::{camera_dict, depth_image, id_image, rgb_image};
use crate::errors::{Kind, no_panic, raise};
use crate::run::{Interrupts, PyRun, adapter_choice, flying, input_for, run_error};
use crate::scenario::PyScenario;
use crate::tracker::{PyMeasurement, two_numbers};
use crate::values::type_name;
use skytrack::run::{Action, Actions};

/// The steppable closed loop.
#[pyclass(name = "Sim", module = "skytrack._native")]
pub struct PySim {
    scenario: PyScenario,
    choices: Option<Vec<TrackerChoice>>,
    actions: Option<Actions>,
    adapter: AdapterChoice,
    interrupts: Interrupts,
    state: Mutex<Option<AnyRun>>,
}

impl PySim {
    fn options(&self) -> RunOptions {
        RunOptions {
            adapter: self.adapter.clone(),
            cancel: Some(Arc::clone(&self.interrupts.cancel)),
            trackers: self.choices.clone(),
            ..RunOptions::default()
        }
    }

    fn lock(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, Option<AnyRun>>> {
        self.state.lock().map_err(|_| {
            raise(
                py,
                Kind::Run,
                "the sim is unusable after an earlier failure".into(),
                None,
            )
        })
    }

    /// The loop, or why there is none.
    fn with_loop<T>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut AnyRun) -> PyResult<T>,
    ) -> PyResult<T> {
        let mut state = self.lock(py)?;
        match state.as_mut() {
            Some(l) => f(l),
            None => Err(raise(
                py,
                Kind::Run,
                "the sim's run was recorded (Sim.record); call reset() to start again".into(),
                None,
            )),
        }
    }

    /// Stores this step's actions for the commanded copies.
    fn set_actions(&self, py: Python<'_>, actions: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        match (&self.actions, actions) {
            (None, None) => Ok(()),
            (None, Some(_)) => Err(raise(
                py,
                Kind::Action,
                "actions: this sim flies no commanded copies; pass trackers=[..., \"commanded\"] \
                 to fly UAVs from Python"
                    .into(),
                None,
            )),
            (Some(_), None) => Err(raise(
                py,
                Kind::Action,
                format!(
                    "actions: this sim flies commanded copies; give step() an array of shape \
                     ({}, 2) of accelerations (m/s²) or a dict {{uav: {{\"accel\": …, \"aim\": …}}}}",
                    self.scenario.input.uavs()
                ),
                None,
            )),
            (Some(shared), Some(given)) => {
                let parsed = parse_actions(py, given, self.scenario.input.uavs())?;
                let mut slot = shared
                    .lock()
                    .map_err(|_| raise(py, Kind::Run, "the actions are unusable".into(), None))?;
                *slot = parsed;
                Ok(())
            }
        }
    }

    fn copy_index(&self, py: Python<'_>, l: &AnyRun, copy: usize) -> PyResult<()> {
        let n = l.copies().len();
        if copy < n {
            Ok(())
        } else {
            Err(raise(
                py,
                Kind::Action,
                format!(
                    "copy {copy}: the sim has {n} copies (0 to {})",
                    n.saturating_sub(1)
                ),
                None,
            ))
        }
    }

    /// The scenario loop and the copy whose camera is meant: `copy`, else UAV `uav`'s first.
    fn camera_copy<'l>(
        &self,
        py: Python<'_>,
        l: &'l mut AnyRun,
        uav: usize,
        copy: Option<usize>,
    ) -> PyResult<(&'l mut ScenarioRun<Arc<Scenario>>, usize)> {
        let index = match copy {
            Some(c) => {
                self.copy_index(py, l, c)?;
                c
            }
            None => self.copy_of_uav(py, l, uav)?,
        };
        match l {
            AnyRun::Scenario(r) => Ok((r.as_mut(), index)),
            AnyRun::Analytic(_) => Err(raise(
                py,
                Kind::Run,
                "the analytic loop has no cameras (nothing to render or geolocate with)".into(),
                None,
            )),
        }
    }

    /// The first copy (record order) of UAV `uav`: the one its camera shows.
    fn copy_of_uav(&self, py: Python<'_>, l: &AnyRun, uav: usize) -> PyResult<usize> {
        l.copies()
            .iter()
            .position(|c| c.of().uav == uav)
            .ok_or_else(|| {
                raise(
                    py,
                    Kind::Action,
                    format!(
                        "uav {uav}: the sim has {} UAV(s)",
                        self.scenario.input.uavs()
                    ),
                    None,
                )
            })
    }
}

/// A number pair from an action's entry.
fn pair(py: Python<'_>, v: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector2<f64>> {
    two_numbers(v, "the action").map_err(|_| {
        raise(
            py,
            Kind::Action,
            format!("actions: {what}: expected two numbers, got {}", describe(v)),
            None,
        )
    })
}

fn describe(v: &Bound<'_, PyAny>) -> String {
    match v.cast::<numpy::PyUntypedArray>() {
        Ok(a) => format!("an array of shape {:?} and dtype {}", a.shape(), a.dtype()),
        Err(_) => type_name(v),
    }
}

/// Actions as an array (n_uavs × 2 accelerations) or a dict {uav: accel | {"accel", "aim"}}.
fn parse_actions(
    py: Python<'_>,
    given: &Bound<'_, PyAny>,
    uavs: usize,
) -> PyResult<Vec<Option<Action>>> {
    let mut out = vec![None; uavs];
    if let Ok(d) = given.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let uav: usize = k.extract().map_err(|_| {
                raise(
                    py,
                    Kind::Action,
                    format!("actions: keys are UAV indices, got {}", type_name(&k)),
                    None,
                )
            })?;
            if uav >= uavs {
                return Err(raise(
                    py,
                    Kind::Action,
                    format!("actions: UAV {uav}: the sim has {uavs} UAV(s)"),
                    None,
                ));
            }
            out[uav] = Some(match v.cast::<PyDict>() {
                Ok(entry) => {
                    let accel = entry.get_item("accel")?.ok_or_else(|| {
                        raise(
                            py,
                            Kind::Action,
                            format!("actions[{uav}]: needs \"accel\""),
                            None,
                        )
                    })?;
                    let aim = entry.get_item("aim")?.filter(|a| !a.is_none());
                    Action {
                        accel_mps2: pair(py, &accel, &format!("[{uav}][\"accel\"]"))?,
                        aim_m: aim
                            .map(|a| pair(py, &a, &format!("[{uav}][\"aim\"]")))
                            .transpose()?,
                    }
                }
                Err(_) => Action {
                    accel_mps2: pair(py, &v, &format!("[{uav}]"))?,
                    aim_m: None,
                },
            });
        }
        return Ok(out);
    }
    let array = given.extract::<PyReadonlyArray2<'_, f64>>().map_err(|_| {
        raise(
            py,
            Kind::Action,
            format!(
                "actions: expected a float array of shape ({uavs}, 2) or a dict, got {}",
                describe(given)
            ),
            None,
        )
    })?;
    let shape = array.shape().to_vec();
    if shape != [uavs, 2] {
        return Err(raise(
            py,
            Kind::Action,
            format!("actions: expected shape ({uavs}, 2), got {shape:?}"),
            None,
        ));
    }
    let a = array.as_array();
    for (j, slot) in out.iter_mut().enumerate() {
        *slot = Some(Action {
            accel_mps2: Vector2::new(a[[j, 0]], a[[j, 1]]),
            aim_m: None,
        });
    }
    Ok(out)
}

#[pymethods]
impl PySim {
    /// A new sim of `scenario` (its seed unless `seed`), flying `trackers` (the scenario's
    /// unless given: built-in names, Python tracker objects and `"commanded"`).
    #[new]
    #[pyo3(signature = (scenario, seed=None, trackers=None, adapter=None))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        seed: Option<u64>,
        trackers: Option<&Bound<'_, PyAny>>,
        adapter: Option<&str>,
    ) -> PyResult<Self> {
        no_panic(py, || {
            let flying = trackers.map(|t| flying(py, t, true)).transpose()?;
            let (scenario, choices) = input_for(py, scenario, flying.as_ref(), seed)?;
            let sim = Self {
                actions: flying.and_then(|f| f.commanded),
                choices,
                adapter: adapter_choice(py, adapter)?,
                interrupts: Interrupts::default(),
                state: Mutex::new(None),
                scenario,
            };
            let started = AnyRun::start(&sim.scenario.input, sim.options())
                .map_err(|e| run_error(py, &e, &sim.interrupts))?;
            *sim.lock(py)? = Some(started);
            Ok(sim)
        })
    }

    /// Starts again from step 0 (the same seed: the same run); returns the observation.
    fn reset<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        no_panic(py, || {
            let started = AnyRun::start(&self.scenario.input, self.options())
                .map_err(|e| run_error(py, &e, &self.interrupts))?;
            *self.lock(py)? = Some(started);
            self.observation(py)
        })
    }

    /// One control period; `actions` fly the commanded copies: an array (n_uavs × 2) of
    /// accelerations (m/s²), or a dict {uav: accel or {"accel": (ax, ay), "aim": (x, y)}}.
    #[pyo3(signature = (actions=None))]
    fn step(&self, py: Python<'_>, actions: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        no_panic(py, || {
            self.set_actions(py, actions)?;
            self.with_loop(py, |l| {
                l.step().map_err(|e| run_error(py, &e, &self.interrupts))
            })
        })
    }

    /// Steps done.
    #[getter]
    fn k(&self, py: Python<'_>) -> PyResult<usize> {
        self.with_loop(py, |l| Ok(l.steps_done()))
    }

    /// The time of the last step done (s); `None` before the first.
    #[getter]
    fn t_s(&self, py: Python<'_>) -> PyResult<Option<f64>> {
        let k = self.k(py)?;
        Ok(k.checked_sub(1)
            .map(|k| k as f64 * self.scenario.input.ts_s()))
    }

    /// Steps in a run.
    #[getter]
    fn steps(&self) -> usize {
        self.scenario.input.steps()
    }

    /// The control period (s).
    #[getter]
    fn ts_s(&self) -> f64 {
        self.scenario.input.ts_s()
    }

    /// Whether every step is done.
    #[getter]
    fn done(&self, py: Python<'_>) -> PyResult<bool> {
        Ok(self.k(py)? >= self.scenario.input.steps())
    }

    /// The number of UAVs.
    #[getter]
    fn uavs(&self) -> usize {
        self.scenario.input.uavs()
    }

    /// The copies, in record order: dicts of `index`, `uav`, `target`, `tracker`,
    /// `measurement_model`.
    #[getter]
    fn copies<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.with_loop(py, |l| {
            l.copies()
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let d = PyDict::new(py);
                    let of = c.of();
                    d.set_item("index", i)?;
                    d.set_item("uav", of.uav)?;
                    d.set_item("target", of.target)?;
                    d.set_item("tracker", c.tracker().name())?;
                    d.set_item("measurement_model", of.gating.map(|g| g.name()))?;
                    Ok(d)
                })
                .collect()
        })
    }

    /// Target `target`'s true state at the last step: `position` (m) and `velocity` (m/s);
    /// `None` before the first step.
    #[pyo3(signature = (target=0))]
    fn truth<'py>(&self, py: Python<'py>, target: usize) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.with_loop(py, |l| {
            let Some(k) = l.steps_done().checked_sub(1) else {
                return Ok(None);
            };
            let Some(t) = l.truth(target, k) else {
                return Err(raise(
                    py,
                    Kind::Action,
                    format!("target {target}: there is no such target"),
                    None,
                ));
            };
            let d = PyDict::new(py);
            d.set_item("position", PyArray1::from_slice(py, t.position.as_slice()))?;
            d.set_item("velocity", PyArray1::from_slice(py, t.velocity.as_slice()))?;
            Ok(Some(d))
        })
    }

    /// Copy `copy`'s UAV state x = [p, v] now (m, m/s).
    #[pyo3(signature = (copy=0))]
    fn uav_state<'py>(&self, py: Python<'py>, copy: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with_loop(py, |l| {
            self.copy_index(py, l, copy)?;
            let x = l.copy(copy).map(UavCopy::state).unwrap_or_default();
            Ok(PyArray1::from_slice(py, x.as_slice()))
        })
    }

    /// Copy `copy`'s measurement at the last step (`None` in a gap or before the first step).
    #[pyo3(signature = (copy=0))]
    fn measurement(&self, py: Python<'_>, copy: usize) -> PyResult<Option<PyMeasurement>> {
        self.with_loop(py, |l| {
            self.copy_index(py, l, copy)?;
            let last = l.copy(copy).and_then(|c| c.steps().last());
            Ok(last.and_then(|s| {
                let (p, r) = (s.measurement?, s.measurement_covariance?);
                Some(PyMeasurement::at(p, r))
            }))
        })
    }

    /// Why copy `copy` had no measurement at the last step (`None` when it had one).
    #[pyo3(signature = (copy=0))]
    fn gap_reason(&self, py: Python<'_>, copy: usize) -> PyResult<Option<&'static str>> {
        self.with_loop(py, |l| {
            self.copy_index(py, l, copy)?;
            Ok(l.copy(copy)
                .and_then(|c| c.steps().last())
                .and_then(|s| s.gap.map(|g| g.name())))
        })
    }

    /// Copy `copy`'s tracker's estimate of the target's position (m), if it has one.
    #[pyo3(signature = (copy=0))]
    fn estimate<'py>(
        &self,
        py: Python<'py>,
        copy: usize,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.with_loop(py, |l| {
            self.copy_index(py, l, copy)?;
            Ok(l.copy(copy)
                .and_then(UavCopy::target_estimate)
                .map(|e| PyArray1::from_slice(py, e.as_slice())))
        })
    }

    /// Everything at once: `k`, `t_s`, `truth` (per target) and per copy its `state`,
    /// `measurement`, `gap_reason` and `estimate`.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("k", self.k(py)?)?;
        d.set_item("t_s", self.t_s(py)?)?;
        let targets = self.scenario.input.targets();
        let truth: Vec<_> = (0..targets)
            .map(|t| self.truth(py, t))
            .collect::<PyResult<_>>()?;
        d.set_item("truth", truth)?;
        let copies = self.copies(py)?;
        for (i, c) in copies.iter().enumerate() {
            c.set_item("state", self.uav_state(py, i)?)?;
            c.set_item("measurement", self.measurement(py, i)?)?;
            c.set_item("gap_reason", self.gap_reason(py, i)?)?;
            c.set_item("estimate", self.estimate(py, i)?)?;
        }
        d.set_item("copies", copies)?;
        Ok(d)
    }

    /// What UAV `uav`'s camera sees now (its first copy's, or copy `copy`'s): `colour`
    /// (H×W×3 uint8), `ids` (H×W uint16), with `depth=True` `depth` (H×W float32, metres along
    /// the optical axis, +inf on the sky), and `camera`.
    #[pyo3(signature = (uav=0, copy=None, depth=false))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        uav: usize,
        copy: Option<usize>,
        depth: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        no_panic(py, || {
            self.with_loop(py, |l| {
                let (r, index) = self.camera_copy(py, l, uav, copy)?;
                let (frame, camera) = py
                    .detach(|| {
                        r.render(
                            index,
                            Images {
                                colour: true,
                                depth,
                            },
                        )
                    })
                    .map_err(|e| run_error(py, &e, &self.interrupts))?;
                let d = PyDict::new(py);
                d.set_item("colour", rgb_image(py, &frame)?)?;
                d.set_item("ids", id_image(py, &frame)?)?;
                if depth {
                    d.set_item("depth", depth_image(py, &frame)?)?;
                }
                d.set_item("camera", camera_dict(py, &camera)?)?;
                Ok(d)
            })
        })
    }

    /// Where `pixel` (x, y in px) of UAV `uav`'s camera lands on the ground by (2.7), with its
    /// covariance: (`position` (2,), `covariance` (2, 2)); `None` where the ray misses it.
    #[pyo3(signature = (uav, pixel, copy=None))]
    #[allow(clippy::type_complexity)] // the pair of arrays the Python method returns
    fn geolocate<'py>(
        &self,
        py: Python<'py>,
        uav: usize,
        pixel: &Bound<'py, PyAny>,
        copy: Option<usize>,
    ) -> PyResult<Option<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>)>> {
        let px = pair(py, pixel, "pixel")?;
        self.with_loop(py, |l| {
            let (r, index) = self.camera_copy(py, l, uav, copy)?;
            let Some(g) = r.geolocate(index, px) else {
                return Ok(None);
            };
            let c = g.covariance;
            let rows = [vec![c[(0, 0)], c[(0, 1)]], vec![c[(1, 0)], c[(1, 1)]]];
            let cov = PyArray2::from_vec2(py, &rows)
                .map_err(|e| raise(py, Kind::Run, e.to_string(), None))?;
            Ok(Some((PyArray1::from_slice(py, g.position.as_slice()), cov)))
        })
    }

    /// The run so far as a `Run` (this ends the sim's run; `reset()` starts a new one).
    fn record(&self, py: Python<'_>) -> PyResult<PyRun> {
        let taken = self.lock(py)?.take();
        match taken {
            Some(l) => Ok(PyRun::new(
                self.scenario.input.clone(),
                l.finish(),
                Vec::new(),
                None,
            )),
            None => Err(raise(
                py,
                Kind::Run,
                "the sim's run was recorded already; call reset() to start again".into(),
                None,
            )),
        }
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "Sim({} UAV(s), step {} of {})",
            self.scenario.input.uavs(),
            self.k(py).unwrap_or(self.scenario.input.steps()),
            self.scenario.input.steps()
        ))
    }
}
