"""A small study from Python: the analytic loop swept over the noise variance, 10 seeds each,
with a Python tracker flown beside the built-in ones; prints the mean error per point with its
95 % interval from study.json.

Run:  python examples/python/small_study.py
"""

import skytrack
from custom_tracker import PythonLqr

SPEC = {
    "description": "noise sweep, cv target, 10 seeds",
    "seeds": 10,
    "analytic": {"class": "cv", "trackers": ["lqr", "kf", "dg2"]},
    "axes": [{"key": "noise_var_m2", "values": [0.25, 1.0, 4.0]}],
}


def main():
    study = skytrack.study(SPEC, out="out/python-small-study", trackers=[PythonLqr()])
    runs = study.runs
    print(runs.groupby(["noise_var_m2", "tracker"], sort=False).mean_error_m.mean().unstack())
    for point in study.stats["points"]:
        for c in point["copies"]:
            m = c["metrics"]["mean_error_m"]
            low, high = m["ci95"] if m["ci95"] else (m["mean"], m["mean"])
            print(f"point {point['point']}  {c['tracker']:<11} mean d {m['mean']:.3f} m "
                  f"[{low:.3f}, {high:.3f}] (n = {m['n']})")
    print(f"folder: {study.folder}")


if __name__ == "__main__":
    main()
