"""The pursuit simulator (``spec/model.md`` section 7).

- :mod:`allocopt.sim.kinematics`: headings, forces and capture as pure array functions;
- :mod:`allocopt.sim.simulator`: :class:`PursuitSimulator` (state, step, re-allocation,
  stimuli) and :func:`simulate`;
- :mod:`allocopt.sim.result`: :class:`PursuitResult` and the per-step :class:`Trajectory`.
"""

from .result import PursuitResult, Trajectory
from .simulator import EXTRA_OPTIONS, PursuitSimulator, simulate

__all__ = ["EXTRA_OPTIONS", "PursuitResult", "PursuitSimulator", "Trajectory", "simulate"]
