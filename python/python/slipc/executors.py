"""Domain maps and synergy searches on any :class:`concurrent.futures.Executor`: a Dask
``Client.get_executor()``, a :class:`~concurrent.futures.ProcessPoolExecutor`, Ray's.

``Problem.domain(…, executor=ex)`` and ``Problem.synergies(…, executor=ex)`` come here. The
work is split into the shards the command line already has (``slipc domain --shard i/n``:
stripes ``i, i+n, …``; ``slipc synergies --shard i/n``: candidates ``i-1, i-1+n, …``); each task
runs one shard in the worker's process and sends back the bytes of the shard's state file (so
no shared file system is needed), and the caller merges them with the commands layer's merge,
which checks every shard's fingerprint against the map or search asked for. The merged
document is the single-process one byte for byte, whatever the number of workers or the order
the shards come back in (they are merged in shard order, and the merges do not depend on it).

Nothing is computed here: a task is one call of the compiled module (``Problem._domain_shard``,
``_synergies_shard``), the merge another (``_domain_merge_bytes``, ``_synergies_merge_bytes``).
What this module owns is the sending: which shards, retries of a shard whose worker died
(bounded; a slipc error is the shard's answer and is never retried), and progress.
"""

from __future__ import annotations

import concurrent.futures as _cf
import math as _math
import os as _os
import sys as _sys
import time as _time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from . import _slipc
from ._errors import SlipcError, UsageError

__all__ = [
    "DOMAIN_SHARD_STRIPES",
    "SYNERGY_SHARD_CANDIDATES",
    "RETRIES",
    "ShardError",
    "domain",
    "domain_shard",
    "domain_merge",
    "synergies",
    "synergies_shard",
    "synergies_merge",
    "fit",
]

#: Stripes per shard of a domain map when ``shard_size`` is not given (see
#: ``benches/dask_scaling.py`` and docs/python.md, "On a cluster"): every shard recomputes
#: the coarse map that seeds the stripes, so fewer, larger shards cost less overhead.
DOMAIN_SHARD_STRIPES = 4
#: Candidates per shard of a synergy search when ``shard_size`` is not given.
SYNERGY_SHARD_CANDIDATES = 8
#: How many times a shard whose task failed for another reason than a slipc error (its worker
#: died, the connection to it was lost) is sent again before the call gives up.
RETRIES = 2

# A hidden test hook (as `slipc domain --stop-after K` is one): a path, copied into every task;
# the first task to create the file there kills its own worker process.
_TEST_KILL_ONCE: Optional[str] = None


class ShardError(RuntimeError):
    """A shard could not be computed: its task failed ``attempts`` times for reasons other than
    a slipc error (a worker that died, a lost connection), or the executor could not take it
    again (a :class:`~concurrent.futures.ProcessPoolExecutor` is broken once one of its workers
    dies; Dask's executor moves the task to another worker). The last failure is chained
    (``__cause__``)."""

    def __init__(self, message: str, shard: Tuple[int, int], attempts: int):
        super().__init__(message)
        self.shard = shard
        self.attempts = attempts


# ---------------------------------------------------------------------------------------------
# The worker's side: a task runs one shard and returns its bytes.

_PROBLEMS: Dict[Tuple[str, str, str], Any] = {}


def _problem(source: str, path: str, name: str) -> Any:
    """The lowered problem of a task, kept per worker process: the shards of one call (and of
    the next) lower the spec once per process, not once per shard."""
    key = (source, path, name)
    p = _PROBLEMS.get(key)
    if p is None:
        if len(_PROBLEMS) >= 8:
            _PROBLEMS.clear()
        # The text has the caller's overrides spliced in already: loaded as it is, it is the
        # same checked text, so the shard's fingerprint is the caller's.
        # A name is looked up among the declared models' problems first, as the CLI does.
        spec = _slipc.loads(source, path, None)
        p = _PROBLEMS[key] = spec.declared_problem(name) if name in spec.declared_problems else spec.problem(name)
    return p


def _maybe_die(payload: Dict[str, Any]) -> None:
    path = payload.get("kill_once")
    if not path:
        return
    try:
        fd = _os.open(path, _os.O_CREAT | _os.O_EXCL | _os.O_WRONLY)
    except FileExistsError:
        return
    _os.close(fd)
    _os._exit(70)


