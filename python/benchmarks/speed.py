"""The Python package's speed figures, measured side by side in one session (the machine is
shared and noisy: every figure is the median of alternating repeats).

- `skytrack.run` of the main job against the CLI's `skytrack run` (both writing the run folder);
- a Python tracker's cost per step over the built-in LQR (the numpy LQR of
  examples/python/custom_tracker.py, which flies the same path);
- `Sim.step` on the analytic loop (steps/s), and on the main job with one rendered 640×480
  frame per step against the CLI's time per rendered image.

Run:  python python/benchmarks/speed.py [--repeats N]   (needs target/release/skytrack)
"""

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import skytrack

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("SKYTRACK_BIN", REPO / "target" / "release" / "skytrack"))


def load_example(name):
    spec = importlib.util.spec_from_file_location(name, REPO / "examples" / "python" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def timed(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def alternate(repeats, **jobs):
    """Median seconds of each job, the jobs run in turn `repeats` times."""
    times = {name: [] for name in jobs}
    for _ in range(repeats):
        for name, job in jobs.items():
            times[name].append(timed(job))
    return {name: statistics.median(t) for name, t in times.items()}


def main_job(repeats):
    out = Path(tempfile.mkdtemp())

    def cli():
        subprocess.run([str(CLI), "run", "--out", str(out / "cli")], check=True,
                       capture_output=True)

    def python():
        skytrack.run(skytrack.Scenario.default(), out=out / "py")

    t = alternate(repeats, cli=cli, python=python)
    print(f"main job (embedded default, rendered, writing its folder): CLI {t['cli']:.3f} s, "
          f"skytrack.run {t['python']:.3f} s, ratio {t['python'] / t['cli']:.3f}")


def python_tracker(repeats):
    custom = load_example("custom_tracker")
    scenario = skytrack.Scenario.analytic(duration_s=15000.0)
    q, r = custom.weights(scenario)
    steps = scenario.steps

    t = alternate(repeats,
                  builtin=lambda: skytrack.run(scenario, trackers=["lqr"]),
                  python=lambda: skytrack.run(scenario, trackers=[custom.PythonLqr(q, r)]))
    extra_us = (t["python"] - t["builtin"]) / steps * 1e6
    print(f"Python LQR over the built-in LQR: {extra_us:.2f} µs per step "
          f"({steps} steps; built-in {t['builtin'] / steps * 1e6:.2f} µs/step, "
          f"Python {t['python'] / steps * 1e6:.2f} µs/step)")


def analytic_sim(repeats):
    scenario = skytrack.Scenario.analytic(duration_s=150000.0)
    built, stepped = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim = skytrack.Sim(scenario, trackers=["lqr"])
        t1 = time.perf_counter()
        step = sim.step
        for _ in range(sim.steps):
            step()
        built.append(t1 - t0)
        stepped.append(time.perf_counter() - t1)
    n = scenario.steps
    print(f"Sim.step, analytic loop, one LQR copy: {n / statistics.median(stepped):,.0f} steps/s "
          f"(building the Sim, which samples the target and draws every measurement up front as "
          f"a run does: {statistics.median(built) / n * 1e6:.2f} µs per step)")


def rendered_sim(repeats):
    scenario = skytrack.Scenario.default()
    out = Path(tempfile.mkdtemp())

    def cli():
        subprocess.run([str(CLI), "run", "--trackers", "lqr", "--out", str(out)], check=True,
                       capture_output=True)

    def stepping():
        sim = skytrack.Sim(scenario, trackers=["lqr"])
        while not sim.done:
            sim.step()

    t = alternate(repeats, cli=cli, sim=stepping)
    n = scenario.steps  # one rendered copy: one image per step
    print(f"rendered main job, one copy (one 640×480 image per step): CLI {t['cli'] / n * 1e3:.2f} "
          f"ms per image end to end, Sim.step {t['sim'] / n * 1e3:.2f} ms per step, ratio "
          f"{t['sim'] / t['cli']:.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    if not CLI.exists():
        sys.exit(f"{CLI} is missing: cargo build --release")
    main_job(args.repeats)
    python_tracker(args.repeats)
    analytic_sim(args.repeats)
    rendered_sim(args.repeats)


if __name__ == "__main__":
    main()
