"""The planner's offset ``l_zs`` of a perch study: undisturbed flights, calibration, pre-experiment.

``l_zs = "paper"`` flies every trial with the configuration's own offset; ``"calibrated"`` with
the offset at which the undisturbed flight touches the surface at the planned T;
``"pre_experiment"`` lowers that offset until the disturbed pre-experiment flights reach the
surface in the declared share (the paper's pre-experiments, Sec. III-D, IV-D l. 531).
"""

from __future__ import annotations

from cupmech.study.perch.disturbances import draw_disturbances, nominal_draws
from cupmech.study.perch.schema import Configuration, PerchStudy
from cupmech.study.perch.trial import _flight_setup, _trial, fly, simulate_trial

__all__ = ["nominal_flight", "calibrated_l_zs", "pre_experiment_l_zs", "l_zs_offsets", "nominal_block"]


def nominal_flight(study: PerchStudy, config: Configuration, l_zs: float | None = None) -> dict:
    """The undisturbed flight of ``config`` (disturbances at their nominal values, no noise).

    Returns
    -------
    dict
        The :func:`simulate_trial` record of that flight (trial index -1).
    """
    t = _trial(study, config, -1, nominal_draws(study, config), config.l_zs if l_zs is None else l_zs, noise=False)
    return simulate_trial(t)


def calibrated_l_zs(study: PerchStudy, config: Configuration) -> dict:
    """The planner's offset ``l_zs`` found by the study's simulated pre-experiment.

    ``l_zs = "calibrated"``: the offset at which the undisturbed flight of ``config`` touches the
    surface at the planned T (:func:`cupmech.planner.calibrate_l_zs`). ``"pre_experiment"``: that
    offset, then lowered until the disturbed pre-experiment flights (:func:`pre_experiment_l_zs`)
    reach the surface in the declared share. Both stand for the paper's pre-experiments that set
    l_Zs to absorb the vehicle's lag (Sec. III-D, IV-D l. 531).
    """
    from cupmech.planner import calibrate_l_zs

    t = _trial(study, config, -1, nominal_draws(study, config), config.l_zs, noise=False)
    quad, limits, cfg, plant, initial, surface, cond, errors = _flight_setup(t)
    r = calibrate_l_zs(initial, surface, config.dv_ys, config.dv_zs, limits, cfg, plant, errors=errors)
    out = {"l_zs": float(r["l_zs"]), "converged": bool(r["converged"]), "status": r["result"].status}
    if study.l_zs_mode == "pre_experiment":
        out["nominal_l_zs"] = out["l_zs"]
        pre = pre_experiment_l_zs(study, config, out["l_zs"])
        out.update({"l_zs": pre["l_zs"], "pre_experiment": pre})
    return out


#: trial index of pre-experiment flight j: negative indices -2, -3, ... (-1 is the nominal flight),
#: so their random streams are not the campaign's
def _pre_index(j: int) -> int:
    return -2 - int(j)


def pre_experiment_l_zs(study: PerchStudy, config: Configuration, l_zs: float, tol: float = 5e-3) -> dict:
    """The largest ``l_zs`` at most ``l_zs`` at which the pre-experiment flights reach the surface.

    ``study.pre_experiment = {"flights": n, "reach": r}``: n flights of ``config`` with the
    study's disturbances (their own random streams, not the campaign's); the offset is bisected
    on [0, ``l_zs``] to ``tol`` for the largest value at which at least ``r n`` of them touch the
    surface (a lower offset puts the rendezvous point closer to the surface, so more flights
    reach it). Only the flights are judged, never an impact outcome.

    Returns
    -------
    dict
        ``l_zs`` [m], ``reached`` (share of the flights that touched at it), ``flights``,
        ``target``, ``evaluations``.
    """
    n = int(study.pre_experiment.get("flights", 20))
    reach = float(study.pre_experiment.get("reach", 0.95))
    draws = [draw_disturbances(study, config, _pre_index(j)) for j in range(n)]
    evals = 0

    def share(lz):
        nonlocal evals
        evals += 1
        hit = sum(fly(_trial(study, config, _pre_index(j), draws[j], lz)).status == "contact" for j in range(n))
        return hit / n

    hi, s_hi = float(l_zs), share(float(l_zs))
    if s_hi >= reach - 1e-12:
        return {"l_zs": hi, "reached": s_hi, "flights": n, "target": reach, "evaluations": evals}
    lo, s_lo = 0.0, share(0.0)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        s_mid = share(mid)
        if s_mid >= reach - 1e-12:
            lo, s_lo = mid, s_mid
        else:
            hi = mid
    return {"l_zs": lo, "reached": s_lo, "flights": n, "target": reach, "evaluations": evals}


def l_zs_offsets(study: PerchStudy) -> dict:
    """Offset used by the planner per configuration [m]: the configuration's ``l_zs``
    (``l_zs = "paper"``) or :func:`calibrated_l_zs` minus ``l_zs_margin`` (``"calibrated"``)."""
    if study.l_zs_mode not in ("calibrated", "pre_experiment"):
        return {c.key: c.l_zs for c in study.configurations}
    return {c.key: max(0.0, calibrated_l_zs(study, c)["l_zs"] - study.l_zs_margin) for c in study.configurations}


def nominal_block(study: PerchStudy) -> dict:
    """Per configuration the offsets (paper, calibration, used) and the undisturbed flight records."""
    out = {}
    for c in study.configurations:
        e = {"l_zs_paper": c.l_zs}
        if study.l_zs_mode in ("calibrated", "pre_experiment"):
            cal = calibrated_l_zs(study, c)
            e["calibration"] = cal
            e["l_zs_used"] = max(0.0, cal["l_zs"] - study.l_zs_margin)
            e["paper_l_zs_flight"] = nominal_flight(study, c, c.l_zs)
        else:
            e["l_zs_used"] = c.l_zs
        e["record"] = nominal_flight(study, c, e["l_zs_used"])
        out[c.key] = e
    return out
