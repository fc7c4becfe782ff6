"""Calibration targets computed from a simulated perch campaign (``campaign_window_*``).

The paper's attitude window is the range of φ_e over the successful perches of its flights
(Sec. IV-C, l. 510), so its edges are extremes of a sample of the paper's size: 120 MD-Gripper
flights over nine configurations. :func:`pooled_window` estimates the same statistic from a
simulated campaign run with ``trials_scale`` times the paper's trials: the mean, over
``subsamples`` random draws of the paper's trial count per configuration, of the smallest and
largest φ_e of the successes in the draw.

Parameters of such a calibration may be design-file fields or perch-study disturbance
parameters (``"<study stem>:disturbances.<target>.<param>"``, SI). The campaign is run by
:func:`cupmech.study.perch.run_perch_study` with a calibration file holding the candidate
values, so the study's own loader applies them (the same path a fitted value takes afterwards).
"""

from __future__ import annotations

import math
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

from cupmech.design.loader import calibration_in_force
from cupmech.errors import CupmechInputError

__all__ = ["pooled_window", "campaign_values", "perch_parameter_value", "scaled_study", "version_header"]


def version_header(simulator: str | None, campaign: bool) -> list[str]:
    """The model-version lines of a calibration file (checked by the design loaders)."""
    from cupmech.study.execute import simulator_model_version
    from cupmech.study.schema import DEFAULT_SIMULATOR

    sim = simulator or DEFAULT_SIMULATOR
    lines = [f'simulator = "{sim}"', f'model_version = "{simulator_model_version(sim)}"']
    if campaign:
        from cupmech.study.perch import FLIGHT_VERSION

        lines.append(f'flight_version = "{FLIGHT_VERSION}"')
    return lines


def perch_parameter_value(key: str) -> float | None:
    """The uncalibrated SI value of a perch-study parameter key, or None when ``key`` is not one."""
    from cupmech.study.perch import load_perch_study

    stem, _, field = key.partition(":")
    parts = field.split(".")
    if len(parts) != 3 or parts[0] != "disturbances":
        return None
    study = _study_file(stem)
    if study is None:
        return None
    s = load_perch_study(study, calibrated=False)
    d = s.disturbance(parts[1])
    if d is None or parts[2] not in d.params:
        raise CupmechInputError(f"parameter {key!r}: study {study} declares no disturbance parameter "
                                f"{parts[1]}.{parts[2]}")
    return float(d.params[parts[2]])


def _study_file(stem: str) -> Path | None:
    p = Path(__file__).resolve().parents[2] / "studies" / f"{stem}.toml"
    return p if p.is_file() else None


def scaled_study(study, k: int, gripper: str | None = None):
    """``study`` with every configuration's trial count multiplied by ``k`` (trial i keeps its
    draws), and only the configurations of ``gripper`` (a label, e.g. ``"MD"``) when given."""
    confs = tuple(replace(c, trials=c.trials * k) for c in study.configurations
                  if gripper is None or c.gripper_label == gripper)
    if not confs:
        raise CupmechInputError(f"calibration target: study {study.path} has no configuration of gripper {gripper!r}")
    return replace(study, configurations=confs)


def pooled_window(trials, study, gripper: str, subsamples: int = 200, seed: int = 0) -> tuple[float, float]:
    """Expected (lower, upper) pooled φ_e window [deg, cupmech sign] of ``gripper``'s successes.

    Parameters
    ----------
    trials : pandas.DataFrame
        Campaign trials (``config``, ``trial``, ``gripper``, ``outcome``, ``phi_e`` [rad]).
    study : PerchStudy
        The *unscaled* study: its configurations' trial counts are the subsample sizes.
    gripper : str
        Gripper label (``"MD"``, ``"Conv"``).
    subsamples : int
        Draws of the paper's counts; with as many trials as the paper (no scaling) the window of
        all successes is returned.

    Returns
    -------
    (float, float)
        NaN when no draw holds a success.
    """
    import numpy as np

    confs = [c for c in study.configurations if c.gripper_label == gripper]
    groups = []
    for c in confs:
        sub = trials[trials["config"] == c.key].sort_values("trial")
        ok = (sub["outcome"] == "success").to_numpy()
        pe = np.degrees(sub["phi_e"].to_numpy(dtype=float))
        groups.append((c.trials, ok, pe))
    if all(len(ok) <= n for n, ok, _ in groups):
        pe = np.concatenate([p[o] for _, o, p in groups]) if groups else np.array([])
        return (float(pe.min()), float(pe.max())) if pe.size else (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    lo, hi = [], []
    for _ in range(subsamples):
        vals = []
        for n, ok, pe in groups:
            idx = rng.choice(len(ok), size=min(n, len(ok)), replace=False)
            vals.append(pe[idx][ok[idx]])
        v = np.concatenate(vals)
        if v.size:
            lo.append(v.min())
            hi.append(v.max())
    return (float(np.mean(lo)), float(np.mean(hi))) if lo else (math.nan, math.nan)


def campaign_values(targets, parameters: dict, simulator: str | None, scheduler=None, workers=None) -> dict:
    """Values [deg] of the ``campaign_window_*`` targets with the candidate ``parameters`` (SI).

    One campaign per (study, trials_scale, gripper), flying only that gripper's configurations;
    the parameters reach the study's loader and the impact workers through a temporary
    calibration file.
    """
    from cupmech.study.perch import load_perch_study, run_perch_study

    values, runs = {}, {}
    tmp = Path(tempfile.mkdtemp(prefix="cupmech-cal-"))
    try:
        cal = tmp / "calibration.toml"
        lines = version_header(simulator, True) + ["[parameters]"]
        lines += [f'"{k}" = {{ value = {v:.12g} }}' for k, v in parameters.items()]
        cal.write_text("\n".join(lines) + "\n")
        with calibration_in_force(str(cal)):
            for t in targets:
                key = (t.study, t.trials_scale, t.gripper)
                if key not in runs:
                    study = load_perch_study(t.study)
                    run = run_perch_study(scaled_study(study, 1, t.gripper), tmp / f"run{len(runs)}",
                                          scheduler=scheduler, workers=workers, progress=False,
                                          trials_scale=t.trials_scale, plots=False)
                    runs[key] = (study, _read_trials(run.trials_path))
                study, trials = runs[key]
                lo, hi = pooled_window(trials, study, t.gripper, t.subsamples)
                values[t.name] = lo if t.kind == "campaign_window_lower" else hi
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return values


def _read_trials(path):
    import pandas as pd

    return pd.read_parquet(path)
