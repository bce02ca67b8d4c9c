"""A run replayed in the rerun viewer: ``skytrack.rerun.log(run, "run.rrd")`` writes a recording
with, over the timelines ``time`` (s) and ``step``:

- ``world/buildings``: the scene's buildings as solid 3D boxes (static);
- ``world/target/<t>``: each target where it is, and ``world/paths/target_<t>``, its whole track;
- ``world/uav_<j>/<tracker>``: each copy's UAV at its altitude, and ``world/paths/…`` its track;
- ``world/measurements/<uav>_<tracker>``: the geolocated target, cleared in a gap;
- ``world/uav_<j>/camera``: each filmed camera (``frames=`` when the run was made) as a pinhole
  with its pose and image, and its copy's detection centroid as a 2D point on the image;
- ``scalars/<uav>_<tracker>/d_m`` (d_k), ``…/ideal_fov`` and ``…/line_of_sight`` (0/1).

Open it with ``rerun run.rrd``. Needs the ``rerun-sdk`` package (``pip install 'skytrack[rerun]'``).
"""

from __future__ import annotations

import os
from typing import Any, Dict, Optional

import numpy as np

try:
    import rerun as rr
except ImportError as e:  # pragma: no cover - the message is the point
    raise ImportError("skytrack.rerun needs rerun-sdk: pip install 'skytrack[rerun]'") from e

#: The height of a vehicle's centre above the ground (m), where targets are drawn.
TARGET_CENTRE_HEIGHT_M = 0.75


def _columns(table: Any) -> Dict[str, np.ndarray]:
    """steps as a dict of numpy columns (from a DataFrame or the dict the package gives
    without pandas)."""
    if isinstance(table, dict):
        return {k: np.asarray(v) for k, v in table.items()}
    return {c: table[c].to_numpy() for c in table.columns}


def _altitudes(run: Any) -> Dict[int, float]:
    """Each UAV's altitude (m) from the run's summary (0 in the analytic loop)."""
    scenario = run.summary.get("scenario") or {}
    uavs = scenario.get("uavs") if isinstance(scenario, dict) else None
    if not isinstance(uavs, list):
        return {}
    return {j: float(u.get("altitude_m", 0.0)) for j, u in enumerate(uavs) if isinstance(u, dict)}


def _flag(values: np.ndarray) -> np.ndarray:
    """A 0/1 column from booleans (blank cells are 0)."""
    out = np.zeros(len(values))
    for i, v in enumerate(values):
        out[i] = 1.0 if v in (True, 1, "true", "True", "1") else 0.0
    return out


def _log_scene(rec: "rr.RecordingStream", run: Any) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    b = run.buildings
    if len(b["yaw_rad"]):
        rec.log(
            "world/buildings",
            rr.Boxes3D(
                centers=b["centre_m"],
                half_sizes=b["half_size_m"],
                rotation_axis_angles=[rr.RotationAxisAngle(axis=[0, 0, 1], radians=float(y))
                                      for y in b["yaw_rad"]],
                colors=[205, 194, 179],
                fill_mode="solid",
            ),
            static=True,
        )


def _log_copies(rec: "rr.RecordingStream", run: Any, steps: Dict[str, np.ndarray]) -> None:
    altitude = _altitudes(run)
    keys = sorted({(int(u), str(t), str(g)) for u, t, g in
                   zip(steps["uav"], steps["tracker"], steps["gating"])})
    models = {g for _, _, g in keys}
    for uav, tracker, gating in keys:
        name = f"{uav}_{tracker}" + (f"_{gating}" if len(models) > 1 else "")
        rows = np.flatnonzero((steps["uav"] == uav) & (steps["tracker"].astype(str) == tracker)
                              & (steps["gating"].astype(str) == gating))
        h = altitude.get(uav, 0.0)
        xyz = np.column_stack([steps["uav_x"][rows], steps["uav_y"][rows], np.full(len(rows), h)])
        rec.log(f"world/paths/uav_{name}", rr.LineStrips3D([xyz]), static=True)
        measured = _flag(steps["measured"][rows])
        d = steps["error_m"][rows].astype(float)
        fov = _flag(steps["ideal_fov"][rows]) if "ideal_fov" in steps else None
        los = _flag(steps["line_of_sight"][rows]) if "line_of_sight" in steps else None
        for i, r in enumerate(rows):
            rec.set_time("step", sequence=int(steps["k"][r]))
            rec.set_time("time", duration=float(steps["t_s"][r]))
            rec.log(f"world/uav_{uav}/{tracker}", rr.Points3D([xyz[i]], radii=1.5))
            if measured[i]:
                m = [float(steps["meas_x"][r]), float(steps["meas_y"][r]), TARGET_CENTRE_HEIGHT_M]
                rec.log(f"world/measurements/{name}", rr.Points3D([m], radii=1.0))
            else:
                rec.log(f"world/measurements/{name}", rr.Clear(recursive=False))
            rec.log(f"scalars/{name}/d_m", rr.Scalars(float(d[i])))
            if fov is not None and str(steps["ideal_fov"][r]) != "":
                rec.log(f"scalars/{name}/ideal_fov", rr.Scalars(float(fov[i])))
            if los is not None and str(steps["line_of_sight"][r]) != "":
                rec.log(f"scalars/{name}/line_of_sight", rr.Scalars(float(los[i])))


