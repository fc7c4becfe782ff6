"""The campaign's vocabulary: calibration targets and kinds, the paper-rule classes, shared row helpers."""

from __future__ import annotations

import math

from cupmech.errors import CupmechInputError

__all__ = ["CALIBRATED", "PREDICTED", "TARGET_NAMES", "WINDOW_BAND_DEG", "PAPER_CLASSES", "parse_calibration_targets",
           "kind_of", "touched_mask"]

CALIBRATED = "calibrated"
PREDICTED = "predicted"
#: fixed calibration-target names (besides ``rate:<configuration key>``)
TARGET_NAMES = ("window:MD", "window:Conv", "nu_s_spread")
#: acceptance band of a pooled window edge against the paper's [deg], by kind
WINDOW_BAND_DEG = {CALIBRATED: 3.0, PREDICTED: 5.0}
#: classes of a touched flight under the paper's rule (``diverged``: no impact result)
PAPER_CLASSES = ("success", "v_failure", "a_failure", "diverged")
_DEG = 180.0 / math.pi


# ============================================================================ calibration targets
def parse_calibration_targets(raw, config_keys, where: str = "calibration_targets") -> tuple[str, ...]:
    """Validate a study's ``calibration_targets`` list.

    Parameters
    ----------
    raw : list of str or None
        The entries as read from the study file (None: no target).
    config_keys : sequence of str
        The study's configuration keys (for ``rate:<key>``).
    where : str
        Prefix of the error message (file name).

    Returns
    -------
    tuple of str
        The entries, in file order, without repetitions.

    Raises
    ------
    CupmechInputError
        Not a list of strings, or an entry outside the vocabulary (one line naming the field and
        the allowed values).
    """
    keys = list(config_keys)
    allowed = ", ".join(TARGET_NAMES) + ", rate:<configuration key> (" + ", ".join(keys) + ")"
    if raw is None:
        return ()
    if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
        raise CupmechInputError(f"{where}: calibration_targets: must be a list of strings; allowed: {allowed}")
    ok = set(TARGET_NAMES) | {f"rate:{k}" for k in keys}
    for i, x in enumerate(raw):
        if x not in ok:
            raise CupmechInputError(f"{where}: calibration_targets[{i}]: {x!r} is not allowed; allowed: {allowed}")
    return tuple(dict.fromkeys(raw))


def kind_of(targets, *names: str) -> str:
    """``"calibrated"`` when one of ``names`` is in ``targets``, else ``"predicted"``."""
    return CALIBRATED if any(n in set(targets) for n in names) else PREDICTED


# ============================================================================ helpers
class _Rows:
    """A tuple of row objects with ``to_dict()``: ``to_dict()`` lists them, ``to_pandas()`` tabulates."""

    def to_dict(self) -> dict:
        return {k: (v.to_dict() if hasattr(v, "to_dict") else v) for k, v in self.__dict__.items()}

    def to_pandas(self):
        import pandas as pd

        return pd.json_normalize([self.to_dict()])


def _frame(rows):
    import pandas as pd

    return pd.json_normalize([r.to_dict() for r in rows]) if rows else pd.DataFrame()


def touched_mask(trials):
    """Boolean Series: the flight touched the surface (``flight_status == "contact"``)."""
    return trials["flight_status"].astype(str) == "contact"


def _deg(x):
    return None if x is None else float(x) * _DEG


def _paper_windows(paper_windows):
    """``{gripper: (lower, upper)}`` [rad, cupmech sign] of the paper (default: data/)."""
    if paper_windows is not None:
        return {g: (float(a), float(b)) for g, (a, b) in paper_windows.items()}
    from cupmech.paperdata import paper_attitude_windows

    pw = paper_attitude_windows()
    return {str(g): (math.radians(r["lower_deg"]), math.radians(r["upper_deg"])) for g, r in pw.iterrows()}


def _to_paper_sign(lo_deg, hi_deg):
    """A window [deg, cupmech sign] in the paper's sign: ``{"lower_deg", "upper_deg"}``."""
    from cupmech.paperdata import phi_e_to_paper

    if lo_deg is None:
        return None
    a, b = phi_e_to_paper(lo_deg), phi_e_to_paper(hi_deg)
    return {"lower_deg": min(a, b), "upper_deg": max(a, b)}


def _conf(c) -> dict:
    """A configuration as a dict (:class:`cupmech.study.perch.Configuration` or its ``to_dict()``)."""
    return c.to_dict() if hasattr(c, "to_dict") else dict(c)
