"""The interface every partner block implements."""
from __future__ import annotations

import math
from typing import Any, ClassVar

from ..errors import ParameterError
from ..engine.model import Signal, validate_parameters


class Partner:
    """A discrete-time block stepped once per communication step."""

    name: ClassVar[str]
    Parameters: ClassVar[type]
    inputs: ClassVar[tuple[Signal, ...]] = ()
    outputs: ClassVar[tuple[Signal, ...]] = ()

    def __init__(self, params: Any = None):
        params = self.Parameters() if params is None else params
        validate_parameters(params)
        self.params = params
        self.input_values = {s.name: s.start for s in self.inputs}
        self.output_values = {s.name: s.start for s in self.outputs}

    def set_input(self, name: str, value: float) -> None:
        if name not in self.input_values:
            raise ParameterError(f"{self.name} has no input {name!r}; inputs: "
                                 f"{', '.join(self.input_values)}")
        if not math.isfinite(value):
            raise ParameterError(f"input `{name}` of {self.name} must be finite, got {value!r}")
        self.input_values[name] = float(value)

    def step(self, h: float) -> None:
        """Advance by h with the inputs held; update :attr:`output_values`."""
        raise NotImplementedError

    def get_state(self) -> dict:
        return {"inputs": dict(self.input_values), "outputs": dict(self.output_values)}

    def set_state(self, state: dict) -> None:
        self.input_values.update(state["inputs"])
        self.output_values.update(state["outputs"])
