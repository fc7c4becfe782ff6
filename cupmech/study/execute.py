"""Execution of study points: in-process, local process pool (default) or Dask.

* ``scheduler=None`` — a local process pool (``spawn``), one single-threaded worker per core by
  default (``workers=1`` runs in this process);
* ``scheduler="local"`` — a Dask ``LocalCluster`` of ``workers`` single-threaded worker processes;
* ``scheduler="tcp://HOST:PORT"`` — an existing Dask distributed scheduler; its workers must be
  able to import ``cupmech`` (and the simulator, see below).

A point is a plain dict of SI inputs (:func:`run_point`); its result depends only on that dict
(the seed is one of its entries), so results are identical whatever the worker count or the
order in which points finish.

The simulator is named ``"module:function"`` (default ``cupmech.simulate:simulate_impact``) or
``"/path/to/file.py:function"``. It is called as ``fn(gripper, phi_s=, surface_speed=, dv_ys=,
dv_zs=, phi_e=, fidelity=, quadrotor=, pneumatics=, surface=, model=, overrides=, seed=)`` and
returns an object with ``to_dict()`` (or a dict) holding at least ``outcome``; the model version
is the ``MODEL_VERSION`` constant of the simulator's module.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import time
from typing import Callable, Iterable

from cupmech.errors import CupmechInputError

__all__ = [
    "load_simulator", "simulator_model_version", "run_point", "Runner", "make_runner",
    "parse_scheduler", "default_workers", "OUTCOMES",
]

OUTCOMES = ("success", "v_failure", "a_failure", "diverged")
_SIM_CACHE: dict[str, Callable] = {}
_CALL_KEYS = ("phi_s", "surface_speed", "dv_ys", "dv_zs", "phi_e", "fidelity", "quadrotor", "pneumatics",
              "surface", "model", "overrides", "seed")


def default_workers() -> int:
    """Cores available to this process (one worker per core)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _module_of(spec: str):
    mod_name, sep, fn_name = spec.rpartition(":")
    if not sep or not fn_name.isidentifier():
        raise CupmechInputError(f"simulator: expected 'module:function' or 'file.py:function', got {spec!r}")
    if mod_name.endswith(".py"):
        alias = "cupmech_user_sim_" + hashlib.sha1(mod_name.encode()).hexdigest()[:12]
        if alias in sys.modules:
            return sys.modules[alias], fn_name
        if not os.path.isfile(mod_name):
            raise CupmechInputError(f"simulator: file {mod_name!r} not found")
        s = importlib.util.spec_from_file_location(alias, mod_name)
        module = importlib.util.module_from_spec(s)
        sys.modules[alias] = module
        try:
            s.loader.exec_module(module)
        except BaseException:
            sys.modules.pop(alias, None)
            raise
        return module, fn_name
    try:
        return importlib.import_module(mod_name), fn_name
    except ModuleNotFoundError as exc:
        raise CupmechInputError(f"simulator: cannot import module {mod_name!r} ({exc})") from None


def load_simulator(spec: str) -> Callable:
    """The simulator function named by ``spec`` (cached per process)."""
    fn = _SIM_CACHE.get(spec)
    if fn is None:
        module, name = _module_of(spec)
        fn = getattr(module, name, None)
        if not callable(fn):
            raise CupmechInputError(f"simulator: {spec!r} is not a function")
        _SIM_CACHE[spec] = fn
    return fn


def simulator_model_version(spec: str) -> str:
    """``MODEL_VERSION`` of the simulator's module (``"unversioned"`` if it has none)."""
    module, _ = _module_of(spec)
    return str(getattr(module, "MODEL_VERSION", "unversioned"))


def run_point(task: dict) -> dict:
    """Simulate one point (runs in a worker).

    Parameters
    ----------
    task : dict
        ``point_id``, ``simulator``, ``gripper`` (design file path) and the simulator's
        keyword arguments (:data:`_CALL_KEYS`, SI units).

    Returns
    -------
    dict
        The simulator's result dict plus ``point_id``, ``seed``, ``model_version`` and
        ``wall_time_s`` (measured here if the simulator does not report it).
    """
    fn = load_simulator(task["simulator"])
    kwargs = {k: task[k] for k in _CALL_KEYS if k in task}
    t0 = time.perf_counter()
    res = fn(task["gripper"], **kwargs)
    wall = time.perf_counter() - t0
    rec = res.to_dict() if hasattr(res, "to_dict") else dict(res)
    if rec.get("outcome") not in OUTCOMES:
        raise RuntimeError(f"simulator {task['simulator']} returned outcome {rec.get('outcome')!r}; expected one of {OUTCOMES}")
    rec.setdefault("wall_time_s", wall)
    rec.setdefault("model_version", simulator_model_version(task["simulator"]))
    rec["seed"] = task["seed"]
    rec["point_id"] = task["point_id"]
    return rec


def _init_worker() -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def parse_scheduler(scheduler: str | None) -> str | None:
    """Validate ``--scheduler``: None (process pool), ``"local"`` or ``"tcp://HOST:PORT"``."""
    if scheduler is None or scheduler == "local":
        return scheduler
    s = str(scheduler)
    if s.startswith(("tcp://", "tls://")):
        host, _, port = s.split("://", 1)[1].rpartition(":")
        if host and port.isdigit() and 0 < int(port) < 65536:
            return s
    raise CupmechInputError(f"--scheduler: expected 'local' or tcp://HOST:PORT (port 1-65535), got {scheduler!r}")


