"""A Python tracker flies its own copies beside the built-in ones, and appears wherever they do."""

import math

import numpy as np
import pytest

import skytrack
from conftest import example
from skytrack import errors

custom = example("custom_tracker")


def lqr_for(scenario):
    q, r = custom.weights(scenario)
    return custom.PythonLqr(q, r)


def copy_index(run, tracker, model=None):
    return next(c["index"] for c in run.copies
                if c["tracker"] == tracker and (model is None or c["measurement_model"] == model))


@pytest.mark.parametrize("scenario", [
    skytrack.Scenario.analytic(noise_var_m2=4.0, gaps=[[10, 14]]),
    skytrack.Scenario.analytic(**{"class": "aggressive"}, fov_gating=True),
    skytrack.Scenario.default(),
], ids=["analytic-gaps", "analytic-fov", "default-rendered"])
def test_a_python_lqr_flies_as_the_builtin_one(scenario):
    run = skytrack.run(scenario, seed=5, trackers=["lqr", lqr_for(scenario)])
    mine = run.arrays(copy_index(run, "python-lqr"))
    builtin = run.arrays(copy_index(run, "lqr"))
    # The same law on the same measurements: the UAVs fly the same path to 1e-9 m.
    assert np.max(np.abs(mine["uav_state"][:, :2] - builtin["uav_state"][:, :2])) < 1e-9
    assert np.max(np.abs(mine["error_m"] - builtin["error_m"])) < 1e-9
    assert len(mine["error_m"]) == scenario.steps


def test_it_appears_in_steps_summary_and_report(tmp_path):
    scenario = skytrack.Scenario.analytic(noise_var_m2=1.0)
    run = skytrack.run(scenario, trackers=["lqr", "kf", lqr_for(scenario)], out=tmp_path)
    assert set(run.steps.tracker) == {"lqr", "kf", "python-lqr"}
    names = [t["name"] for t in run.summary["trackers"]]
    assert names == ["lqr", "kf", "python-lqr"]
    mine = run.summary["trackers"][2]
    assert abs(mine["eta_vs_lqr"]) < 1e-12
    assert "python-lqr" in (run.folder / "report.html").read_text()


def test_reset_is_told_about_its_copy():
    seen = []

    class Recorder:
        name = "recorder"

        def reset(self, info):
            seen.append(info)

        def step(self, t_s, uav_state, measurement):
            return np.zeros(2)

    scenario = skytrack.Scenario.default().set("measurement", ["line_of_sight", "always"])
    skytrack.run(scenario.set("duration_s", 4), trackers=["lqr", Recorder()])
    assert [i["measurement_model"] for i in seen] == ["line_of_sight", "always"]
    assert seen[0]["ts_s"] == 1.0 and seen[0]["uav"] == 0
    assert list(seen[0]["start"]) == [-27.5, -45.0, 0.0, 0.0]


def test_every_copy_is_its_own_object_with_its_own_clock():
    times = {}

    class Clock:
        def reset(self, info):
            self.model = info["measurement_model"]
            times[self.model] = []

        def step(self, t_s, uav_state, measurement):
            times[self.model].append(t_s)
            return (0.0, 0.0)

    scenario = skytrack.Scenario.default().set("measurement", ["line_of_sight", "always"])
    run = skytrack.run(scenario.set("duration_s", 6), trackers=[Clock()])
    clock = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert times == {"line_of_sight": clock, "always": clock}
    assert set(run.steps.tracker) == {"Clock"}


def test_an_exception_stops_the_run_with_its_traceback_step_and_copy():
    class Fails:
        name = "fails"
        steps = 0

        def step(self, t_s, uav_state, measurement):
            self.steps += 1
            if self.steps > 3:
                return 1 / 0
            return (0.0, 0.0)

    with pytest.raises(errors.TrackerError, match=r"fails on UAV 0 at step 3") as caught:
        skytrack.run(skytrack.Scenario.analytic(), trackers=[Fails()])
    cause = caught.value.__cause__
    assert isinstance(cause, ZeroDivisionError)
    assert cause.__traceback__ is not None
    assert "ZeroDivisionError" in str(caught.value)


@pytest.mark.parametrize("returned, message", [
    (lambda: (math.nan, 0.0), "non-finite acceleration at step 0"),
    (lambda: np.zeros(3), r"array of shape \(3,\)"),
    (lambda: "fast", "str"),
    (lambda: None, "NoneType"),
    (lambda: np.zeros((2, 1)), r"shape \[2, 1\]"),
], ids=["nan", "three", "str", "none", "column"])
def test_a_bad_return_is_a_tracker_error(returned, message):
    class Bad:
        name = "bad"

        def step(self, t_s, uav_state, measurement):
            return returned()

    with pytest.raises(errors.TrackerError, match=message):
        skytrack.run(skytrack.Scenario.analytic(), trackers=[Bad()])


def test_names_may_not_clash():
    class Named:
        def __init__(self, name):
            self.name = name

        def step(self, t_s, uav_state, measurement):
            return (0.0, 0.0)

    with pytest.raises(errors.ScenarioError, match="`lqr` names two trackers"):
        skytrack.run(skytrack.Scenario.analytic(), trackers=["kf", Named("lqr")])
    with pytest.raises(errors.ScenarioError, match="`dg2` names two trackers"):
        skytrack.run(skytrack.Scenario.analytic(), trackers=[Named("dg2")])
    with pytest.raises(errors.ScenarioError, match="`twin` names two trackers"):
        skytrack.run(skytrack.Scenario.analytic(), trackers=[Named("twin"), Named("twin")])


def test_a_failing_reset_is_reported():
    class NoReset:
        def reset(self, info):
            raise KeyError("gain")

        def step(self, t_s, uav_state, measurement):
            return (0.0, 0.0)

    with pytest.raises(errors.TrackerError, match="while being built") as caught:
        skytrack.run(skytrack.Scenario.analytic(), trackers=[NoReset()])
    assert isinstance(caught.value.__cause__, KeyError)


def test_a_python_tracker_in_a_study(tmp_path):
    scenario = skytrack.Scenario.analytic()
    spec = {"description": "python tracker", "seeds": [1, 2, 3],
            "analytic": {"trackers": ["lqr"]},
            "axes": [{"key": "noise_var_m2", "values": [1.0, 4.0]}]}
    result = skytrack.study(spec, out=tmp_path / "s", jobs=2, trackers=[lqr_for(scenario)])
    runs = result.runs
    assert set(runs.tracker) == {"lqr", "python-lqr"}
    assert len(runs) == 2 * 3 * 2
    mine = runs[runs.tracker == "python-lqr"].reset_index(drop=True)
    builtin = runs[runs.tracker == "lqr"].reset_index(drop=True)
    assert np.allclose(mine.mean_error_m, builtin.mean_error_m, atol=1e-6)
    copies = [c for p in result.stats["points"] for c in p["copies"]]
    assert {c["tracker"] for c in copies} == {"lqr", "python-lqr"}
