"""Mutable per-cup state of the reduced model as a view of its kernel row."""

from __future__ import annotations


from cupmech.model.cup.slots import (N_STATE, S_DELTA, S_DP, S_EDGE0, S_EXT, S_EXT_FN, S_EXT_FN0,
    S_EXT_FX0, S_EXT_GAP0, S_EXT_GAP1, S_EXT_M0, S_EXT_VOLUME, S_FN_EDGE0, S_F_NORMAL, S_F_TRIG,
    S_GAP0, S_GAP1, S_SEALED, S_TILT, S_TIPX0, S_VOLUME)


class CupState:
    """Mutable per-cup state of the reduced model: a view of one float64 row (indices ``S_*``).

    ``CupState(volume0)`` owns its row; the impact model passes ``row=`` (a row of its
    ``(n_cups, N_STATE)`` array) so that its kernel and the Python side share the state. The
    attributes read as Python floats, bools and lists (copies: assign whole values)."""

    __slots__ = ("s",)

    def __init__(self, volume0: float, row=None):
        import numpy as np

        self.s = np.zeros(N_STATE) if row is None else row
        self.s[:] = 0.0
        self.s[S_VOLUME] = volume0
        self.s[S_GAP0] = self.s[S_GAP1] = 1.0

    def _get(i):
        return property(lambda self: float(self.s[i]))

    def _getset(i):
        def setter(self, v):
            self.s[i] = v
        return property(lambda self: float(self.s[i]), setter)

    def _flag(i):
        return property(lambda self: bool(self.s[i]))

    def _pair(i, kind=float):
        return property(lambda self: [kind(self.s[i]), kind(self.s[i + 1])])

    volume = _get(S_VOLUME)
    f_trigger = _get(S_F_TRIG)
    delta = _get(S_DELTA)
    f_normal = _get(S_F_NORMAL)
    tilt = _get(S_TILT)
    sealed = _flag(S_SEALED)
    #: chamber vacuum p_a - p_c >= 0 [Pa] loading the lips (set by the impact model each step)
    dp = _getset(S_DP)
    #: heights [m] of the two lip edges' faces above the surface (+, -) (0 on the surface)
    gap_edge = _pair(S_GAP0)
    #: edge on the surface (within the roughness gap) (+, -)
    edge_in = _pair(S_EDGE0, bool)
    #: normal force of each lip edge (+, -) at the last evaluation [N]
    fn_edge = _pair(S_FN_EDGE0)
    #: tip positions [m] (+, -)
    tip_x = _pair(S_TIPX0)
    del _get, _getset, _flag, _pair

    def set_lip_readout(self, gap_pos, gap_neg, volume, force, sides=()):
        """Lips modelled elsewhere (the full model's ANCF lips): their edge gaps [m], chamber
        volume [m^3] and normal force [N] for the next evaluation (``None``: no lips built);
        ``sides``: per side (+, -) the normal force [N], the contact resultant's x-force [N] and
        its moment about the surface frame's origin [N m] (read-outs for the history)."""
        s = self.s
        if gap_pos is None:
            s[S_EXT] = 0.0
            return
        s[S_EXT], s[S_EXT_GAP0], s[S_EXT_GAP1], s[S_EXT_VOLUME], s[S_EXT_FN] = 1.0, gap_pos, gap_neg, volume, force
        for m, (fn, fx, m0) in enumerate(sides):
            s[S_EXT_FN0 + 3 * m], s[S_EXT_FX0 + 3 * m], s[S_EXT_M0 + 3 * m] = fn, fx, m0
