"""A Python detector in the loop: the OpenCV example tracks the car on the default scenario, its
choices scored against the id image in the summary; bad detectors are errors."""

import numpy as np
import pytest

import skytrack
from conftest import example
from skytrack import errors

opencv = example("opencv_detector")


@pytest.fixture(scope="module")
def runs():
    return opencv.compare(skytrack.Scenario.default(), seed=1)


def test_the_opencv_detector_tracks_the_car_on_the_default_scenario(runs):
    builtin, mine = runs
    for t in mine.summary["trackers"]:
        score = t["external_detector"]
        assert score["name"] == "opencv-red"
        assert "colour_detector" not in t
        # It finds the car wherever the id image shows it, and takes nothing else for it.
        assert score["target_visible_frames"] > 20
        assert score["correct"] >= 0.9 * score["target_visible_frames"]
        assert score["wrong_distractor"] == 0 and score["wrong_clutter"] == 0
        # Its choices geolocate to the car within a few metres.
        assert score["correct_geolocation_error"]["mean_m"] < 3.0
    # The trackers follow the car as closely as with the built-in colour detector.
    for ours, theirs in zip(mine.summary["trackers"], builtin.summary["trackers"]):
        assert ours["error"]["mean_m"] == pytest.approx(theirs["error"]["mean_m"], abs=2.0)


def test_its_detections_are_in_steps_csv(runs):
    _, mine = runs
    steps = mine.steps
    seen = steps[steps.measured == 1]
    assert len(seen) > 0 and seen.centroid_u.notna().all() and seen.cov_xx.notna().all()
    assert set(seen.associated) == {"target"}


def test_a_centroid_is_geolocated_like_a_box():
    def centre_of_red(image, camera):
        box = opencv.detect(image, camera)
        return None if box is None else ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)

    run = skytrack.run(skytrack.Scenario.default(), seed=1, detector=centre_of_red)
    score = run.summary["trackers"][0]["external_detector"]
    assert score["name"] == "centre_of_red" and score["correct"] > 20


@pytest.mark.parametrize("returned, message", [
    ((1.0, 2.0, 3.0), "3 numbers"),
    ("car", "str"),
    ((10.0, 10.0, 5.0, 5.0), "maximum is below its minimum"),
], ids=["three", "str", "inverted"])
def test_a_bad_detection_is_a_tracker_error(returned, message):
    def bad(image, camera):
        return returned

    scenario = skytrack.Scenario.default().set("duration_s", 10)
    with pytest.raises(errors.TrackerError, match=message):
        skytrack.run(scenario, detector=bad)


def test_a_raising_detector_stops_the_run_with_its_cause():
    def raises(image, camera):
        raise RuntimeError("model not loaded")

    scenario = skytrack.Scenario.default().set("duration_s", 10)
    with pytest.raises(errors.TrackerError, match="detector raises on UAV 0 at step 0") as e:
        skytrack.run(scenario, detector=raises)
    assert isinstance(e.value.__cause__, RuntimeError)


def test_the_detector_sees_the_rendered_image_and_camera():
    seen = []

    def look(image, camera):
        seen.append((image.shape, image.dtype, camera["K"].shape))
        return None

    skytrack.run(skytrack.Scenario.default().set("duration_s", 6), detector=look)
    assert seen and all(s == ((480, 640, 3), np.uint8, (3, 3)) for s in seen)


def test_a_detector_is_refused_where_nothing_is_rendered():
    with pytest.raises(errors.ScenarioError, match="renders nothing"):
        skytrack.run(skytrack.Scenario.analytic(), detector=lambda i, c: None)
    with pytest.raises(errors.ScenarioError, match="callable"):
        skytrack.run(skytrack.Scenario.default(), detector=42)
