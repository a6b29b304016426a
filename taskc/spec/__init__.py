"""The spec language: typed models, loading with positions, validation."""

from taskc.spec.loader import SpecDocument, load_spec
from taskc.spec.models import Spec

__all__ = ["Spec", "SpecDocument", "load_spec"]
