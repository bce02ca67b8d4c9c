"""Runs from Python equal the CLI's, bit for bit, and overrides equal the same edit in the file."""

import json

import numpy as np
import pandas as pd
import pytest

import skytrack
from conftest import REPO, only_folder


def test_default_scenario_steps_and_summary_equal_the_cli(cli, tmp_path):
    cli("run", "--seed", 3, "--out", tmp_path)
    folder = only_folder(tmp_path)
    run = skytrack.run(skytrack.Scenario.default(), seed=3)
    expected = pd.read_csv(folder / "steps.csv")
    pd.testing.assert_frame_equal(run.steps, expected, check_exact=True)
    assert list(run.steps.columns) == list(expected.columns)
    assert run.steps_csv() == (folder / "steps.csv").read_text()
    assert run.summary == json.loads((folder / "summary.json").read_text())


def test_analytic_run_equals_the_cli(cli, tmp_path):
    cli("run", "--analytic", "--noise-var", 4, "--trackers", "lqr,kf,dg2", "--seed", 7,
        "--out", tmp_path)
    folder = only_folder(tmp_path)
    scenario = skytrack.Scenario.analytic(noise_var_m2=4)
    run = skytrack.run(scenario, seed=7, trackers=["lqr", "kf", "dg2"])
    assert run.steps_csv() == (folder / "steps.csv").read_text()
    assert run.summary == json.loads((folder / "summary.json").read_text())


def test_out_writes_the_usual_folder(tmp_path):
    run = skytrack.run(skytrack.Scenario.analytic(), seed=2, trackers=["lqr"], out=tmp_path)
    assert run.folder.parent == tmp_path and run.folder.name.startswith("analytic-cv-seed2")
    names = {p.name for p in run.folder.iterdir()}
    assert {"steps.csv", "summary.json", "trajectories.png", "error.png", "report.html"} <= names
    again = tmp_path / "again"
    files = run.write(again)
    assert (again / "steps.csv").read_text() == (run.folder / "steps.csv").read_text()
    assert len(files) == len(list(again.iterdir()))


def test_set_equals_the_same_edit_in_the_toml():
    text = (REPO / "assets" / "scenarios" / "default.toml").read_text()
    assert "altitude_m = 60.0" in text
    edited = skytrack.Scenario.from_toml(text.replace("altitude_m = 60.0", "altitude_m = 70.0"),
                                         base_dir=REPO / "assets" / "scenarios")
    by_set = skytrack.Scenario.default().set("uavs[0].altitude_m", 70)
    by_dict = skytrack.Scenario.default(overrides={"uavs[0].altitude_m": 70.0})
    want = skytrack.run(edited, seed=1).steps_csv()
    assert skytrack.run(by_set, seed=1).steps_csv() == want
    assert skytrack.run(by_dict, seed=1).steps_csv() == want
    assert want != skytrack.run(skytrack.Scenario.default(), seed=1).steps_csv()


