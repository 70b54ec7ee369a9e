"""slipc from Python: deadbeat control problems of running (the spatial spring-loaded inverted
pendulum) compiled and solved by the slipc library, with numpy arrays.

This module wraps the compiled core ``slipc._slipc``: reports come from it as the JSON documents
``slipc ... --json`` prints and are given attributes here (``to_dict()`` returns the document
itself); the return map (:func:`map`, :func:`map_many`) and the domain arrays are numpy arrays
made in Rust. Nothing is computed in Python. The guide is ``docs/python.md``.
"""

from __future__ import annotations

import json
import operator
import os
import sys
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _slipc
from ._errors import (
    DomainError,
    DomainMapError,
    FileError,
    FitError,
    ObservationsError,
    InternalError,
    SlipcError,
    SolveError,
    SpecError,
    UsageError,
)

__version__: str = _slipc.__version__

#: One evaluation of the N-step return map (compiled; see ``docs/python.md``).
map = _slipc.map
#: The return map over the rows of two arrays, in parallel with the GIL released.
map_many = _slipc.map_many
#: A SLIP model (mass, leg, gravity, spring law) for :func:`map`.
Model = _slipc.Model
#: A problem's target map ``f(x0, U) - f*`` with exact Jacobians.
TargetMap = _slipc.TargetMap

APEX = ("x", "xd", "y", "yd", "z")
CONTROLS = ("theta", "phi", "kc", "kd")

__all__ = [
    "load",
    "loads",
    "map",
    "map_many",
    "Model",
    "Spec",
    "Problem",
    "Gait",
    "GaitSweep",
    "CheckReport",
    "Condition",
    "Margin",
    "Blame",
    "Solution",
    "AllSolutions",
    "Run",
    "DomainMap",
    "TargetMap",
    "SlipcError",
    "SpecError",
    "UsageError",
    "SolveError",
    "DomainError",
    "DomainMapError",
    "FileError",
    "FitError",
    "ObservationsError",
    "InternalError",
    "APEX",
    "CONTROLS",
]


def _error(code: str, message: str) -> Dict[str, Any]:
    """A CLI error object (every key present, as the CLI's JSON has them)."""
    return {"code": code, "message": message, "line": None, "column": None, "hint": None, "detail": None}


