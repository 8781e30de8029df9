"""Exceptions of cvfmu: each message names the item, the value and what is allowed.

One class per layer and kind of problem, all defined here:

* engine: :class:`ParameterError`, a parameter, start value, option or input refused;
  :class:`StepFailure`, a step that could not be completed (an integrator's step; the
  chains' engines use it for a failed communication step too);
* scenes: :class:`ScenarioError`, a scenario file (or its ``[study]`` table) with problems;
* chains: :class:`ChainError`, an ``.ssp`` with problems, a kind of :class:`ScenarioError`
  since ``cvfmu run`` and ``cvfmu validate`` take a chain where they take a scenario file
  and report both alike; :class:`EngineError`, an engine that could not run a chain (not
  installed, no usable communication step, the chain refused).

Three more live beside the code that raises them, each a subclass of one of these or of
:class:`CvfmuError`: ``cvfmu.symbolic.model.ModelError`` (a :class:`ParameterError`),
``cvfmu.native.build.NativeBuildError`` and ``cvfmu.extras.MissingExtra``.

Every one is a :class:`CvfmuError`, which the command line reports as one message and a
non-zero exit code, never a traceback.
"""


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
    """A step could not be completed: an integration step (the state is left as it was) or
    a chain's communication step (the chain's run ends with what it recorded)."""


class ScenarioError(CvfmuError, ValueError):
    """A scenario file has one or more problems; the message lists each one
    (:attr:`problems`, one line each naming the file, the key and the value)."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class ChainError(ScenarioError):
    """An ``.ssp`` chain has one or more problems; each line names the .ssp and the item
    (component, connection or binding)."""


class EngineError(CvfmuError, RuntimeError):
    """An engine could not run a chain (not installed, no usable communication step...)."""
