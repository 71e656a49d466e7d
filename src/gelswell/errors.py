"""The exceptions every layer of gelswell raises, at the bottom of the dependency tree.

* :class:`ParameterError` (a ``ValueError``): a value, key or file that cannot be used; its
  message is one sentence, and the CLI turns it into exit status 2.
* :class:`SolverFailure`: a run that could not continue; ``result`` holds what was computed
  up to the failure (also saved to the run's output folder, if any); exit status 3.
* :class:`EquilibriumError`: no equilibrium root was found for the parameters.
"""
from __future__ import annotations


class ParameterError(ValueError):
    """A parameter value, key or file that cannot be used; the message is one sentence."""


class SolverFailure(RuntimeError):
    """A run that could not continue (every solver raises it); ``result`` holds what was
    computed up to the failure (also saved to the run's output folder, if any)."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class EquilibriumError(RuntimeError):
    """No equilibrium root was found (should not happen for physical parameters)."""


class OutputError(ParameterError):
    """An output folder or file that cannot be written (not a folder, not writable, a full
    disk); one sentence, exit status 2 like every bad input."""


class RunInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM during a run (the CLI turns SIGTERM into this); ``signal`` names it."""

    def __init__(self, signal: str = "SIGINT"):
        super().__init__(signal)
        self.signal = signal
