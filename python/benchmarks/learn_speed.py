"""The learning environments' speed, measured side by side in one session (medians of
alternating repeats; the machine is shared and noisy):

- ``skytrack/Track-v0`` with the state observation on the analytic loop: the environment itself
  and through ``gymnasium.make`` (its order-enforcing and checking wrappers), steps/s with a fixed
  action, resets included;
- with a 64×48 image observation in the city (line-of-sight measurement), at T_s = 0.1 s and at
  the scenario's own T_s = 2 s (whose physics is 20 times the work per step);
- ``TrackVectorEnv(8)`` against one env of the same kind, env-steps/s (with images also with
  ``tiled_images=True``).

Run:  python python/benchmarks/learn_speed.py [--repeats N] [--seconds S]
"""

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import skytrack
from skytrack.envs import TrackEnv
from skytrack.vector import TrackVectorEnv

CITY_FAST = {"measurement": "line_of_sight", "ts_s": 0.1}
CITY = {"measurement": "line_of_sight"}


def rate(env, seconds, n=1):
    """Env-steps per second of `env` under a fixed action for `seconds` (resets on ends)."""
    action = np.full((n, 2) if n > 1 else (2,), 0.1, np.float32)
    env.reset(seed=0)
    step = env.step
    k, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        out = step(action)
        k += 1
        if n == 1 and (out[2] or out[3]):
            env.reset()
    return k * n / (time.perf_counter() - t0)


def alternate(repeats, seconds, **envs):
    """Median env-steps/s of each (env, n), measured in turn `repeats` times."""
    rates = {name: [] for name in envs}
    for _ in range(repeats):
        for name, (env, n) in envs.items():
            rates[name].append(rate(env, seconds, n))
    return {name: statistics.median(r) for name, r in rates.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=2.0)
    args = parser.parse_args()
    r, s = args.repeats, args.seconds
    analytic = skytrack.Scenario.analytic()
    t = alternate(r, s, raw=(TrackEnv(analytic), 1),
                  made=(gym.make("skytrack/Track-v0", scenario=analytic), 1))
    print(f"Track-v0, state, analytic loop: {t['raw']:,.0f} steps/s "
          f"(through gymnasium.make: {t['made']:,.0f})")
    for label, overrides in (("T_s = 0.1 s", CITY_FAST), ("T_s = 2 s", CITY)):
        state = TrackEnv(overrides=overrides)
        image = TrackEnv(overrides=overrides, observation="both", image_size=(48, 64))
        t = alternate(r, s, state=(state, 1), image=(image, 1),
                      vec_state=(TrackVectorEnv(8, overrides=overrides), 8),
                      vec_image=(TrackVectorEnv(8, overrides=overrides, observation="both",
                                                image_size=(48, 64)), 8),
                      vec_tiled=(TrackVectorEnv(8, overrides=overrides, observation="both",
                                                image_size=(48, 64), tiled_images=True), 8))
        print(f"city, line of sight, {label}: state {t['state']:,.0f} steps/s, "
              f"with a 64×48 image {t['image']:,.0f} steps/s; TrackVectorEnv(8): state "
              f"{t['vec_state']:,.0f} env-steps/s ({t['vec_state'] / t['state']:.2f}×), image "
              f"{t['vec_image']:,.0f} env-steps/s ({t['vec_image'] / t['image']:.2f}×), tiled "
              f"{t['vec_tiled']:,.0f} ({t['vec_tiled'] / t['image']:.2f}×)")


if __name__ == "__main__":
    main()
