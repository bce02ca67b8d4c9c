"""Learning environments on skytrack's closed loop: ``TrackEnv`` (gymnasium, registered as
``skytrack/Track-v0``) and ``TeamEnv`` (a PettingZoo ``ParallelEnv``, one agent per UAV).

Both fly UAVs of a scenario (or the analytic loop) by normalised actions: each component in
[-1, 1] commands that fraction of the UAV's acceleration limit ū (components outside are clipped,
and ``info["action_clipped"]`` says so). The physics, the sensing and the bookkeeping are skytrack's
Rust loop; these classes only add the spaces.

Timing: the first observation holds the measurement taken at the start state; each step flies
the UAV one control period and returns what it senses at the new state. The run's last step is
observed and never acted on, so an episode has at most ``steps - 1`` steps, and ``truncated`` is
set on the step that reaches it.

Observation (a ``Dict``):

- ``uav``: the UAV's state [p_east, p_north, v_east, v_north] (m, m/s), float32;
- ``measurement``: the geolocated target [east, north] (m), zeros in a gap, float32;
- ``measured``: 1 when there is a measurement this step, else 0 (``Discrete(2)``);
- ``time_since_measured_s``: seconds since the last measurement (0 when measured now; since the
  episode's start when there has been none), float32, shape (1,);
- ``image`` (``observation="image"`` or ``"both"``): the UAV camera's view, uint8 H×W×3, rendered at
  ``image_size=(H, W)`` with the camera's vertical field of view (``"image"`` alone drops the rest).

Reward, per step k → k+1 (times ``reward_scale``):

- ``"lq"`` (default): −(e_{k+1}ᵀ Q e_{k+1} + u_kᵀ R u_k) with e = x − [p_t; v_t] against the true
  target state and the UAV's own Q, R: the stage terms of the LQ objective (2.2), the realised
  cost a run's ``summary.json`` adds up;
- ``"distance"``: −d_{k+1}, the planar UAV–target distance (m).

``terminated``: the target is lost, d_{k+1} > ``lost_distance_m`` (default three times the UAV's
camera footprint radius c(h) = h tan θ). ``truncated``: the scenario's duration is reached.

``info``: ``k``, ``t_s``, ``truth_position_m``, ``truth_velocity_mps``, ``distance_m``,
``gap_reason`` (why there is no measurement, ``None`` when there is one), ``ideal_fov`` and
``line_of_sight`` (whether the target is inside the ideal FOV cone and whether the ray-traced line
of sight is clear; physics world only), ``action_clipped``, ``accel_saturated``,
``speed_saturated``, ``applied_accel_mps2``, ``stage_cost``.

Seeds: ``reset(seed=s)`` runs the scenario with seed s (its target motion, noise, distractors —
the whole episode); a reset without a seed runs the next seed of a fixed sequence after the last
one (the scenario's own seed first). ``options`` defines nothing and is ignored.
"""

from __future__ import annotations

import functools
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - the message is the point
    raise ImportError(
        "skytrack.envs needs gymnasium: pip install 'skytrack[learning]'"
    ) from e

try:
    from pettingzoo import ParallelEnv
except ImportError:  # TeamEnv works without it; PettingZoo's tools need it
    ParallelEnv = object

from ._native import Scenario, TaskCore

ScenarioLike = Union[None, str, "Scenario"]


def resolve_scenario(scenario: ScenarioLike, overrides: Optional[Mapping[str, Any]]) -> Scenario:
    """A ``Scenario`` from a scenario, a path to a scenario file, or ``None`` (the embedded
    default), with ``overrides`` (key path → value) applied to a copy."""
    if scenario is None:
        s = Scenario.default()
    elif isinstance(scenario, Scenario):
        s = scenario
    else:
        s = Scenario.load(scenario)
    return s.with_overrides(dict(overrides)) if overrides else s


#: Positions in observations lie within this of the origin (m): farther than any run reaches.
POSITION_BOUND_M = 1.0e5


def state_spaces(max_speed_mps: float, duration_s: float) -> Dict[str, spaces.Space]:
    """The state part of the observation space: positions within ``POSITION_BOUND_M``,
    velocities within the UAV's speed limit, the gap timer within the episode."""
    p = POSITION_BOUND_M
    v = max_speed_mps if np.isfinite(max_speed_mps) else p
    return {
        "uav": spaces.Box(np.array([-p, -p, -v, -v], np.float32),
                          np.array([p, p, v, v], np.float32), (4,), np.float32),
        "measurement": spaces.Box(np.float32(-p), np.float32(p), (2,), np.float32),
        "measured": spaces.Discrete(2),
        "time_since_measured_s": spaces.Box(np.float32(0), np.float32(duration_s), (1,),
                                            np.float32),
    }


def observation_space(observation: str, image_size: Tuple[int, int], max_speed_mps: float,
                      duration_s: float) -> spaces.Dict:
    """The observation space for ``observation`` ("state", "image" or "both")."""
    parts: Dict[str, spaces.Space] = ({} if observation == "image"
                                      else state_spaces(max_speed_mps, duration_s))
    if observation in ("image", "both"):
        h, w = image_size
        parts["image"] = spaces.Box(0, 255, (h, w, 3), np.uint8)
    return spaces.Dict(parts)


def core_observation_space(core: Any, observation: str,
                           image_size: Tuple[int, int]) -> spaces.Dict:
    """The observation space of agent 0 of ``core`` (a ``TaskCore`` or ``TaskBatch``)."""
    return observation_space(observation, image_size, core.max_speed_mps(0),
                             core.steps * core.ts_s)


