"""skytrack/Track-v0 and TrackVectorEnv: gymnasium's own checker, the timing of observations
against the built-in LQR, replay across processes, the vector env against single envs."""

import subprocess
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import skytrack  # noqa: E402
from conftest import REPO, example  # noqa: E402
from skytrack import errors  # noqa: E402
from skytrack.envs import TrackEnv  # noqa: E402
from skytrack.vector import TrackVectorEnv  # noqa: E402

custom = example("custom_tracker")
learn = example("learn_track")

CITY_LOS = {"measurement": "line_of_sight"}
# Handed off 35 m east of the car's street: the car is hidden until the UAV finds it.
CITY_LOS_FAR = {"measurement": "line_of_sight", "uavs[0].start": [0.0, -60.0, 0.0, 0.0]}
CITY_FAST = {"measurement": "line_of_sight", "ts_s": 0.5, "duration_s": 20.0}


def checked(env):
    """check_env on `env`, every warning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


@pytest.mark.parametrize("kwargs", [
    {},
    {"scenario": skytrack.Scenario.analytic()},
    {"overrides": CITY_FAST, "observation": "both", "image_size": (24, 32)},
    {"overrides": CITY_FAST, "observation": "image", "render_mode": "rgb_array"},
], ids=["default-city", "analytic", "city-both", "city-image-render"])
def test_gymnasiums_checker_passes_without_warnings(kwargs):
    env = gym.make("skytrack/Track-v0", **kwargs)
    checked(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    if "image" in obs:
        assert obs["image"].dtype == np.uint8
        assert obs["image"].shape == (*kwargs["image_size"], 3) if "image_size" in kwargs \
            else obs["image"].shape == (48, 64, 3)


def lqr_policy(scenario, env):
    q, r = custom.weights(scenario)
    return learn.LqrPolicy(env.ts_s, env.max_accel_mps2, q, r)


@pytest.mark.parametrize("scenario", [
    skytrack.Scenario.analytic(noise_var_m2=4.0, gaps=[[10, 14]]),
    skytrack.Scenario.analytic(**{"class": "aggressive"}, fov_gating=True),
    skytrack.Scenario.default(overrides=CITY_LOS),
], ids=["analytic-gaps", "analytic-fov", "city-line-of-sight"])
def test_the_env_flown_by_the_lqr_law_flies_as_the_builtin_lqr(scenario):
    """The observation at step k holds m_k and x_k before u_k is chosen: the position-feedback
    law acting on observations reproduces the built-in LQR's copy."""
    env = TrackEnv(scenario, lost_distance_m=1e6)
    policy = lqr_policy(scenario, env)
    obs, info = env.reset(seed=5)
    uav, dist = [obs["uav"].astype(float)], [info["distance_m"]]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        uav.append(obs["uav"].astype(float))
        dist.append(info["distance_m"])
        done = terminated or truncated
    run = skytrack.run(scenario, seed=5, trackers=["lqr"])
    builtin = run.arrays(0)
    # float32 observations: 1e-3 m at positions of 10² m; the distances are float64.
    assert len(uav) == scenario.steps
    assert np.max(np.abs(np.array(uav)[:, :2] - builtin["uav_state"][:, :2])) < 1e-3
    assert np.max(np.abs(np.array(dist) - builtin["error_m"])) < 1e-3


def test_rewards_are_the_lq_stage_costs_and_distances():
    """−(eᵀQe + uᵀRu) with Q, R from the scenario, recomputed in numpy from info."""
    scenario = skytrack.Scenario.default(overrides=CITY_LOS)
    q, r = (np.diag(w) for w in custom.weights(scenario))
    lq = TrackEnv(scenario, lost_distance_m=1e6)
    dist = TrackEnv(scenario, reward="distance", reward_scale=2.0, lost_distance_m=1e6)
    lq.reset(seed=2)
    dist.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        o, reward, *_, info = lq.step(a)
        _, reward_d, *_, info_d = dist.step(a)
        e = o["uav"].astype(float) - np.concatenate(
            [info["truth_position_m"], info["truth_velocity_mps"]])
        u = info["applied_accel_mps2"]
        assert reward == pytest.approx(-(e @ q @ e + u @ r @ u), rel=1e-5, abs=1e-3)
        assert reward_d == pytest.approx(-2.0 * info_d["distance_m"], rel=1e-12)
        if not info["speed_saturated"]:
            assert np.allclose(u, a.astype(float) * lq.max_accel_mps2, rtol=1e-12)


def test_actions_are_clipped_and_said_so():
    env = TrackEnv(skytrack.Scenario.analytic(max_speed_mps=100.0))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([3.0, -0.5], np.float32))
    assert info["action_clipped"]
    assert info["applied_accel_mps2"] == pytest.approx([env.max_accel_mps2,
                                                        -0.5 * env.max_accel_mps2])


