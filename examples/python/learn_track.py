"""Learning to track on ``skytrack/Track-v0``: a linear policy trained by the cross-entropy
method (numpy only) against the position-feedback LQR, scored on held-out seeds.

The task: the analytic loop (Section 3.7's ``nonlinear`` target, a unicycle with a time-varying
input; measurements only inside the camera footprint) observed as state — the UAV's [p, v], the
geolocated target and whether there is a measurement this step. The reward is −d_k, the planar
UAV–target distance; the score is the mean d over an episode.

The baseline, ``LqrPolicy``, is the dissertation's position-feedback LQR u = −K (x − [ȳ; 0]) on
the latest measurement ȳ, K from the DARE of the UAV's double integrator (2.1): exactly the
built-in ``lqr`` tracker, acting through the environment. The learner's policy sees the same
error and the UAV's velocity plus the target's velocity estimated from its last two
measurements, with one gain on each, the same on both axes: a class that holds the LQR (zero
gain on the target's velocity) and also a velocity lead. The search starts from zero gains.
Training uses seeds 0–999; the result is reported on seeds 20 000–20 049, used neither in
training nor in choosing the design, with 95 % confidence intervals and the paired difference.

Run:  python examples/python/learn_track.py [--out learning-curve.png]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from custom_tracker import double_integrator, lqr_gain  # noqa: E402

import skytrack  # noqa: E402
from skytrack.envs import TrackEnv  # noqa: E402

TRAIN_SEEDS = np.arange(0, 1000)
# Seeds 10 000–10 049 scored the designs tried while writing this example (a 12-gain policy,
# which lost to the LQR); the result is reported on seeds used for nothing else.
HELD_OUT_SEEDS = np.arange(20_000, 20_050)


class LqrPolicy:
    """The position-feedback LQR as a policy on Track-v0's state observation."""

    def __init__(self, ts_s, max_accel_mps2, q_diag, r_diag):
        a, b = double_integrator(ts_s)
        self.k = lqr_gain(a, b, np.diag(q_diag), np.diag(r_diag))
        self.max_accel = max_accel_mps2
        self.held = None

    def reset(self):
        self.held = None

    def __call__(self, obs):
        if obs["measured"]:
            self.held = obs["measurement"].astype(float)
        if self.held is None:
            return np.zeros(2)
        error = obs["uav"].astype(float) - np.array([*self.held, 0.0, 0.0])
        return -self.k @ error / self.max_accel


class LinearPolicy:
    """a = w₀ (p − ȳ) + w₁ v + w₂ v̂_t on each axis alike (the task is isotropic): ȳ the latest
    measurement and v̂_t the target velocity from the last two (zero until there are two)."""

    parameters = 3

    def __init__(self, weights, ts_s):
        self.w = np.asarray(weights, float).reshape(self.parameters)
        self.ts_s = ts_s
        self.reset()

    def reset(self):
        self.last = None  # (time, position) of the latest measurement
        self.velocity = np.zeros(2)
        self.t = 0.0

    def __call__(self, obs):
        if obs["measured"]:
            m = obs["measurement"].astype(float)
            if self.last is not None and self.t > self.last[0]:
                self.velocity = (m - self.last[1]) / (self.t - self.last[0])
            self.last = (self.t, m)
        self.t += self.ts_s
        if self.last is None:
            return np.zeros(2)
        x = obs["uav"].astype(float)
        return self.w[0] * (x[:2] - self.last[1]) + self.w[1] * x[2:] + self.w[2] * self.velocity


def make_env():
    scenario = skytrack.Scenario.analytic(**{"class": "nonlinear"}, fov_gating=True,
                                          duration_s=120.0)
    return TrackEnv(scenario, reward="distance", lost_distance_m=1e6)


def mean_distance(env, policy, seed):
    """Mean d_k over one episode (the first step's included)."""
    obs, info = env.reset(seed=int(seed))
    policy.reset()
    d, done = [info["distance_m"]], False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        d.append(info["distance_m"])
        done = terminated or truncated
    return float(np.mean(d))


def lqr_for(env):
    tracking = env.scenario.to_dict()["tracking"]
    return LqrPolicy(env.ts_s, env.max_accel_mps2, tracking["q_diag"], tracking["r_diag"])


