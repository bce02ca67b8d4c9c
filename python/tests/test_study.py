"""Studies from Python: the CLI's runs.csv, --resume semantics, and Ctrl-C stopping cleanly."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pandas as pd

import skytrack
from conftest import REPO

SPEC = {
    "description": "noise sweep",
    "seeds": [1, 2, 3, 4],
    "analytic": {"trackers": ["lqr", "kf"], "duration_s": 30.0},
    "axes": [{"key": "noise_var_m2", "values": [0.5, 2.0]}],
}


def test_a_study_file_gives_the_clis_runs_and_statistics(cli, tmp_path):
    spec = REPO / "assets" / "studies" / "analytic-noise.toml"
    cli("study", spec, "--out", tmp_path / "cli", "--jobs", 2)
    result = skytrack.study(spec, out=tmp_path / "py", jobs=2)
    cli_runs = (tmp_path / "cli" / "runs.csv").read_text()
    assert (result.folder / "runs.csv").read_text() == cli_runs
    pd.testing.assert_frame_equal(result.runs, pd.read_csv(tmp_path / "cli" / "runs.csv"))
    assert result.stats == json.loads((tmp_path / "cli" / "study.json").read_text())
    assert result.stats["runs_done"] == 120


def test_a_dict_spec_runs_and_resumes(tmp_path):
    out = tmp_path / "s"
    first = skytrack.study(SPEC, out=out, jobs=2)
    assert len(first.runs) == 2 * 4 * 2
    again = skytrack.study(SPEC, out=out, jobs=2, resume=True)
    pd.testing.assert_frame_equal(again.runs, first.runs)
    try:
        skytrack.study(SPEC, out=out)
    except skytrack.ScenarioError as e:
        assert "not empty" in str(e)
    else:
        raise AssertionError("a full folder without resume must be refused")
    other = dict(SPEC, seeds=[9])
    try:
        skytrack.study(other, out=out, resume=True)
    except skytrack.ScenarioError:
        pass
    else:
        raise AssertionError("another study in the folder must be refused")


def test_ctrl_c_stops_a_study_and_resume_finishes_it(tmp_path):
    out = tmp_path / "long"
    # Long enough that it cannot finish between its first recorded run and the interrupt: 2 000
    # runs of 300 steps with a data-guided copy (1.8 M copy-steps, within the default budget).
    # A 800-run study of cheaper trackers once finished before the signal arrived.
    seeds = list(range(1, 1001))
    spec = dict(SPEC, seeds=seeds, analytic={"trackers": ["lqr", "kf", "dg2"], "duration_s": 600.0})
    script = textwrap.dedent(f"""
        import sys, skytrack
        print("started", flush=True)
        try:
            skytrack.study({spec!r}, out={str(out)!r}, jobs=2)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(3)
        print("finished", flush=True)
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                             env=dict(os.environ))
    assert child.stdout.readline().strip() == "started"
    # Interrupt as soon as a run is recorded.
    runs_csv = out / "runs.csv"
    deadline = time.time() + 60
    while time.time() < deadline and (not runs_csv.exists() or
                                      runs_csv.read_text().count("\n") < 2):
        time.sleep(0.005)
    child.send_signal(signal.SIGINT)
    stdout, _ = child.communicate(timeout=60)
    assert child.returncode == 3 and "interrupted" in stdout
    kept = runs_csv.read_text().count("\n") - 1
    assert 0 < kept < 2 * len(seeds) * 3
    resumed = skytrack.study(spec, out=out, jobs=2, resume=True)
    assert len(resumed.runs) == 2 * len(seeds) * 3


def test_resuming_after_the_scene_changed_is_refused_naming_the_scene(tmp_path):
    scene = (REPO / "assets" / "scenes" / "open.toml").read_text()
    (tmp_path / "field.toml").write_text(scene)
    scenario = (REPO / "assets" / "scenarios" / "open-cv.toml").read_text()
    scenario = scenario.replace('scene = "open"', 'scene = "field.toml"').replace(
        "duration_s = 60.0", "duration_s = 8.0"
    )
    (tmp_path / "sc.toml").write_text(scenario)
    spec = tmp_path / "s.toml"
    spec.write_text('scenario = "sc.toml"\nseeds = 2\n')
    out = tmp_path / "out"
    first = skytrack.study(spec, out=out, jobs=1)
    plan = json.loads((out / "plan.json").read_text())
    assert [p["file"] for p in plan["inputs"]] == ["sc.toml", "field.toml"]
    (tmp_path / "field.toml").write_text(scene + "\n[[buildings]]\ncentre_m = [150.0, 150.0]\n"
                                         "size_m = [10.0, 10.0]\nheight_m = 20.0\n")
    try:
        skytrack.study(spec, out=out, resume=True)
    except skytrack.ScenarioError as e:
        assert "`field.toml` changed since the study was planned" in str(e)
    else:
        raise AssertionError("a study whose scene changed must not resume")
    assert (out / "runs.csv").read_text() == (first.folder / "runs.csv").read_text()