def test_losing_the_target_terminates():
    """Flying away at full thrust: terminated on the first step d exceeds 3 c(h)."""
    scenario = skytrack.Scenario.analytic()
    spec = scenario.to_dict()
    footprint = spec["altitude_m"] * np.tan(np.radians(spec["fov_half_angle_deg"]))
    env = TrackEnv(scenario)
    env.reset(seed=0)
    for _ in range(scenario.steps):
        _, _, terminated, truncated, info = env.step(np.array([-1.0, -1.0], np.float32))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["distance_m"] > 3 * footprint
    with pytest.raises(errors.RunError, match="reset"):
        env.step(np.zeros(2, np.float32))


def test_an_episode_is_truncated_at_the_scenarios_last_step():
    scenario = skytrack.Scenario.analytic()
    env = TrackEnv(scenario, lost_distance_m=1e6)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, np.float32))[3] for _ in range(scenario.steps - 1)]
    assert flags == [False] * (scenario.steps - 2) + [True]


REPLAY = """
import hashlib, json, sys
import numpy as np
from skytrack.envs import TrackEnv
env = TrackEnv(overrides={"measurement": "line_of_sight", "ts_s": 1.0, "duration_s": 30.0,
                          "uavs[0].noise_var_m2": 1.0},
               observation="both", image_size=(12, 16))
env.action_space.seed(7)
h = hashlib.sha256()
obs, _ = env.reset(seed=int(sys.argv[1]))
for _ in range(40):
    a = env.action_space.sample()
    obs, r, te, tr, _ = env.step(a)
    for v in (a, *(obs[k] for k in sorted(obs)), np.float64(r)):
        h.update(np.ascontiguousarray(v).tobytes())
    if te or tr:
        obs, _ = env.reset()
print(h.hexdigest())
"""


def test_a_seeded_episode_replays_identically_in_another_process():
    def digest(seed):
        done = subprocess.run([sys.executable, "-c", REPLAY, str(seed)], capture_output=True,
                              text=True, cwd=REPO, check=True)
        return done.stdout.strip()

    first, second, other = digest(11), digest(11), digest(12)
    assert first == second
    assert first != other


def test_reset_without_a_seed_continues_a_fixed_sequence():
    a, b = TrackEnv(skytrack.Scenario.analytic()), TrackEnv(skytrack.Scenario.analytic())
    for env in (a, b):
        env.reset(seed=3)
    first = [a.reset()[1]["truth_position_m"] for _ in range(2)]
    again = [b.reset()[1]["truth_position_m"] for _ in range(2)]
    assert all(np.array_equal(x, y) for x, y in zip(first, again))


def rollout_single(env, seed, actions):
    """Observations and rewards of `env` under `actions`, reset on the step after an end."""
    obs, _ = env.reset(seed=seed)
    out, rewards, done = [obs], [], False
    for a in actions:
        if done:
            obs, _ = env.reset()
            reward, done = 0.0, False
        else:
            obs, reward, terminated, truncated, _ = env.step(a)
            done = terminated or truncated
        out.append(obs)
        rewards.append(reward)
    return out, rewards


@pytest.mark.parametrize("kwargs", [
    {"scenario": skytrack.Scenario.analytic(duration_s=20.0)},
    {"overrides": CITY_FAST, "observation": "both", "image_size": (24, 32)},
], ids=["analytic", "city-images"])
def test_each_vector_copy_is_the_single_env_with_its_seed(kwargs):
    n = 3
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1.2, 1.2, (60, n, 2)).astype(np.float32)
    vec = TrackVectorEnv(n, **kwargs)
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = vec.reset(seed=20)
    got, rewards = [obs], []
    for a in actions:
        obs, reward, *_ = vec.step(a)
        got.append(obs)
        rewards.append(reward)
    for i in range(n):
        want, want_rewards = rollout_single(TrackEnv(**kwargs), 20 + i, actions[:, i])
        for t, o in enumerate(want):
            for key, value in o.items():
                assert np.array_equal(got[t][key][i], value), (i, t, key)
        assert np.array_equal(np.array(rewards)[:, i], want_rewards)


def test_gymnasiums_own_vector_envs_step_it_alike():
    make = lambda: TrackEnv(skytrack.Scenario.analytic())  # noqa: E731
    sync = gym.vector.SyncVectorEnv([make, make])
    asynchronous = gym.vector.AsyncVectorEnv([make, make])
    ours = TrackVectorEnv(2, skytrack.Scenario.analytic())
    results = []
    for env in (sync, asynchronous, ours):
        obs, _ = env.reset(seed=4)
        total = np.zeros(2)
        for a in np.full((40, 2, 2), 0.3, np.float32):
            obs, reward, *_ = env.step(a)
            total += reward
        results.append((obs["uav"], total))
        env.close()
    for uav, total in results[1:]:
        assert np.array_equal(uav, results[0][0])
        assert np.array_equal(total, results[0][1])


