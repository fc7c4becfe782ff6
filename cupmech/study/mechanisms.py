"""The paper's explanations of its failures, tallied on the simulated campaign (l. 525-531).

The paper names five mechanisms: a fixed (Conv) cup bent by friction when ``n_c . nu < 0``
(Fig. `compareandfailurepics` b1-b4), while the MD wheel rolls so that a cup with
``n_c . nu >= 0`` takes the load; the airframe hitting the surface past the MD limit (Fig. c);
no activation when the approach is too slow; a bounce when it is too fast; a peel by the
downward momentum below the rectangle's lower ΔV_Ys edge. Each is a statement about which
impact states fail and how, so each is checked on the campaign's touched flights against the
mode the impact model gave (``mode``: the mechanics, :mod:`cupmech.simulate.outcome`), the
impact state at contact and the gripper's campaign rectangle.

For a cup along -Z_q moving at ``dv_ys`` along Y_s, ``n_c . nu = dv_ys sin(phi - phi_s) =
dv_ys sin(phi_e)`` (cupmech's sign): negative for an under-rotated quadrotor with dv_ys > 0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["MechanismCheck", "check_mechanisms", "mechanisms_markdown", "n_dot_nu_sign"]


def n_dot_nu_sign(dv_ys, phi_e):
    """Sign of ``n_c . nu`` of a fixed cup along -Z_q: ``sign(dv_ys sin phi_e)`` (arrays)."""
    import numpy as np

    return np.sign(np.asarray(dv_ys, dtype=float) * np.sin(np.asarray(phi_e, dtype=float)))


@dataclass(frozen=True)
class MechanismCheck:
    """One of the paper's explanations against the campaign.

    Attributes
    ----------
    mechanism : str
        Short name (``fixed_cup_friction``, ``wheel_rolls``, ``airframe_collision``,
        ``no_activation_slow``, ``bounce_fast``, ``peel_low_dv_ys``).
    paper : str
        The paper's claim.
    gripper : str
    n : int
        Flights the claim is about (the denominator of ``share``).
    count : int
        Of those, the flights that behave as the paper says.
    share : float or None
        ``count / n``.
    detail : str
        What was counted, with the numbers it rests on.
    """

    mechanism: str
    paper: str
    gripper: str
    n: int
    count: int
    share: float | None
    detail: str

    def to_dict(self) -> dict:
        return asdict(self)


def _modes(series) -> dict:
    return {str(k): int(v) for k, v in series.value_counts().items()}


def _rate(mask, ok):
    n = int(mask.sum())
    return n, int((mask & ok).sum()), (float((mask & ok).sum()) / n if n else None)


def _friction_checks(sub, g):
    """Success by the sign of n_c . nu: the fixed cup fails when it is negative, the wheel does not."""
    import numpy as np

    sgn = n_dot_nu_sign(sub["dv_ys"], sub["phi_e"])
    ok = (sub["outcome"] == "success").to_numpy()
    neg, pos = sgn < 0, sgn >= 0
    n1, k1, r1 = _rate(neg, ok)
    n0, k0, r0 = _rate(pos, ok)
    detail = (f"success {k1}/{n1} with n_c.nu < 0 against {k0}/{n0} with n_c.nu >= 0; "
              f"failure modes with n_c.nu < 0: {_modes(sub['mode'][neg & ~ok])}")
    if g == "Conv":
        return MechanismCheck("fixed_cup_friction", "a fixed cup fails when n_c.nu < 0 (friction bends it)", g,
                              n1, n1 - k1, (n1 - k1) / n1 if n1 else None, detail)
    return MechanismCheck("wheel_rolls", "the wheel perches whatever the sign of n_c.nu", g, n1, k1, r1,
                          detail + f"; slider angle (median) {np.nanmedian(sub['impact_slider_angle_max_deg']) if 'impact_slider_angle_max_deg' in sub else float('nan'):.1f} deg")


def _velocity_checks(sub, g, rect):
    """Slow approaches fail by no activation, fast ones by a bounce, low dv_ys ones by a peel."""
    fail = (sub["outcome"] != "success").to_numpy()
    mode = sub["mode"].to_numpy()
    dvz, dvy = sub["dv_zs"].to_numpy(dtype=float), sub["dv_ys"].to_numpy(dtype=float)
    out = []
    for name, paper, m, side in (
            ("no_activation_slow", "too slow an approach does not open the trigger", "no_activation", "dv_zs_max"),
            ("bounce_fast", "too fast an approach bounces off", "bounce", "dv_zs_min"),
            ("peel_low_dv_ys", "below the lower dV_Ys edge the cup is peeled off", "peel", "dv_ys_min")):
        sel = fail & (mode == m)
        if rect is None:
            out.append(MechanismCheck(name, paper, g, int(sel.sum()), 0, None, "no campaign rectangle"))
            continue
        edge = rect[side]
        beyond = {"dv_zs_max": dvz > edge, "dv_zs_min": dvz < edge, "dv_ys_min": dvy < edge}[side]
        n, k, r = _rate(sel, beyond)
        out.append(MechanismCheck(name, paper, g, n, k, r, f"{k} of {n} {m} failures lie beyond the rectangle's "
                                  f"{side} = {edge:+.2f} m/s"))
    return out


def _collision_check(sub, g, window):
    sel = (sub["mode"] == "collision").to_numpy() & (sub["outcome"] != "success").to_numpy()
    pe = sub["phi_e"].to_numpy(dtype=float)
    if window is None:
        return MechanismCheck("airframe_collision", "past the MD limit the airframe hits the surface", g,
                              int(sel.sum()), 0, None, "no pooled window")
    beyond = pe < window[0]
    n, k, r = _rate(sel, beyond)
    lo = math.degrees(window[0])
    a = ((pe < window[0]) & (sub["outcome"] != "success").to_numpy())
    return MechanismCheck("airframe_collision", "past the MD limit the airframe hits the surface", g, n, k, r,
                          f"{k} of {n} collisions lie below the pooled window's failure edge {lo:+.1f} deg; of the "
                          f"{int(a.sum())} failures below it, modes {_modes(sub['mode'][a])}")


def check_mechanisms(impacts, rectangles: dict, windows: dict) -> tuple[MechanismCheck, ...]:
    """Every explanation of the paper against the touched flights (:func:`classify_impacts` rows).

    Parameters
    ----------
    impacts : pandas.DataFrame
        Touched flights with ``gripper``, ``outcome``, ``mode``, ``dv_ys``, ``dv_zs``, ``phi_e`` [rad].
    rectangles : dict
        ``{gripper: rectangle dict or None}`` (``dv_zs_min``, ``dv_zs_max``, ``dv_ys_min`` ...).
    windows : dict
        ``{gripper: (lower, upper) [rad] or None}``: the pooled windows (cupmech sign).
    """
    out = []
    imp = impacts[impacts["outcome"] != "diverged"]
    for g in dict.fromkeys(imp["gripper"]):
        sub = imp[imp["gripper"] == g]
        out.append(_friction_checks(sub, g))
        if g == "MD":
            out.append(_collision_check(sub, g, windows.get(g)))
        out += _velocity_checks(sub, g, rectangles.get(g))
    return tuple(out)


def mechanisms_markdown(checks, level: int = 3) -> list[str]:
    """A table of :func:`check_mechanisms` rows."""
    h = "#" * level
    L = [f"{h} The paper's failure mechanisms in the simulated flights", "",
         "Each row counts the flights a claim of the paper (l. 525–531) is about and how many behave as it says; "
         "`mode` is the mechanism the impact model found (n_c·ν = ΔV_Ys sin φ_e, cupmech's sign).", "",
         "| gripper | paper | flights | as the paper says | detail |", "|---|---|---|---|---|"]
    for c in checks:
        share = "–" if c.share is None else f"{c.count} ({100 * c.share:.0f} %)"
        L.append(f"| {c.gripper} | {c.paper} | {c.n} | {share} | {c.detail} |")
    return L + [""]
