"""FMU entry script: a lane-change driver for the tricycle (cvfmu.partners.path_driver)."""
from pythonfmu.default_experiment import DefaultExperiment

from cvfmu.slave import PartnerSlave


class PathDriver(PartnerSlave):
    partner = "path_driver"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)
