"""Design exploration (``cupmech explore``): which cup and gripper perch best.

:mod:`~cupmech.explore.schema` (study files), :mod:`~cupmech.explore.evaluate` (a design's
objectives from simulated impacts), :mod:`~cupmech.explore.campaign` (the campaign's contact
states), :mod:`~cupmech.explore.mass` (mass from the solids), :mod:`~cupmech.explore.sensitivity`
(SALib Morris and Sobol), :mod:`~cupmech.explore.optimise` (optuna search, resumable),
:mod:`~cupmech.explore.verify` (full-model re-runs), :mod:`~cupmech.explore.report` (outputs),
:mod:`~cupmech.explore.run` (the whole run). SALib and optuna are the ``explore`` extra,
imported only when used.
"""

from cupmech.explore.run import ExploreRun, run_explore
from cupmech.explore.schema import OBJECTIVES, load_explore_study

__all__ = ["run_explore", "ExploreRun", "load_explore_study", "OBJECTIVES"]
