"""Minimum terminal time search (paper Sec. III-B, Algorithm 1) and a faster batched search.

Both searchers keep the two global variables of Algorithm 1, ``T_last`` (the minimum terminal
time solved in the last call) and ``T_e`` (the time at the end of the last call), and apply the
paper's safeguards:

* when no feasible time is found, the last plan is reused with ``T = T_last - (now - T_e)``;
* when ``T < t_stop`` (0.4 s in the paper) the call returns no plan ("Null"), and the caller keeps
  flying the last trajectory.

:class:`Algorithm1` is the paper's algorithm line by line (dynamic time domain
``[0.5 T_last, 1.5 T_last]``, step refinement, dichotomy down to a 0.1 s bracket). In the first
call, when ``T_last`` does not exist yet, the terminal time is enumerated from 0 by a small step
(``init_step``) until a feasible one is found, as the text says.

:class:`FastSearch` is cupmech's search: a batched scan of a coarse grid (``coarse_step``, all T
of a chunk in one vectorised feasibility test), then a batched refinement (regula falsi on the
feasibility margin with a small window, or k-section / bisection) between the last infeasible
and the first feasible coarse point on the fine grid ``k * resolution``,
with a warm start around ``T_last - elapsed`` for replanning calls; its result ``T`` is feasible
and ``T - resolution`` is infeasible. It finds the true minimum on the fine grid provided
feasibility does not switch on and off again between two coarse grid points.

Times ``now`` are in seconds on any clock (the closed-loop simulation passes simulation time;
by default :func:`time.monotonic`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cupmech.errors import CupmechInputError
from cupmech.physics.terminal import TerminalState, terminal_arrays
from cupmech.planner.conditions import TerminalConditions, get_terminal_states
from cupmech.planner.flatness import DEFAULT_SAMPLES, FeasibilityChecker
from cupmech.planner.limits import PlannerLimits
from cupmech.planner.minjerk import PlanarTrajectory, QuadState, plan_planar
from cupmech.planner.surface import SurfacePrediction

__all__ = ["SearchResult", "Algorithm1", "FastSearch", "plan", "binding_limit", "T_STOP"]

#: the paper's stop threshold: no new plan when T < 0.4 s (Algorithm 1, lines 37-41)
T_STOP = 0.4


@dataclass(frozen=True)
class SearchResult:
    """Outcome of one replanning call.

    Attributes
    ----------
    T : float or None
        Terminal time from now [s] (None when nothing could be planned).
    terminal : TerminalState or None
        S_T = GetTerminalStates(S_p(T)).
    feasible : bool
        True when this call found a T that passes the feasibility test.
    status : str
        ``found`` (new minimum T), ``reused`` (no feasible T; last plan shifted,
        ``T = T_last - elapsed``), ``stopped`` (T < t_stop: Null, keep flying the last
        trajectory), ``infeasible`` (no feasible T and no last plan).
    n_tests : int
        Trajectories passed through the feasibility test.
    solve_time_s : float
        Wall time of the call [s].
    method : str
        ``fast`` or ``alg1``.
    cpu_time_s : float
        CPU time of the calling thread during the call [s] (excludes time the process waited
        for a shared CPU).
    """

    T: float | None
    terminal: TerminalState | None
    feasible: bool
    status: str
    n_tests: int
    solve_time_s: float
    method: str
    cpu_time_s: float = float("nan")

    @property
    def ok(self) -> bool:
        """A plan to fly: status ``found`` or ``reused`` (Algorithm 1 returns T and S_T)."""
        return self.status in ("found", "reused")

    def trajectory(self, S0: QuadState) -> PlanarTrajectory:
        """The minimum-jerk trajectory from ``S0`` (Eqs. 8-10) for this result."""
        if self.T is None or self.terminal is None or not self.T > 0:
            raise CupmechInputError(f"SearchResult.trajectory: no trajectory for status {self.status!r}")
        return plan_planar(S0, self.terminal, self.T)

    def to_dict(self) -> dict:
        return {
            "T": self.T, "terminal": None if self.terminal is None else self.terminal.to_dict(),
            "feasible": self.feasible, "status": self.status, "n_tests": self.n_tests,
            "solve_time_s": self.solve_time_s, "method": self.method, "cpu_time_s": self.cpu_time_s,
        }


def _check_common(limits, conditions, t_stop, t_max):
    if not isinstance(limits, PlannerLimits):
        raise CupmechInputError("planner: limits must be a PlannerLimits")
    if not isinstance(conditions, TerminalConditions):
        raise CupmechInputError("planner: conditions must be a TerminalConditions")
    if not (math.isfinite(t_stop) and 0 <= t_stop < 10):
        raise CupmechInputError(f"planner: t_stop must be in [0, 10) s, got {t_stop!r}")
    if not (math.isfinite(t_max) and 0.1 <= t_max <= 60):
        raise CupmechInputError(f"planner: t_max must be in [0.1, 60] s, got {t_max!r}")


class _Searcher:
    method = "?"

    def __init__(self, limits, conditions, n_samples, t_stop, t_max, clock, checker):
        _check_common(limits, conditions, t_stop, t_max)
        self.limits = limits
        self.conditions = conditions
        self.checker = checker if checker is not None else FeasibilityChecker(limits, n_samples)
        self.t_stop = float(t_stop)
        self.t_max = float(t_max)
        self.clock = clock
        self.T_last: float | None = None
        self.T_e: float | None = None
        self._now: float | None = None

    def reset(self) -> None:
        """Forget ``T_last`` and ``T_e`` (a new perch)."""
        self.T_last = None
        self.T_e = None

    # GetTerminalStates and FeasibilityTestFunction of Algorithm 1
    def _terminal(self, prediction, T):
        return get_terminal_states(prediction, T, self.conditions, self.limits.g)

    def _prepare(self, S0, prediction) -> None:
        """Per-call constants: S_0 as a (2, 3) array and the terminal state as a function of T.

        For a constant-velocity :class:`SurfacePrediction` S_T(T) is affine in T
        (Eqs. 16-19 with y_s(T) = y_s + vy_s T), so ``S_T = B0 + B1 T`` is precomputed.
        """
        self._b0 = np.array([S0.axis("y"), S0.axis("z")], dtype=float)
        self._pred = prediction
        if isinstance(prediction, SurfacePrediction):
            B = []
            for t in (0.0, 1.0):
                y, z, vy, vz, ay, az = self._terminal_arrays(prediction, np.array([t]))
                B.append(np.array([[y[0], vy[0], ay[0]], [z[0], vz[0], az[0]]]))
            self._B0, self._B1 = B[0][..., None], (B[1] - B[0])[..., None]
        else:
            self._B0 = None

    def _terminal_arrays(self, prediction, T):
        c = self.conditions
        ys, zs, vys, vzs = prediction.state(T)
        return terminal_arrays(prediction.phi_s, ys, zs, vys, vzs, c.dv_ys, c.dv_zs, c.l_zs, self.limits.g)

    def _check(self, T) -> np.ndarray:
        """Batched FeasibilityTestFunction(S_0, GetTerminalStates(S_p(T)), T) for the prepared call."""
        T = np.atleast_1d(np.asarray(T, dtype=float))
        if self._B0 is not None:
            bT = self._B0 + self._B1 * T
        else:
            y, z, vy, vz, ay, az = (np.broadcast_to(x, T.shape) for x in self._terminal_arrays(self._pred, T))
            bT = np.array([[y, vy, ay], [z, vz, az]])
        return self.checker.check_raw(self._b0, bT, T)

    def _test(self, T) -> bool:
        return bool(self._check(T)[0])

    def _finish(self, T, found, prediction, n0, t0, now, c0=None) -> SearchResult:
        """Lines 31-41 of Algorithm 1 (shared by both searchers)."""
        if found:
            status = "found"
            self.T_last, self.T_e = T, now
        elif self.T_last is not None:
            T = self.T_last - (now - self.T_e)
            self.T_last, self.T_e = T, now
            status = "reused"
        else:
            status = "infeasible"
        term = None
        if T is not None:
            if T < self.t_stop:
                status = "stopped"
            if T > 0:
                term = self._terminal(prediction, T)
        wall = time.perf_counter() - t0
        cpu = time.thread_time() - c0 if c0 is not None else float("nan")
        return SearchResult(None if T is None else float(T), term, bool(found), status,
                            self.checker.n_tests - n0, wall, self.method, cpu)

    def solve(self, S0: QuadState, prediction, now: float | None = None) -> SearchResult:
        """One replanning call with the current state ``S0`` and surface prediction."""
        t0 = time.perf_counter()
        c0 = time.thread_time()
        n0 = self.checker.n_tests
        self._prepare(S0, prediction)
        self._now = now if now is not None else self.clock()
        T, found = self._search()
        if now is None:
            now = self.clock()
        return self._finish(T, found, prediction, n0, t0, now, c0)

    def _search(self):  # pragma: no cover - abstract
        raise NotImplementedError


class Algorithm1(_Searcher):
    """Algorithm 1 of the paper, literally (see the module docstring).

    Parameters
    ----------
    limits : PlannerLimits
    conditions : TerminalConditions
    n_samples : int
        Samples of the feasibility test.
    t_stop : float
        Stop threshold [s] (paper 0.4).
    init_step : float
        Enumeration step of the first call [s] (the paper's "small step"; default 0.01 s, the
        same resolution as the step-refinement stop ``delta_T < 0.01`` of line 10).
    t_max : float
        Upper end of the first-call enumeration [s] (safeguard against endless loops).
    clock : callable
        Source of ``now`` when ``solve`` is called without it.
    """

    method = "alg1"

    def __init__(self, limits: PlannerLimits, conditions: TerminalConditions, *, n_samples: int = DEFAULT_SAMPLES,
                 t_stop: float = T_STOP, init_step: float = 0.01, t_max: float = 10.0,
                 clock=time.monotonic, checker: FeasibilityChecker | None = None):
        super().__init__(limits, conditions, n_samples, t_stop, t_max, clock, checker)
        if not (math.isfinite(init_step) and 1e-4 <= init_step <= 0.5):
            raise CupmechInputError(f"Algorithm1: init_step must be in [1e-4, 0.5] s, got {init_step!r}")
        self.init_step = float(init_step)

    def _search(self):
        if self.T_last is None:  # first loop: enumerate from 0 by a small step
            k = 1
            while k * self.init_step <= self.t_max + 1e-12:
                T = k * self.init_step
                if self._test(T):
                    return T, True
                k += 1
            return None, False
        T_last = self.T_last
        if not T_last > 0:  # safeguard: an expired plan cannot centre the time domain
            return None, False
        T_l, T_r = 0.5 * T_last, 1.5 * T_last                       # line 1
        dT = (T_r - T_l) / 5.0
        flag = False                                                 # line 2
        while not flag:                                              # line 3
            flag = self._test(T_l)                   # lines 4-5
            if not flag:                                             # line 6
                T_l = T_l + dT                                       # line 7
                if T_l > T_r:                                        # line 8
                    dT = dT / 2.0                                    # line 9
                    T_l = 0.5 * T_last + dT
                    if dT < 0.01:                                    # lines 10-12
                        break
            else:
                T_r = T_l                                            # line 19
                T_l = T_r - dT
                while T_r - T_l > 0.1:                               # lines 20-27
                    mid = 0.5 * (T_l + T_r)
                    if not self._test(mid):
                        T_l = mid
                    else:
                        T_r = mid
                break                                                # line 28
        if flag:
            return T_r, True
        return None, False


class FastSearch(_Searcher):
    """Batched coarse scan + batched bisection to the minimum feasible T on a fine grid.

    Candidate times live on the fine grid ``T = k * resolution``. One call

    1. (warm start, when a previous plan exists) tests in one batch the fine-grid window
       ``T_last - (now - T_e) +- warm_window``; if its first point is infeasible and a later one
       feasible, the first feasible point is the answer; otherwise one more window is tried,
       centred on the root of the secant of the feasibility margin across the first window;
    2. otherwise scans the coarse grid ``k * coarse_step`` in batches of ``chunk`` points and
       stops at the first batch containing a feasible point;
    3. refines the bracket (last infeasible, first feasible coarse point) on the fine grid.
       With ``interpolate`` (default) each round places the root of the feasibility margin
       (:attr:`FeasibilityChecker.last_margin`, linear between the bracket ends: regula falsi)
       and tests the ``2 window + 1`` fine points around it in one batch; otherwise, or when
       the margins do not bracket 0, it tests ``sections`` evenly spaced interior points in one
       batch (k-section; ``sections = 1`` is plain bisection). Every round shrinks the bracket
       (last infeasible, first feasible) until the two are adjacent fine-grid points.

    The result ``T`` passed the feasibility test and ``T - resolution`` did not. It is the
    minimum feasible T of the fine grid whenever feasibility does not switch on and off again
    between two coarse points (or, for the warm start, inside the window).

    Parameters
    ----------
    limits, conditions, n_samples, t_stop, t_max, clock, checker
        As :class:`Algorithm1`.
    coarse_step : float
        Coarse grid spacing [s] (default 0.05 s); rounded to a multiple of ``resolution``.
    resolution : float
        Fine grid spacing [s] (default 1 ms): the result is a multiple of it.
    chunk : int
        Coarse points per batched test (default 32, i.e. 1.6 s of T per batch).
    sections : int
        Interior points per k-section round (default 49; 1 = bisection).
    interpolate : bool
        Use the regula-falsi window rounds (default True).
    window : int
        Half width of the regula-falsi window in fine-grid points (default 3).
    warm_window : float
        Half width of the warm-start windows [s] (default 0.004 s; 0 disables the warm start).
    """

    method = "fast"

    def __init__(self, limits: PlannerLimits, conditions: TerminalConditions, *, n_samples: int = DEFAULT_SAMPLES,
                 t_stop: float = T_STOP, t_max: float = 10.0, coarse_step: float = 0.05,
                 resolution: float = 1e-3, chunk: int = 32, sections: int = 49, warm_window: float = 0.004,
                 interpolate: bool = True, window: int = 3, clock=time.monotonic,
                 checker: FeasibilityChecker | None = None):
        super().__init__(limits, conditions, n_samples, t_stop, t_max, clock, checker)
        if not (math.isfinite(resolution) and 1e-5 <= resolution <= 0.1):
            raise CupmechInputError(f"FastSearch: resolution must be in [1e-5, 0.1] s, got {resolution!r}")
        if not (math.isfinite(coarse_step) and resolution <= coarse_step <= 1.0):
            raise CupmechInputError(f"FastSearch: coarse_step must be in [resolution, 1] s, got {coarse_step!r}")
        if not (isinstance(chunk, int) and 1 <= chunk <= 10000):
            raise CupmechInputError(f"FastSearch: chunk must be an integer in [1, 10000], got {chunk!r}")
        if not (isinstance(sections, int) and 1 <= sections <= 10000):
            raise CupmechInputError(f"FastSearch: sections must be an integer in [1, 10000], got {sections!r}")
        if not (math.isfinite(warm_window) and 0 <= warm_window <= 1.0):
            raise CupmechInputError(f"FastSearch: warm_window must be in [0, 1] s, got {warm_window!r}")
        self.resolution = float(resolution)
        self.kc = max(1, int(round(coarse_step / resolution)))
        self.coarse_step = self.kc * self.resolution
        self.chunk = chunk
        self.sections = sections
        if not (isinstance(window, int) and 0 <= window <= 1000):
            raise CupmechInputError(f"FastSearch: window must be an integer in [0, 1000], got {window!r}")
        self.interpolate = bool(interpolate)
        self.window = window
        self.kw = int(round(warm_window / self.resolution))
        self.k_max = int(math.floor(self.t_max / self.resolution + 1e-9))
        self.last_path = ""  # "warm" or "scan": how the last call found its T (diagnostics)

    def minimum_time(self, S0: QuadState, prediction) -> float | None:
        """Minimum feasible T on the fine grid [s] by the cold path (no warm start), or None."""
        self._prepare(S0, prediction)
        self._now = None
        T, _ = self._search()
        return T

    def _search(self):
        res = self.resolution
        if self.kw > 0 and self.T_last is not None and self._now is not None:
            k = int(round((self.T_last - (self._now - self.T_e)) / res))
            for _ in range(2):  # window around the prediction, then around the secant root
                K = np.arange(max(1, k - self.kw), min(self.k_max, k + self.kw) + 1)
                if K.size < 2:
                    break
                ok = self._check(K * res)
                if ok.any() and not ok[0]:
                    self.last_path = "warm"
                    return round(int(K[int(np.argmax(ok))]) * res, 9), True
                mg = self.checker.last_margin
                slope = (mg[-1] - mg[0]) / (K[-1] - K[0])
                if not (np.isfinite(slope) and slope > 0):
                    break
                if ok.all():  # transition below the window
                    k = int(K[0] - math.ceil(mg[0] / slope))
                elif not ok.any():  # transition above the window
                    k = int(K[-1] + math.ceil(-mg[-1] / slope))
                else:
                    break
        self.last_path = "scan"
        K = np.arange(self.kc, self.k_max + 1, self.kc)
        k_prev, m_prev = 0, -math.inf  # T = 0 is infeasible by definition
        kb = m_b = None
        for i in range(0, K.size, self.chunk):
            Kc = K[i:i + self.chunk]
            ok = self._check(Kc * res)
            mg = self.checker.last_margin
            if ok.any():
                j = int(np.argmax(ok))
                kb, m_b = int(Kc[j]), float(mg[j])
                if j > 0:
                    k_prev, m_prev = int(Kc[j - 1]), float(mg[j - 1])
                break
            k_prev, m_prev = int(Kc[-1]), float(mg[-1])
        if kb is None:
            return None, False
        ka = k_prev
        ma, mb = m_prev, m_b
        while kb - ka > 1:
            if self.interpolate and ma < 0.0 <= mb and math.isfinite(ma):
                # regula falsi on the margin, then a small window of fine points around it
                kg = ka + (kb - ka) * (-ma) / (mb - ma)
                c = min(max(int(round(kg)), ka + 1), kb)
                Ki = np.arange(max(ka + 1, c - self.window), min(kb, c + self.window) + 1)
            else:
                m = min(self.sections, kb - ka - 1)
                Ki = np.unique(ka + np.round((kb - ka) * np.arange(1, m + 1) / (m + 1)).astype(int))
            ok = self._check(Ki * res)
            mg = self.checker.last_margin
            if ok.any():
                j = int(np.argmax(ok))
                kb, mb = int(Ki[j]), float(mg[j])
                if j > 0:
                    ka, ma = int(Ki[j - 1]), float(mg[j - 1])
            else:
                ka, ma = int(Ki[-1]), float(mg[-1])
        return round(kb * res, 9), True


def plan(S0: QuadState, prediction, conditions: TerminalConditions, limits: PlannerLimits, *,
         method: str = "fast", t_stop: float = T_STOP, **kwargs) -> SearchResult:
    """One-shot planning call (no previous plan): minimum T and the terminal state.

    Parameters
    ----------
    S0 : QuadState
        Current quadrotor state.
    prediction : SurfacePrediction
        Surface prediction from now.
    conditions : TerminalConditions
    limits : PlannerLimits
    method : {"fast", "alg1"}
    t_stop : float
        Stop threshold [s]; a T below it gives status ``stopped``.
    **kwargs
        Passed to :class:`FastSearch` or :class:`Algorithm1`.
    """
    if method == "fast":
        s = FastSearch(limits, conditions, t_stop=t_stop, **kwargs)
    elif method == "alg1":
        s = Algorithm1(limits, conditions, t_stop=t_stop, **kwargs)
    else:
        raise CupmechInputError(f"plan: method must be 'fast' or 'alg1', got {method!r}")
    return s.solve(S0, prediction, now=0.0)


#: the bounds of Eqs. (11)-(12) that :func:`binding_limit` names, with their unit
_BOUNDS = {"z_min": "m", "z_max": "m", "v_min": "m/s", "v_max": "m/s", "F_min": "N", "F_max": "N"}


def binding_limit(S0: QuadState, prediction, conditions: TerminalConditions, limits: PlannerLimits, *,
                  t_max: float = 10.0, step: float = 0.01, n_samples: int = DEFAULT_SAMPLES) -> dict:
    """The bound of Eqs. (11)-(12) that keeps a perch unplannable, for a user-facing message.

    A search that finds no T says only that none passed the test; a designer needs to know which
    limit to relax. The trajectories of T = step, 2 step, ..., t_max (the searches' range) are
    sampled as the feasibility test samples them; the T whose smallest slack (normalised by each
    range's width, or by F_max, as :meth:`FeasibilityChecker.check_raw`) is largest is the one
    closest to feasible, and its smallest slack names the binding bound.

    Returns
    -------
    dict
        ``limit`` (``z_min``, ``z_max``, ``v_min``, ``v_max``, ``F_min`` = a rotor-pair lift
        below 0, ``F_max``), ``bound`` (the limit's value), ``unit``, ``worst`` (the sampled
        quantity at its worst point on that trajectory: z [m], y' or z' [m/s], F1 or F2 [N]),
        ``T`` [s] of the closest trajectory, ``violated`` (every bound violated there) and
        ``feasible`` (True when some T of the range passes: nothing binds).
    """
    if not (math.isfinite(step) and 1e-4 <= step <= 1.0):
        raise CupmechInputError(f"binding_limit: step must be in [1e-4, 1] s, got {step!r}")
    _check_common(limits, conditions, 0.0, t_max)
    T = np.arange(1, int(math.floor(t_max / step + 1e-9)) + 1) * step
    ST = get_terminal_states(prediction, T, conditions, limits.g)
    dy, dz, fi = FeasibilityChecker(limits, n_samples).profiles(S0, ST, T)
    L = limits
    z, vy, vz = dz[0], dy[1], dz[1]
    F_lo, F_hi = np.minimum(fi.F1, fi.F2), np.maximum(fi.F1, fi.F2)
    dz_w, dv_w = L.z_max - L.z_min, L.v_max - L.v_min
    worst = {  # per bound: (normalised slack per T, the quantity at its worst sample per T)
        "z_min": ((z.min(axis=1) - L.z_min) / dz_w, z.min(axis=1)),
        "z_max": ((L.z_max - z.max(axis=1)) / dz_w, z.max(axis=1)),
        "v_min": ((np.minimum(vy, vz).min(axis=1) - L.v_min) / dv_w, np.minimum(vy, vz).min(axis=1)),
        "v_max": ((L.v_max - np.maximum(vy, vz).max(axis=1)) / dv_w, np.maximum(vy, vz).max(axis=1)),
        "F_min": (F_lo.min(axis=1) / L.F_max, F_lo.min(axis=1)),
        "F_max": ((L.F_max - F_hi.max(axis=1)) / L.F_max, F_hi.max(axis=1)),
    }
    names = list(worst)
    slack = np.nan_to_num(np.array([worst[k][0] for k in names]), nan=-np.inf)
    i = int(np.argmax(slack.min(axis=0)))
    j = int(np.argmin(slack[:, i]))
    bounds = {"z_min": L.z_min, "z_max": L.z_max, "v_min": L.v_min, "v_max": L.v_max, "F_min": 0.0, "F_max": L.F_max}
    return {"limit": names[j], "bound": bounds[names[j]], "unit": _BOUNDS[names[j]],
            "worst": float(worst[names[j]][1][i]), "T": float(T[i]),
            "violated": [k for k, s in zip(names, slack[:, i]) if s < 0], "feasible": bool(slack[:, i].min() >= 0)}
