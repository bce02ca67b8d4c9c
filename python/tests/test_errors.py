"""Every error path raises its exception of skytrack.errors, with the CLI's located message —
never a PanicException."""

import numpy as np
import pytest

import skytrack
from skytrack import errors


def test_the_family():
    assert issubclass(errors.ScenarioError, ValueError)
    assert issubclass(errors.RunError, RuntimeError)
    assert issubclass(errors.TrackerError, errors.RunError)
    assert issubclass(errors.ActionError, ValueError)
    for e in (errors.ScenarioError, errors.RunError, errors.StudyError, errors.ActionError):
        assert issubclass(e, errors.SkytrackError)


def test_a_missing_file(tmp_path):
    with pytest.raises(errors.ScenarioError, match="nope.toml"):
        skytrack.Scenario.load(tmp_path / "nope.toml")


def test_a_file_that_does_not_parse_is_located(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('scene = "city"\nts_s = = 2\n')
    with pytest.raises(errors.ScenarioError, match=r"bad.toml:2:"):
        skytrack.Scenario.load(bad)


def test_an_unknown_key_names_the_nearest():
    with pytest.raises(errors.ScenarioError, match="did you mean `altitude_m`"):
        skytrack.Scenario.default().set("uavs[0].altitud_m", 70)


def test_a_bad_key_path():
    with pytest.raises(errors.ScenarioError, match="not a key path"):
        skytrack.Scenario.default().set("uavs[.x", 1)


def test_a_value_of_the_wrong_kind_or_range():
    with pytest.raises(errors.ScenarioError, match="expected a number"):
        skytrack.Scenario.default().set("uavs[0].altitude_m", "high")
    with pytest.raises(errors.ScenarioError, match="ts_s"):
        skytrack.Scenario.default().set("ts_s", -1.0)
    with pytest.raises(errors.ScenarioError, match="expected a bool, number"):
        skytrack.Scenario.default().set("ts_s", object())


def test_a_failed_set_leaves_the_scenario_as_it_was():
    s = skytrack.Scenario.default()
    with pytest.raises(errors.ScenarioError):
        s.set("uavs[0].altitude_m", -5)
    assert s.overrides == [] and s.to_dict()["uavs"][0]["altitude_m"] == 60.0


def test_an_index_out_of_range():
    with pytest.raises(errors.ScenarioError, match="uavs"):
        skytrack.Scenario.default().set("uavs[3].altitude_m", 70)


def test_bad_run_arguments():
    s = skytrack.Scenario.analytic()
    with pytest.raises(errors.ScenarioError, match="trackers\\[0\\]"):
        skytrack.run(s, trackers=["lqrr"])
    with pytest.raises(errors.ScenarioError, match="step"):
        skytrack.run(s, trackers=[42])
    with pytest.raises(errors.ScenarioError, match="renders nothing"):
        skytrack.run(s, frames="colour")
    with pytest.raises(errors.ScenarioError, match="frames"):
        skytrack.run(skytrack.Scenario.default(), frames="pictures")
    with pytest.raises(errors.RunError, match="no graphics adapter matches .*SKYTRACK_ADAPTER"):
        skytrack.run(skytrack.Scenario.default(), adapter="no-such-adapter")


def test_a_run_error_is_a_run_error():
    # A target driving off a small ground.
    s = skytrack.Scenario.default().set("duration_s", 600)
    s.set("targets[0].motion", {"class": "cv", "start_m": [0.0, -27.5], "velocity_mps": [8.0, 0.0]})
    with pytest.raises(errors.RunError, match="drove off the ground"):
        skytrack.run(s)


def test_study_spec_errors_are_scenario_errors(tmp_path):
    with pytest.raises(errors.ScenarioError):
        skytrack.study({"description": "x", "analytic": {}, "seedz": [1]},
                       out=tmp_path / "s")
    with pytest.raises(errors.ScenarioError):
        skytrack.study(tmp_path / "missing.toml", out=tmp_path / "s2")


def test_no_error_is_a_panic_exception():
    # Every call above raised a SkytrackError; here the extremes of the inputs.
    for key, value in [("duration_s", 1e300), ("ts_s", float("nan")), ("seed", -1),
                       ("uavs[0].camera.width_px", 10**12), ("uavs", [])]:
        with pytest.raises(errors.SkytrackError):
            skytrack.Scenario.default().set(key, value)
    with pytest.raises(errors.ScenarioError):
        skytrack.Scenario.default().set("uavs[0].start", np.array([["a"]]))


def test_a_panic_surfaces_as_a_run_error():
    from skytrack import _native

    with pytest.raises(errors.RunError, match="internal error in skytrack.*the guard holds"):
        _native._panic_inside_the_guard("the guard holds")
