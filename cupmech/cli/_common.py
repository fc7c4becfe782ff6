"""Helpers shared by the CLI command modules.

Each command lives in its own module ``cupmech/cli/<name>.py`` exposing
``register(subparsers)`` which adds its parser and sets ``func=run`` where
``run(args) -> int`` returns the exit code. Bad input raises
:class:`cupmech.errors.CupmechInputError`; :func:`cupmech.cli.main.main` turns it into one line
on stderr and exit code 2.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any, Callable

__all__ = ["emit", "add_json_flag", "add_execution_flags", "finite_float", "to_jsonable", "trials_scale",
           "number_overrides", "check_impact_overrides"]


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, dataclasses with ``to_dict`` and NaN into JSON-safe values."""
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict())
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    try:
        import numpy as np

        if isinstance(obj, np.ndarray):
            return to_jsonable(obj.tolist())
        if isinstance(obj, np.generic):
            obj = obj.item()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def emit(obj: Any, as_json: bool, text: str | Callable[[], str] | None = None) -> None:
    """Print ``obj`` as one JSON object (``--json``) or a readable text."""
    if as_json or text is None:
        sys.stdout.write(json.dumps(to_jsonable(obj), indent=None if as_json else 2) + "\n")
    else:
        sys.stdout.write((text() if callable(text) else text).rstrip("\n") + "\n")


def add_json_flag(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def finite_float(name: str, lo: float | None = None, hi: float | None = None):
    """argparse ``type=`` factory: a finite float in [lo, hi].

    Bad values give argparse's one-line error (``argument --x: ...``) and exit code 2.
    """
    import argparse

    def conv(s: str) -> float:
        rng = f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number in {rng}, got {s!r}") from None
        if not math.isfinite(v) or (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"{name}: must be a finite number in {rng}, got {s}")
        return v

    return conv


def _workers(s: str) -> int:
    import argparse

    try:
        n = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer in [1, 1024], got {s!r}") from None
    if not 1 <= n <= 1024:
        raise argparse.ArgumentTypeError(f"must be an integer in [1, 1024], got {n}")
    return n


def trials_scale(s: str) -> int:
    """argparse ``type=`` of ``--trials-scale``: an integer in [1, MAX_TRIALS_SCALE]."""
    import argparse

    from cupmech.errors import CupmechInputError
    from cupmech.study.perch import MAX_TRIALS_SCALE, check_trials_scale

    try:
        return check_trials_scale(int(s))
    except (ValueError, CupmechInputError):
        raise argparse.ArgumentTypeError(f"must be an integer in [1, {MAX_TRIALS_SCALE}], got {s!r}") from None


def add_execution_flags(parser) -> None:
    """``--scheduler``, ``--workers``, ``--fresh`` and ``--no-progress`` of the commands that run studies."""
    parser.add_argument("--scheduler", default=None, metavar="local|tcp://HOST:PORT",
                        help="Dask: 'local' starts a LocalCluster, tcp://HOST:PORT uses a running scheduler "
                             "(default: local process pool)")
    parser.add_argument("--workers", type=_workers, default=None, metavar="N",
                        help="worker processes (default: one per core)")
    parser.add_argument("--fresh", action="store_true", help="discard results of another study or model version in DIR")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def number_overrides(items) -> dict:
    """``{key: float}`` of repeated ``--override KEY=NUMBER`` (``<stem>:<section>.<key>=<SI number>``).

    Only the syntax is checked here; the keys and values are checked against the design files by
    the caller (:func:`cupmech.simulate.impact.load_impact_designs`), which names the field and its
    allowed range.
    """
    from cupmech.errors import CupmechInputError

    ov = {}
    for kv in items or ():
        k, eq, v = kv.partition("=")
        if not eq or ":" not in k:
            raise CupmechInputError(f"--override: needs KEY=NUMBER, KEY = <stem>:<section>.<key>, NUMBER in SI "
                                    f"units (e.g. surface:contact.mu=0.306), got {kv!r}")
        try:
            x = float(v)
        except ValueError:
            x = math.nan
        if not math.isfinite(x):
            raise CupmechInputError(f"--override {k}: value must be a finite number in SI units, got {v!r}")
        ov[k.strip()] = x
    return ov


def _field_range(designs: dict, key: str) -> str:
    """``allowed range [lo, hi] unit`` of the design field an override key addresses, or ''."""
    from cupmech.design.loader import _range_of

    stem, _, path = key.partition(":")
    g = designs["gripper"]
    roots = {"ss_cup": g.cup, "cup": g.cup, "quadrotor": designs["quad"], "pneumatics": designs["pneumatics"],
             "surface_glass": designs["surface"], "surface": designs["surface"], "model": designs["model"]}
    obj = roots.get(stem, g)
    parts = path.split(".")
    try:
        for p in parts[:-1]:
            obj = getattr(obj, p)
        return _range_of(type(obj).model_fields.get(parts[-1]))
    except (AttributeError, TypeError):
        return ""


def check_impact_overrides(gripper, overrides: dict) -> None:
    """Refuse overrides that the impact's design files do not accept, in one line with the range."""
    if not overrides:
        return
    from cupmech.errors import CupmechInputError
    from cupmech.simulate.impact import load_impact_designs

    try:
        load_impact_designs(gripper, overrides=overrides)
    except CupmechInputError as exc:
        designs = load_impact_designs(gripper)
        for key, value in overrides.items():
            try:
                load_impact_designs(gripper, overrides={key: value})
            except CupmechInputError as one:
                rng = _field_range(designs, key).removesuffix(" 1")  # unit "1" = dimensionless
                msg = str(one).split(": ", 1)[-1] if str(one).startswith("override ") else str(one)
                raise CupmechInputError(f"--override {key}={value:g}: {msg}" + (f"; {rng}" if rng else "")) from None
        raise exc from None
