"""cvfmu: constrained mechanisms as FMI co-simulation units that stay on their constraints."""
from .errors import CvfmuError, ParameterError, ScenarioError, StepFailure
from .mechanisms import MECHANISMS
from .methods import METHODS
from .integrators import INTEGRATORS
from .simulation import Options, Simulation, SimulationResult, simulate

__all__ = ["simulate", "Simulation", "Options", "SimulationResult", "MECHANISMS", "METHODS",
           "INTEGRATORS", "CvfmuError", "ParameterError", "ScenarioError", "StepFailure"]
__version__ = "0.1.0"
