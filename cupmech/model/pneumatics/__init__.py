"""Lumped pneumatics of the shared vacuum line: the network (``network.py``), its compiled step
(``kernels.py``) and the coupled single-cup press (``press.py``); the orifice and pump laws are
:mod:`cupmech.physics.pneumatic_laws`.

The reduced impact's pre-step kernel reads the step kernel, its slot indices and tolerances
through this package (``_pn._step_kernel``, ``_pn._P_RT``, ``_pn.ADVANCE_TOL``, ...), so they are
re-exported here with the public names.
"""

from __future__ import annotations

from cupmech.model.pneumatics.kernels import (
    _P_PA, _P_RT, ADVANCE_MAX_ITER, ADVANCE_TOL, ADVANCE_V_MIN, _rebase_chamber, _step_kernel,
)
from cupmech.model.pneumatics.network import PneumaticNetwork
from cupmech.model.pneumatics.press import simulate_cup_press
from cupmech.physics.pneumatic_laws import (
    CRITICAL_RATIO, GAMMA_AIR, R_AIR, orifice_mass_flow, orifice_mass_flow_derivatives,
    pump_volume_flow, trigger_area,
)

__all__ = [
    "R_AIR", "GAMMA_AIR", "CRITICAL_RATIO", "orifice_mass_flow", "orifice_mass_flow_derivatives",
    "pump_volume_flow", "trigger_area", "PneumaticNetwork", "simulate_cup_press",
]
