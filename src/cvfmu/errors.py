"""Exceptions of cvfmu: each message names the item, the value and what is allowed."""


class CvfmuError(Exception):
    """Base class of every error cvfmu raises on purpose."""


class ParameterError(CvfmuError, ValueError):
    """A parameter, start value, option or input is out of its allowed range.

    Made from one message or a list of them (:attr:`problems`, one line each), so a check
    of many values can report every problem at once.
    """

    def __init__(self, problems):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))


class StepFailure(CvfmuError, RuntimeError):
    """An integration step could not be completed; the state is left as it was."""


class ScenarioError(CvfmuError, ValueError):
    """A scenario file has one or more problems; the message lists each one."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))
