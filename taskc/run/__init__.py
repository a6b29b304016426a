"""The runtime: a compiled bundle executed in simulation under a supervisor (``taskc run``)."""

from taskc.run.faults import FaultsDocument, check_faults_against, load_faults
from taskc.run.report import FailureCause, RunReport, read_report, write_report

#: Exported on first use: they import PyBullet and OpenCV, which commands that only read
#: faults files or reports do not need.
_SIM = ("JointCommand", "JointMeasurement", "SimSettings", "Simulation", "SimulationBlowUp",
        "SimulationError")
_VISION = ("OracleVision", "RenderedVision", "TagObservation", "VisionNoise")
_LAZY = {**dict.fromkeys(_SIM, "taskc.run.sim"), **dict.fromkeys(_VISION, "taskc.run.vision")}

__all__ = ["FailureCause", "FaultsDocument", "JointCommand", "JointMeasurement", "OracleVision",
           "RenderedVision", "RunReport", "SimSettings", "Simulation", "SimulationBlowUp",
           "SimulationError", "TagObservation", "VisionNoise", "check_faults_against",
           "load_faults", "read_report", "write_report"]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'taskc.run' has no attribute {name!r}")