def cross_entropy(env, generations=30, population=32, elite=8, episodes=4, seed=0):
    """The cross-entropy method over W; returns the final mean and the curve (per generation:
    the elite's mean score and the mean's score on that generation's episodes)."""
    rng = np.random.default_rng(seed)
    dim = LinearPolicy.parameters
    mean, std = np.zeros(dim), np.full(dim, 0.3)
    curve = []
    for g in range(generations):
        seeds = rng.choice(TRAIN_SEEDS, episodes, replace=False)
        candidates = mean + std * rng.standard_normal((population, dim))
        scores = np.array([np.mean([mean_distance(env, LinearPolicy(c, env.ts_s), s)
                                    for s in seeds]) for c in candidates])
        best = candidates[np.argsort(scores)[:elite]]
        mean, std = best.mean(axis=0), best.std(axis=0) + 0.02 * 0.9**g
        at_mean = np.mean([mean_distance(env, LinearPolicy(mean, env.ts_s), s) for s in seeds])
        curve.append((float(np.sort(scores)[:elite].mean()), float(at_mean)))
        print(f"generation {g + 1:2d}: elite mean d {curve[-1][0]:6.2f} m, "
              f"policy mean d {curve[-1][1]:6.2f} m")
    return mean, curve


def builtin_distances(scenario, trackers=("lqr", "kf", "dg2")):
    """Each built-in tracker's mean d per held-out seed, from ordinary runs."""
    out = {t: [] for t in trackers}
    for seed in HELD_OUT_SEEDS:
        run = skytrack.run(scenario, seed=int(seed), trackers=list(trackers))
        for tracker, c in zip(trackers, run.copies):  # one UAV: one copy per tracker, in order
            out[tracker].append(float(np.mean(run.arrays(c["index"])["error_m"])))
    return {t: np.array(v) for t, v in out.items()}


def interval(x):
    """Mean and the half-width of its 95 % t interval."""
    from math import sqrt
    t975 = {49: 2.0096}.get(len(x) - 1, 1.96)  # Student's t, 97.5 % quantile
    return float(np.mean(x)), float(t975 * np.std(x, ddof=1) / sqrt(len(x)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="learning-curve.png")
    parser.add_argument("--generations", type=int, default=30)
    args = parser.parse_args()
    env = make_env()
    start = time.perf_counter()
    weights, curve = cross_entropy(env, generations=args.generations)
    trained_s = time.perf_counter() - start
    lqr = lqr_for(env)
    learned = np.array([mean_distance(env, LinearPolicy(weights, env.ts_s), s)
                        for s in HELD_OUT_SEEDS])
    baseline = np.array([mean_distance(env, lqr, s) for s in HELD_OUT_SEEDS])
    (m_l, h_l), (m_b, h_b) = interval(learned), interval(baseline)
    m_d, h_d = interval(learned - baseline)
    n = len(HELD_OUT_SEEDS)
    print(f"trained in {trained_s:.1f} s")
    print(f"held-out seeds (n = {n}): learned mean d {m_l:.2f} ± {h_l:.2f} m, "
          f"LQR {m_b:.2f} ± {h_b:.2f} m (95 % CI)")
    print(f"paired difference learned − LQR: {m_d:.2f} ± {h_d:.2f} m "
          f"({100 * m_d / m_b:+.0f} %); learned better on {np.sum(learned < baseline)} of {n}")
    print("the built-in trackers on the same held-out seeds (skytrack.run), mean d:")
    for tracker, values in builtin_distances(env.scenario).items():
        m, h = interval(values)
        print(f"  {tracker:5s} {m:6.2f} ± {h:.2f} m")
    gains = -lqr.k[0, [0, 2]] / lqr.max_accel
    print(f"learned w = {np.array2string(weights, precision=3)} (on p − ȳ, v, v̂_t); "
          f"the LQR's is [{gains[0]:.3f} {gains[1]:.3f} 0]")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    g = np.arange(1, len(curve) + 1)
    ax.plot(g, [c[0] for c in curve], label="elite candidates (training episodes)")
    ax.plot(g, [c[1] for c in curve], label="CEM mean policy (training episodes)")
    ax.axhline(m_b, color="k", ls="--", label=f"LQR, held-out seeds ({m_b:.1f} m)")
    ax.axhline(m_l, color="C2", ls=":", label=f"learned, held-out seeds ({m_l:.1f} m)")
    ax.set_xlabel("generation")
    ax.set_ylabel("mean d (m)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title("Cross-entropy search on skytrack/Track-v0 (analytic, nonlinear target)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"learning curve: {args.out}")


if __name__ == "__main__":
    main()
