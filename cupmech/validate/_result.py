"""Base of the validation results and their files.

A result is a frozen dataclass whose fields, in order, are the keys of the JSON object its tool
writes (``to_dict()``); a field declared with ``metadata={"json": False}`` is kept for the text
report only. ``to_pandas()`` is the result's main table.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path

__all__ = ["Result", "table", "write_json", "write_text", "stem_paths"]


@dataclass(frozen=True)
class Result:
    """Base of the validation results (``to_dict()``, ``to_pandas()``, ``text()``)."""

    def to_dict(self) -> dict:
        """The JSON object of the result (plain dicts and lists, the keys of the file it writes)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.metadata.get("json", True)}

    def to_pandas(self):  # pragma: no cover - every result defines its table
        raise NotImplementedError

    def text(self) -> str:  # pragma: no cover - every result defines its report
        raise NotImplementedError


def table(rows):
    """``pandas.DataFrame`` of a list of flat dicts (nested dicts become dotted columns)."""
    import pandas as pd

    return pd.json_normalize(list(rows)) if rows else pd.DataFrame()


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (a killed run leaves the old file or none)."""
    from cupmech.study.store import atomic_write_text

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)
    return path


def write_json(path, obj, default=None) -> Path:
    """Write ``obj`` as JSON (indent 1, as the stored results) to ``path`` atomically."""
    return write_text(path, json.dumps(obj, indent=1, default=default))


def stem_paths(out) -> tuple[Path, Path]:
    """``(OUT.json, OUT.md)`` of an output stem."""
    out = Path(out)
    return out.with_suffix(".json"), out.with_suffix(".md")
