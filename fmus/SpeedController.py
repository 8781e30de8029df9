"""FMU entry script: a PI speed controller (cvfmu.partners.speed_controller)."""
from pythonfmu.default_experiment import DefaultExperiment

from cvfmu.slave import PartnerSlave


class SpeedController(PartnerSlave):
    partner = "speed_controller"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)
