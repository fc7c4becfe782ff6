"""Validation of the reduced impact model against the full (ANCF-lip) model, and of the full model itself.

Each tool runs impacts through the study runner (:mod:`cupmech.study.execute`) and returns a
result object with ``to_dict()`` (the JSON it writes), ``to_pandas()`` (its main table) and
``text()`` (the report printed by ``cupmech validate``):

* :mod:`~cupmech.validate.agreement` -- reduced vs full outcomes on a validation set
  (:func:`run_agreement`, :class:`AgreementRun`; report :mod:`~cupmech.validate.agreement_report`);
* :mod:`~cupmech.validate.recheck` -- a stored run re-checked: the reduced model alone
  (:func:`reduced_recheck`), the full model refined at the disagreements (:func:`refine_disagreements`);
* :mod:`~cupmech.validate.rerun` -- the stored references re-run into a resumable log
  (:func:`rerun_full`, :func:`rerun_summary`) and a reduced variant against them (:func:`variant_against_rerun`);
* :mod:`~cupmech.validate.maps` -- the attitude scan and velocity lattice (:func:`impact_scan`), both
  fidelities' windows and rectangles side by side (:func:`map_fidelity`, :func:`reduced_against`);
* :mod:`~cupmech.validate.convergence` -- the reduced model against two full references (:func:`compare`);
* :mod:`~cupmech.validate.sensitivity` -- the full model's own flip rate under a perturbation
  (:func:`full_sensitivity`);
* :mod:`~cupmech.validate.replay` -- the reduced lips replayed along recorded full-model cups (:func:`lip_replay`);
* :mod:`~cupmech.validate.points` -- the validation box and set, tasks, point ids, stored sets, the
  runner and its resumable log; :mod:`~cupmech.validate.stats` -- agreement statistics (pure functions).

Names are imported on first use, so ``import cupmech.validate`` loads neither Exudyn nor pandas.
"""

from __future__ import annotations

import importlib

__all__ = [
    "AgreementRun", "run_agreement", "rerender", "Recheck", "Refinement", "reduced_recheck", "refine_disagreements",
    "RerunSummary", "VariantComparison", "rerun_full", "rerun_summary", "variant_against_rerun", "Scan",
    "impact_scan", "MapComparison", "map_fidelity", "MapRecheck", "reduced_against", "Convergence", "compare",
    "Sensitivity", "full_sensitivity", "Replay", "lip_replay", "validation_set",
]

_WHERE = {
    "agreement": ("AgreementRun", "run_agreement", "rerender"),
    "recheck": ("Recheck", "Refinement", "reduced_recheck", "refine_disagreements"),
    "rerun": ("RerunSummary", "VariantComparison", "rerun_full", "rerun_summary", "variant_against_rerun"),
    "maps": ("Scan", "impact_scan", "MapComparison", "map_fidelity", "MapRecheck", "reduced_against"),
    "convergence": ("Convergence", "compare"),
    "sensitivity": ("Sensitivity", "full_sensitivity"),
    "replay": ("Replay", "lip_replay"),
    "points": ("validation_set",),
}
_MODULE = {name: mod for mod, names in _WHERE.items() for name in names}


def __getattr__(name: str):
    if name not in _MODULE:
        raise AttributeError(f"module 'cupmech.validate' has no attribute {name!r}")
    return getattr(importlib.import_module(f"cupmech.validate.{_MODULE[name]}"), name)
