"""Tables and cameras as Python users want them: a pandas DataFrame where pandas is installed
(else a dict of numpy columns), and cameras with numpy matrices."""

import csv
import io

import numpy as np


def table_from_csv(text):
    """The CSV ``text`` as a DataFrame read exactly as ``pandas.read_csv`` reads the file; without
    pandas, a dict of column name to numpy array (float where every value is a number or empty,
    else str)."""
    try:
        import pandas as pd
    except ImportError:
        return _columns(text)
    return pd.read_csv(io.StringIO(text))


def _columns(text):
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    out = {}
    for i, name in enumerate(header):
        values = [r[i] if i < len(r) else "" for r in body]
        try:
            out[name] = np.array([float(v) if v != "" else np.nan for v in values])
        except ValueError:
            out[name] = np.array(values, dtype=object)
    return out


def camera_arrays(camera):
    """A camera dict with ``K`` (3×3), ``distortion`` (4,) and ``world_from_camera`` (4×4) as
    numpy arrays."""
    for key in ("K", "distortion", "world_from_camera"):
        camera[key] = np.asarray(camera[key], dtype=float)
    return camera
