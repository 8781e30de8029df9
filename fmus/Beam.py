"""FMU entry script: the paper's elastic beam over two supports (cvfmu.mechanisms.beam)."""
from pythonfmu.default_experiment import DefaultExperiment

from cvfmu.slave import MechanismSlave


class Beam(MechanismSlave):
    mechanism = "beam"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.2, step_size=0.001)
