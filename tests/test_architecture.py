"""docs/ARCHITECTURE.md names every folder and module that exists, and nothing that does not.

The table's rows start with a backticked folder (`cupmech/model/`, `docs/`); the backticked
tokens of a row that end in ``.py`` (a module) or ``/`` (a folder or subpackage) name what that
folder holds. A module of a nested package (``cupmech/study/perch/trial.py``) may be named in
its own row or in the row of the package it sits in. Tokens that are neither (functions, files
of other folders, options) are not checked.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "ARCHITECTURE.md"
_NAME = re.compile(r"^[\w.\-/]+(\.py|/)$")


def _files() -> list[str]:
    """Repository files (``git ls-files``; the working tree where git is not available)."""
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        files = [f for f in out.splitlines() if (ROOT / f).exists()]
        if files:
            return files
    except (OSError, subprocess.CalledProcessError):
        pass
    return [p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*") if p.is_file()
            and not any(part.startswith(".") or part == "__pycache__" for part in p.relative_to(ROOT).parts)]


def _rows() -> dict[str, list[str]]:
    """``{folder: [named tokens]}`` of the table rows of docs/ARCHITECTURE.md."""
    rows: dict[str, list[str]] = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^\|\s*`([^`]+/)`\s*\|", line)
        if m:
            tokens = re.findall(r"`([^`]+)`", line[m.end():])
            rows.setdefault(m.group(1), []).extend(t.strip() for t in tokens if _NAME.match(t.strip()))
    return rows


FILES = _files()
PY = sorted(f for f in FILES if f.startswith("cupmech/") and f.endswith(".py"))
PACKAGES = sorted({f.rsplit("/", 1)[0] + "/" for f in PY if f.endswith("/__init__.py")})
TOP = sorted({"cupmech/"} | {"/".join(p.split("/")[:2]) + "/" for p in PACKAGES if p != "cupmech/"})
ROWS = _rows()


def _top_of(path: str) -> str:
    parts = path.split("/")
    return "cupmech/" if len(parts) <= 2 else "/".join(parts[:2]) + "/"


def _names_for(package: str) -> set[str]:
    """Tokens that may name ``package``'s modules: its own row and the rows of its parents below
    ``cupmech/`` (the root row names only the root's modules)."""
    names = set(ROWS.get(package, []))
    parts = package.rstrip("/").split("/")
    for n in range(2, len(parts)):
        names |= set(ROWS.get("/".join(parts[:n]) + "/", []))
    return names


def _case(top: str):
    return pytest.param(top, id=top.rstrip("/").replace("/", "."))


def test_the_table_is_found():
    assert "cupmech/" in ROWS and "cupmech/model/" in ROWS and len(PY) > 50, (sorted(ROWS), len(PY))


@pytest.mark.parametrize("top", [_case(t) for t in TOP])
def test_every_module_is_named(top):
    """Each module and subpackage under ``top`` appears in its row (a nested package's in its own
    row or its parent's)."""
    assert top in ROWS, f"docs/ARCHITECTURE.md has no row for `{top}`"
    missing = []
    for f in PY:
        if _top_of(f) != top or f.endswith("/__init__.py") and f != "cupmech/__init__.py":
            continue
        package, name = f.rsplit("/", 1)
        if name not in _names_for(package + "/"):
            missing.append(f)
    for p in PACKAGES:
        if _top_of(p.rstrip("/") + "/x.py") == top and p.count("/") > 2:
            parent, name = p.rstrip("/").rsplit("/", 1)
            if p not in ROWS and name + "/" not in _names_for(parent + "/"):
                missing.append(p)
    assert not missing, f"not named in docs/ARCHITECTURE.md: {missing}"


@pytest.mark.parametrize("top", [_case(t) for t in TOP])
def test_every_named_module_exists(top):
    """Each ``name.py`` / ``name/`` token of the rows under ``top`` is a file or folder there."""
    tracked_dirs = {f.rsplit("/", 1)[0] + "/" for f in FILES if "/" in f}
    tracked_dirs |= {"/".join(d.split("/")[:n]) + "/" for d in tracked_dirs for n in range(1, d.count("/"))}
    dangling = []
    for folder, tokens in ROWS.items():
        if not folder.startswith("cupmech/") or (folder != top and not (top != "cupmech/" and folder.startswith(top))):
            continue
        for t in tokens:
            if t.startswith("cupmech/"):
                ok = t in FILES or t in tracked_dirs
            elif t.endswith(".py"):
                ok = any(f.startswith(folder) and f.endswith("/" + t) for f in FILES)
            else:
                ok = any(d.startswith(folder) and d.endswith("/" + t) for d in tracked_dirs)
            if not ok:
                dangling.append(f"{folder} `{t}`")
    assert not dangling, f"named in docs/ARCHITECTURE.md but absent: {dangling}"


def test_every_top_level_folder_has_a_row_and_every_row_exists():
    folders = {f.split("/", 1)[0] + "/" for f in FILES if "/" in f and not f.startswith(".")}
    assert not sorted(folders - {r.split("/", 1)[0] + "/" for r in ROWS}), sorted(ROWS)
    absent = [r for r in ROWS if not (ROOT / r).is_dir()]
    assert not absent, f"rows of docs/ARCHITECTURE.md for folders that do not exist: {absent}"


@pytest.mark.parametrize("folder", ["docs/", "benchmarks/", "geometry/"])
def test_the_files_of_a_documentation_folder_are_named(folder):
    """What ``folder`` holds directly (files and subfolders) is named in its row, and the files
    its row names without a path are there."""
    tokens = set(_all_tokens(folder))
    present = {f[len(folder):].split("/", 1)[0] + ("/" if "/" in f[len(folder):] else "")
               for f in FILES if f.startswith(folder)}
    missing = sorted(present - tokens)
    assert not missing, f"the {folder} row of docs/ARCHITECTURE.md does not name {missing}"
    own = {t for t in tokens if re.match(r"^[\w.\-]+\.(py|md|toml|png)$", t)}
    absent = sorted(t for t in own if not any(f.startswith(folder) and f.endswith("/" + t) for f in FILES))
    assert not absent, f"the {folder} row of docs/ARCHITECTURE.md names files it does not hold: {absent}"


def _all_tokens(folder: str) -> list[str]:
    """Every backticked token of ``folder``'s row."""
    for line in DOC.read_text(encoding="utf-8").splitlines():
        if re.match(r"^\|\s*`%s`\s*\|" % re.escape(folder), line):
            return [t.strip() for t in re.findall(r"`([^`]+)`", line)]
    return []
