"""taskc: a declarative task compiler for robot manipulation."""

__version__ = "0.1.0"
