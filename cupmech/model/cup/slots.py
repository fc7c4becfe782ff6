"""Slot indices of the reduced cup's kernel arrays.

The per-step kernels take a cup's constants as one float64 array (indices ``_C_*``, written by
:func:`cupmech.model.cup.packing.pack_constants`), a cup's mutable state as one float64 row
(``S_*``), the bodies of an impact step as rows (``B_*``), the cup mounts as rows (``G_*``) and
the step's parameters as one vector (``P_*``). Module-level integers are compile-time constants
for Numba, so every kernel module reads them from here.
"""

#: slots of the packed constants, in order (each name one float64; flags are 0.0 / 1.0): the
#: lip's geometry and PRB stiffnesses, the holder rim and end stop, the trigger (Eq. 1), the
#: mouth, the table and volume switches, the free lip's swing mode, the vacuum share's centre,
#: and the seal-first rows of the depth table
(_C_R_TIP, _C_R0, _C_H_L, _C_ALPHA0, _C_L, _C_RHO, _C_K_B, _C_K_H,
 _C_SIN_A0, _C_COS_A0, _C_B_MIN, _C_B_MAX, _C_TIP_OFF, _C_RECESS, _C_T_LIP, _C_V_DEAD,
 _C_W_P, _C_C_LIP, _C_K_RIM, _C_C_RIM, _C_K_STOP, _C_C_STOP, _C_STOP_D,
 _C_K_TRIG, _C_C_TRIG, _C_EQ_RH, _C_EQ_RS, _C_EQ_K, _C_EQ_R_, _C_EQ_r, _C_EQ_HC,
 _C_MOUTH, _C_HAS_TDP, _C_VOL_SECTION,
 _C_SW_W, _C_SW_Z, _C_SW_UU, _C_SW_UN, _C_SW_NU, _C_SW_NN,
 _C_P_CENTRE,
 _C_LB_ROW, _C_LB_N, _C_LB_B0, _C_LB_DB, _N_C) = range(46)

#: indices of a cup's state row (float64; flags are 0.0 / 1.0): friction anchors and flags of
#: the two lip tips, the trigger tip and the two holder rims; chamber volume; edge gaps; edge
#: flags; seal; trigger force and gap; normal force; tilt; tip positions; vacuum; edge forces;
#: the ANCF lip read-out of the full model (flag, gaps, volume, force); the mouth centre; the
#: compression of the lip along the axis (rest face to surface, the volume table's depth)
S_LIP_A0, S_LIP_ON0, S_LIP_A1, S_LIP_ON1, S_TRIG_A, S_TRIG_ON = 0, 1, 2, 3, 4, 5
S_RIM_A0, S_RIM_ON0, S_RIM_A1, S_RIM_ON1, S_VOLUME, S_GAP0, S_GAP1 = 6, 7, 8, 9, 10, 11, 12
S_EDGE0, S_EDGE1, S_SEALED, S_F_TRIG, S_DELTA, S_F_NORMAL, S_TILT = 13, 14, 15, 16, 17, 18, 19
S_TIPX0, S_TIPX1, S_DP, S_FN_EDGE0, S_FN_EDGE1 = 20, 21, 22, 23, 24
S_EXT, S_EXT_GAP0, S_EXT_GAP1, S_EXT_VOLUME, S_EXT_FN, S_CX, S_CY = 25, 26, 27, 28, 29, 30, 31
S_DEPTH = 32
#: the swing mode: the holder's last velocity (3), its start flag, and per edge (4 each) the tip
#: deviation (u_s, n) and its rate
S_SW_V, S_SW_INIT, S_SW_E0, S_SW_E1 = 33, 36, 37, 41
#: per edge: where its normal force acts along the surface [m] (the edge, or inside it by the
#: vacuum share's inset)
S_XA0, S_XA1 = 45, 46
#: the full model's ANCF lips, per side (+, -): normal force [N], and the contact resultant's
#: x-force [N] and moment about the surface frame's origin [N m] (read-outs for the history)
S_EXT_FN0, S_EXT_FX0, S_EXT_M0, S_EXT_FN1, S_EXT_FX1, S_EXT_M1 = 47, 48, 49, 50, 51, 52
N_STATE = 53

#: columns of a body row of :func:`cupmech.model.cup.step.cups_step` (float64): ODE2 index and
#: reference coordinates, then the state of the step (position, angle, velocities), the loads it
#: accumulates and (cos, sin) of the angle
B_I0, B_RX, B_RY, B_RTH, B_X, B_Y, B_TH, B_VX, B_VY, B_OM, B_FX, B_FY, B_M, B_C, B_S, N_BODY = range(16)
#: columns of a cup mount row: carrying body, mouth centre and cup direction in the body frame
G_BODY, G_CX, G_CY, G_NX, G_NY = range(5)
#: entries of the parameter vector of :func:`cupmech.model.cup.step.cups_step`
(P_MU, P_ROUGH, P_KT, P_CN, P_H, P_REACH, P_REACH_VAC, P_REST_V, P_WITH_LIPS, P_K_AIR, P_C_AIR,
 P_OUT_REACH, P_LAG, N_PARAM) = range(14)
