"""skytrack: camera-equipped UAVs tracking ground vehicles through a city, in Python.

Scenarios and runs are values::

    import skytrack
    scenario = skytrack.Scenario.default().set("uavs[0].altitude_m", 70)
    run = skytrack.run(scenario, seed=1, trackers=["lqr", "kf", MyTracker()])
    run.steps          # steps.csv as a DataFrame
    run.summary        # summary.json as a dict

Studies run on Rust threads (``skytrack.study``); ``skytrack.Sim`` steps the loop one control
period at a time. Errors are the classes of :mod:`skytrack.errors`.

With gymnasium installed, importing skytrack registers ``skytrack/Track-v0``
(:class:`skytrack.envs.TrackEnv`); :mod:`skytrack.vector` has the Rust-vectorised
``TrackVectorEnv``, :class:`skytrack.envs.TeamEnv` is the PettingZoo team, and
:mod:`skytrack.rerun` replays a run in the rerun viewer.
"""

from . import errors
from ._native import Measurement, Run, Scenario, Sim, Study, __version__, run, study
from .errors import (
    ActionError,
    RunError,
    ScenarioError,
    SkytrackError,
    StudyError,
    TrackerError,
)

__all__ = [
    "Scenario",
    "Run",
    "Sim",
    "Study",
    "Measurement",
    "run",
    "study",
    "errors",
    "SkytrackError",
    "ScenarioError",
    "RunError",
    "TrackerError",
    "StudyError",
    "ActionError",
    "__version__",
]


def _register() -> None:
    """Registers ``skytrack/Track-v0`` with gymnasium, if gymnasium is installed."""
    try:
        import gymnasium
    except ImportError:
        return
    if "skytrack/Track-v0" not in gymnasium.registry:
        gymnasium.register(id="skytrack/Track-v0", entry_point="skytrack.envs:TrackEnv",
                           disable_env_checker=False)


_register()