def _domain_task(payload: Dict[str, Any], shard: Tuple[int, int], attempt: int = 0) -> bytes:
    _maybe_die(payload)
    p = _problem(payload["source"], payload["path"], payload["problem"])
    return p._domain_shard(payload["slice"], payload["grid"], payload["stripes"], shard, payload["threads"])


def _fit_task(payload: Dict[str, Any], shard: Tuple[int, int], attempt: int = 0) -> bytes:
    """Start ``shard[0] - 1`` of the fit's multi-start. A slipc error is returned, not raised:
    the caller raises the first start's, as one process would."""
    _maybe_die(payload)
    p = _problem(payload["source"], payload["path"], payload["problem"])
    try:
        return _slipc._fit_start(
            p, payload["data"], payload["sigma"], payload["starts"], payload["max_iterations"], shard[0] - 1
        ).encode()
    except SlipcError as e:
        return e  # type: ignore[return-value]


def _declared(p: Any) -> bool:
    """Whether the native problem ``p`` is on a declared model (its search has no
    robustness study; its slice names the model's section coordinates)."""
    return isinstance(p, _slipc.DeclaredProblem)


def _synergies_task(payload: Dict[str, Any], shard: Tuple[int, int], attempt: int = 0) -> bytes:
    _maybe_die(payload)
    p = _problem(payload["source"], payload["path"], payload["problem"])
    if _declared(p):
        return _slipc._declared_synergies_shard(p, shard, payload["slice"], payload["grid"], payload["threads"],
                                                payload["runs"], payload["steps"], payload["noise"], payload["seed"])
    return _slipc._synergies_shard(
        p, shard, payload["slice"], payload["grid"], payload["threads"], payload["runs"], payload["steps"],
        payload["noise"], payload["seed"],
    )


# ---------------------------------------------------------------------------------------------
# The caller's side.


def _retry_worthy(e: BaseException) -> bool:
    """Whether a failed task is worth sending again: not when it is a slipc error (the same
    shard fails the same way everywhere) or the caller's interrupt."""
    return isinstance(e, Exception) and not isinstance(e, SlipcError)


def _send(
    executor: _cf.Executor,
    task: Callable[[Dict[str, Any], Tuple[int, int], int], bytes],
    payload: Dict[str, Any],
    n: int,
    retries: int,
    on_done: Callable[[int], None],
) -> List[Tuple[str, bytes]]:
    """Shards ``1/n … n/n`` of ``task`` sent to ``executor``; a shard whose task fails for a
    retry-worthy reason is sent again, at most ``retries`` times. ``[(name, bytes), …]`` in
    shard order."""
    if not isinstance(retries, int) or isinstance(retries, bool) or retries < 0:
        raise UsageError(_usage(f"retries must be a whole number >= 0, not {retries!r}"))
    results: Dict[int, bytes] = {}
    failures: Dict[int, int] = {}
    pending: Dict[_cf.Future, int] = {}

    def submit(i: int) -> None:
        try:
            # The attempt is an argument so that a second attempt is a new task: Dask keys a
            # task by its arguments and would answer the same key with the same failure.
            pending[executor.submit(task, payload, (i, n), failures.get(i, 0))] = i
        except Exception as e:
            raise ShardError(
                f"the executor cannot take shard {i}/{n}{' again' if failures.get(i) else ''} ({type(e).__name__}: {e}); "
                "a ProcessPoolExecutor is broken once one of its workers dies, Dask's executor moves the task to another worker",
                (i, n),
                failures.get(i, 0),
            ) from e

    try:
        for i in range(1, n + 1):
            submit(i)
        while pending:
            done, _ = _cf.wait(list(pending), return_when=_cf.FIRST_COMPLETED)
            for f in done:
                i = pending.pop(f)
                try:
                    results[i] = f.result()
                except BaseException as e:
                    if not _retry_worthy(e):
                        raise
                    failures[i] = failures.get(i, 0) + 1
                    if failures[i] > retries:
                        raise ShardError(
                            f"shard {i}/{n} failed {failures[i]} times, the last with {type(e).__name__}: {e}",
                            (i, n),
                            failures[i],
                        ) from e
                    submit(i)
                    continue
                on_done(i)
    finally:
        for f in pending:
            f.cancel()
    return [(f"shard {i}/{n}", results[i]) for i in range(1, n + 1)]


