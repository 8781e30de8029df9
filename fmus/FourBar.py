"""FMU entry script: the paper's four-bar linkage (cvfmu.mechanisms.fourbar)."""
from pythonfmu.default_experiment import DefaultExperiment

from cvfmu.slave import MechanismSlave


class FourBar(MechanismSlave):
    mechanism = "fourbar"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=100.0, step_size=0.1)
