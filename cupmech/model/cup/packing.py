"""A reduced cup's constants as the kernels' float64 arrays (slots of
:mod:`cupmech.model.cup.slots`), and their cache for the Python entry points."""

from __future__ import annotations

from typing import TYPE_CHECKING

from cupmech.model.cup.slots import (_C_ALPHA0, _C_B_MAX, _C_B_MIN, _C_COS_A0, _C_C_LIP, _C_C_RIM,
    _C_C_STOP, _C_C_TRIG, _C_EQ_HC, _C_EQ_K, _C_EQ_RH, _C_EQ_RS, _C_EQ_R_, _C_EQ_r, _C_HAS_TDP,
    _C_H_L, _C_K_B, _C_K_H, _C_K_RIM, _C_K_STOP, _C_K_TRIG, _C_L, _C_LB_B0, _C_LB_DB, _C_LB_N,
    _C_LB_ROW, _C_MOUTH, _C_P_CENTRE, _C_R0, _C_RECESS, _C_RHO, _C_R_TIP, _C_SIN_A0, _C_STOP_D,
    _C_SW_NN, _C_SW_NU, _C_SW_UN, _C_SW_UU, _C_SW_W, _C_SW_Z, _C_TIP_OFF, _C_T_LIP,
    _C_VOL_SECTION, _C_V_DEAD, _C_W_P, _N_C)

if TYPE_CHECKING:
    from cupmech.model.cup.constants import CupConstants


def pack_constants(c: CupConstants):
    """``(cst, tab_d, tab_p)``: the constants of ``c`` as the kernels' float64 arrays.

    ``tab_d`` is ``(3, n)``: depth [m], force [N], pressure length [m] (with the seal-first
    table ``(3 + n_b, n)``: row ``3 + i`` the pressure length at the angle ``tab_la[i]``);
    ``tab_p`` is ``(2, m)``: vacuum [Pa], free reach [m] (``m`` = 0 without the reach table; at
    least one column is kept so that the arrays are never empty)."""
    import numpy as np

    r_h, r_s, k, R, r, h_c = c.eq1
    v = [0.0] * _N_C
    v[_C_R_TIP], v[_C_R0], v[_C_H_L], v[_C_ALPHA0], v[_C_L], v[_C_RHO] = c.R_tip, c.r0, c.h_l, c.alpha0, c.L, c.rho
    v[_C_K_B], v[_C_K_H], v[_C_SIN_A0], v[_C_COS_A0] = c.K_b, c.K_h, c.sin_a0, c.cos_a0
    v[_C_B_MIN], v[_C_B_MAX], v[_C_TIP_OFF], v[_C_RECESS] = c.b_min, c.b_max, c.tip_offset, c.recess
    v[_C_T_LIP], v[_C_V_DEAD], v[_C_W_P], v[_C_C_LIP] = c.t_lip, c.v_dead, c.w_p, c.c_lip
    v[_C_K_RIM], v[_C_C_RIM], v[_C_K_STOP], v[_C_C_STOP], v[_C_STOP_D] = c.k_rim, c.c_rim, c.k_stop, c.c_stop, c.stop_depth
    v[_C_K_TRIG], v[_C_C_TRIG] = c.k_trigger, c.c_trigger
    v[_C_EQ_RH], v[_C_EQ_RS], v[_C_EQ_K], v[_C_EQ_R_], v[_C_EQ_r], v[_C_EQ_HC] = r_h, r_s, k, R, r, h_c
    v[_C_MOUTH] = c.mouth_area
    v[_C_HAS_TDP] = 1.0 if c.tab_dp else 0.0
    v[_C_VOL_SECTION] = 1.0 if c.vol_section else 0.0
    v[_C_P_CENTRE] = c.p_centre
    if c.sw_c:
        v[_C_SW_W], v[_C_SW_Z] = c.sw_omega, c.sw_zeta
        v[_C_SW_UU], v[_C_SW_UN], v[_C_SW_NU], v[_C_SW_NN] = c.sw_c
    td = np.array([c.tab_d, c.tab_n, c.tab_l], dtype=np.float64)
    if c.tab_la:
        # rows of tab_d from _C_LB_ROW: the pressure length [m] over the depths at the lip
        # angles b0 + i db
        v[_C_LB_ROW], v[_C_LB_N], v[_C_LB_B0] = float(td.shape[0]), float(len(c.tab_la)), c.tab_la[0]
        v[_C_LB_DB] = (c.tab_la[-1] - c.tab_la[0]) / (len(c.tab_la) - 1)
        td = np.vstack([td, np.array(c.tab_lr, dtype=np.float64)])
    tp = np.array([c.tab_dp, c.tab_e], dtype=np.float64) if c.tab_dp else np.zeros((2, 1))
    return np.array(v, dtype=np.float64), td, tp


_PACKED: dict = {}


def _packed(c: CupConstants):
    """:func:`pack_constants` cached per constants object (the Python entry points)."""
    key = id(c)
    hit = _PACKED.get(key)
    if hit is None or hit[0] is not c:
        if len(_PACKED) > 64:
            _PACKED.clear()
        hit = _PACKED[key] = (c, pack_constants(c))
    return hit[1]
