"""FMU entry script: the paper's tricycle (cvfmu.mechanisms.tricycle)."""
from pythonfmu.default_experiment import DefaultExperiment

from cvfmu.slave import MechanismSlave


class Tricycle(MechanismSlave):
    mechanism = "tricycle"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0, step_size=1.0)
