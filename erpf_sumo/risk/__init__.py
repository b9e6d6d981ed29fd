"""Risk model: RPF, history evolution factor, TTC/TWH risk ellipses, adaptive EF.

Pure numpy, vectorised over horizon x obstacles. A controller builds one
:class:`RiskModel`, calls :meth:`RiskModel.snapshot` once per control step and
:meth:`RiskModel.evaluate` once per planning pass. Formulas: ``docs/risk.md``.
"""

from __future__ import annotations

from erpf_sumo.risk.history import DistanceHistory
from erpf_sumo.risk.model import RiskEval, RiskModel, RiskSnapshot
from erpf_sumo.risk.params import RiskParams

__all__ = ["DistanceHistory", "RiskEval", "RiskModel", "RiskParams", "RiskSnapshot"]
