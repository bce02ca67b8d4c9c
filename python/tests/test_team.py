"""TeamEnv: PettingZoo's parallel API test, and each agent as the single env of its UAV."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from pettingzoo.test import parallel_api_test  # noqa: E402

import skytrack  # noqa: E402
from conftest import REPO  # noqa: E402
from skytrack.envs import TeamEnv, TrackEnv  # noqa: E402

TEAM = REPO / "assets" / "scenarios" / "city-team.toml"
LOS = {"measurement": "line_of_sight", "duration_s": 40.0}


@pytest.mark.parametrize("kwargs", [
    {"scenario": str(TEAM), "overrides": LOS},
    {"scenario": str(TEAM), "overrides": LOS, "observation": "both", "image_size": (12, 16)},
    {"scenario": skytrack.Scenario.analytic(trackers=["dg2-team"], team_noise_var_m2=[1.0, 4.0])},
], ids=["city-team", "city-team-images", "analytic-team"])
def test_pettingzoos_parallel_api_test_passes(kwargs):
    env = TeamEnv(**kwargs)
    parallel_api_test(env, num_cycles=100)
    assert len(env.possible_agents) == env.scenario.uavs >= 2


def test_each_agent_flies_as_the_single_env_of_its_uav():
    team = TeamEnv(str(TEAM), overrides=LOS)
    obs, _ = team.reset(seed=3)
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (15, len(team.possible_agents), 2)).astype(np.float32)
    got = {a: [obs[a]["uav"]] for a in team.possible_agents}
    rewards = {a: [] for a in team.possible_agents}
    for step in actions:
        live = list(team.agents)
        obs, reward, *_ = team.step({a: step[i] for i, a in enumerate(team.possible_agents)
                                     if a in live})
        for a in live:
            got[a].append(obs[a]["uav"])
            rewards[a].append(reward[a])
    for i, agent in enumerate(team.possible_agents):
        # The other UAVs do not change what this UAV sees: its own camera, its own target.
        single = TrackEnv(str(TEAM), overrides=LOS, uav=i)
        o, _ = single.reset(seed=3)
        want, want_rewards = [o["uav"]], []
        for step in actions[: len(got[agent]) - 1]:
            o, r, *_ = single.step(step[i])
            want.append(o["uav"])
            want_rewards.append(r)
        assert np.array_equal(np.array(got[agent]), np.array(want)), agent
        assert rewards[agent] == want_rewards, agent


def test_actions_for_agents_not_flying_are_refused():
    team = TeamEnv(str(TEAM), overrides=LOS)
    team.reset(seed=0)
    with pytest.raises(ValueError, match="not live agents"):
        team.step({"uav_9": np.zeros(2)})