def _read_text(path: Union[str, "os.PathLike[str]"]) -> Tuple[str, str]:
    """The name and UTF-8 text of an observations file, as ``slipc fit`` reads it: a file that
    cannot be read (missing, a directory, no permission) is :class:`FileError` (code ``io``),
    one that is not UTF-8 text :class:`ObservationsError` (code ``data``)."""
    name = os.fspath(path)
    try:
        with open(name, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise FileError(_error("io", f"cannot read {name}: {e.strerror or e}")) from None
    try:
        return name, raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ObservationsError(_error("data", f"{name}: not UTF-8 text ({e})")) from None


def _grid(grid: Sequence[Any]) -> Tuple[int, int]:
    """Two whole numbers of grid points; ``(5.9, 5)`` is refused, never truncated to 5x5."""
    try:
        nx, ny = grid
    except (TypeError, ValueError):
        raise UsageError(_error("usage", f"grid must be two whole numbers (nx, ny), not {grid!r}")) from None
    out = []
    for g in (nx, ny):
        if isinstance(g, bool):
            raise UsageError(_error("usage", f"grid must be two whole numbers (nx, ny), not {grid!r}"))
        try:
            out.append(operator.index(g))
        except TypeError:
            raise UsageError(_error("usage", f"grid must be two whole numbers (nx, ny), not {grid!r}")) from None
    return out[0], out[1]


def _apexes(objs: Sequence[Mapping[str, float]]) -> np.ndarray:
    return np.array([[o[k] for k in APEX] for o in objs], dtype=float).reshape(-1, 5)


def _controls(objs: Sequence[Mapping[str, float]]) -> np.ndarray:
    return np.array([[o[k] for k in CONTROLS] for o in objs], dtype=float).reshape(-1, 4)


def load(path: Union[str, "os.PathLike[str]"]) -> "Spec":
    """Read and check the spec file ``path``; raises :class:`SpecError` (or :class:`FileError`)."""
    return Spec(_slipc.load(os.fspath(path)))


def loads(text: str, path: str = "<string>") -> "Spec":
    """Check a spec given as text (``path`` names it in diagnostics)."""
    return Spec(_slipc.loads(text, path))


class Spec:
    """A checked spec: its problems, gaits and models."""

    __slots__ = ("_spec",)

    def __init__(self, spec: Any):
        self._spec = spec

    @property
    def path(self) -> str:
        return self._spec.path

    @property
    def source(self) -> str:
        return self._spec.source

    @property
    def problems(self) -> List[str]:
        """The problems' names, in the file's order."""
        return self._spec.problems

    @property
    def gaits(self) -> List[str]:
        return self._spec.gaits

    @property
    def models(self) -> List[str]:
        return self._spec.models

    def problem(self, name: Optional[str] = None) -> "Problem":
        """The problem ``name`` (default: the first), lowered (its gait solved)."""
        return Problem(self._spec.problem(name))

    def gait(self, name: str) -> "Gait":
        """The solved reference gait ``name`` (what ``slipc gait --gait NAME`` reports)."""
        return Gait(json.loads(self._spec._gait(name)))

    def gait_sweep(
        self,
        name: str,
        start: Union[str, float],
        stop: Union[str, float],
        step: Union[str, float],
    ) -> "GaitSweep":
        """The family of gaits over the defining value ``name`` (``"running.contact_speed"``)
        from ``start`` to ``stop`` by ``step``, each continued from the previous one: what
        ``slipc gait --sweep NAME=START:STOP:STEP --json`` prints. Values are quantities as
        ``--set`` takes them (``"5m/s"``); a float is SI."""
        q = lambda v: v if isinstance(v, str) else repr(float(v))
        return GaitSweep(json.loads(self._spec._gait_sweep(name, q(start), q(stop), q(step))))

    def model(self, name: Optional[str] = None) -> Model:
        """The model ``name`` (default: the first), for :func:`map`."""
        return self._spec.model(name)

    def __repr__(self) -> str:
        return f"Spec(path={self.path!r}, problems={self.problems!r})"


class _Document:
    """A report with the JSON document of the CLI behind it."""

    __slots__ = ("_doc",)

    def __init__(self, doc: Dict[str, Any]):
        self._doc = doc

    def to_dict(self) -> Dict[str, Any]:
        """The JSON document ``slipc ... --json`` prints (a fresh copy)."""
        return json.loads(json.dumps(self._doc))


class Gait(_Document):
    """A solved reference gait: ``controls`` (period × 4), ``apex`` (5,), and the summary
    (``contact_time``, ``flight_time``, ``contact_speed``, ``step_length``,
    ``leg_compression``, ``peak_force``, ``flight_height``, ...) as attributes. ``to_dict()`` is
    the gait's object in ``slipc gait --json``'s ``gaits`` list."""

    __slots__ = ()

    @property
    def name(self) -> str:
        return self._doc["name"]

    @property
    def controls(self) -> np.ndarray:
        return _controls(self._doc["controls"])

    @property
    def apex(self) -> np.ndarray:
        return _apexes([self._doc["apex"]])[0]

    def __getattr__(self, key: str) -> Any:
        try:
            return self._doc[key]
        except KeyError:
            raise AttributeError(key) from None

    def __repr__(self) -> str:
        return f"Gait(name={self.name!r}, apex={self.apex!r})"


class GaitSweep(_Document):
    """``slipc gait --sweep``: ``sweep`` (what was swept, SI), ``rows`` (each ``value``,
    ``solved`` and its ``gait`` as a :class:`Gait`'s dictionary, or its ``failure``) and
    ``end`` (``None``, or where the family ends: ``last_solved``, ``value``, ``reason``,
    ``not_tried``). ``to_dict()`` is the CLI's document."""

    __slots__ = ()

    sweep = property(lambda self: self._doc["sweep"])
    rows = property(lambda self: self._doc["rows"])
    end = property(lambda self: self._doc["end"])

    @property
    def gaits(self) -> List["Gait"]:
        """The solved rows' gaits, in order."""
        return [Gait(r["gait"]) for r in self._doc["rows"] if r["solved"]]

    def __repr__(self) -> str:
        return f"GaitSweep(name={self.sweep['name']!r}, rows={len(self.rows)})"


@dataclass(frozen=True)
class Condition:
    """One condition of the implicit function theorem (1 counts, 2 interior, 3 rank)."""

    number: int
    holds: bool
    message: str


@dataclass(frozen=True)
class Margin:
    """An interior margin of the reference point: smallest over the steps, at ``step``;
    ``relative`` is ``value`` in the model's natural units."""

    name: str
    step: int
    value: float
    unit: str
    relative: float


@dataclass(frozen=True)
class Blame:
    """The rows and columns of ``df/dU`` to blame for a rank failure."""

    rows: List[str]
    columns: List[str]
    message: str


class CheckReport(_Document):
    """``slipc check``: the three conditions with margins, singular values and the blame."""

    __slots__ = ()

    problem = property(lambda self: self._doc["problem"])
    holds = property(lambda self: self._doc["holds"], doc="Whether all three conditions hold.")
    unknowns = property(lambda self: self._doc["unknowns"])
    criteria = property(lambda self: self._doc["criteria"])
    synergies = property(lambda self: self._doc["synergies"])
    rank = property(lambda self: self._doc["rank"])
    least_horizon = property(lambda self: self._doc["least_horizon"])

    @property
    def conditions(self) -> List[Condition]:
        return [Condition(**c) for c in self._doc["conditions"]]

    @property
    def margins(self) -> List[Margin]:
        return [Margin(**m) for m in self._doc["margins"]]

    @property
    def singular_values(self) -> np.ndarray:
        return np.array(self._doc["singular_values"], dtype=float)

    @property
    def blame(self) -> Optional[Blame]:
        b = self._doc["blame"]
        return None if b is None else Blame(**b)

    @property
    def blocks(self) -> Optional[Dict[str, Any]]:
        """The sagittal / mediolateral block structure of ``df/dU`` (Appendix B), where the
        CLI reports it: keys as in docs/cli.md; None otherwise."""
        return self._doc.get("blocks")

    def __bool__(self) -> bool:
        return bool(self.holds)

    def __repr__(self) -> str:
        return f"CheckReport(problem={self.problem!r}, holds={self.holds}, rank={self.rank})"


class Solution(_Document):
    """``slipc solve``: the deadbeat controls for a perturbed apex. ``controls`` is
    (N, 4) in the paper's angles (theta, phi in rad; kc, kd in N/m), ``apexes`` (N+1, 5)."""

    __slots__ = ()

    problem = property(lambda self: self._doc["problem"])
    residual = property(lambda self: self._doc["residual"], doc="max |f - f*| at a finer accuracy.")
    scaled_residual = property(lambda self: self._doc["scaled_residual"])
    residuals = property(
        lambda self: [dict(r) for r in self._doc["residuals"]],
        doc="Each row of equation (16): kind, equation, residual (SI, its own units) and the bound the tolerance gives it.",
    )
    one_step_distance = property(lambda self: self._doc["one_step_distance"])
    stats = property(lambda self: dict(self._doc["stats"]))

    @property
    def controls(self) -> np.ndarray:
        return _controls(self._doc["controls"])

    @property
    def chart_controls(self) -> np.ndarray:
        return np.array(self._doc["chart_controls"], dtype=float).reshape(-1, 4)

    @property
    def apexes(self) -> np.ndarray:
        return _apexes(self._doc["apexes"])

    @property
    def reference_apexes(self) -> np.ndarray:
        return _apexes(self._doc["reference_apexes"])

    @property
    def perturbation(self) -> np.ndarray:
        return _apexes([self._doc["perturbation"]])[0]

    @property
    def initial(self) -> np.ndarray:
        return _apexes([self._doc["initial"]])[0]

    def __repr__(self) -> str:
        return f"Solution(problem={self.problem!r}, residual={self.residual:.3g}, steps={len(self._doc['controls'])})"


class AllSolutions(_Document):
    """``slipc solve --all``: every distinct solution the search found at one apex.
    ``solutions`` is a list of :class:`Solution` (each with its ``straight``, ``sheet``,
    ``parity`` and ``found_by`` in ``to_dict()``), ``search`` what the search did (region, starts,
    evaluations, ``exhausted``), ``straight_error`` the straight path's failure or ``None``."""

    __slots__ = ()

    problem = property(lambda self: self._doc["problem"])
    search = property(lambda self: dict(self._doc["search"]))
    straight_error = property(lambda self: self._doc["straight_error"])

    @property
    def solutions(self) -> List["Solution"]:
        keep = ("problem", "perturbation", "initial", "reference_apexes")
        return [
            Solution(dict(s, **{k: self._doc[k] for k in keep})) for s in self._doc["solutions"]
        ]

    @property
    def parities(self) -> List[int]:
        """Each solution's sheet parity (the sign of det dF/dU against the reference's)."""
        return [s["parity"] for s in self._doc["solutions"]]

    @property
    def sheets(self) -> List[Optional[int]]:
        """Each solution's sheet: 1 the reference's own (``slipc solve``'s), 2 and on the
        reference apex's other solutions its straight path back ends at; ``None`` unnamed."""
        return [s["sheet"] for s in self._doc["solutions"]]

    @property
    def one_step_distances(self) -> np.ndarray:
        return np.array([s["one_step_distance"] for s in self._doc["solutions"]], dtype=float)

    def __repr__(self) -> str:
        return f"AllSolutions(problem={self.problem!r}, solutions={len(self._doc['solutions'])})"


class Run(_Document):
    """``slipc simulate``: a closed-loop run. Per step (K rows): ``starts``, ``apexes``
    (reached), ``references``, ``distance``, ``controls``, ``times`` (touchdown, bottom,
    liftoff, apex since the step's start), ``feet``, ``start_times``. ``stop`` says why a run
    ended early (``completed`` is False then)."""

    __slots__ = ()

    problem = property(lambda self: self._doc["problem"])
    policy = property(lambda self: self._doc["policy"])
    completed = property(lambda self: self._doc["completed"])
    reason = property(lambda self: self._doc.get("reason"))
    stop = property(lambda self: self._doc.get("stop"))

    @property
    def initial(self) -> np.ndarray:
        return _apexes([self._doc["initial"]])[0]

    def _steps(self, key: str) -> np.ndarray:
        return _apexes([s[key] for s in self._doc["steps"]])

    starts = property(lambda self: self._steps("start"))
    apexes = property(lambda self: self._steps("apex"))
    references = property(lambda self: self._steps("reference"))

    @property
    def distance(self) -> np.ndarray:
        return np.array([s["distance"] for s in self._doc["steps"]], dtype=float)

    @property
    def controls(self) -> np.ndarray:
        return _controls([s["controls"] for s in self._doc["steps"]])

    @property
    def times(self) -> np.ndarray:
        keys = ("touchdown", "bottom", "liftoff", "apex")
        return np.array([[s["times"][k] for k in keys] for s in self._doc["steps"]], dtype=float).reshape(-1, 4)

    @property
    def feet(self) -> np.ndarray:
        return np.array([s["foot"] for s in self._doc["steps"]], dtype=float).reshape(-1, 2)

    @property
    def start_times(self) -> np.ndarray:
        return np.array([s["start_time"] for s in self._doc["steps"]], dtype=float)

    def __repr__(self) -> str:
        return f"Run(problem={self.problem!r}, policy={self.policy!r}, steps={len(self._doc['steps'])}, completed={self.completed})"


class DomainMap:
    """``slipc domain``: the law's domain on a slice. Arrays are (ny, nx), row ``j`` along the
    second axis, ready for ``plt.imshow(a, origin="lower", extent=m.extent)``:
    ``in_domain`` (bool), ``distance`` (one-step distance, the smallest over the point's
    solutions; NaN outside), ``solutions`` (count), ``reference_sheet`` (bool: a solution on
    sheet 1, the reference's own, which ``slipc solve`` continues), ``controls`` ((ny, nx, N, 4), the first
    solution; NaN outside), ``boundary`` (class code at the edge, index into
    ``boundary_classes``; -1 for none). ``summary`` and ``to_dict()`` are the CLI's JSON."""

    def __init__(self, text: str, arrays: Dict[str, Any]):
        self._text = text
        self._doc: Optional[Dict[str, Any]] = None
        self.in_domain: np.ndarray = arrays["in_domain"]
        self.distance: np.ndarray = arrays["distance"]
        self.solutions: np.ndarray = arrays["solutions"]
        self.reference_sheet: np.ndarray = arrays["reference_sheet"]
        self.controls: np.ndarray = arrays["controls"]
        self.boundary: np.ndarray = arrays["boundary"]
        self.boundary_classes: Tuple[str, ...] = tuple(arrays["boundary_classes"])
        doc = self._document()
        self.axes: Tuple[str, str] = (doc["axes"][0]["name"], doc["axes"][1]["name"])
        self.summary: Dict[str, Any] = doc["summary"]
        a, b = doc["axes"]
        self.extent: Tuple[float, float, float, float] = (a["from"], a["to"], b["from"], b["to"])
        self.a: np.ndarray = np.array([p["value"][0] for p in doc["points"][: a["points"]]], dtype=float)
        self.b: np.ndarray = np.array(
            [doc["points"][j * a["points"]]["value"][1] for j in range(b["points"])], dtype=float
        )

    def _document(self) -> Dict[str, Any]:
        if self._doc is None:
            self._doc = json.loads(self._text)
        return self._doc

    def to_dict(self) -> Dict[str, Any]:
        """The JSON document of ``slipc domain --json`` (every point)."""
        return json.loads(self._text)

    def __repr__(self) -> str:
        s = self.summary
        return f"DomainMap(axes={self.axes!r}, grid={self.in_domain.shape[::-1]}, in_domain={s['in_domain']})"


ProgressLike = Union[None, bool, Callable[[int, int], Any], Any]


def _progress(progress: ProgressLike, what: str) -> Tuple[Optional[Callable[[int, int], Any]], Callable[[], None]]:
    """A ``(done, total)`` callback for ``progress`` and what closes it: nothing for
    None/False; tqdm (or a line on stderr without it) for True; ``update``/``total`` for a
    tqdm-compatible object; the function itself for a callable."""
    if progress is None or progress is False:
        return None, lambda: None
    if progress is True:
        try:
            from tqdm.auto import tqdm  # type: ignore

            progress = tqdm(desc=what, unit=" solutions")
            bar = progress

            def close() -> None:
                bar.close()

        except ImportError:
            def text(done: int, total: int) -> None:
                sys.stderr.write(f"\r{what}: {done}/{total} solutions")
                sys.stderr.flush()

            return text, lambda: sys.stderr.write("\n")
    else:
        def close() -> None:
            pass

    if hasattr(progress, "update"):
        bar = progress
        seen = [0]

        def update(done: int, total: int) -> None:
            if getattr(bar, "total", None) != total:
                try:
                    bar.total = total
                except AttributeError:
                    pass
            if done > seen[0]:
                bar.update(done - seen[0])
                seen[0] = done

        return update, close
    if callable(progress):
        return progress, close
    raise TypeError("progress: expected True, False, a callable (done, total) or a tqdm-like object")


class Problem:
    """A lowered problem: ``check``, ``solve``, ``simulate``, ``domain``, ``target_map``."""

    __slots__ = ("_p",)

    def __init__(self, p: Any):
        self._p = p

    @property
    def name(self) -> str:
        return self._p.name

    @property
    def horizon(self) -> int:
        return self._p.horizon

    @property
    def chart(self) -> List[str]:
        return self._p.chart

    @property
    def reference_apexes(self) -> np.ndarray:
        """``x*_0 … x*_N`` as (N+1, 5)."""
        return np.array(self._p._reference_apexes, dtype=float)

    def check(self) -> CheckReport:
        """The conditions of the implicit function theorem at the reference (``slipc check``)."""
        return CheckReport(json.loads(self._p._check()))

    def solve(self, perturb: Optional[Mapping[str, float]] = None) -> Solution:
        """The deadbeat controls for the reference apex plus ``perturb`` (deltas of ``x, xd,
        y, yd, z``); raises :class:`SolveError` where ``slipc solve`` exits 1."""
        return Solution(json.loads(self._p._solve(dict(perturb) if perturb else None)))

    def solve_all(
        self, perturb: Optional[Mapping[str, float]] = None, starts: Optional[int] = None
    ) -> AllSolutions:
        """Every distinct solution found at the reference apex plus ``perturb``: what
        ``slipc solve --all [--starts N] --json`` prints (docs/cli.md, "All solutions").
        Raises :class:`SolveError` where no solution is found (exit 1)."""
        return AllSolutions(
            json.loads(self._p._solve_all(dict(perturb) if perturb else None, starts))
        )

    def simulate(
        self,
        perturb: Optional[Mapping[str, float]] = None,
        steps: int = 6,
        policy: str = "first-step",
        disturb: Optional[Sequence[Tuple[int, Mapping[str, float]]]] = None,
    ) -> Run:
        """Closed-loop steps (``slipc simulate``). ``disturb`` lists ``(step, deltas)`` added
        to the apex reached at the end of that step."""
        d = [(int(s), dict(v)) for s, v in disturb] if disturb else None
        return Run(json.loads(self._p._simulate(dict(perturb) if perturb else None, steps, policy, d)))

    def domain(
        self,
        slice: Optional[Mapping[str, Tuple[float, float]]] = None,
        grid: Tuple[int, int] = (201, 201),
        stripes: int = 1,
        threads: Optional[int] = None,
        progress: ProgressLike = False,
    ) -> DomainMap:
        """The law's domain on a slice of initial apexes (``slipc domain``), e.g.
        ``slice={"x": (-4, 4), "y": (-4, 4)}``. Releases the GIL; Ctrl-C stops it within a
        level of the exploration (well under a second). ``progress``: True (tqdm, or a line on
        stderr), a ``(done, total)`` callable or a tqdm-like object; silent by default."""
        if slice is None:
            slice = {"x": (-0.5, 0.5), "y": (-0.5, 0.5)}
        callback, close = _progress(progress, f"domain {self.name}")
        try:
            text, arrays = self._p._domain(
                {str(k): (float(v[0]), float(v[1])) for k, v in slice.items()},
                _grid(grid),
                int(stripes),
                threads,
                callback,
            )
        finally:
            close()
        return DomainMap(text, arrays)

    def synergies(
        self,
        slice: Optional[Mapping[str, Tuple[float, float]]] = None,
        grid: Tuple[int, int] = (41, 41),
        rank_by: str = "domain",
        top: Optional[int] = None,
        threads: Optional[int] = None,
    ) -> Dict[str, Any]:
        """The synergy search of the problem's ``family { … }`` (``slipc synergies --json``):
        every candidate with its conditions, Appendix C properties and, with ``slice``, its
        domain on that slice; ranked by ``rank_by``. The keys are docs/cli.md's."""
        s = {str(k): (float(v[0]), float(v[1])) for k, v in slice.items()} if slice else None
        text = _slipc._synergies(self._p, s, _grid(grid), rank_by, top, threads)
        return json.loads(text)

    def fit(
        self,
        data: Union[str, "os.PathLike[str]"],
        sigma: Optional[Union[str, "os.PathLike[str]"]] = None,
        starts: int = 3,
        max_iterations: int = 50,
    ) -> Dict[str, Any]:
        """Fit the problem's ``fit { … }`` parameters to the observed maneuvers in the CSV
        file ``data`` (``slipc fit SPEC DATA --json``; docs/fitting.md): estimates with
        standard errors, correlations, chi-square, AIC, BIC, identifiability, residuals.
        ``sigma`` is the optional file of standard deviations. A bad file raises
        :class:`ObservationsError` (code ``data``) at its line and column; no law for any
        observation raises :class:`FitError`."""
        name, text = _read_text(data)
        sig = _read_text(sigma) if sigma is not None else None
        return json.loads(_slipc._fit(self._p, name, text, sig, int(starts), int(max_iterations)))

    def reach(
        self,
        perturb: Optional[Mapping[str, float]] = None,
        samples: int = 2000,
        seed: int = 1,
    ) -> Dict[str, Any]:
        """The apexes one step can reach from the reference apex plus ``perturb``, sampled
        over every control of the first step (``slipc reach --json``; docs/actuation.md,
        Appendix A). Besides the document's keys, ``reached`` is a numpy array with one row
        per reached apex and the columns named in ``reached_columns``."""
        text, rows = _slipc._reach(self._p, dict(perturb) if perturb else None, int(samples), int(seed))
        doc = json.loads(text)
        doc["reached"] = rows
        doc["reached_columns"] = [r["name"] for r in doc["ranges"]] + [
            "x", "xd", "y", "yd", "z", "displacement", "speed", "distance",
        ]
        return doc

    def target_map(self) -> TargetMap:
        """The lowered target map with ``residual(x0, U)`` and ``jacobian(x0, U)``."""
        return self._p.target_map()

    def model(self) -> Model:
        """The problem's model at its integrator accuracy, for :func:`map`."""
        return self._p.model()

    def __repr__(self) -> str:
        return repr(self._p)
