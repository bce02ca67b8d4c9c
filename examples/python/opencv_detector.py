"""Your own detector in the loop: an OpenCV colour threshold with contours.

A detector is a callable ``f(image, camera)``: ``image`` is the rendered frame (H×W×3 uint8,
RGB), ``camera`` a dict with ``K``, ``distortion``, ``world_from_camera`` (the attitude as the
UAV's sensors report it, noise included) and ``gimbal_rad``. It returns the target's pixel
centroid ``(x, y)``, its box ``(x_min, y_min, x_max, y_max)`` (pixel (i, j) spans
[i, i + 1) × [j, j + 1)), or ``None``. skytrack geolocates what it returns with the camera
model and the scenario's pixel and attitude noise, and scores every choice against the id image
(correct / wrong distractor / wrong clutter / missed) in the summary's ``external_detector``.

This one thresholds the targets' red in HSV (a different test from the built-in colour
detector's RGB ratio), keeps the contours of a vehicle's size — from 20 px up to four times the
area a 4.5 m × 1.8 m car covers seen straight down from the camera's height, so a red brick
facade is not taken for a car — and returns the box of the largest. It has no association gate:
among red distractors of a car's size it takes whichever is largest.

Run:  python examples/python/opencv_detector.py
"""

import cv2
import numpy as np

import skytrack

#: Fewest pixels a contour needs to count (the scenarios' min_target_pixels).
MIN_AREA_PX = 20
#: A car's footprint (m), and how much larger than it seen straight down a contour may be.
CAR_M = (4.5, 1.8)
LARGEST_CAR_FACTOR = 4.0


def red_mask(image_rgb):
    """Pixels of a saturated, bright enough red (the hue wraps at 0/180 in OpenCV)."""
    hsv = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2HSV)
    low = cv2.inRange(hsv, (0, 140, 70), (8, 255, 255))
    high = cv2.inRange(hsv, (172, 140, 70), (180, 255, 255))
    return cv2.bitwise_or(low, high)


def largest_car_px(camera):
    """The area (px) of a car seen straight down from the camera's height, times the factor:
    nothing nearer than the ground below is in view, so no car looks larger."""
    focal_px = camera["K"][0, 0]
    height_m = camera["world_from_camera"][2, 3]
    side = [focal_px * m / height_m for m in CAR_M]
    return LARGEST_CAR_FACTOR * side[0] * side[1]


def detect(image, camera):
    """The box of the largest red contour of a car's size, or None."""
    contours, _ = cv2.findContours(red_mask(image), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    largest = largest_car_px(camera)
    contours = [c for c in contours if MIN_AREA_PX <= cv2.contourArea(c) <= largest]
    if not contours:
        return None
    x, y, w, h = cv2.boundingRect(max(contours, key=cv2.contourArea))
    return (x, y, x + w, y + h)


detect.name = "opencv-red"


def scores(summary, key):
    """A detector's scores over every copy of a run, from its summary."""
    per_copy = [t[key] for t in summary["trackers"] if t.get(key)]
    total = {k: sum(s[k] for s in per_copy)
             for k in ("frames", "target_visible_frames", "correct", "wrong_distractor",
                       "wrong_clutter", "missed")}
    chosen = total["correct"] + total["wrong_distractor"] + total["wrong_clutter"]
    precision = total["correct"] / chosen if chosen else float("nan")
    recall = (total["correct"] / total["target_visible_frames"]
              if total["target_visible_frames"] else float("nan"))
    return (f"{len(per_copy)} copies, {total['frames']} frames, target visible "
            f"{total['target_visible_frames']}, correct {total['correct']}, wrong distractor "
            f"{total['wrong_distractor']}, wrong clutter {total['wrong_clutter']}, missed "
            f"{total['missed']}; precision {precision:.3f}, recall {recall:.3f}")


def compare(scenario, seed=1):
    """The built-in colour detector and this one on the same scenario and seed."""
    scenario = scenario.with_overrides({"uavs[0].detector": "colour"})
    builtin = skytrack.run(scenario, seed=seed)
    mine = skytrack.run(scenario, seed=seed, detector=detect)
    return builtin, mine


def main():
    for name, scenario in [("default", skytrack.Scenario.default()),
                           ("dataset", skytrack.Scenario.load("assets/scenarios/dataset.toml"))]:
        builtin, mine = compare(scenario)
        print(f"{name}:")
        print(f"  built-in colour: {scores(builtin.summary, 'colour_detector')}")
        print(f"  opencv-red:      {scores(mine.summary, 'external_detector')}")
        for label, run in (("built-in", builtin), ("opencv", mine)):
            errors = {t["name"]: round(t["error"]["mean_m"], 2) for t in run.summary["trackers"]}
            print(f"  mean error with {label}: {errors}")


if __name__ == "__main__":
    main()