def _usage(message: str) -> Dict[str, Any]:
    return {"code": "usage", "message": message, "line": None, "column": None, "hint": None, "detail": None}


def _shard_count(total: int, shard_size: Optional[int], default: int, what: str) -> int:
    size = default if shard_size is None else shard_size
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise UsageError(_usage(f"shard_size must be a whole number >= 1 ({what} per shard), not {shard_size!r}"))
    return max(1, _math.ceil(total / size))


def _reporter(progress: Any, what: str, unit: str, n: int, weights: Sequence[int]) -> Tuple[Callable[[int], None], Callable[[], None]]:
    """Progress as for local work: ``True`` a tqdm bar (a line on stderr without tqdm) over the
    shards with the ``unit``s per second of the shards done, a callable ``callback(done, n)``,
    a tqdm-like object driven by ``update``; silent for None/False."""
    start = _time.monotonic()
    state = {"done": 0, "units": 0}
    if progress is None or progress is False:
        return lambda i: None, lambda: None
    bar = None
    if progress is True:
        try:
            from tqdm.auto import tqdm  # type: ignore

            bar = tqdm(total=n, desc=what, unit=" shards")
        except ImportError:
            bar = None

            def line(i: int) -> None:
                state["done"] += 1
                state["units"] += weights[i - 1]
                rate = state["units"] / max(_time.monotonic() - start, 1e-9)
                _sys.stderr.write(f"\r{what}: {state['done']}/{n} shards, {rate:.0f} {unit}/s")
                _sys.stderr.flush()

            return line, lambda: _sys.stderr.write("\n")
    elif hasattr(progress, "update"):
        bar = progress
        try:
            if getattr(bar, "total", None) != n:
                bar.total = n
        except AttributeError:
            pass
    elif not callable(progress):
        raise TypeError("progress: expected True, False, a callable (done, total) or a tqdm-like object")

    def done(i: int) -> None:
        state["done"] += 1
        state["units"] += weights[i - 1]
        if bar is not None:
            bar.update(1)
            if hasattr(bar, "set_postfix_str"):
                rate = state["units"] / max(_time.monotonic() - start, 1e-9)
                bar.set_postfix_str(f"{rate:.0f} {unit}/s")
        else:
            progress(state["done"], n)

    def close() -> None:
        if progress is True and bar is not None:
            bar.close()

    return done, close


def _bounds(slice: Optional[Any]) -> Optional[Dict[str, Tuple[Any, Any]]]:
    if slice is None:
        return None
    b = lambda v: v if isinstance(v, str) else float(v)
    return {str(k): (b(v[0]), b(v[1])) for k, v in slice.items()}


def _check_executor(executor: Any) -> None:
    if not callable(getattr(executor, "submit", None)):
        raise TypeError(f"executor: expected a concurrent.futures.Executor (with submit), not {type(executor).__name__}")
    # A forked worker inherits this process's thread pool without its threads: its first
    # parallel call would wait for them for ever. Refused before anything is sent.
    ctx = getattr(executor, "_mp_context", None)
    if isinstance(executor, _cf.ProcessPoolExecutor) and ctx is not None and ctx.get_start_method() == "fork":
        raise UsageError(_usage(
            "executor: a ProcessPoolExecutor that forks its workers cannot run slipc (a forked child has its "
            "parent's thread pool without the threads); give it mp_context=multiprocessing.get_context(\"spawn\") "
            "or \"forkserver\""
        ))


def _source(problem: Any) -> Tuple[str, str, str]:
    spec = problem._spec
    return spec.source, spec.path, problem.name


# Domain maps.


def domain_shard(problem: Any, slice: Dict[str, Tuple[Any, Any]], grid: Tuple[int, int], stripes: int,
                 shard: Tuple[int, int], threads: Optional[int] = None) -> bytes:
    """Shard ``shard=(i, n)`` of the map explored here; the bytes of its state file (what
    ``slipc domain --shard i/n --checkpoint F`` writes into ``F``), no file written."""
    from . import _grid

    return problem._p._domain_shard(_bounds(slice), _grid(grid), int(stripes), (int(shard[0]), int(shard[1])), threads)