class Runner:
    """Runs point tasks and reports each result as soon as it finishes.

    Use as a context manager; :meth:`run` may be called repeatedly (adaptive rounds reuse the
    pool / cluster). Build with :func:`make_runner`.
    """

    kind = "serial"

    def __init__(self, workers: int = 1):
        self.workers = workers

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self) -> None:
        pass

    def run(self, tasks: Iterable[dict], on_result: Callable[[dict], None], fn: Callable = run_point) -> None:
        """Run ``tasks``; call ``on_result(record)`` in this process for every finished task.

        ``fn`` is the picklable module-level function run on each task (default
        :func:`run_point`: one impact); each task is a dict with a ``point_id``.
        """
        for t in tasks:
            on_result(_wrap(fn, t))

    def describe(self) -> str:
        return f"{self.kind} ({self.workers} worker{'s' if self.workers != 1 else ''})"


def _wrap(fn, task):
    try:
        return fn(task)
    except CupmechInputError:
        raise
    except Exception as exc:
        raise RuntimeError(f"point {task.get('point_id')} ({_describe_task(task)}) failed: {exc}") from exc


def _describe_task(task: dict) -> str:
    import math

    if not all(isinstance(task.get(k), (int, float)) for k in ("phi_s", "dv_zs", "dv_ys")):
        return str(task.get("kind", "task"))
    return (f"{os.path.basename(str(task.get('gripper')))}, phi_s={math.degrees(task.get('phi_s', 0)):.4g} deg, "
            f"dv_zs={task.get('dv_zs'):.4g}, dv_ys={task.get('dv_ys'):.4g} m/s, "
            f"phi_e={math.degrees(task.get('phi_e', 0)):.4g} deg")


class PoolRunner(Runner):
    """Local process pool (``spawn`` start method).

    The workers are replaced after about ``recycle_after`` points each (a fresh pool for the
    next batch), bounding the memory a long study can accumulate in a worker process.
    ``max_tasks_per_child`` is not used: it deadlocks on Python 3.11-3.13 (CPython gh-115634).
    """

    kind = "process pool"

    def __init__(self, workers: int, recycle_after: int = 1000):
        super().__init__(workers)
        self.recycle_after = int(recycle_after)
        self._ex = None
        self._done_in_pool = 0

    def _executor(self):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        if self._ex is not None and self._done_in_pool >= self.recycle_after * self.workers:
            self._ex.shutdown(wait=True)
            self._ex = None
        if self._ex is None:
            self._ex = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                           initializer=_init_worker)
            self._done_in_pool = 0
        return self._ex

    def close(self) -> None:
        if self._ex is not None:
            self._ex.shutdown(wait=True, cancel_futures=True)
            self._ex = None

    def run(self, tasks, on_result, fn: Callable = run_point) -> None:
        tasks = list(tasks)
        batch = max(1, self.recycle_after * self.workers)
        for i in range(0, len(tasks), batch):
            self._run_batch(tasks[i:i + batch], on_result, fn)

    def _run_batch(self, tasks, on_result, fn) -> None:
        from concurrent.futures import FIRST_COMPLETED, wait

        ex = self._executor()
        futs = {ex.submit(fn, t): t for t in tasks}
        self._done_in_pool += len(tasks)
        pending = set(futs)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    t = futs[f]
                    exc = f.exception()
                    if exc is not None:
                        if isinstance(exc, CupmechInputError):
                            raise exc
                        raise RuntimeError(f"point {t['point_id']} ({_describe_task(t)}) failed: {exc}") from exc
                    on_result(f.result())
        except BaseException:
            for f in pending:
                f.cancel()
            raise


class DaskRunner(Runner):
    """Dask distributed: a new ``LocalCluster`` (``scheduler="local"``) or an existing scheduler."""

    def __init__(self, scheduler: str, workers: int | None):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise CupmechInputError("--scheduler: Dask is not installed (pip install 'cupmech[dask]')") from None
        import logging

        self._cluster = None
        if scheduler == "local":
            n = workers or default_workers()
            super().__init__(n)
            self.kind = "dask LocalCluster"
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                         dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self._cluster)
        else:
            try:
                self.client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise CupmechInputError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
            n = sum(w.get("nthreads", 1) for w in self.client.scheduler_info().get("workers", {}).values())
            super().__init__(max(n, 1))
            self.kind = f"dask {scheduler}"

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()

    def run(self, tasks, on_result, fn: Callable = run_point) -> None:
        from distributed import as_completed

        tasks = list(tasks)
        if not tasks:
            return
        futs = self.client.map(fn, tasks, key=[f"cupmech-point-{t['point_id']}" for t in tasks], pure=False)
        by_key = {f.key: t for f, t in zip(futs, tasks)}
        try:
            for f in as_completed(futs):
                if f.status == "error":
                    t = by_key[f.key]
                    exc = f.exception()
                    if isinstance(exc, CupmechInputError):
                        raise exc
                    raise RuntimeError(f"point {t['point_id']} ({_describe_task(t)}) failed: {exc}") from exc
                on_result(f.result())
        except BaseException:
            self.client.cancel(futs)
            raise


def make_runner(scheduler: str | None = None, workers: int | None = None) -> Runner:
    """Build the runner for ``scheduler`` / ``workers`` (see the module docstring).

    Parameters
    ----------
    scheduler : str or None
        None (local process pool), ``"local"`` (Dask LocalCluster) or ``"tcp://HOST:PORT"``.
    workers : int or None
        Worker processes (default: one per core; ignored for an existing Dask scheduler).

    Raises
    ------
    CupmechInputError
        Bad scheduler string, ``workers`` < 1, Dask missing, or no connection.
    """
    scheduler = parse_scheduler(scheduler)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 1024):
        raise CupmechInputError(f"--workers: must be an integer in [1, 1024], got {workers!r}")
    if scheduler is not None:
        return DaskRunner(scheduler, workers)
    n = workers or default_workers()
    return Runner(1) if n == 1 else PoolRunner(n)
