"""Type stubs of skytrack's native module (re-exported by ``skytrack``)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Mapping, Optional, Protocol, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike]
FloatArray = npt.NDArray[np.float64]


class Measurement:
    """A measurement as a tracker sees it."""

    @property
    def position(self) -> FloatArray:
        """The measured planar position of the target (m, east and north), shape (2,)."""
    @property
    def covariance(self) -> FloatArray:
        """Its covariance (m²), shape (2, 2)."""


class Tracker(Protocol):
    """What a Python tracker provides (``reset``, ``name`` and ``target_estimate`` optional)."""

    def step(self, t_s: float, uav_state: FloatArray,
             measurement: Optional[Measurement]) -> Sequence[float]:
        """u_k (m/s², east and north) from t_k, x_k = [p, v] and the measurement (None in a
        gap), before the UAV model's saturation."""


Detector = Callable[[npt.NDArray[np.uint8], Dict[str, Any]],
                    Optional[Sequence[float]]]
TrackerSpec = Union[str, Tracker]


class Scenario:
    """A scenario (or the analytic loop) with its overrides, validated."""

    @staticmethod
    def load(path: _Path, overrides: Optional[Mapping[str, Any]] = None) -> "Scenario":
        """A scenario file (TOML); its scene path is relative to the file."""
    @staticmethod
    def default(overrides: Optional[Mapping[str, Any]] = None) -> "Scenario":
        """The embedded default scenario."""
    @staticmethod
    def from_toml(text: str, overrides: Optional[Mapping[str, Any]] = None,
                  base_dir: Optional[_Path] = None, name: Optional[str] = None) -> "Scenario":
        """A scenario from TOML text; ``base_dir`` resolves a relative scene path."""
    @staticmethod
    def analytic(path: Optional[_Path] = None, overrides: Optional[Mapping[str, Any]] = None,
                 **options: Any) -> "Scenario":
        """The analytic loop (Table 3.1 defaults, or a spec file), every keyword an override."""
    def set(self, key: str, value: Any) -> "Scenario":
        """Sets a key path (as ``--set`` writes it), checked at once; edits in place."""
    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scenario":
        """A copy with the overrides applied."""
    def to_dict(self) -> Dict[str, Any]:
        """The resolved input with every default, as ``summary.json`` echoes it."""
    def footprints(self) -> List[Dict[str, Any]]:
        """The GeoJSON buildings in the scene's frame: ``outer`` (N, 2), ``holes``, ``height_m``."""
    def segments_blocked(self, starts: "np.ndarray", ends: "np.ndarray") -> "np.ndarray":
        """Whether a building blocks each segment (rows of (N, 3) arrays), as line of sight tests it."""
    @property
    def overrides(self) -> List[Tuple[str, str]]: ...
    @property
    def kind(self) -> str:
        """``"scenario"`` or ``"analytic"``."""
    @property
    def seed(self) -> int: ...
    @property
    def ts_s(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def trackers(self) -> List[str]: ...
    @property
    def uavs(self) -> int: ...
    @property
    def measurement_models(self) -> List[str]: ...


class Run:
    """A finished run."""

    @property
    def steps(self) -> Any:
        """``steps.csv`` as a pandas DataFrame (a dict of numpy columns without pandas)."""
    def steps_csv(self) -> str: ...
    @property
    def summary(self) -> Dict[str, Any]:
        """``summary.json`` as a dict."""
    @property
    def frames(self) -> List[Dict[str, Any]]:
        """Saved frames: ``uav``, ``index``, ``t_s``, ``colour``, ``ids`` (frames "ids" or
        "depth"), ``depth`` (frames "depth"), ``camera``."""
    @property
    def copies(self) -> List[Dict[str, Any]]: ...
    def arrays(self, copy: int) -> Dict[str, FloatArray]:
        """A copy's steps at full precision."""
    @property
    def folder(self) -> Optional[PathLike]: ...
    @property
    def seed(self) -> int: ...
    @property
    def buildings(self) -> Dict[str, FloatArray]:
        """The scene's buildings as boxes: ``centre_m`` (N, 3), ``half_size_m`` (N, 3),
        ``yaw_rad`` (N,)."""
    def write(self, dir: _Path) -> List[PathLike]:
        """Writes the run's folder (steps.csv, summary.json, plots, report.html) into ``dir``."""


class Sim:
    """The closed loop, one control period at a time."""

    def __init__(self, scenario: Scenario, seed: Optional[int] = None,
                 trackers: Optional[Sequence[TrackerSpec]] = None,
                 adapter: Optional[str] = None) -> None: ...
    def reset(self) -> Dict[str, Any]: ...
    def step(self, actions: Union[None, npt.ArrayLike, Mapping[int, Any]] = None) -> None: ...
    @property
    def k(self) -> int: ...
    @property
    def t_s(self) -> Optional[float]: ...
    @property
    def steps(self) -> int: ...
    @property
    def ts_s(self) -> float: ...
    @property
    def done(self) -> bool: ...
    @property
    def uavs(self) -> int: ...
    @property
    def copies(self) -> List[Dict[str, Any]]: ...
    def truth(self, target: int = 0) -> Optional[Dict[str, FloatArray]]: ...
    def uav_state(self, copy: int = 0) -> FloatArray: ...
    def measurement(self, copy: int = 0) -> Optional[Measurement]: ...
    def gap_reason(self, copy: int = 0) -> Optional[str]: ...
    def estimate(self, copy: int = 0) -> Optional[FloatArray]: ...
    def observation(self) -> Dict[str, Any]: ...
    def render(self, uav: int = 0, copy: Optional[int] = None,
               depth: bool = False) -> Dict[str, Any]: ...
    def geolocate(self, uav: int, pixel: Sequence[float],
                  copy: Optional[int] = None) -> Optional[Tuple[FloatArray, FloatArray]]: ...
    def record(self) -> Run: ...


class TaskCore:
    """A learning task (behind ``skytrack.envs``): ``reset``/``step`` as gymnasium's, per agent."""

    def __init__(self, scenario: Scenario, agents: Sequence[int] = ..., observation: str = ...,
                 image_size: Tuple[int, int] = ..., reward: str = ..., reward_scale: float = ...,
                 lost_distance_m: Optional[float] = ..., adapter: Optional[str] = ...) -> None: ...
    @property
    def steps(self) -> int: ...
    @property
    def ts_s(self) -> float: ...
    @property
    def agents(self) -> int: ...
    @property
    def has_cameras(self) -> bool: ...
    def max_accel_mps2(self, agent: int) -> Optional[float]: ...
    def max_speed_mps(self, agent: int) -> Optional[float]: ...
    def camera_size(self, agent: int) -> Optional[Tuple[int, int]]: ...
    def reset_one(self, seed: Optional[int] = None) -> Tuple[Dict[str, Any], Dict[str, Any]]: ...
    def reset(self, seed: Optional[int] = None) -> List[Tuple[Dict[str, Any], Dict[str, Any]]]: ...
    def step_one(self, action: npt.ArrayLike) -> Tuple[Dict[str, Any], float, bool, bool,
                                                       Dict[str, Any]]: ...
    def step(self, actions: npt.ArrayLike) -> List[Tuple[Dict[str, Any], float, bool, bool,
                                                         Dict[str, Any]]]: ...
    def render(self, size: Optional[Tuple[int, int]] = None) -> List[npt.NDArray[np.uint8]]: ...


class TaskBatch:
    """n learning tasks stepped together in Rust (behind ``skytrack.vector``)."""

    def __init__(self, n: int, scenario: Scenario, uav: int = ..., observation: str = ...,
                 image_size: Tuple[int, int] = ..., reward: str = ..., reward_scale: float = ...,
                 lost_distance_m: Optional[float] = ..., adapter: Optional[str] = ...,
                 tiled_images: bool = ...) -> None: ...
    @property
    def n(self) -> int: ...
    @property
    def steps(self) -> int: ...
    @property
    def ts_s(self) -> float: ...
    def max_speed_mps(self, agent: int) -> Optional[float]: ...
    def reset(self, seeds: Sequence[Optional[int]]) -> Tuple[Dict[str, Any], Dict[str, Any]]: ...
    def step(self, actions: npt.ArrayLike) -> Tuple[Dict[str, Any], Any, Any, Any,
                                                    Dict[str, Any]]: ...


class Study:
    """A finished study."""

    @property
    def runs(self) -> Any:
        """``runs.csv`` as a pandas DataFrame (a dict of numpy columns without pandas)."""
    @property
    def stats(self) -> Dict[str, Any]:
        """``study.json`` as a dict."""
    @property
    def folder(self) -> PathLike: ...
    @property
    def files(self) -> List[PathLike]: ...


def run(scenario: Scenario, seed: Optional[int] = None,
        trackers: Optional[Sequence[TrackerSpec]] = None, frames: Optional[str] = None,
        frame_rate_hz: Optional[float] = None, out: Optional[_Path] = None,
        detector: Optional[Detector] = None, adapter: Optional[str] = None) -> Run:
    """Runs the scenario once, as ``skytrack run`` would."""


def study(spec: Union[_Path, Mapping[str, Any]], out: Optional[_Path] = None,
          jobs: Optional[int] = None, resume: bool = False, shard: Optional[str] = None,
          trackers: Optional[Sequence[Tracker]] = None, adapter: Optional[str] = None,
          progress: bool = True, retry_failed: bool = False) -> Study:
    """Runs a study into its folder, as ``skytrack study`` would."""
