"""``TrackVectorEnv``: n copies of ``skytrack/Track-v0`` stepped together in Rust.

Every copy's loop advances on its own Rust thread with the GIL released; their cameras (with
``observation="image"`` or ``"both"``) render through one renderer, one device, in one submission
(``tiled_images=True``: in one render pass). Results come as
gymnasium's vector layout: observations and rewards with a leading axis of n, ``infos`` a dict of
arrays each with its ``_key`` mask.

Autoreset: ``AutoresetMode.NEXT_STEP`` (gymnasium's default). The step on which a copy's episode
ends returns that episode's last observation; the next step resets it instead of stepping it —
its action is ignored, its reward is 0 and it is neither terminated nor truncated.

Seeds: ``reset(seed=s)`` gives copy i the seed s + i (a list gives each its own); a reset without
a seed, and every autoreset, continues each copy's own fixed sequence, so copy i replays exactly
what a ``TrackEnv`` reset with copy i's seed would.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._native import TaskBatch
from .envs import ScenarioLike, action_space, core_observation_space, resolve_scenario


class TrackVectorEnv(VectorEnv):
    """``n`` copies of ``TrackEnv`` with the same arguments (``scenario``, ``overrides``, ``uav``,
    ``observation``, ``image_size``, ``reward``, ``reward_scale``, ``lost_distance_m``).

    ``tiled_images=True`` renders every copy's camera in its own tile of one render pass: on a
    CPU rasteriser (which shares a pass's 64×64 px bins among its threads, and a 64×48 camera is
    one bin) this is several times faster; each image then equals the single env's but for a
    few pixels on an edge (everything else stays equal). By default each camera is its own pass
    and every image is exactly the single env's.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        n: int,
        scenario: ScenarioLike = None,
        *,
        overrides: Optional[Mapping[str, Any]] = None,
        uav: int = 0,
        observation: str = "state",
        image_size: Tuple[int, int] = (48, 64),
        reward: str = "lq",
        reward_scale: float = 1.0,
        lost_distance_m: Optional[float] = None,
        adapter: Optional[str] = None,
        tiled_images: bool = False,
    ) -> None:
        self.scenario = resolve_scenario(scenario, overrides)
        h, w = (int(v) for v in image_size)
        self._batch = TaskBatch(int(n), self.scenario, int(uav), observation, (h, w), reward,
                                float(reward_scale), lost_distance_m, adapter, bool(tiled_images))
        self.num_envs = self._batch.n
        self.single_observation_space = core_observation_space(self._batch, observation, (h, w))
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None

    def reset(self, *, seed: Union[None, int, Sequence[Optional[int]]] = None,
              options: Optional[dict] = None):
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = [None if s is None else int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        return self._batch.reset(seeds)

    def step(self, actions):
        return self._batch.step(np.asarray(actions))
