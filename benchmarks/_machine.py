"""Machine description shared by the benchmark scripts (run as ``python benchmarks/<name>.py``)."""

from __future__ import annotations

from cupmech.validate.points import cpu_name

__all__ = ["cpu_name"]
