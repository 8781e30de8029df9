"""cvfmu: constrained mechanisms as FMI co-simulation units that stay on their constraints."""
from .api import Simulation, SimulationResult, simulate
from .engine.integrators import INTEGRATORS
from .engine.methods import METHODS
from .engine.simulation import Options
from .errors import CvfmuError, ParameterError, ScenarioError, StepFailure
from .mechanisms import MECHANISMS

__all__ = ["simulate", "Simulation", "Options", "SimulationResult", "MECHANISMS", "METHODS",
           "INTEGRATORS", "CvfmuError", "ParameterError", "ScenarioError", "StepFailure",
           "__version__"]
from .version import __version__
