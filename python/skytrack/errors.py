"""The exceptions skytrack raises, one family under :class:`SkytrackError`.

Each message is the command line's: the error and its causes on one line, located where the
value came from (``file:line:column``, the key path, the ``Scenario.set`` call). An exception
raised by your tracker or detector is the new exception's ``__cause__``, with its traceback.
"""


class SkytrackError(Exception):
    """Every error skytrack raises."""


class ScenarioError(SkytrackError, ValueError):
    """A bad scenario, study spec, key path or value: a file that is missing or does not
    parse, an unknown key, a value of the wrong kind or out of range, an unknown tracker."""


class RunError(SkytrackError, RuntimeError):
    """A run that could not go on: a target off the ground, a renderer that failed, a finished
    sim stepped, the budget exceeded."""


class TrackerError(RunError):
    """A tracker or detector failed: it raised (the exception is ``__cause__``), returned
    something that is not an acceleration or a detection, or commanded a non-finite one."""


class StudyError(SkytrackError, RuntimeError):
    """A study that could not go on: its folder holds another study, a journal could not be
    written."""


class ActionError(SkytrackError, ValueError):
    """An action, copy or UAV index of the wrong shape, type or range given to a ``Sim``."""


__all__ = [
    "SkytrackError",
    "ScenarioError",
    "RunError",
    "TrackerError",
    "StudyError",
    "ActionError",
]
