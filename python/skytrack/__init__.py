"""skytrack: camera-equipped UAVs tracking ground vehicles through a city, in Python.

Scenarios and runs are values::

    import skytrack
    scenario = skytrack.Scenario.default().set("uavs[0].altitude_m", 70)
    run = skytrack.run(scenario, seed=1, trackers=["lqr", "kf", MyTracker()])
    run.steps          # steps.csv as a DataFrame
    run.summary        # summary.json as a dict

Studies run on Rust threads (``skytrack.study``); ``skytrack.Sim`` steps the loop one control
period at a time. Errors are the classes of :mod:`skytrack.errors`.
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
