"""Closed loop to contact and Monte Carlo perching success rates (paper Sec. IV, Tables III-V).

One **trial** flies the quadrotor, with the study's disturbances drawn, to the surface and
simulates the impact at the state reached at contact; a study runs every configuration's
trials and compares the success rates with the paper's. The modules, in the order of the data:

* :mod:`~cupmech.study.perch.schema` -- the study file's schema, the resolved study and its
  configurations (:class:`PerchStudy`, :class:`Configuration`);
* :mod:`~cupmech.study.perch.parse` -- reading and validating a study file
  (:func:`load_perch_study`, :func:`parse_perch_study`);
* :mod:`~cupmech.study.perch.disturbances` -- the disturbance targets (:data:`TARGETS`), their
  distributions and the seeded per-trial draws;
* :mod:`~cupmech.study.perch.trial` -- one flight and its impact (:func:`simulate_trial`,
  :func:`make_trials`, the model version);
* :mod:`~cupmech.study.perch.offset` -- the planner's offset ``l_zs``: undisturbed flights,
  calibration, pre-experiment;
* :mod:`~cupmech.study.perch.statistics` -- success counts, paired comparisons, ``summary.json``
  (the intervals themselves: :mod:`cupmech.stats`);
* :mod:`~cupmech.study.perch.report` -- ``report.md``;
* :mod:`~cupmech.study.perch.run` -- :func:`run_perch_study`: the runner, the resumable store,
  progress and the output files.

Every name below is importable from ``cupmech.study.perch``.
"""

from cupmech.stats import mcnemar_exact, newcombe_interval, wilson_interval
from cupmech.study.perch.disturbances import TARGETS, Disturbance, draw_disturbances, nominal_draws, stream_seed
from cupmech.study.perch.offset import calibrated_l_zs, l_zs_offsets, nominal_flight, pre_experiment_l_zs
from cupmech.study.perch.parse import load_perch_study, parse_perch_study
from cupmech.study.perch.report import write_report
from cupmech.study.perch.run import PerchRun, run_perch_study
from cupmech.study.perch.schema import DEFAULT_IMPACT, MOTIONS, Configuration, PerchStudy
from cupmech.study.perch.statistics import aggregate, paired_comparisons, summarize
from cupmech.study.perch.trial import (
    FLIGHT_VERSION, MAX_TRIALS_SCALE, MODEL_VERSION, PerchTrial, check_trials_scale, fly,
    make_trials, perch_trial, simulate_trial, trial_model_version,
)

# private helpers some tests drive directly (not part of __all__)
from cupmech.study.perch.offset import _pre_index as _pre_index
from cupmech.study.perch.trial import _trial as _trial

__all__ = [
    "TARGETS", "MOTIONS", "FLIGHT_VERSION", "MODEL_VERSION", "DEFAULT_IMPACT",
    "Disturbance", "Configuration", "PerchStudy", "PerchTrial", "PerchRun",
    "load_perch_study", "parse_perch_study", "stream_seed", "draw_disturbances", "nominal_draws",
    "make_trials", "check_trials_scale", "MAX_TRIALS_SCALE", "fly", "simulate_trial", "perch_trial",
    "nominal_flight", "calibrated_l_zs", "pre_experiment_l_zs", "l_zs_offsets", "trial_model_version",
    "wilson_interval", "newcombe_interval", "mcnemar_exact", "aggregate", "paired_comparisons", "summarize",
    "write_report", "run_perch_study",
]
