"""The runtime: a compiled bundle executed in simulation under a supervisor (``taskc run``)."""

from taskc.run.faults import FaultsDocument, check_faults_against, load_faults
from taskc.run.report import FailureCause, RunReport, read_report, write_report

__all__ = ["FailureCause", "FaultsDocument", "RunReport", "check_faults_against", "load_faults",
           "read_report", "write_report"]