def checked_render_mode(render_mode: Optional[str], core: TaskCore) -> Optional[str]:
    """``render_mode`` if ``core`` can render it: ``None``, or ``"rgb_array"`` with cameras."""
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
    if render_mode == "rgb_array" and not core.has_cameras:
        raise ValueError("render_mode='rgb_array': the analytic loop has no camera to render")
    return render_mode


def action_space() -> spaces.Box:
    """Normalised accelerations: each component times ū."""
    return spaces.Box(np.float32(-1), np.float32(1), (2,), np.float32)


class TrackEnv(gym.Env):
    """One UAV tracks the target of a scenario (``skytrack/Track-v0``).

    ``scenario``: a ``skytrack.Scenario`` (any scenario or ``Scenario.analytic()``), a path to a
    scenario file, or ``None`` for the embedded default city scenario; ``overrides``: key paths
    and values applied to it; ``uav``: which of its UAVs the agent flies (the others hold still).
    The rest as the module says.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        scenario: ScenarioLike = None,
        *,
        overrides: Optional[Mapping[str, Any]] = None,
        uav: int = 0,
        observation: str = "state",
        image_size: Tuple[int, int] = (48, 64),
        reward: str = "lq",
        reward_scale: float = 1.0,
        lost_distance_m: Optional[float] = None,
        render_mode: Optional[str] = None,
        adapter: Optional[str] = None,
    ) -> None:
        self.scenario = resolve_scenario(scenario, overrides)
        h, w = (int(v) for v in image_size)
        self._core = TaskCore(self.scenario, [int(uav)], observation, (h, w), reward,
                              float(reward_scale), lost_distance_m, adapter)
        self.render_mode = checked_render_mode(render_mode, self._core)
        self.observation_space = core_observation_space(self._core, observation, (h, w))
        self.action_space = action_space()
        self.metadata = {**self.metadata, "render_fps": 1.0 / self._core.ts_s,
                         "render_modes": ["rgb_array"] if self._core.has_cameras else []}
        self.max_accel_mps2 = self._core.max_accel_mps2(0)
        self.ts_s = self._core.ts_s
        self.max_episode_steps = self._core.steps - 1

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        return self._core.reset_one(seed)

    def step(self, action):
        return self._core.step_one(action)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render()[0]
        return None


class TeamEnv(ParallelEnv):
    """The UAVs of a scenario as the agents of a PettingZoo ``ParallelEnv`` (``"uav_0"``,
    ``"uav_1"``, …; ``uavs`` picks some, all by default): per-agent observations, actions, rewards
    and infos as ``TrackEnv``'s, each agent rewarded for its own UAV and its target. An agent that
    loses its target is terminated and leaves ``agents`` (its UAV then holds still); the rest are
    truncated at the scenario's duration. ``scenario`` is any scenario with one measurement model,
    e.g. ``assets/scenarios/city-team.toml`` with ``overrides={"measurement": "line_of_sight"}``.
    """

    metadata = {"render_modes": ["rgb_array"], "name": "skytrack_team_v0", "is_parallelizable": True}

    def __init__(
        self,
        scenario: Union[str, Scenario],
        *,
        overrides: Optional[Mapping[str, Any]] = None,
        uavs: Optional[Sequence[int]] = None,
        observation: str = "state",
        image_size: Tuple[int, int] = (48, 64),
        reward: str = "lq",
        reward_scale: float = 1.0,
        lost_distance_m: Optional[float] = None,
        render_mode: Optional[str] = None,
        adapter: Optional[str] = None,
    ) -> None:
        self.scenario = resolve_scenario(scenario, overrides)
        chosen = list(range(self.scenario.uavs)) if uavs is None else [int(u) for u in uavs]
        h, w = (int(v) for v in image_size)
        self._core = TaskCore(self.scenario, chosen, observation, (h, w), reward,
                              float(reward_scale), lost_distance_m, adapter)
        self.render_mode = checked_render_mode(render_mode, self._core)
        self.possible_agents = [f"uav_{u}" for u in chosen]
        self.agents: list = []
        self._observation_space = core_observation_space(self._core, observation, (h, w))
        self._action_space = action_space()
        self.ts_s = self._core.ts_s

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Dict:
        return self._observation_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Box:
        return self._action_space

    @property
    def num_agents(self) -> int:
        return len(self.agents)

    @property
    def max_num_agents(self) -> int:
        return len(self.possible_agents)

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        firsts = self._core.reset(seed)
        self.agents = list(self.possible_agents)
        obs = {a: o for a, (o, _) in zip(self.possible_agents, firsts)}
        infos = {a: i for a, (_, i) in zip(self.possible_agents, firsts)}
        return obs, infos

    def step(self, actions: Mapping[str, Any]):
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset() first")
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(f"actions: not live agents: {sorted(unknown)} (live: {self.agents})")
        rows = np.zeros((len(self.possible_agents), 2), np.float64)
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                rows[i] = np.asarray(actions[a], np.float64).reshape(2)
        results = self._core.step(rows)
        live = set(self.agents)
        out = [{}, {}, {}, {}, {}]
        for a, r in zip(self.possible_agents, results):
            if a in live:
                for d, v in zip(out, r):
                    d[a] = v
        obs, rewards, terminated, truncated, infos = out
        self.agents = [a for a in self.agents if not (terminated[a] or truncated[a])]
        return obs, rewards, terminated, truncated, infos

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render()
        return None

    def close(self) -> None:
        pass
