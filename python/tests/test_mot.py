"""Saved sequences carry MOTChallenge ground truth that py-motmetrics (written by others) reads
and scores: the truth against itself is perfect, a copy with lines dropped loses exactly them."""

import json

import numpy as np
import pytest

mm = pytest.importorskip("motmetrics")
if not hasattr(np, "asfarray"):
    # py-motmetrics 1.4.0 (the newest release) still calls np.asfarray, gone in numpy 2.
    np.asfarray = lambda a, dtype=np.float64: np.asarray(a, dtype=dtype)

import skytrack  # noqa: E402
from conftest import REPO, only_folder  # noqa: E402

METRICS = ["mota", "idf1", "recall", "precision", "num_switches", "num_misses",
           "num_false_positives", "num_objects"]


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    out = tmp_path_factory.mktemp("mot")
    scenario = skytrack.Scenario.load(REPO / "assets" / "scenarios" / "dataset.toml",
                                      {"duration_s": 12.0})
    skytrack.run(scenario, frames="ids", frame_rate_hz=2.0, out=out)
    return only_folder(out) / "frames" / "uav0"


def score(gt, hypothesis):
    acc = mm.utils.compare_to_groundtruth(gt, hypothesis, "iou", distth=0.5)
    return mm.metrics.create().compute(acc, metrics=METRICS, name="uav0").iloc[0]


def load(path):
    # mot15-2D reads frame, id, box, confidence (our `consider`), class, visibility;
    # min_confidence=1 drops the wholly hidden lines, as scorers do.
    return mm.io.loadtxt(str(path), fmt="mot15-2D", min_confidence=1)


def test_the_truth_scores_perfectly_against_itself(sequence):
    gt = load(sequence / "gt" / "gt.txt")
    assert len(gt) > 50
    s = score(gt, gt)
    assert s["mota"] == 1.0 and s["idf1"] == 1.0 and s["num_switches"] == 0


def test_dropping_lines_costs_exactly_the_misses(sequence):
    gt = load(sequence / "gt" / "gt.txt")
    dropped = gt.iloc[::10]
    hypothesis = gt.drop(dropped.index)
    s = score(gt, hypothesis)
    n = len(gt)
    assert s["num_misses"] == len(dropped) and s["num_false_positives"] == 0
    assert s["mota"] == pytest.approx(1 - len(dropped) / n, abs=1e-12)
    assert s["recall"] == pytest.approx(1 - len(dropped) / n, abs=1e-12)
    assert s["precision"] == 1.0


def test_the_lines_agree_with_coco_json_and_seqinfo(sequence):
    coco = json.loads((sequence / "coco.json").read_text())
    rows = np.loadtxt(sequence / "gt" / "gt.txt", delimiter=",", ndmin=2)
    labelled = [a for a in coco["annotations"] if a["bbox_amodal"] is not None]
    assert len(rows) == len(labelled)
    for row, a in zip(rows, labelled):
        assert row[0] == a["image_id"]
        assert row[1] == (a["target_id"] + 1 if "target_id" in a else 1001 + a["distractor_id"])
        assert np.allclose(row[2:6], a["bbox_amodal"], atol=5e-4)
        assert row[6] == (a["area"] > 0)
        assert row[8] == pytest.approx(a["visible_fraction"], abs=5e-5)
    info = (sequence / "seqinfo.ini").read_text()
    assert f"seqLength={len(coco['images'])}\n" in info and "frameRate=2\n" in info
