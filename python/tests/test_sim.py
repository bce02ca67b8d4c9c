"""The steppable loop: the same numbers as run(), deterministic, flown from Python, and every
misuse an exception of its own."""

import numpy as np
import pytest

import skytrack
from skytrack import errors


def step_all(sim, **kw):
    while not sim.done:
        sim.step(**kw)


@pytest.mark.parametrize("scenario", [
    skytrack.Scenario.analytic(noise_var_m2=4.0),
    skytrack.Scenario.default().set("duration_s", 30),
], ids=["analytic", "rendered"])
def test_a_sim_stepped_to_the_end_is_the_run(scenario):
    sim = skytrack.Sim(scenario, seed=4)
    step_all(sim)
    assert sim.record().steps_csv() == skytrack.run(scenario, seed=4).steps_csv()


def test_two_sims_of_one_seed_agree_and_reset_starts_again():
    scenario = skytrack.Scenario.default().set("duration_s", 20)
    a, b = skytrack.Sim(scenario, seed=2), skytrack.Sim(scenario, seed=2)
    for _ in range(6):
        a.step()
        b.step()
        for c in range(len(a.copies)):
            assert np.array_equal(a.uav_state(c), b.uav_state(c))
            assert a.gap_reason(c) == b.gap_reason(c)
    first = [a.uav_state(c) for c in range(len(a.copies))]
    obs = a.reset()
    assert obs["k"] == 0 and obs["truth"] == [None]
    for _ in range(6):
        a.step()
    assert all(np.array_equal(x, a.uav_state(c)) for c, x in enumerate(first))
    # Another seed draws other noise.
    noisy = skytrack.Scenario.analytic(noise_var_m2=1.0)
    two, three = skytrack.Sim(noisy, seed=2), skytrack.Sim(noisy, seed=3)
    two.step()
    three.step()
    assert not np.array_equal(two.measurement(0).position, three.measurement(0).position)


def test_what_a_step_reads_back():
    sim = skytrack.Sim(skytrack.Scenario.analytic(noise_var_m2=1.0, gaps=[[2, 3]]),
                       trackers=["lqr", "kf"])
    assert sim.truth() is None and sim.t_s is None and sim.k == 0
    assert [c["tracker"] for c in sim.copies] == ["lqr", "kf"]
    sim.step()
    m = sim.measurement(0)
    assert m.position.shape == (2,) and np.allclose(m.covariance, np.eye(2))
    assert np.linalg.norm(m.position - sim.truth()["position"]) < 6.0
    sim.step()
    sim.step()
    assert sim.measurement(1) is None and sim.gap_reason(1) == "gap_mask"
    assert sim.k == 3 and sim.t_s == pytest.approx(2 * sim.ts_s)
    obs = sim.observation()
    assert obs["copies"][1]["gap_reason"] == "gap_mask"
    assert obs["copies"][0]["state"].shape == (4,)


def test_commanded_copies_fly_the_actions():
    scenario = skytrack.Scenario.analytic(max_accel_mps2=2.0)
    sim = skytrack.Sim(scenario, trackers=["lqr", "commanded"])
    ts = sim.ts_s
    x0 = sim.uav_state(1)
    sim.step(np.array([[1.0, -0.5]]))
    # The double integrator (2.1) under a constant, unsaturated acceleration.
    x1 = sim.uav_state(1)
    assert np.allclose(x1[:2], x0[:2] + x0[2:] * ts + 0.5 * ts**2 * np.array([1.0, -0.5]))
    assert np.allclose(x1[2:], x0[2:] + ts * np.array([1.0, -0.5]))
    sim.step({0: {"accel": (0.0, 0.0), "aim": (10.0, 5.0)}})
    assert np.allclose(sim.estimate(1), [10.0, 5.0])
    run = sim.record()
    assert set(run.steps.tracker) == {"lqr", "commanded"}


def test_a_commanded_uav_in_the_city_points_its_gimbal_where_told():
    scenario = skytrack.Scenario.default().set("duration_s", 20)
    sim = skytrack.Sim(scenario, trackers=["commanded"])
    truth_start = np.array([-27.5, -27.5])
    for _ in range(3):
        sim.step({0: {"accel": (0.0, 0.0), "aim": truth_start}})
    view = sim.render(0)
    assert view["colour"].shape == (480, 640, 3) and view["ids"].dtype == np.uint16
    # The camera's boresight (its z axis) points from the UAV toward the aim point.
    w = view["camera"]["world_from_camera"]
    towards = np.append(truth_start, 0.9) - w[:3, 3]
    assert np.dot(w[:3, 2], towards / np.linalg.norm(towards)) > 0.99


def test_geolocating_the_image_centre_lands_where_the_boresight_meets_the_ground():
    sim = skytrack.Sim(skytrack.Scenario.default().set("duration_s", 20), seed=1)
    for _ in range(3):
        sim.step()
    cam = sim.render(0)["camera"]
    k, w = cam["K"], cam["world_from_camera"]
    position, covariance = sim.geolocate(0, (k[0, 2], k[1, 2]))
    # Closed form: the boresight ray from the camera centre to the plane z = target height.
    height = skytrack.Scenario.default().to_dict()["uavs"][0]["target_height_m"]
    origin, axis = w[:3, 3], w[:3, 2]
    s = (height - origin[2]) / axis[2]
    assert np.allclose(position, (origin + s * axis)[:2], atol=1e-6)
    assert covariance.shape == (2, 2) and np.all(np.linalg.eigvalsh(covariance) > 0)
    assert sim.geolocate(0, (k[0, 2], -10_000.0)) is None


@pytest.mark.parametrize("action, message", [
    (np.zeros((2, 2)), r"expected shape \(1, 2\)"),
    (np.zeros(3), "expected a float array"),
    (np.array([["a", "b"]]), "dtype"),
    ({5: (0.0, 0.0)}, "UAV 5"),
    ({0: {"aim": (1, 2)}}, "needs \"accel\""),
    ({0: (1.0, 2.0, 3.0)}, "two numbers"),
    ("left", "expected a float array"),
], ids=["rows", "flat", "strings", "uav", "no-accel", "three", "str"])
def test_bad_actions_are_action_errors(action, message):
    sim = skytrack.Sim(skytrack.Scenario.analytic(), trackers=["commanded"])
    with pytest.raises(errors.ActionError, match=message):
        sim.step(action)


def test_misuse_is_an_error_not_a_panic():
    sim = skytrack.Sim(skytrack.Scenario.analytic(duration_s=6.0), trackers=["lqr"])
    with pytest.raises(errors.ActionError, match="no commanded copies"):
        sim.step(np.zeros((1, 2)))
    with pytest.raises(errors.ActionError, match="copy 4"):
        sim.uav_state(4)
    with pytest.raises(errors.RunError, match="analytic loop has no cameras"):
        sim.render(0)
    step_all(sim)
    with pytest.raises(errors.RunError, match="finished"):
        sim.step()
    sim.record()
    with pytest.raises(errors.RunError, match="recorded"):
        sim.step()
    with pytest.raises(errors.RunError, match="recorded"):
        sim.record()
    commanded = skytrack.Sim(skytrack.Scenario.analytic(), trackers=["commanded"])
    with pytest.raises(errors.ActionError, match="flies commanded copies"):
        commanded.step()
    with pytest.raises(errors.ScenarioError, match="commanded"):
        skytrack.run(skytrack.Scenario.analytic(), trackers=["commanded"])