@pytest.mark.parametrize("kwargs, message", [
    ({"observation": "pixels"}, "observation"),
    ({"reward": "happiness"}, "reward"),
    ({"scenario": skytrack.Scenario.analytic(), "observation": "image"}, "no cameras"),
    ({"overrides": {"measurement": ["line_of_sight", "ideal_fov"]}}, "one measurement model"),
    ({"uav": 3}, "UAV 3"),
    ({"lost_distance_m": -1.0}, "lost_distance_m"),
    ({"observation": "image", "image_size": (0, 10)}, "image_size"),
], ids=["observation", "reward", "analytic-image", "models", "uav", "lost", "size"])
def test_bad_arguments_are_scenario_errors(kwargs, message):
    with pytest.raises(errors.ScenarioError, match=message):
        TrackEnv(**kwargs)


def test_bad_actions_are_action_errors():
    env = TrackEnv(skytrack.Scenario.analytic())
    env.reset(seed=0)
    with pytest.raises(errors.ActionError, match="finite"):
        env.step(np.array([np.nan, 0.0], np.float32))
    with pytest.raises(errors.ActionError, match="2 numbers"):
        env.step(np.zeros(3, np.float32))
    vec = TrackVectorEnv(2, skytrack.Scenario.analytic())
    vec.reset(seed=0)
    with pytest.raises(errors.ActionError, match=r"shape \(2, 2\)"):
        vec.step(np.zeros((3, 2), np.float32))


def test_info_says_what_the_camera_could_see():
    """Under the line-of-sight model a measurement comes exactly when the ray-traced line of
    sight is clear; the car starts behind buildings, so both happen."""
    env = TrackEnv(overrides=CITY_LOS_FAR)
    policy = lqr_policy(env.scenario, env)
    obs, _ = env.reset(seed=1)
    seen = {"line_of_sight": set(), "gap_reason": set()}
    done = False
    while not done:
        obs, _, te, tr, info = env.step(policy(obs))
        for k in seen:
            seen[k].add(info[k])
        assert (obs["measured"] == 1) == (info["gap_reason"] is None) == info["line_of_sight"]
        assert isinstance(info["ideal_fov"], bool)
        done = te or tr
    assert seen == {"line_of_sight": {True, False}, "gap_reason": {None, "not_visible"}}


def test_scenarios_pickle_so_gymnasiums_async_vector_envs_take_them():
    import pickle

    scenario = skytrack.Scenario.load(REPO / "assets" / "scenarios" / "city-team.toml",
                                      {"measurement": "line_of_sight", "uavs[1].altitude_m": 60})
    again = pickle.loads(pickle.dumps(scenario))
    assert again.to_dict() == scenario.to_dict()
    assert again.overrides == scenario.overrides
    analytic = skytrack.Scenario.analytic(noise_var_m2=2.0)
    envs = gym.make_vec("skytrack/Track-v0", num_envs=2, vectorization_mode="async",
                        scenario=analytic)
    ours = TrackVectorEnv(2, analytic)
    results = []
    for env in (envs, ours):
        obs, _ = env.reset(seed=8)
        for _ in range(5):
            obs, *_ = env.step(np.full((2, 2), -0.2, np.float32))
        results.append(obs["uav"])
        env.close()
    assert np.array_equal(results[0], results[1])


def test_tiled_images_change_only_edge_pixels():
    """One render pass for all copies: the same states, rewards and infos, and images equal to
    the exact ones but for a few pixels on edges."""
    kwargs = {"overrides": CITY_FAST, "observation": "both", "image_size": (48, 64)}
    exact, tiled = TrackVectorEnv(4, **kwargs), TrackVectorEnv(4, tiled_images=True, **kwargs)
    rng = np.random.default_rng(3)
    outs = []
    for env in (exact, tiled):
        obs, _ = env.reset(seed=30)
        steps = [obs]
        for a in rng.uniform(-1, 1, (25, 4, 2)).astype(np.float32):
            steps.append(env.step(a))
        outs.append(steps)
        rng = np.random.default_rng(3)
    differ, total = 0, 0
    for e, t in zip(outs[0][1:], outs[1][1:]):
        for key in ("uav", "measurement", "measured", "time_since_measured_s"):
            assert np.array_equal(e[0][key], t[0][key])
        assert np.array_equal(e[1], t[1])
        differ += np.count_nonzero(np.any(e[0]["image"] != t[0]["image"], axis=-1))
        total += e[0]["image"][..., 0].size
    assert differ <= total // 200, f"{differ} of {total} pixels differ"
