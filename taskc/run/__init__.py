"""The runtime: a compiled bundle executed in simulation under a supervisor (``taskc run``)."""

from taskc.run.faults import FaultsDocument, check_faults_against, load_faults
from taskc.run.report import FailureCause, RunReport, read_report, write_report

#: Exported on first use: they import PyBullet and OpenCV, which commands that only read
#: faults files or reports do not need.
_LAZY = {
    "JointCommand": "taskc.run.sim", "JointMeasurement": "taskc.run.sim", "SimSettings": "taskc.run.sim",
    "Simulation": "taskc.run.sim", "SimulationBlowUp": "taskc.run.sim", "SimulationError": "taskc.run.sim",
    "OracleVision": "taskc.run.vision", "RenderedVision": "taskc.run.vision",
    "TagObservation": "taskc.run.vision", "VisionNoise": "taskc.run.vision",
}

__all__ = ["FailureCause", "FaultsDocument", "RunReport", "check_faults_against", "load_faults",
           "read_report", "write_report", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'taskc.run' has no attribute {name!r}")