def _log_targets(rec: "rr.RecordingStream", steps: Dict[str, np.ndarray]) -> None:
    for target in sorted({int(t) for t in steps["target"]}):
        rows = np.flatnonzero(steps["target"] == target)
        _, first = np.unique(steps["k"][rows], return_index=True)
        rows = rows[first]
        xyz = np.column_stack([steps["target_x"][rows], steps["target_y"][rows],
                               np.full(len(rows), TARGET_CENTRE_HEIGHT_M)])
        rec.log(f"world/paths/target_{target}", rr.LineStrips3D([xyz]), static=True)
        for i, r in enumerate(rows):
            rec.set_time("step", sequence=int(steps["k"][r]))
            rec.set_time("time", duration=float(steps["t_s"][r]))
            rec.log(f"world/target/{target}", rr.Points3D([xyz[i]], radii=2.0,
                                                          colors=[230, 60, 40]))


def _log_frames(rec: "rr.RecordingStream", run: Any, steps: Dict[str, np.ndarray]) -> None:
    for f in run.frames:
        cam = f["camera"]
        pose = np.asarray(cam["world_from_camera"], float)
        entity = f"world/uav_{f['uav']}/camera"
        rec.set_time("time", duration=float(f["t_s"]))
        rec.log(entity, rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3]))
        colour = f.get("colour")
        h, w = (colour.shape[0], colour.shape[1]) if colour is not None else (0, 0)
        rec.log(entity, rr.Pinhole(image_from_camera=np.asarray(cam["K"], float),
                                   resolution=[w, h], camera_xyz=rr.ViewCoordinates.RDF))
        if colour is not None:
            rec.log(f"{entity}/image", rr.Image(colour))
        if "centroid_u" in steps:
            _log_detection(rec, entity, f, steps)


def _log_detection(rec: "rr.RecordingStream", entity: str, frame: Dict[str, Any],
                   steps: Dict[str, np.ndarray]) -> None:
    rows = np.flatnonzero((steps["uav"] == frame["uav"])
                          & np.isclose(steps["t_s"].astype(float), float(frame["t_s"])))
    for r in rows[:1]:
        u, v = steps["centroid_u"][r], steps["centroid_v"][r]
        if str(u) not in ("", "nan") and np.isfinite(float(u)):
            rec.log(f"{entity}/image/detection", rr.Points2D([[float(u), float(v)]], radii=4.0))
        else:
            rec.log(f"{entity}/image/detection", rr.Clear(recursive=False))


def log(run: Any, path: "os.PathLike[str] | str", *, application_id: str = "skytrack",
        recording_id: Optional[str] = None) -> os.PathLike:
    """Writes ``run`` (a ``skytrack.Run``) to ``path`` as a rerun recording (``.rrd``); returns
    the path."""
    rec = rr.RecordingStream(application_id,
                             recording_id=recording_id or f"skytrack-seed{run.seed}")
    rec.save(os.fspath(path))
    steps = _columns(run.steps)
    _log_scene(rec, run)
    _log_targets(rec, steps)
    _log_copies(rec, run, steps)
    _log_frames(rec, run, steps)
    rec.flush()
    rec.disconnect()
    return os.fspath(path)