def domain_merge(problem: Any, shards: Sequence[Tuple[str, bytes]], slice: Dict[str, Tuple[Any, Any]],
                 grid: Tuple[int, int], stripes: int, figure: Any = None, csv: Any = None, sheets: Any = None,
                 figure_style: Any = None) -> Any:
    """The shards' bytes ``[(name, bytes), …]`` merged into the map ``problem.domain(slice,
    grid, stripes)`` makes in one process, byte for byte; a shard of another map (spec, problem,
    slice, grid or stripes: another fingerprint), a stripe given twice, a missing or unfinished
    shard is refused with :class:`~slipc.DomainMapError` naming it, never merged."""
    from . import DomainMap, _grid, _path, _paths, _style

    sheet_list = None if sheets is None else ",".join("unnamed" if k is None else str(k) for k in sheets)
    text, arrays = problem._p._domain_merge_bytes(
        _bounds(slice), _grid(grid), int(stripes), [(str(k), bytes(v)) for k, v in shards],
        _paths(figure), _path(csv), sheet_list, figure_style=_style(figure_style),
    )
    return DomainMap(text, arrays)


def domain(problem: Any, executor: Any, slice: Dict[str, Tuple[Any, Any]], grid: Tuple[int, int], stripes: int,
           threads: Optional[int] = None, progress: Any = False, figure: Any = None, csv: Any = None,
           sheets: Any = None, shard_size: Optional[int] = None, retries: int = RETRIES,
           figure_style: Any = None) -> Any:
    """``problem.domain(…, executor=…)``: the map's ``stripes`` in shards of ``shard_size``
    stripes (default :data:`DOMAIN_SHARD_STRIPES`) on ``executor``, ``threads`` per task."""
    from . import _grid

    _check_executor(executor)
    nx, ny = _grid(grid)
    n = _shard_count(int(stripes), shard_size, DOMAIN_SHARD_STRIPES, "stripes")
    source, path, name = _source(problem)
    payload = {
        "source": source, "path": path, "problem": name, "slice": _bounds(slice), "grid": (nx, ny),
        "stripes": int(stripes), "threads": threads, "kill_once": _TEST_KILL_ONCE,
    }
    # The grid points of each shard's stripes, for the points per second (row j is in stripe
    # j * stripes // ny, the explorer's rule).
    k = int(stripes)
    rows = [sum(1 for j in range(ny) if (j * k // ny) % n == i) for i in range(n)] if 1 <= k <= ny else [0] * n
    done, close = _reporter(progress, f"domain {name}", "points", n, [r * nx for r in rows])
    try:
        shards = _send(executor, _domain_task, payload, n, retries, done)
    finally:
        close()
    return domain_merge(problem, shards, slice, (nx, ny), k, figure, csv, sheets, figure_style)


# Synergy searches.


def _synergy_payload(problem: Any, slice: Any, grid: Tuple[int, int], threads: Optional[int], runs: int,
                     steps: int, noise: Any, seed: int) -> Dict[str, Any]:
    from . import _grid

    source, path, name = _source(problem)
    return {
        "source": source, "path": path, "problem": name, "slice": _bounds(slice), "grid": _grid(grid),
        "threads": threads, "runs": int(runs), "steps": int(steps), "noise": dict(noise) if noise else None,
        "seed": int(seed), "kill_once": _TEST_KILL_ONCE,
    }


def synergies_shard(problem: Any, shard: Tuple[int, int], slice: Any = None, grid: Tuple[int, int] = (41, 41),
                    threads: Optional[int] = None, runs: int = 0, steps: int = 10, noise: Any = None,
                    seed: int = 1) -> bytes:
    """Shard ``shard=(i, n)`` of the search evaluated here; the bytes of its shard file (what
    ``slipc synergies --shard i/n --out F`` writes), no file written."""
    p = _synergy_payload(problem, slice, grid, threads, runs, steps, noise, seed)
    if _declared(problem._p):
        return _slipc._declared_synergies_shard(problem._p, (int(shard[0]), int(shard[1])), p["slice"], p["grid"],
                                                threads, p["runs"], p["steps"], p["noise"], p["seed"])
    return _slipc._synergies_shard(problem._p, (int(shard[0]), int(shard[1])), p["slice"], p["grid"], threads,
                                   p["runs"], p["steps"], p["noise"], p["seed"])


def synergies_merge(problem: Any, shards: Sequence[Tuple[str, bytes]], slice: Any = None,
                    grid: Tuple[int, int] = (41, 41), runs: int = 0, steps: int = 10, noise: Any = None,
                    seed: int = 1, rank_by: str = "domain", top: Optional[int] = None, figure: Any = None,
                    csv: Any = None, figure_style: Any = None) -> Any:
    """The shards' bytes ``[(name, bytes), …]`` merged into the report of the search these
    arguments define, byte for byte the single run's; a shard of another search (another
    fingerprint), a shard given twice or missing is refused with :class:`~slipc.UsageError`
    naming it, never merged."""
    from . import SynergyReport, _path, _paths, _style
    import json

    p = _synergy_payload(problem, slice, grid, None, runs, steps, noise, seed)
    if _declared(problem._p):
        text = _slipc._declared_synergies_merge_bytes(
            problem._p, [(str(k), bytes(v)) for k, v in shards], p["slice"], p["grid"], rank_by, top,
            _paths(figure), _path(csv), _style(figure_style), p["runs"], p["steps"], p["noise"], p["seed"],
        )
        return SynergyReport(json.loads(text))
    text = _slipc._synergies_merge_bytes(
        problem._p, [(str(k), bytes(v)) for k, v in shards], p["slice"], p["grid"], p["runs"], p["steps"],
        p["noise"], p["seed"], rank_by, top, _paths(figure), _path(csv), figure_style=_style(figure_style),
    )
    r = SynergyReport(json.loads(text))
    return r


def synergies(problem: Any, executor: Any, slice: Any = None, grid: Tuple[int, int] = (41, 41),
              rank_by: str = "domain", top: Optional[int] = None, threads: Optional[int] = None, runs: int = 0,
              steps: int = 10, noise: Any = None, seed: int = 1, figure: Any = None, csv: Any = None,
              progress: Any = False, shard_size: Optional[int] = None, retries: int = RETRIES,
              figure_style: Any = None) -> Any:
    """``problem.synergies(…, executor=…)``: the family's candidates in shards of
    ``shard_size`` (default :data:`SYNERGY_SHARD_CANDIDATES`) on ``executor``."""
    _check_executor(executor)
    count = problem._p._family_count
    if count is None:
        # No family: the local call says so, as the CLI does.
        return problem.synergies(slice=slice, grid=grid, rank_by=rank_by, top=top)
    n = min(_shard_count(count, shard_size, SYNERGY_SHARD_CANDIDATES, "candidates"), max(count, 1))
    payload = _synergy_payload(problem, slice, grid, threads, runs, steps, noise, seed)
    weights = [len(range(i, count, n)) for i in range(n)]
    done, close = _reporter(progress, f"synergies {problem.name}", "candidates", n, weights)
    try:
        shards = _send(executor, _synergies_task, payload, n, retries, done)
    finally:
        close()
    return synergies_merge(problem, shards, slice, grid, runs, steps, noise, seed, rank_by, top, figure, csv,
                           figure_style)


# Fits.


def fit(problem: Any, executor: Any, data: Any, sigma: Any = None, starts: int = 3, max_iterations: int = 50,
        progress: Any = False, retries: int = RETRIES) -> Any:
    """``problem.fit(…, executor=…)``: each start of the multi-start a task on ``executor``
    (the observations sent as text, so no shared file system is needed), the report made from
    their outcomes here, bit for bit the one-process report. The best start is run once more
    here, for the refinement that continues from it."""
    from . import FitReport
    import json

    _check_executor(executor)
    d = _slipc._fit_read(_os.fspath(data))
    sg = None if sigma is None else _slipc._fit_read(_os.fspath(sigma))
    n = _slipc._fit_start_count(problem._p, int(starts), int(max_iterations))
    source, path, name = _source(problem)
    payload = {
        "source": source, "path": path, "problem": name, "data": d, "sigma": sg, "starts": int(starts),
        "max_iterations": int(max_iterations), "kill_once": _TEST_KILL_ONCE,
    }
    done, close = _reporter(progress, f"fit {name}", "starts", n, [1] * n)
    try:
        outs = _send(executor, _fit_task, payload, n, retries, done)
    finally:
        close()
    for _, o in outs:
        if isinstance(o, BaseException):
            raise o
    text = _slipc._fit_from_starts(problem._p, d, sg, int(starts), int(max_iterations), [o.decode() for _, o in outs])
    return FitReport(json.loads(text))
