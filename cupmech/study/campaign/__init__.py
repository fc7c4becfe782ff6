"""The paper's analysis applied to a simulated perch campaign (Sec. IV-C, l. 496-514).

Input: the trials table of :func:`cupmech.study.perch.run_perch_study` (``trials.parquet``: one
row per simulated flight, columns ``config``, ``trial``, ``gripper``, ``motion``,
``phi_s_deg``, ``flight_status``, ``outcome``, ``mode``, ``phi_e`` [rad], ``dv_ys``, ``dv_zs``
[m/s], ``surface_speed`` [m/s]). Every function is pure (no file or network access); the
results are frozen objects with ``to_dict()`` (JSON-ready) and ``to_pandas()``.

The analysis, as the paper does it with its flights
--------------------------------------------------
* **Touched / lost.** A flight whose status is not ``contact`` never touched the surface: it has
  no impact velocity, is counted "lost before contact" per configuration (by flight status) and
  enters neither a window nor a scatter (:func:`lost_before_contact`). A touched flight whose
  impact simulation failed numerically (outcome ``diverged``) is no observation either: it is
  counted apart and drawn as a grey cross, never a V- or A-failure.
* **Windows** (Fig. ``angleerrorsdistri``, l. 508-510). The tolerable range of a gripper is the
  range of φ_e over all its successful perches, pooled over static / forward / backward and
  47-90° (:func:`pooled_windows`; :func:`cupmech.classify.attitude_window` of the successes
  alone, which is their range). Per configuration the φ_e distribution of the successes is
  reported as the figure's box plots (:func:`phi_e_distributions`).
* **A- and V-failures** (l. 512-514). A failure whose φ_e lies outside the gripper's tolerable
  range (closed interval) is an A-failure, every other failure a V-failure
  (:func:`classify_impacts`). *The tolerable range used is the gripper's pooled simulated
  window* (the paper's own procedure on the simulated flights: its range is that of its own
  successes); the A-failure count under the paper's printed window (converted to cupmech's sign)
  is reported beside it. A gripper without a success has no range: every failure is a V-failure.
  The impact model's own mechanism (``mode``: ``peel``, ``bounce``, ``no_seal``, ``collision``,
  ``no_activation``) is reported beside the paper-rule class.
* **Rectangles** (Fig. ``collisionveldistribution_horizon``, l. 514). Per gripper the largest
  rectangle in the scatter of the flights' actual (ΔV_Zs, ΔV_Ys) at contact that holds no
  V-failure and has a success on each side, A-failures ignored
  (:func:`cupmech.classify.feasibility_rectangle` on the paper-rule classes).
* **Rates.** The model's successes at N = K·n trials with their Wilson 95 % interval beside the
  paper's count and its Wilson interval at the paper's n; a model rate is "inside" when it lies
  in the paper's interval (:func:`rate_rows`). MD vs Conv at 70° per motion with Newcombe's
  interval of the difference (:func:`gripper_comparisons`).
* **Avg ν_s** (Tables IV-V). Per moving configuration the mean surface speed at contact of the
  successful perches beside the paper's, and their spread: the pooled standard deviation about
  the per-motion means (:func:`nu_s_spread`).

Signs
-----
Every φ_e here is cupmech's (φ − φ_s, positive = over-rotated; ``docs/ARCHITECTURE.md``). The
paper's numbers enter only through :func:`cupmech.paperdata.paper_attitude_windows`; every
window also carries its values in the paper's sign (``paper_sign``, via
:func:`cupmech.paperdata.phi_e_to_paper`).

Calibrated or predicted
-----------------------
A perch study may list ``calibration_targets`` (:func:`parse_calibration_targets`; vocabulary
``window:MD``, ``window:Conv``, ``nu_s_spread``, ``rate:<configuration key>``). Every row
carries ``kind``: ``calibrated`` when its quantity is such a target, else ``predicted``
(:func:`kind_of`). A comparison is calibrated when one of its rates is.

Modules: :mod:`~cupmech.study.campaign.base` (targets, kinds, row helpers),
:mod:`~cupmech.study.campaign.windows`, :mod:`~cupmech.study.campaign.rectangles`,
:mod:`~cupmech.study.campaign.rates`, :mod:`~cupmech.study.campaign.summary`
(:func:`analyse_campaign`) and :mod:`~cupmech.study.campaign.report`; every name below is
importable from ``cupmech.study.campaign``.
"""

from cupmech.study.campaign.base import (
    CALIBRATED, PAPER_CLASSES, PREDICTED, TARGET_NAMES, WINDOW_BAND_DEG, kind_of, parse_calibration_targets,
    touched_mask,
)
from cupmech.study.campaign.rates import (
    GripperComparison, LostCount, NuSpread, RateRow, gripper_comparisons, lost_before_contact, nu_s_spread, rate_rows,
)
from cupmech.study.campaign.rectangles import (
    GripperRectangle, RectangleComparison, campaign_rectangles, classify_impacts, compare_rectangles,
)
from cupmech.study.campaign.report import campaign_markdown, campaign_rows, write_campaign_plots
from cupmech.study.campaign.summary import Campaign, analyse_campaign
from cupmech.study.campaign.windows import PhiEDistribution, PooledWindow, phi_e_distributions, pooled_windows

__all__ = [
    "CALIBRATED", "PREDICTED", "TARGET_NAMES", "WINDOW_BAND_DEG", "PAPER_CLASSES",
    "parse_calibration_targets", "kind_of", "touched_mask",
    "PooledWindow", "PhiEDistribution", "GripperRectangle", "RectangleComparison", "LostCount", "RateRow",
    "GripperComparison", "NuSpread", "Campaign",
    "pooled_windows", "phi_e_distributions", "classify_impacts", "campaign_rectangles", "compare_rectangles",
    "lost_before_contact", "rate_rows", "gripper_comparisons", "nu_s_spread", "analyse_campaign",
    "campaign_markdown", "campaign_rows", "write_campaign_plots",
]
