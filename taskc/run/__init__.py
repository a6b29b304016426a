"""The runtime: a compiled bundle executed in simulation under a supervisor (``taskc run``)."""

from taskc.run.faults import FaultsDocument, check_faults_against, load_faults

__all__ = ["FaultsDocument", "check_faults_against", "load_faults"]
