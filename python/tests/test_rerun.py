"""skytrack.rerun: a run written as a .rrd and read back with rerun's own reader."""

import numpy as np
import pytest

pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

import skytrack  # noqa: E402
import skytrack.rerun  # noqa: E402


def scalar_column(chunks, entity):
    """The values logged at `entity` over the step timeline, in step order."""
    rows = []
    for c in chunks:
        if c.entity_path != entity:
            continue
        batch = c.to_record_batch()
        names = batch.schema.names
        step = batch.column(names.index("step")).to_pylist()
        value = [v[0] for v in batch.column(next(i for i, n in enumerate(names)
                                                 if n.endswith(":scalars"))).to_pylist()]
        rows += zip(step, value)
    return np.array([v for _, v in sorted(rows)])


def test_a_rendered_run_is_read_back_with_its_scene_tracks_cameras_and_scalars(tmp_path):
    run = skytrack.run(skytrack.Scenario.default(), trackers=["lqr", "kf"], frames="colour")
    path = skytrack.rerun.log(run, tmp_path / "run.rrd")
    chunks = RrdReader(path).stream().to_chunks()
    entities = {c.entity_path for c in chunks}
    for expected in ["/world/buildings", "/world/target/0", "/world/paths/target_0",
                     "/world/uav_0/lqr", "/world/uav_0/kf", "/world/measurements/0_lqr",
                     "/world/uav_0/camera", "/world/uav_0/camera/image",
                     "/world/uav_0/camera/image/detection", "/scalars/0_lqr/d_m",
                     "/scalars/0_kf/ideal_fov", "/scalars/0_kf/line_of_sight"]:
        assert expected in entities, expected
    for index, tracker in enumerate(["lqr", "kf"]):
        d = scalar_column(chunks, f"/scalars/0_{tracker}/d_m")
        assert np.allclose(d, run.arrays(index)["error_m"], rtol=1e-6, atol=0)
    buildings = next(c for c in chunks if c.entity_path == "/world/buildings")
    assert buildings.is_static
    images = [c for c in chunks if c.entity_path == "/world/uav_0/camera/image"]
    assert sum(c.num_rows for c in images) == len(run.frames)


def test_an_analytic_run_has_no_scene_but_its_tracks(tmp_path):
    run = skytrack.run(skytrack.Scenario.analytic(), trackers=["lqr"])
    chunks = RrdReader(skytrack.rerun.log(run, tmp_path / "a.rrd")).stream().to_chunks()
    entities = {c.entity_path for c in chunks}
    assert "/world/buildings" not in entities
    assert "/world/uav_0/lqr" in entities
    assert len(scalar_column(chunks, "/scalars/0_lqr/d_m")) == run.summary["steps"]
