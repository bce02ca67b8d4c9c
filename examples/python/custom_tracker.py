"""Your own tracker beside the built-in ones.

A tracker is any object with ``step(t_s, uav_state, measurement) -> acceleration``; ``reset(info)``
and ``name`` are optional. skytrack deep-copies it for every copy it flies (each UAV, each
measurement model) and calls ``reset`` with that copy's ``uav``, ``target``,
``measurement_model``, ``ts_s``, ``start``, ``max_accel_mps2`` and ``max_speed_mps``.

``PythonLqr`` below is the dissertation's position-feedback LQR, u = −K (x − [ȳ; 0]) on the
latest measurement ȳ (held through gaps), with K from the discrete algebraic Riccati equation of
the UAV's double integrator (2.1) solved here in numpy. It flies exactly as the built-in ``lqr``.

Run:  python examples/python/custom_tracker.py
"""

import numpy as np

import skytrack


def double_integrator(ts_s):
    """A and B of the UAV model (2.1): x = [p, v], u = a, one control period ``ts_s``."""
    i2 = np.eye(2)
    a = np.block([[i2, ts_s * i2], [np.zeros((2, 2)), i2]])
    b = np.vstack([0.5 * ts_s**2 * i2, ts_s * i2])
    return a, b


def lqr_gain(a, b, q, r, iterations=10_000, tol=1e-14):
    """K of the infinite-horizon discrete LQR, by iterating the Riccati difference equation to
    its fixed point (the DARE's stabilising solution)."""
    p = q.copy()
    for _ in range(iterations):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        p_next = q + a.T @ p @ (a - b @ k)
        if np.max(np.abs(p_next - p)) <= tol * max(1.0, np.max(np.abs(p))):
            p = p_next
            break
        p = p_next
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


class PythonLqr:
    """The position-feedback LQR, written in Python."""

    name = "python-lqr"

    def __init__(self, q_diag=(1.0, 1.0, 0.1, 0.1), r_diag=(0.5, 0.5)):
        self.q = np.diag(q_diag)
        self.r = np.diag(r_diag)
        self.k = None
        self.held = None

    def reset(self, info):
        a, b = double_integrator(info["ts_s"])
        self.k = lqr_gain(a, b, self.q, self.r)
        self.held = None

    def step(self, t_s, uav_state, measurement):
        if measurement is not None:
            self.held = measurement.position
        if self.held is None:
            return (0.0, 0.0)
        error = uav_state - np.array([self.held[0], self.held[1], 0.0, 0.0])
        return -self.k @ error

    def target_estimate(self):
        return self.held


def weights(scenario):
    """The LQ weights the scenario's built-in trackers use."""
    tracking = scenario.to_dict()["tracking"]
    return tracking["q_diag"], tracking["r_diag"]


def main():
    for scenario in (skytrack.Scenario.analytic(noise_var_m2=4.0), skytrack.Scenario.default()):
        q, r = weights(scenario)
        run = skytrack.run(scenario, seed=1, trackers=["lqr", "kf", PythonLqr(q, r)])
        steps = run.steps
        builtin = steps[steps.tracker == "lqr"].error_m.to_numpy()
        mine = steps[steps.tracker == "python-lqr"].error_m.to_numpy()
        print(f"{scenario.kind}: largest |d(python-lqr) − d(lqr)| = "
              f"{np.max(np.abs(builtin - mine)):.3g} m over {len(mine)} steps")
        for t in run.summary["trackers"]:
            print(f"  {t['name']:<11} mean d = {t['error']['mean_m']:7.3f} m, "
                  f"η vs lqr = {t.get('eta_vs_lqr')}")


if __name__ == "__main__":
    main()