def test_analytic_keywords_equal_a_spec_file(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('class = "spiral"\nnoise_var_m2 = 2.5\ntrackers = ["lqr", "dg2"]\n'
                    "[tracking]\nrho = 0.9\n")
    from_file = skytrack.Scenario.analytic(spec)
    from_keywords = skytrack.Scenario.analytic(
        noise_var_m2=2.5, trackers=["lqr", "dg2"], tracking={"rho": 0.9}, **{"class": "spiral"})
    flat = skytrack.Scenario.analytic(overrides={"class": "spiral", "noise_var_m2": 2.5,
                                                 "trackers": ["lqr", "dg2"], "rho": 0.9})
    want = skytrack.run(from_file).steps_csv()
    assert skytrack.run(from_keywords).steps_csv() == want
    assert skytrack.run(flat).steps_csv() == want


def test_scenario_reads_back_what_it_is():
    s = skytrack.Scenario.default()
    assert s.kind == "scenario" and s.uavs == 1 and s.steps == 90 and s.ts_s == 1.0
    assert s.measurement_models == ["rendered"]
    s.set("duration_s", 10).set("seed", 9)
    assert s.steps == 10 and s.seed == 9
    assert s.overrides == [("duration_s", "10"), ("seed", "9")]
    assert s.to_dict()["uavs"][0]["altitude_m"] == 60.0
    a = skytrack.Scenario.analytic(**{"class": "aggressive"})
    assert a.kind == "analytic" and a.to_dict()["class"] == "aggressive"


def test_numpy_values_are_accepted_as_overrides():
    s = skytrack.Scenario.default().set("uavs[0].altitude_m", np.float64(60.0))
    s.set("uavs[0].start", np.array([1.0, -60.0, 0.0, 0.0]))
    assert s.to_dict()["uavs"][0]["start"] == [1.0, -60.0, 0.0, 0.0]


def test_frames_come_back_as_images_with_their_camera():
    s = skytrack.Scenario.default().set("duration_s", 30)
    run = skytrack.run(s, seed=1, frames="ids")
    assert len(run.frames) == 30
    f = run.frames[1]
    assert f["colour"].shape == (480, 640, 3) and f["colour"].dtype == np.uint8
    assert f["ids"].shape == (480, 640) and f["ids"].dtype == np.uint16
    k = f["camera"]["K"]
    assert k.shape == (3, 3) and k[2, 2] == 1.0 and k[0, 2] == 320.0
    assert f["camera"]["world_from_camera"].shape == (4, 4)
    # The UAV flies at 60 m: the camera's height.
    assert f["camera"]["world_from_camera"][2, 3] == pytest.approx(60.0)
    # The car (id 2) is in the id image from the first frame: the gimbal starts on the cue.
    assert (run.frames[0]["ids"] == 2).sum() > 20


def test_frames_with_out_are_also_written_as_files(tmp_path):
    s = skytrack.Scenario.default().set("duration_s", 4)
    run = skytrack.run(s, seed=1, frames="colour", out=tmp_path)
    pngs = sorted((run.folder / "frames" / "uav0").glob("*.png"))
    assert len(pngs) == len(run.frames) == 4


def _ground_depth(camera, shape):
    """Depth along the optical axis of each pixel centre's ray to the ground plane z = 0,
    written out from the camera's K and world_from_camera (the ray's camera z is 1)."""
    k, pose = camera["K"], camera["world_from_camera"]
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]] + 0.5
    rays = np.stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u)], -1)
    down = rays @ pose[:3, :3].T
    return -pose[2, 3] / down[..., 2]


def test_depth_frames_match_their_tiff_files_and_the_ground_plane(tmp_path):
    import cv2

    s = skytrack.Scenario.default().set("duration_s", 4)
    run = skytrack.run(s, seed=1, frames="depth", out=tmp_path)
    assert len(run.frames) == 4
    for f in run.frames:
        depth = f["depth"]
        assert depth.dtype == np.float32 and depth.shape == (480, 640)
        path = run.folder / "frames" / f"uav{f['uav']}" / "depth" / f"{f['index']:06}.tiff"
        on_disk = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        assert on_disk.dtype == np.float32 and np.array_equal(on_disk, depth)
        ids = f["ids"]
        assert np.all(np.isinf(depth[ids == 0])) and np.all(np.isfinite(depth[ids != 0]))
        ground = ids == 1
        assert ground.sum() > 10_000
        want = _ground_depth(f["camera"], depth.shape)
        np.testing.assert_allclose(depth[ground], want[ground], rtol=1e-4)


def test_sim_render_gives_depth_when_asked():
    sim = skytrack.Sim(skytrack.Scenario.default(), seed=1)
    sim.step()
    plain = sim.render()
    view = sim.render(depth=True)
    assert "depth" not in plain and np.array_equal(plain["ids"], view["ids"])
    ground = view["ids"] == 1
    want = _ground_depth(view["camera"], view["depth"].shape)
    np.testing.assert_allclose(view["depth"][ground], want[ground], rtol=1e-4)
