"""Global sensitivity of the objectives to the design parameters (SALib, imported lazily).

* :func:`morris_screening` -- Morris elementary effects over all parameters: ``mu_star`` (mean
  absolute effect), ``sigma`` (their spread: interaction or non-linearity) and ``mu_star_conf``
  per parameter and objective (``SALib.sample.morris`` / ``SALib.analyze.morris``);
* :func:`sobol_indices` -- first-order and total Sobol indices ``S1``, ``ST`` of the few
  parameters that matter most by Morris (Saltelli sampling, ``SALib.sample.sobol``), the other
  parameters held at the design files' values.

Both sample in SI between each parameter's bounds, with the study seed; a parameter with a
``step`` is put on its grid (the analyses use the values evaluated).
"""

from __future__ import annotations

import math

__all__ = ["problem", "morris_designs", "morris_analyse", "top_parameters", "sobol_designs", "sobol_analyse",
           "SensitivityResult"]


def _salib():
    try:
        import SALib  # noqa: F401
    except ImportError:
        from cupmech.errors import CupmechInputError

        raise CupmechInputError("sensitivity: SALib is not installed (pip install 'cupmech[explore]')") from None


def problem(params) -> dict:
    """The SALib problem of ``params`` (:class:`cupmech.explore.schema.Parameter`), SI bounds."""
    return {"num_vars": len(params), "names": [p.key for p in params], "bounds": [[p.low, p.high] for p in params]}


def morris_designs(study) -> list[dict]:
    """The Morris trajectories' designs (``sensitivity.morris_trajectories`` x (k + 1))."""
    _salib()
    from SALib.sample import morris

    s = study.sensitivity
    X = morris.sample(problem(study.parameters), N=s.morris_trajectories, num_levels=s.morris_levels,
                      seed=study.seed)
    return [study.snap(dict(zip(study.keys, map(float, x)))) for x in X]


def _clean(v):
    v = float(v)
    return v if math.isfinite(v) else None


class SensitivityResult:
    """Indices per objective: ``{objective: {parameter: {index: value}}}`` (JSON-ready)."""

    def __init__(self, method: str, indices: dict, n_designs: int, parameters: list[str]):
        self.method, self.indices, self.n_designs, self.parameters = method, indices, n_designs, parameters

    def to_dict(self) -> dict:
        return {"method": self.method, "n_designs": self.n_designs, "parameters": self.parameters,
                "indices": self.indices}

    def to_pandas(self):
        import pandas as pd

        rows = [{"objective": o, "parameter": p, **v} for o, d in self.indices.items() for p, v in d.items()]
        return pd.DataFrame(rows)


def morris_analyse(study, designs: list[dict], rows: list[dict], objectives) -> SensitivityResult:
    """Morris ``mu_star``, ``sigma``, ``mu_star_conf`` of each objective (NaN objectives as 0)."""
    _salib()
    import numpy as np
    from SALib.analyze import morris

    X = np.array([[d[k] for k in study.keys] for d in designs])
    out = {}
    for o in objectives:
        Y = np.array([r[o] if r[o] == r[o] else 0.0 for r in rows], dtype=float)
        si = morris.analyze(problem(study.parameters), X, Y, num_levels=study.sensitivity.morris_levels,
                            seed=study.seed)
        out[o] = {k: {"mu_star": _clean(si["mu_star"][i]), "sigma": _clean(si["sigma"][i]),
                      "mu_star_conf": _clean(si["mu_star_conf"][i])} for i, k in enumerate(study.keys)}
    return SensitivityResult("morris", out, len(designs), list(study.keys))


def top_parameters(morris: SensitivityResult, n: int) -> list[str]:
    """The ``n`` parameters of the largest ``mu_star`` relative to each objective's largest
    (the maximum over the objectives), ties by the study's order."""
    score = {k: 0.0 for k in morris.parameters}
    for d in morris.indices.values():
        top = max((v["mu_star"] or 0.0) for v in d.values())
        if top > 0.0:
            for k, v in d.items():
                score[k] = max(score[k], (v["mu_star"] or 0.0) / top)
    return sorted(morris.parameters, key=lambda k: (-score[k], morris.parameters.index(k)))[:n]


def sobol_designs(study, keys: list[str]) -> list[dict]:
    """Saltelli designs of the parameters ``keys`` (``sobol_n`` x (len(keys) + 2)), the others
    at the design files' values."""
    _salib()
    from SALib.sample import sobol

    ps = [p for p in study.parameters if p.key in keys]
    X = sobol.sample(problem(ps), study.sensitivity.sobol_n, calc_second_order=False, seed=study.seed)
    base = {p.key: min(max(p.base, p.low), p.high) for p in study.parameters}
    return [study.snap({**base, **dict(zip([p.key for p in ps], map(float, x)))}) for x in X]


def sobol_analyse(study, keys: list[str], rows: list[dict], objectives) -> SensitivityResult:
    """First-order and total Sobol indices (``S1``, ``ST`` with confidences) per objective."""
    _salib()
    import numpy as np
    from SALib.analyze import sobol

    ps = [p for p in study.parameters if p.key in keys]
    out = {}
    for o in objectives:
        Y = np.array([r[o] if r[o] == r[o] else 0.0 for r in rows], dtype=float)
        if np.ptp(Y) == 0.0:
            out[o] = {p.key: {"S1": None, "ST": None, "S1_conf": None, "ST_conf": None} for p in ps}
            continue
        si = sobol.analyze(problem(ps), Y, calc_second_order=False, seed=study.seed)
        out[o] = {p.key: {"S1": _clean(si["S1"][i]), "ST": _clean(si["ST"][i]), "S1_conf": _clean(si["S1_conf"][i]),
                          "ST_conf": _clean(si["ST_conf"][i])} for i, p in enumerate(ps)}
    return SensitivityResult("sobol", out, len(rows), [p.key for p in ps])
