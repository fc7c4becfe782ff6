"""Multi-objective design search with optuna (imported lazily), resumable from its storage.

A parameter with a ``step`` is asked as its grid index. The trials live in an optuna SQLite storage, ``DIR/optuna.db`` (study name: the explore study's
name and fingerprint). The search runs in generations of ``population`` designs: all of a
generation's trials are asked, then evaluated together (:func:`cupmech.explore.evaluate
.evaluate_designs`, in parallel on the runner), then told. The sampler (NSGA-II or TPE) is made
afresh before each ask with a seed derived from the study seed and the trial number, and both
samplers keep their state in the storage, so a search killed at any point and started again
asks the same designs: it first asks the rest of the generation it was in, evaluates the trials
left running (their parameters are in the storage; finished points are reused from the
evaluation stores) and goes on, ending with the front of an uninterrupted search.
"""

from __future__ import annotations

import hashlib

__all__ = ["search", "trial_seed", "pareto_rows"]


def trial_seed(seed: int, number: int) -> int:
    """The sampler seed of trial ``number`` (32 bits of a hash of the study seed and the number)."""
    return int(hashlib.sha256(f"{int(seed)}:{int(number)}".encode()).hexdigest()[:8], 16)


def _optuna():
    try:
        import optuna
    except ImportError:
        from cupmech.errors import CupmechInputError

        raise CupmechInputError("optimise: optuna is not installed (pip install 'cupmech[explore]')") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def _sampler(study, number: int):
    optuna = _optuna()
    seed = trial_seed(study.seed, number)
    o = study.optimise
    if o.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=o.population)
    return optuna.samplers.NSGAIISampler(population_size=o.population, seed=seed)


def _design(study, params: dict) -> dict:
    """A trial's design [SI]: a stepped parameter is asked as its grid index (an integer, so the
    grid is exact), the others as their value."""
    return {p.key: (p.low + int(params[p.key]) * p.step if p.step else float(params[p.key])) for p in study.parameters}


def _after_ask(number: int) -> None:
    """Called after each ask (a point where a search may be killed; tests replace it)."""


def _open(study, out):
    from cupmech.explore.schema import OBJECTIVES

    optuna = _optuna()
    name = f"{study.name}-{study.fingerprint()[:16]}"
    return optuna.create_study(storage=f"sqlite:///{out / 'optuna.db'}", study_name=name, load_if_exists=True,
                               directions=[OBJECTIVES[o][0] for o in study.optimise.objectives],
                               sampler=_sampler(study, 0))


def _values(row: dict, objectives) -> list[float]:
    return [float(row[o]) if row[o] == row[o] else 0.0 for o in objectives]


def search(study, out, evaluate, progress=None) -> list:
    """Run (or resume) the search; returns the storage's trials.

    Parameters
    ----------
    study : cupmech.explore.schema.ExploreStudy
    out : pathlib.Path
        The explore run's folder (``optuna.db``).
    evaluate : callable
        ``evaluate(designs: list[dict], batch: str) -> list[row]`` (the objectives of each).
    """
    _optuna()
    from optuna.distributions import FloatDistribution, IntDistribution
    from optuna.trial import TrialState

    from cupmech.explore.evaluate import design_id

    o = study.optimise
    total = o.population * o.generations
    st = _open(study, out)
    dists = {p.key: (IntDistribution(0, round((p.high - p.low) / p.step)) if p.step else FloatDistribution(p.low, p.high))
             for p in study.parameters}
    while True:
        n = len(st.trials)
        running = [t for t in st.trials if t.state == TrialState.RUNNING]
        if n < total and (n % o.population or not running):
            st = _open(study, out)
            end = min(total, (n // o.population + 1) * o.population)     # the end of this generation
            while len(st.trials) < end:
                st.sampler = _sampler(study, len(st.trials))
                tr = st.ask(dists)
                tr.set_user_attr("design_id", design_id(_design(study, tr.params)))
                _after_ask(tr.number)
            continue
        if not running:
            break
        gen = running[0].number // o.population
        rows = evaluate([_design(study, t.params) for t in running], f"opt{gen:03d}")
        for t, r in zip(running, rows):
            if r.get("infeasible"):     # no lip law fits its lip: not a design the front can hold
                st.tell(t.number, state=TrialState.FAIL)
            else:
                st.tell(t.number, _values(r, o.objectives))
    return st.trials


def pareto_rows(study, out) -> list[dict]:
    """The non-dominated trials of the storage: number, parameters [SI], objective values."""
    st = _open(study, out)
    best = sorted(st.best_trials, key=lambda t: t.number)
    return [{"trial": t.number, "design_id": t.user_attrs.get("design_id"),
             **{f"param:{k}": v for k, v in _design(study, t.params).items()},
             **dict(zip(study.optimise.objectives, map(float, t.values)))} for t in best]
