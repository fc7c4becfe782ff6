"""Helpers shared by the impact tests: the MD wheel's turn after the first contact."""

from __future__ import annotations

import math

from cupmech.simulate import simulate_impact


def wheel_tilt_after_contact(*, phi_e_deg, dv_ys, dv_zs, times, mu=None, fidelity="reduced", overrides=None):
    """MD-Gripper impact on a floor (phi_s = 0): ``(tilt0, tilts, result)``, the rear middle
    cup's tilt [rad] (airframe angle + rear slider angle) at the first contact and ``times`` [s]
    after it (nearest recorded step), and the :class:`~cupmech.simulate.ImpactResult`.
    ``mu`` overrides the surface friction coefficient at the contacts (the reduced lip keeps its
    table's law: ``lip_law="table"``); the full model runs with 4 ANCF elements per lip side;
    ``overrides``: more design overrides (e.g. the wheel's)."""
    ov = dict(overrides or {})
    if mu is not None:
        ov["surface_glass:contact.mu"] = mu
    if fidelity == "full":
        ov["model:lip.elements"] = 4
    r = simulate_impact("md_gripper.toml", phi_s=0.0, dv_ys=dv_ys, dv_zs=dv_zs, phi_e=math.radians(phi_e_deg),
                        fidelity=fidelity, overrides=ov or None, record=True,
                        lip_law="table" if mu is not None else "own")
    df = r.to_pandas()
    tilt = df["phi"] + df["slider2"]
    i0 = df.index[df["normal_force"] > 0][0]
    t0 = df["t"][i0]
    tilts = [float(tilt[(df["t"] - (t0 + dt)).abs().idxmin()]) for dt in times]
    return float(tilt[i0]), tilts, r
