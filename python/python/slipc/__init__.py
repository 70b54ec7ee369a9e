"""slipc from Python: deadbeat control problems of running (the spatial spring-loaded inverted
pendulum) compiled and solved by the slipc library, with numpy arrays.

This module wraps the compiled core ``slipc._slipc``: reports come from it as the JSON documents
``slipc ... --json`` prints and are given attributes here (``to_dict()`` returns the document
itself); the return map (:func:`map`, :func:`map_many`) and the domain arrays are numpy arrays
made in Rust. Nothing is computed in Python. The guide is ``docs/python.md``.
"""

from __future__ import annotations

import html as _html
from collections.abc import Mapping as _Mapping
import json as _json
import operator as _operator
import os as _os
import sys as _sys
from dataclasses import dataclass as _dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as _np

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
    "fmt",
    "domain_merge",
    "synergies_merge",
    "map",
    "map_many",
    "Model",
    "Spec",
    "Problem",
    "DeclaredAllSolutions",
    "DeclaredProblem",
    "DeclaredReach",
    "DeclaredRun",
    "DeclaredSolution",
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
    "StudyReport",
    "CompileReport",
    "SynergyReport",
    "FitReport",
    "FitComparison",
    "Reach",
    "TimeLaw",
    "FmtReport",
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
            out.append(_operator.index(g))
        except TypeError:
            raise UsageError(_error("usage", f"grid must be two whole numbers (nx, ny), not {grid!r}")) from None
    return out[0], out[1]


def _apexes(objs: Sequence[Mapping[str, float]]) -> _np.ndarray:
    return _np.array([[o[k] for k in APEX] for o in objs], dtype=float).reshape(-1, 5)


def _controls(objs: Sequence[Mapping[str, float]]) -> _np.ndarray:
    return _np.array([[o[k] for k in CONTROLS] for o in objs], dtype=float).reshape(-1, 4)


def _overrides(set: Optional[Mapping[str, Any]]) -> Optional[List[str]]:
    """``{"running.contact_speed": "7.5 m/s", "sprinter.mass": 80}`` as the CLI's ``--set
    NAME=VALUE`` arguments (a number is SI, written so that it reads back to the same double)."""
    if not set:
        return None
    out = []
    for k, v in set.items():
        if isinstance(v, bool) or not isinstance(v, (str, int, float)):
            raise UsageError(_error("usage", f"set: `{k}` must be a quantity such as \"7.5 m/s\" or a number, not {v!r}"))
        out.append(f"{k}={v if isinstance(v, str) else repr(float(v))}")
    return out


def _style(style: Optional[Mapping[str, Any]]) -> Optional[Dict[str, Any]]:
    """A call's ``figure_style`` as the plain dict the extension reads (``range`` a dict of
    axis name to ``(lo, hi)``); the extension checks it as the CLI checks its flags."""
    if style is None:
        return None
    out = dict(style)
    if isinstance(out.get("range"), _Mapping):
        out["range"] = {str(k): tuple(v) for k, v in out["range"].items()}
    if "color_range" in out and out["color_range"] is not None:
        out["color_range"] = tuple(out["color_range"])
    return out


def _paths(p: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]]) -> Optional[List[str]]:
    """One figure path or several (PNG or SVG by the extension, as ``--figure`` takes them)."""
    if p is None:
        return None
    if isinstance(p, (str, _os.PathLike)):
        return [_os.fspath(p)]
    return [_os.fspath(x) for x in p]


def _path(p: Union[None, str, "os.PathLike[str]"]) -> Optional[str]:
    return None if p is None else _os.fspath(p)


def load(path: Union[str, "os.PathLike[str]"], set: Optional[Mapping[str, Any]] = None) -> "Spec":
    """Read and check the spec file ``path`` with the overrides ``set`` (``slipc --set``, e.g.
    ``{"running.contact_speed": "7.5 m/s"}``); raises :class:`SpecError` (or
    :class:`FileError`)."""
    return Spec(_slipc.load(_os.fspath(path), _overrides(set)))


def loads(text: str, path: str = "<string>", set: Optional[Mapping[str, Any]] = None) -> "Spec":
    """Check a spec given as text (``path`` names it in diagnostics), with the overrides
    ``set``."""
    return Spec(_slipc.loads(text, path, _overrides(set)))


def fmt(paths: Union[str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]], check: bool = False) -> "FmtReport":
    """``slipc fmt [--check] FILES… --json``: format spec files in place in the canonical
    layout (atomically, comments kept), or with ``check`` only say which are not formatted.
    ``status`` is the CLI's exit status (0 fine, 1 ``check`` found work, 2 an error)."""
    text, status = _slipc._fmt(_paths(paths), bool(check))
    return FmtReport(_json.loads(text), status)


def domain_merge(
    shards: Sequence[Union[str, "os.PathLike[str]"]],
    out: Union[str, "os.PathLike[str]"],
    figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
    csv: Union[None, str, "os.PathLike[str]"] = None,
    sheets: Optional[Sequence[Union[int, str, None]]] = None,
    figure_style: Optional[Mapping[str, Any]] = None,
) -> "DomainMap":
    """``slipc domain merge SHARDS --out FILE``: the state files of every shard
    (``Problem.domain(shard=…, checkpoint=…)``) merged into the result of one run, written to
    ``out``; the same map a single run makes, byte for byte. ``figure_style`` as for
    :meth:`Problem.domain`."""
    sheet_list = None if sheets is None else ",".join("unnamed" if k is None else str(k) for k in sheets)
    text, arrays = _slipc._domain_merge(
        _paths(shards), _os.fspath(out), _paths(figure), _path(csv), sheet_list, figure_style=_style(figure_style)
    )
    return DomainMap(text, arrays)


def synergies_merge(
    shards: Sequence[Union[str, "os.PathLike[str]"]],
    rank_by: str = "domain",
    top: Optional[int] = None,
    figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
    csv: Union[None, str, "os.PathLike[str]"] = None,
    figure_style: Optional[Mapping[str, Any]] = None,
) -> "SynergyReport":
    """``slipc synergies merge SHARDS``: the shards' results (``Problem.synergies(shard=…,
    out=…)``) merged and ranked as one search ranks them."""
    return SynergyReport(_json.loads(_slipc._synergies_merge(
        _paths(shards), rank_by, top, _paths(figure), _path(csv), figure_style=_style(figure_style)
    )))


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
        return Problem(self._spec.problem(name), self)

    def gait(self, name: str) -> "Gait":
        """The solved reference gait ``name`` (what ``slipc gait --gait NAME`` reports)."""
        return Gait(_json.loads(self._spec._gait(name)))

    def gait_sweep(
        self,
        name: str,
        start: Union[str, float],
        stop: Union[str, float],
        step: Union[str, float],
        csv: Union[None, str, "os.PathLike[str]"] = None,
    ) -> "GaitSweep":
        """The family of gaits over the defining value ``name`` (``"running.contact_speed"``)
        from ``start`` to ``stop`` by ``step``, each continued from the previous one: what
        ``slipc gait --sweep NAME=START:STOP:STEP --json`` prints. Values are quantities as
        ``--set`` takes them (``"5m/s"``); a float is SI. ``csv`` also writes the rows (``--csv``)."""
        q = lambda v: v if isinstance(v, str) else repr(float(v))
        return GaitSweep(_json.loads(self._spec._gait_sweep(name, q(start), q(stop), q(step), _path(csv))))

    @property
    def declared_models(self) -> List[str]:
        """The declared hybrid models' names (docs/models.md)."""
        return self._spec.declared_models

    def check(self) -> "_Document":
        """``slipc check SPEC --json``: every problem's conditions and every declared model's
        report (its declarations and the step from its declared state)."""
        return _Document(_json.loads(self._spec._check_all()))

    @property
    def declared_problems(self) -> List[str]:
        """The problems on declared models' gaits (docs/models.md)."""
        return self._spec.declared_problems

    @property
    def declared_gaits(self) -> List[str]:
        """The periodic gaits of declared models."""
        return self._spec.declared_gaits

    def declared_gait(self, name: str) -> "_Document":
        """The periodic gait ``name`` of a declared model, solved: what ``slipc gait --gait
        NAME --json`` lists under ``declared`` (``coordinate_names``, ``coordinates``, ``next``,
        ``controls``, ``residual``, ``events``, ...)."""
        return _Document(_json.loads(self._spec._declared_gait(name)))

    def declared_problem(self, name: str) -> "DeclaredProblem":
        """The problem ``name`` on a declared model's gait, lowered (its gait solved)."""
        return DeclaredProblem(self._spec.declared_problem(name), self)

    def declared_step(self, name: str, coords: Sequence[float], controls: Sequence[float]):
        """One step of the declared model ``name`` from its section coordinates ``coords``
        under ``controls``: ``(next, d_coords, d_controls)`` as numpy arrays (the next
        coordinates and the section map's exact Jacobians)."""
        nxt, a, b = self._spec._declared_step(name, [float(v) for v in coords], [float(v) for v in controls])
        return _np.array(nxt), _np.array(a), _np.array(b)

    def model(self, name: Optional[str] = None) -> Model:
        """The model ``name`` (default: the first), for :func:`map`."""
        return self._spec.model(name)

    def __repr__(self) -> str:
        return f"Spec(path={self.path!r}, problems={self.problems!r})"


def _short(v: Any) -> str:
    """A value for a report's summary: numbers to 6 significant digits, lists by length."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return f"[{len(v)} items]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_short(x)}" for k, x in list(v.items())[:6]) + (", …}" if len(v) > 6 else "}")
    return repr(v)


class _Document:
    """A report with the JSON document of the CLI behind it. Its top-level keys are
    attributes (``dir()`` lists them); ``to_dict()`` is the document; a notebook shows its
    numbers as a table (``_repr_html_``)."""

    __slots__ = ("_doc",)

    def __init__(self, doc: Dict[str, Any]):
        self._doc = doc

    def to_dict(self) -> Dict[str, Any]:
        """The JSON document ``slipc ... --json`` prints (a fresh copy)."""
        return _json.loads(_json.dumps(self._doc))

    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            return self._doc[key]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no attribute {key!r} (its keys: {', '.join(self._doc)})") from None

    def __dir__(self) -> List[str]:
        return sorted(set(object.__dir__(self)) | {k for k in self._doc if k.isidentifier() and k != "schema"})

    def _rows(self) -> List[Tuple[str, str]]:
        return [(k, _short(v)) for k, v in self._doc.items() if k != "schema"]

    def __repr__(self) -> str:
        body = ",\n".join(f"  {k}={v}" for k, v in self._rows())
        return f"{type(self).__name__}(\n{body}\n)"

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><th style='text-align:left'>{_html.escape(k)}</th><td style='text-align:left'>{_html.escape(v)}</td></tr>"
            for k, v in self._rows()
        )
        return f"<b>{type(self).__name__}</b><table>{rows}</table>"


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
    def controls(self) -> _np.ndarray:
        return _controls(self._doc["controls"])

    @property
    def apex(self) -> _np.ndarray:
        return _apexes([self._doc["apex"]])[0]

    def _rows(self) -> List[Tuple[str, str]]:
        rows = [("apex " + k, f"{v:.6g}") for k, v in self._doc["apex"].items()]
        for j, u in enumerate(self._doc["controls"]):
            rows.append((f"controls u*_{j}", ", ".join(f"{k} {u[k]:.6g}" for k in CONTROLS)))
        skip = ("apex", "controls")
        return [(k, _short(v)) for k, v in self._doc.items() if k not in skip] + rows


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



@_dataclass(frozen=True)
class Condition:
    """One condition of the implicit function theorem (1 counts, 2 interior, 3 rank)."""

    number: int
    holds: bool
    message: str


@_dataclass(frozen=True)
class Margin:
    """An interior margin of the reference point: smallest over the steps, at ``step``;
    ``relative`` is ``value`` in the model's natural units."""

    name: str
    step: int
    value: float
    unit: str
    relative: float


@_dataclass(frozen=True)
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
    def singular_values(self) -> _np.ndarray:
        return _np.array(self._doc["singular_values"], dtype=float)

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

    def _rows(self) -> List[Tuple[str, str]]:
        rows = [("problem", repr(self.problem)), ("holds", repr(self.holds))]
        rows += [(f"condition {c['number']}", ("ok: " if c["holds"] else "FAIL: ") + c["message"]) for c in self._doc["conditions"]]
        rows += [(f"margin {m['name']}", f"{m['value']:.4g} {m['unit']} (step {m['step']})") for m in self._doc["margins"]]
        rows.append(("singular values", " ".join(f"{v:.4g}" for v in self._doc["singular_values"])))
        rows.append(("least horizon", repr(self._doc.get("least_horizon"))))
        rows += [("warning", w) for w in self._doc.get("warnings", [])]
        if "gains" in self._doc:
            rows.append(("gains", _short(self._doc["gains"]) if self._doc["gains"] else repr(self._doc.get("gains_error"))))
        return rows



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
    def controls(self) -> _np.ndarray:
        return _controls(self._doc["controls"])

    @property
    def chart_controls(self) -> _np.ndarray:
        return _np.array(self._doc["chart_controls"], dtype=float).reshape(-1, 4)

    @property
    def apexes(self) -> _np.ndarray:
        return _apexes(self._doc["apexes"])

    @property
    def reference_apexes(self) -> _np.ndarray:
        return _apexes(self._doc["reference_apexes"])

    @property
    def perturbation(self) -> _np.ndarray:
        return _apexes([self._doc["perturbation"]])[0]

    @property
    def initial(self) -> _np.ndarray:
        return _apexes([self._doc["initial"]])[0]

    def _rows(self) -> List[Tuple[str, str]]:
        rows = [("problem", repr(self._doc.get("problem"))), ("perturbation", _short(self._doc.get("perturbation", {})))]
        for j, u in enumerate(self._doc["controls"]):
            rows.append((f"controls u_{j}", ", ".join(f"{k} {u[k]:.6g}" for k in CONTROLS)))
        rows += [("residual", f"{self.residual:.3g} (SI)"), ("one_step_distance", f"{self.one_step_distance:.6g}")]
        if "gains" in self._doc:
            rows.append(("gains", _short(self._doc["gains"]) if self._doc["gains"] else repr(self._doc.get("gains_error"))))
        return rows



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
    def one_step_distances(self) -> _np.ndarray:
        return _np.array([s["one_step_distance"] for s in self._doc["solutions"]], dtype=float)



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
    def initial(self) -> _np.ndarray:
        return _apexes([self._doc["initial"]])[0]

    def _steps(self, key: str) -> _np.ndarray:
        return _apexes([s[key] for s in self._doc["steps"]])

    starts = property(lambda self: self._steps("start"))
    apexes = property(lambda self: self._steps("apex"))
    references = property(lambda self: self._steps("reference"))

    @property
    def distance(self) -> _np.ndarray:
        return _np.array([s["distance"] for s in self._doc["steps"]], dtype=float)

    @property
    def controls(self) -> _np.ndarray:
        return _controls([s["controls"] for s in self._doc["steps"]])

    @property
    def times(self) -> _np.ndarray:
        keys = ("touchdown", "bottom", "liftoff", "apex")
        return _np.array([[s["times"][k] for k in keys] for s in self._doc["steps"]], dtype=float).reshape(-1, 4)

    @property
    def feet(self) -> _np.ndarray:
        return _np.array([s["foot"] for s in self._doc["steps"]], dtype=float).reshape(-1, 2)

    @property
    def start_times(self) -> _np.ndarray:
        return _np.array([s["start_time"] for s in self._doc["steps"]], dtype=float)

    def plot(self, axes: Any = None, title: Optional[str] = None) -> Any:
        """The run as Figs. 5, 8 and 9 draw it (``slipc.plotting.run``): from above and from
        the side, flight blue, stance red (the dense path needs ``trajectory=True``). Returns
        the matplotlib figure."""
        from . import plotting

        return plotting.run(self, axes=axes, title=title)

    def _repr_png_(self) -> Optional[bytes]:
        try:
            from . import plotting

            return plotting.png(self.plot())
        except ImportError:
            return None


class StudyReport(_Document):
    """``slipc simulate --noise``: a robustness study of ``runs`` runs under Gaussian apex noise,
    one entry of ``policies`` per policy (steps survived, distance quantiles, failures)."""

    __slots__ = ()

    def _rows(self) -> List[Tuple[str, str]]:
        rows = [(k, _short(self._doc[k])) for k in ("problem", "steps", "runs", "seed", "noise") if k in self._doc]
        for p in self._doc.get("policies", []):
            rows.append((f"policy {p.get('policy')}", _short({k: v for k, v in p.items() if k != "policy"})))
        return rows


class CompileReport(_Document):
    """``slipc compile --emit json``: the lowered target map (unknowns, equations as written,
    reference point, ``f*``, residual and Jacobian at the reference, singular values)."""

    __slots__ = ()

    @property
    def jacobian(self) -> _np.ndarray:
        return _np.array(self._doc["jacobian"], dtype=float)

    @property
    def singular_values(self) -> _np.ndarray:
        return _np.array(self._doc["singular_values"], dtype=float)


class SynergyReport(_Document):
    """``slipc synergies``: every candidate synergy set of the problem's ``family``, with its
    conditions, Appendix C properties and (with a slice) domain, ranked. ``candidates`` is the
    ranked list of dictionaries (keys as in docs/cli.md)."""

    __slots__ = ()

    def _rows(self) -> List[Tuple[str, str]]:
        rows = [(k, _short(v)) for k, v in self._doc.items() if k not in ("schema", "candidates")]
        for c in self._doc.get("candidates", [])[:9]:
            rows.append((f"#{c.get('rank')}", ", ".join(c.get("synergies", [])) + f" (conditions hold: {c.get('conditions_hold')})"))
        return rows

    def plot(self, ax: Any = None, top: int = 20, key: str = "domain_fraction") -> Any:
        """The ranking (``slipc.plotting.search``): a bar of ``key`` per candidate whose law
        exists, the best ``top``. Returns the matplotlib figure."""
        from . import plotting

        return plotting.search(self, ax=ax, top=top, key=key)


class FitReport(_Document):
    """``slipc fit``: the parameters' estimates with standard errors, correlations,
    chi-square, AIC, BIC, identifiability, residuals and the observations outside the law's
    domain (docs/fitting.md)."""

    __slots__ = ()

    def _rows(self) -> List[Tuple[str, str]]:
        rows = [(k, _short(v)) for k, v in self._doc.items() if k not in ("schema", "parameters", "residuals", "correlations")]
        for q in self._doc.get("parameters", []):
            rows.append((f"parameter {q.get('name')}", _short({k: v for k, v in q.items() if k != "name"})))
        return rows


class FitComparison(_Document):
    """``slipc fit --compare``: several specs fitted to the same data, ranked by AIC and BIC."""

    __slots__ = ()


class Reach(_Document):
    """``slipc reach``: the apexes one step reaches from the reference apex plus a
    perturbation (Appendix A). ``reached`` is a numpy array, one row per reached apex, its
    columns named by ``reached_columns``."""

    __slots__ = ("reached", "reached_columns")

    def __init__(self, doc: Dict[str, Any], rows: _np.ndarray):
        super().__init__(doc)
        self.reached: _np.ndarray = rows
        self.reached_columns: List[str] = [r["name"] for r in doc["ranges"]] + [
            "x", "xd", "y", "yd", "z", "displacement", "speed", "distance",
        ]

    def _rows(self) -> List[Tuple[str, str]]:
        return [(k, _short(v)) for k, v in self._doc.items() if k not in ("schema", "reached")] + [
            ("reached", f"array {self.reached.shape}")
        ]


class DeclaredReach(_Document):
    """``slipc reach --problem NAME`` on a declared model: the sections one step reaches from
    the reference section plus a perturbation. ``reached`` is a numpy array, one row per
    reached section, its columns named by ``reached_columns`` (the controls, the section
    coordinates, the distance to the target)."""

    __slots__ = ("reached", "reached_columns")

    def __init__(self, doc: Dict[str, Any], rows: _np.ndarray):
        super().__init__(doc)
        self.reached: _np.ndarray = rows
        self.reached_columns: List[str] = [r["name"] for r in doc["ranges"]] + list(doc["coordinates"]) + [
            "distance"
        ]

    def _rows(self) -> List[Tuple[str, str]]:
        return [(k, _short(v)) for k, v in self._doc.items() if k not in ("schema", "reached")] + [
            ("reached", f"array {self.reached.shape}")
        ]


class TimeLaw(_Document):
    """``slipc timelaw``: the time-based law over a range of ground heights (docs/terrain.md):
    ``exists``, ``law_exists``, ``no_law``, ``ambiguous``, ``table``, and with a terrain
    ``run`` (the time-based law and leg placement), with amplitudes ``survival``; ``status``
    the CLI's exit status (0 the law exists and a run asked for completed, else 1)."""

    __slots__ = ("status",)

    def __init__(self, doc: Dict[str, Any], status: int):
        super().__init__(doc)
        self.status: int = status


class FmtReport(_Document):
    """``slipc fmt --json``: what happened to every file (``files``: ``path``, ``status``
    ``unchanged``/``formatted``/``would_change``/``error``); ``status`` the CLI's exit status."""

    __slots__ = ("status",)

    def __init__(self, doc: Dict[str, Any], status: int):
        super().__init__(doc)
        self.status: int = status


class DomainMap:
    """``slipc domain``: the law's domain on a slice. Arrays are (ny, nx), row ``j`` along the
    second axis, ready for ``plt.imshow(a, origin="lower", extent=m.extent)``:
    ``in_domain`` (bool), ``distance`` (one-step distance, the smallest over the point's
    solutions; NaN outside), ``solutions`` (count), ``reference_sheet`` (bool: a solution on
    sheet 1, the reference's own, which ``slipc solve`` continues), ``controls`` ((ny, nx, N, C), the first
    solution, C controls per step: the chart's 4, or a declared model's own; NaN outside),
    ``boundary`` (class code at the edge, index into ``boundary_classes``; -1 for none).
    ``summary`` and ``to_dict()`` are the CLI's JSON."""

    def __init__(self, text: str, arrays: Dict[str, Any]):
        self._text = text
        self._doc: Optional[Dict[str, Any]] = None
        self.in_domain: _np.ndarray = arrays["in_domain"]
        self.distance: _np.ndarray = arrays["distance"]
        self.solutions: _np.ndarray = arrays["solutions"]
        self.reference_sheet: _np.ndarray = arrays["reference_sheet"]
        self.controls: _np.ndarray = arrays["controls"]
        self.boundary: _np.ndarray = arrays["boundary"]
        self.boundary_classes: Tuple[str, ...] = tuple(arrays["boundary_classes"])
        doc = self._document()
        self.axes: Tuple[str, str] = (doc["axes"][0]["name"], doc["axes"][1]["name"])
        self.summary: Dict[str, Any] = doc["summary"]
        a, b = doc["axes"]
        self.extent: Tuple[float, float, float, float] = (a["from"], a["to"], b["from"], b["to"])
        self.a: _np.ndarray = _np.array([p["value"][0] for p in doc["points"][: a["points"]]], dtype=float)
        self.b: _np.ndarray = _np.array(
            [doc["points"][j * a["points"]]["value"][1] for j in range(b["points"])], dtype=float
        )

    def _document(self) -> Dict[str, Any]:
        if self._doc is None:
            self._doc = _json.loads(self._text)
        return self._doc

    def to_dict(self) -> Dict[str, Any]:
        """The JSON document of ``slipc domain --json`` (every point)."""
        return _json.loads(self._text)

    def __repr__(self) -> str:
        body = ",\n".join(f"  {k}={_short(v)}" for k, v in self.summary.items())
        return f"DomainMap(axes={self.axes!r}, grid={self.in_domain.shape[::-1]},\n{body}\n)"

    def __dir__(self) -> List[str]:
        return sorted(set(object.__dir__(self)))

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><th style='text-align:left'>{_html.escape(str(k))}</th><td style='text-align:left'>{_html.escape(_short(v))}</td></tr>"
            for k, v in [("axes", self.axes), ("grid", self.in_domain.shape[::-1]), *self.summary.items()]
        )
        return f"<b>DomainMap</b><table>{rows}</table>"

    def plot(self, ax: Any = None, sheets: Optional[Sequence[int]] = None, color_range: Optional[Tuple[float, float]] = None, title: Optional[str] = None) -> Any:
        """The map as Figs. 7 and 9 draw it (``slipc.plotting.domain``): green by the one-step
        distance on ``sheets`` (every sheet by default; Fig. 7 is ``sheets=(1, 3)``), white where
        none was found; ``color_range`` fixes the scale. Returns the matplotlib figure."""
        from . import plotting

        return plotting.domain(self, ax=ax, sheets=sheets, color_range=color_range, title=title)

    def _repr_png_(self) -> Optional[bytes]:
        try:
            from . import plotting

            return plotting.png(self.plot())
        except ImportError:
            return None


_ProgressLike = Union[None, bool, Callable[[int, int], Any], Any]


def _progress(progress: _ProgressLike, what: str) -> Tuple[Optional[Callable[[int, int], Any]], Callable[[], None]]:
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
                _sys.stderr.write(f"\r{what}: {done}/{total} solutions")
                _sys.stderr.flush()

            return text, lambda: _sys.stderr.write("\n")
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


class DeclaredSolution(_Document):
    """``slipc solve`` on a declared model's problem: ``controls`` (N, controls) in the
    model's order (``control_names``), ``sections`` (N+1, coordinates) in ``coordinates``'
    order, ``residual`` re-checked at a finer accuracy."""

    __slots__ = ()

    @property
    def controls(self) -> _np.ndarray:
        return _np.array(self._doc["controls"], dtype=float)

    @property
    def sections(self) -> _np.ndarray:
        return _np.array(self._doc["sections"], dtype=float)


def _domain_map(
    owner: Any, slice: Mapping[str, Tuple[Any, Any]], grid: Tuple[int, int], stripes: int, threads: Optional[int],
    progress: Any, figure: Any, csv: Any, sheets: Any, shard: Any, checkpoint: Any, resume: bool,
    executor: Any, shard_size: Optional[int], retries: Optional[int], figure_style: Any = None,
) -> "DomainMap":
    """``owner.domain(…)`` of a built-in or a declared problem: in this process, or in shards
    on ``executor`` (whose tasks load ``owner``'s spec and pick its problem by name)."""
    if executor is not None:
        if shard is not None or checkpoint is not None or resume:
            raise UsageError(_error("usage", "executor: shards are the executor's; shard, checkpoint and resume are for one process"))
        if owner._spec is None:
            raise UsageError(_error("usage", "executor: this problem has no spec to send to the workers (take it from `slipc.load(…)`)"))
        from . import executors as _ex

        return _ex.domain(
            owner, executor, slice, grid, stripes, threads, progress, figure, csv, sheets, shard_size,
            _ex.RETRIES if retries is None else retries, figure_style=figure_style,
        )
    if shard_size is not None or retries is not None:
        raise UsageError(_error("usage", "shard_size and retries need an executor"))
    bounds = lambda v: v if isinstance(v, str) else float(v)
    sheet_list = None if sheets is None else ",".join("unnamed" if k is None else str(k) for k in sheets)
    callback, close = _progress(progress, f"domain {owner.name}")
    try:
        text, arrays = owner._p._domain(
            {str(k): (bounds(v[0]), bounds(v[1])) for k, v in slice.items()},
            _grid(grid),
            int(stripes),
            threads,
            callback,
            _paths(figure),
            _path(csv),
            sheet_list,
            None if shard is None else (int(shard[0]), int(shard[1])),
            _path(checkpoint),
            bool(resume),
            figure_style=_style(figure_style),
        )
    finally:
        close()
    return DomainMap(text, arrays)


class DeclaredAllSolutions(_Document):
    """``slipc solve --all`` on a declared model's problem: every distinct solution the
    search found at one section. ``solutions`` is a list of :class:`DeclaredSolution` (each
    with its ``straight``, ``sheet`` and ``found_by`` in ``to_dict()``), ``search`` what the
    search did (region, starts, evaluations, ``exhausted``), ``straight_error`` the straight
    path's failure or ``None``."""

    __slots__ = ()

    problem = property(lambda self: self._doc["problem"])
    search = property(lambda self: dict(self._doc["search"]))
    straight_error = property(lambda self: self._doc["straight_error"])

    @property
    def solutions(self) -> List[DeclaredSolution]:
        return [DeclaredSolution(dict(s)) for s in self._doc["solutions"]]

    @property
    def sheets(self) -> List[Optional[int]]:
        return [s["sheet"] for s in self._doc["solutions"]]


class DeclaredRun(_Document):
    """``slipc simulate`` on a declared model's problem: one corrected run in the model's
    own coordinates. Per step (K rows): ``starts``, ``sections`` (reached), ``references``
    (the gait's own sections there), ``distance``, ``criteria_distance``, ``controls``,
    ``start_times``, ``durations``; ``coordinate_names``, ``control_names``,
    ``state_names`` name the columns; ``trajectory`` (with ``trajectory=True``) is the dense
    samples. ``stop`` says why a run ended early (``completed`` is False then)."""

    __slots__ = ()

    problem = property(lambda self: self._doc["problem"])
    model = property(lambda self: self._doc["model"])
    policy = property(lambda self: self._doc["policy"])
    completed = property(lambda self: self._doc["completed"])
    stop = property(lambda self: self._doc.get("stop"))
    coordinate_names = property(lambda self: list(self._doc["coordinate_names"]))
    control_names = property(lambda self: list(self._doc["control_names"]))
    state_names = property(lambda self: list(self._doc["state_names"]))

    @property
    def initial(self) -> _np.ndarray:
        return _np.array(self._doc["initial"], dtype=float)

    def _rows(self, key: str) -> _np.ndarray:
        n = len(self._doc["coordinate_names"] if key != "controls" else self._doc["control_names"])
        return _np.array([s[key] for s in self._doc["steps"]], dtype=float).reshape(-1, n)

    starts = property(lambda self: self._rows("start"))
    sections = property(lambda self: self._rows("section"))
    references = property(lambda self: self._rows("reference"))
    controls = property(lambda self: self._rows("controls"))

    @property
    def distance(self) -> _np.ndarray:
        return _np.array([s["distance"] for s in self._doc["steps"]], dtype=float)

    @property
    def criteria_distance(self) -> _np.ndarray:
        """NaN where a criterion is not finite at the section."""
        return _np.array([s.get("criteria_distance", _np.nan) for s in self._doc["steps"]], dtype=float)

    @property
    def start_times(self) -> _np.ndarray:
        return _np.array([s["start_time"] for s in self._doc["steps"]], dtype=float)

    @property
    def durations(self) -> _np.ndarray:
        return _np.array([s["duration"] for s in self._doc["steps"]], dtype=float)

    @property
    def trajectory(self) -> Optional[Dict[str, Any]]:
        """``{"names", "units", "time", "step", "phase", "state"}`` with ``state`` as
        (samples, states), or ``None`` without ``trajectory=True``."""
        t = self._doc.get("trajectory")
        if t is None:
            return None
        samples = t["samples"]
        return {
            "names": list(t["names"]),
            "units": list(t["units"]),
            "time": _np.array([s["time"] for s in samples], dtype=float),
            "step": _np.array([s["step"] for s in samples], dtype=int),
            "phase": [s["phase"] for s in samples],
            "state": _np.array([s["state"] for s in samples], dtype=float).reshape(-1, len(t["names"])),
        }

    def plot(self, axes: Any = None, title: Optional[str] = None) -> Any:
        """The run against time, a panel per coordinate it moves (``slipc.plotting.declared_run``;
        the dense path needs ``trajectory=True``). Returns the matplotlib figure."""
        from . import plotting

        return plotting.declared_run(self, axes=axes, title=title)

    def _repr_png_(self) -> Optional[bytes]:
        try:
            from . import plotting

            return plotting.png(self.plot())
        except ImportError:
            return None


class DeclaredProblem:
    """A problem on a declared model (docs/models.md), lowered: ``check()``, ``compile()``,
    ``solve()``, ``solve_all()``, ``domain()``, ``synergies()``, ``simulate()``, ``reach()``,
    ``fit()`` and ``synthesize()`` as the CLI's commands answer them."""

    __slots__ = ("_p", "_spec")

    def __init__(self, p: Any, spec: Optional["Spec"] = None):
        self._p = p
        # The spec it came from: its text and path are what an executor's tasks load.
        self._spec = spec

    name = property(lambda self: self._p.name)
    model = property(lambda self: self._p.model)
    horizon = property(lambda self: self._p.horizon)
    coordinates = property(lambda self: self._p.coordinates, doc="The section coordinates' names.")
    control_names = property(lambda self: self._p.control_names, doc="The controls' names.")

    @property
    def reference_sections(self) -> _np.ndarray:
        """``x*_0 … x*_N`` (N+1, coordinates)."""
        return _np.array(self._p._reference_sections, dtype=float)

    def check(self, gains: bool = False, gains_csv: Union[None, str, "os.PathLike[str]"] = None) -> CheckReport:
        """``slipc check --problem NAME``: the three conditions, margins, blame, least horizon;
        ``gains=True`` adds ``dU/dx0`` at the reference (``gains``), ``gains_csv`` writes it."""
        return CheckReport(_json.loads(self._p._check(bool(gains), _path(gains_csv))))

    def solve(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        gains: bool = False,
        gains_csv: Union[None, str, "os.PathLike[str]"] = None,
    ) -> DeclaredSolution:
        """``slipc solve --perturb …``: the law at the reference section plus ``perturb``
        (coordinate name to delta, a number in SI or text with a unit such as ``"5cm/s"``);
        ``gains=True`` adds ``dU/dx0`` at the solution."""
        return DeclaredSolution(_json.loads(self._p._solve(dict(perturb) if perturb else None, bool(gains), _path(gains_csv))))

    def solve_all(
        self, perturb: Optional[Mapping[str, Union[float, str]]] = None, starts: Optional[int] = None
    ) -> DeclaredAllSolutions:
        """``slipc solve --problem NAME --all [--starts N]``: every distinct solution found at
        the reference section plus ``perturb`` (docs/models.md). Raises :class:`SolveError`
        where none is found (exit 1)."""
        return DeclaredAllSolutions(_json.loads(self._p._solve_all(dict(perturb) if perturb else None, starts)))

    def domain(
        self,
        slice: Mapping[str, Tuple[Union[float, str], Union[float, str]]],
        grid: Tuple[int, int] = (41, 41),
        stripes: int = 1,
        threads: Optional[int] = None,
        progress: _ProgressLike = False,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        sheets: Optional[Sequence[Union[int, str, None]]] = None,
        shard: Optional[Tuple[int, int]] = None,
        checkpoint: Union[None, str, "os.PathLike[str]"] = None,
        resume: bool = False,
        executor: Optional[Any] = None,
        shard_size: Optional[int] = None,
        retries: Optional[int] = None,
        figure_style: Optional[Mapping[str, Any]] = None,
    ) -> DomainMap:
        """``slipc domain --problem NAME --slice …``: the law's domain on a slice of initial
        sections, along two of the model's section coordinates, e.g. ``slice={"x": (-0.5,
        0.5), "y": (-0.5, 0.5)}`` (deltas in each coordinate's unit, or text with a unit). The
        same exploration and options as :meth:`Problem.domain`, ``executor`` included
        (docs/models.md, "Every solution at a section, and domain maps of a declared law");
        ``controls`` has one column per control of the model."""
        return _domain_map(
            self, slice, grid, stripes, threads, progress, figure, csv, sheets, shard, checkpoint, resume,
            executor, shard_size, retries, figure_style,
        )

    def compile(self) -> CompileReport:
        """``slipc compile --problem NAME``: the lowered map in the model's names (unknowns,
        equations, reference sections and controls, ``f*``, the scaled Jacobian at the
        reference and its singular values)."""
        return CompileReport(_json.loads(self._p._compile()))

    def synergies(
        self,
        slice: Optional[Mapping[str, Tuple[Union[float, str], Union[float, str]]]] = None,
        grid: Tuple[int, int] = (41, 41),
        rank_by: str = "domain",
        top: Optional[int] = None,
        threads: Optional[int] = None,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        shard: Optional[Tuple[int, int]] = None,
        out: Union[None, str, "os.PathLike[str]"] = None,
        figure_style: Optional[Mapping[str, Any]] = None,
        executor: Optional[Any] = None,
        shard_size: Optional[int] = None,
        retries: Optional[int] = None,
        progress: _ProgressLike = False,
        runs: int = 0,
        steps: int = 10,
        noise: Optional[Mapping[str, Union[float, str]]] = None,
        seed: int = 1,
    ) -> "SynergyReport":
        """``slipc synergies --problem NAME --json`` on a declared model: every candidate of
        the problem's ``family { … }`` over the model's controls, with its conditions, its
        one-step expressibility and greediness (decided from the synergies; the energy
        property is the SLIP's and is ``None`` here) and, with ``slice`` (two section
        coordinates), its domain; ranked by ``rank_by`` (docs/synergies.md, "Declared
        models"). ``shard=(i, n)`` with ``out`` writes one shard's result for
        :func:`synergies_merge`. ``executor``, ``shard_size``, ``retries`` and ``progress``
        are :meth:`Problem.synergies`'s: the same report as without an executor, byte for
        byte. ``runs`` and ``noise`` (sigmas by section coordinate) add each law's
        robustness: the fraction of ``runs`` first-step runs of ``steps`` steps that took every
        step (docs/models.md, "Robustness")."""
        if executor is not None:
            if shard is not None or out is not None:
                raise UsageError(_error("usage", "executor: shards are the executor's; shard and out are for one process"))
            from . import executors as _ex

            return _ex.synergies(
                self, executor, slice, grid, rank_by, top, threads, runs, steps, noise, seed, figure, csv,
                progress, shard_size, _ex.RETRIES if retries is None else retries, figure_style=figure_style,
            )
        if shard_size is not None or retries is not None or progress not in (False, None):
            raise UsageError(_error("usage", "shard_size, retries and progress need an executor"))
        bounds = lambda v: v if isinstance(v, str) else float(v)
        sl = {str(k): (bounds(v[0]), bounds(v[1])) for k, v in slice.items()} if slice else None
        text = _slipc._declared_synergies(
            self._p, sl, _grid(grid), rank_by, top, threads, _paths(figure), _path(csv),
            None if shard is None else (int(shard[0]), int(shard[1])), _path(out),
            figure_style=_style(figure_style), runs=int(runs), steps=int(steps),
            noise=dict(noise) if noise else None, seed=int(seed),
        )
        return SynergyReport(_json.loads(text))

    def simulate(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        steps: int = 6,
        policy: Optional[str] = None,
        disturb: Optional[Sequence[Tuple[int, Mapping[str, Union[float, str]]]]] = None,
        trajectory: bool = False,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        trajectory_csv: Union[None, str, "os.PathLike[str]"] = None,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        title: Optional[str] = None,
        figure_style: Optional[Mapping[str, Any]] = None,
        terrain: Union[None, str, "os.PathLike[str]"] = None,
    ) -> DeclaredRun:
        """``slipc simulate --problem NAME``: one corrected run from the reference section
        plus ``perturb`` (coordinate name to delta), planning at every section
        (``"first-step"``, the default) or once per N-step schedule (``"schedule"``), each
        plan against the gait's own section there. ``disturb`` lists ``(step, deltas)`` added
        to the section reached at the end of that step; ``csv``, ``trajectory_csv`` and
        ``figure`` write the CLI's files (docs/models.md, "Corrected runs"). ``terrain`` is
        ``--terrain`` (a profile file or ``"random:uniform:AMPLITUDE[:seed=N]"``) for a model
        that reads ``ground`` (docs/models.md, "The ground"); every plan sees it."""
        d = [(int(s), dict(v)) for s, v in disturb] if disturb else None
        return DeclaredRun(
            _json.loads(
                self._p._simulate(
                    dict(perturb) if perturb else None,
                    int(steps),
                    policy,
                    d,
                    bool(trajectory),
                    _path(csv),
                    _path(trajectory_csv),
                    _paths(figure),
                    title,
                    None if terrain is None else str(_os.fspath(terrain)),
                    figure_style=_style(figure_style),
                )
            )
        )

    def robustness(
        self,
        noise: Union[float, Mapping[str, Union[float, str]]],
        runs: int = 100,
        seed: int = 0,
        steps: int = 6,
        policy: Optional[str] = None,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        disturb: Optional[Sequence[Tuple[int, Mapping[str, Union[float, str]]]]] = None,
        terrain: Union[None, str, "os.PathLike[str]"] = None,
    ) -> StudyReport:
        """``slipc simulate --problem NAME --noise … --runs R --seed S``: ``runs`` closed-loop
        runs with a Gaussian perturbation of every section coordinate drawn at every section
        (``noise``: one standard deviation for all, or by coordinate name, numbers in SI or
        text with a unit), under both policies unless ``policy`` names one; the same draws as
        the built-in study's (docs/models.md, "Robustness"). ``terrain`` (a model that reads
        ``ground``) is ``--terrain``: a profile file is every run's ground, a random profile
        is drawn afresh for each run."""
        n = dict(noise) if isinstance(noise, _Mapping) else float(noise)
        d = [(int(s), dict(v)) for s, v in disturb] if disturb else None
        t = None if terrain is None else str(_os.fspath(terrain))
        return StudyReport(
            _json.loads(
                self._p._robustness(
                    n, int(runs), int(seed), int(steps), policy, dict(perturb) if perturb else None, d, t
                )
            )
        )

    def reach(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        control_range: Optional[Mapping[str, Tuple[Union[float, str], Union[float, str]]]] = None,
        samples: int = 2000,
        seed: int = 1,
        axes: Optional[Tuple[str, str]] = None,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        figure_style: Optional[Mapping[str, Any]] = None,
    ) -> DeclaredReach:
        """``slipc reach --problem NAME``: the sections one step can reach from the reference
        section plus ``perturb``, sampled over the model's controls, against the reference's
        next section (docs/models.md, "One-step reachable sets"). ``control_range`` maps a control to
        ``(lo, hi)`` (numbers in SI or text with a unit, as ``--control-range``); the others
        follow the default rule the document states. ``axes`` names the figure's two
        section coordinates."""
        rg = {str(k): (v[0] if isinstance(v[0], str) else float(v[0]), v[1] if isinstance(v[1], str) else float(v[1]))
              for k, v in control_range.items()} if control_range else None
        text, rows = _slipc._declared_reach(
            self._p, dict(perturb) if perturb else None, rg, int(samples), int(seed),
            None if axes is None else (str(axes[0]), str(axes[1])), _paths(figure), _path(csv),
            figure_style=_style(figure_style),
        )
        return DeclaredReach(_json.loads(text), rows)

    def fit(
        self,
        data: Union[str, "os.PathLike[str]"],
        sigma: Optional[Union[str, "os.PathLike[str]"]] = None,
        starts: int = 3,
        max_iterations: int = 50,
        compare: Optional[Sequence[Union["Problem", "DeclaredProblem"]]] = None,
        executor: Optional[Any] = None,
        retries: Optional[int] = None,
        progress: _ProgressLike = False,
    ) -> Union[FitReport, FitComparison]:
        """``slipc fit SPEC DATA --problem NAME --json`` (docs/fitting.md, "Fitting a declared
        model"): :meth:`Problem.fit` on this problem, the columns of ``data`` named by the
        model's section coordinates and controls."""
        return Problem.fit(self, data, sigma, starts, max_iterations, compare, executor, retries, progress)  # type: ignore[arg-type]

    def synthesize(
        self,
        count: int,
        truth: Optional[Mapping[str, float]] = None,
        observe: Optional[Sequence[str]] = None,
        noise: Optional[Mapping[str, float]] = None,
        spread: Optional[Mapping[str, float]] = None,
        seed: int = 1,
        out: Union[None, str, "os.PathLike[str]"] = None,
    ) -> str:
        """``slipc fit --problem NAME --synthesize N``: :meth:`Problem.synthesize` on this
        problem, in the model's names (``spread`` by section coordinate)."""
        return Problem.synthesize(self, count, truth, observe, noise, spread, seed, out)  # type: ignore[arg-type]

    def __repr__(self) -> str:
        return f"DeclaredProblem(name={self.name!r}, model={self.model!r}, horizon={self.horizon})"


class Problem:
    """A lowered problem: every command of the CLI that works on one problem (``check``,
    ``compile``, ``solve``, ``solve_all``, ``simulate``, ``robustness``, ``domain``,
    ``synergies``, ``fit``, ``synthesize``, ``reach``) and ``target_map``."""

    __slots__ = ("_p", "_spec")

    def __init__(self, p: Any, spec: Optional["Spec"] = None):
        self._p = p
        # The spec it came from: its text and path are what an executor's tasks load.
        self._spec = spec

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
    def reference_apexes(self) -> _np.ndarray:
        """``x*_0 … x*_N`` as (N+1, 5)."""
        return _np.array(self._p._reference_apexes, dtype=float)

    def check(self, gains: bool = False, gains_csv: Union[None, str, "os.PathLike[str]"] = None) -> CheckReport:
        """The conditions of the implicit function theorem at the reference (``slipc check
        --problem NAME``); ``gains`` adds the gains ``dU/dx0`` of the linearised law
        (``--gains``), ``gains_csv`` writes them (``--gains-csv``)."""
        return CheckReport(_json.loads(self._p._check(bool(gains), _path(gains_csv))))

    def compile(self) -> CompileReport:
        """The lowered target map as ``slipc compile --emit json`` prints it."""
        return CompileReport(_json.loads(self._p._compile()))

    def solve(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        gains: bool = False,
        gains_csv: Union[None, str, "os.PathLike[str]"] = None,
    ) -> Solution:
        """The deadbeat controls for the reference apex plus ``perturb`` (deltas of ``x, xd,
        y, yd, z``: numbers in SI or quantities such as ``"5cm"``); raises
        :class:`SolveError` where ``slipc solve`` exits 1. ``gains``/``gains_csv`` as for
        :meth:`check`, at the solution."""
        return Solution(_json.loads(self._p._solve(dict(perturb) if perturb else None, bool(gains), _path(gains_csv))))

    def solve_all(
        self, perturb: Optional[Mapping[str, Union[float, str]]] = None, starts: Optional[int] = None
    ) -> AllSolutions:
        """Every distinct solution found at the reference apex plus ``perturb``: what
        ``slipc solve --all [--starts N] --json`` prints (docs/cli.md, "All solutions").
        Raises :class:`SolveError` where no solution is found (exit 1)."""
        return AllSolutions(
            _json.loads(self._p._solve_all(dict(perturb) if perturb else None, starts))
        )

    def simulate(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        steps: int = 6,
        policy: Optional[str] = None,
        disturb: Optional[Sequence[Tuple[int, Mapping[str, Union[float, str]]]]] = None,
        trajectory: bool = False,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        trajectory_csv: Union[None, str, "os.PathLike[str]"] = None,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        title: Optional[str] = None,
        terrain: Union[None, str, "os.PathLike[str]"] = None,
        figure_style: Optional[Mapping[str, Any]] = None,
    ) -> Run:
        """Closed-loop steps (``slipc simulate``) under ``policy`` (``"first-step"``, the
        default, or ``"schedule"``). ``disturb`` lists ``(step, deltas)`` added to the apex
        reached at the end of that step. ``trajectory`` adds the dense samples to the document;
        ``csv``, ``trajectory_csv`` and ``figure`` (PNG, SVG or PDF by the extension) write the
        CLI's files; ``figure_style`` is the CLI's figure options (``{"range": {"y": (-0.1,
        0.2)}, "aspect": "equal", "font_size": 18}``, docs/figures.md). ``terrain`` is ``--terrain``: a profile file of one ground height per
        step, or ``"random:uniform:AMPLITUDE[:seed=N]"`` / ``"random:normal:SIGMA[:seed=N]"``
        (docs/terrain.md); the controller sees it."""
        d = [(int(s), dict(v)) for s, v in disturb] if disturb else None
        return Run(
            _json.loads(
                self._p._simulate(
                    dict(perturb) if perturb else None,
                    int(steps),
                    policy,
                    d,
                    bool(trajectory),
                    _path(csv),
                    _path(trajectory_csv),
                    _paths(figure),
                    title,
                    None if terrain is None else str(_os.fspath(terrain)),
                    figure_style=_style(figure_style),
                )
            )
        )

    def robustness(
        self,
        noise: Union[float, Mapping[str, Union[float, str]]],
        runs: int = 100,
        seed: int = 0,
        steps: int = 6,
        policy: Optional[str] = None,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        disturb: Optional[Sequence[Tuple[int, Mapping[str, Union[float, str]]]]] = None,
        terrain: Union[None, str, "os.PathLike[str]"] = None,
    ) -> StudyReport:
        """A robustness study (``slipc simulate --noise SIGMA --runs R --seed S``): ``runs``
        runs with a Gaussian apex perturbation of standard deviation ``noise`` (one number for
        every component, or by component) drawn at every apex, under both policies unless
        ``policy`` names one. Seeded: the same seed gives the same study on every machine.
        ``terrain`` is ``--terrain``: a profile file is every run's ground, and a random profile
        (``"random:uniform:2cm:seed=0"``) is drawn afresh for each run (docs/terrain.md)."""
        n = dict(noise) if isinstance(noise, _Mapping) else float(noise)
        d = [(int(s), dict(v)) for s, v in disturb] if disturb else None
        return StudyReport(
            _json.loads(
                self._p._robustness(
                    n,
                    int(runs),
                    int(seed),
                    int(steps),
                    policy,
                    dict(perturb) if perturb else None,
                    d,
                    None if terrain is None else str(_os.fspath(terrain)),
                )
            )
        )

    def domain(
        self,
        slice: Optional[Mapping[str, Tuple[Union[float, str], Union[float, str]]]] = None,
        grid: Tuple[int, int] = (201, 201),
        stripes: int = 1,
        threads: Optional[int] = None,
        progress: _ProgressLike = False,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        sheets: Optional[Sequence[Union[int, str, None]]] = None,
        shard: Optional[Tuple[int, int]] = None,
        checkpoint: Union[None, str, "os.PathLike[str]"] = None,
        resume: bool = False,
        executor: Optional[Any] = None,
        shard_size: Optional[int] = None,
        retries: Optional[int] = None,
        figure_style: Optional[Mapping[str, Any]] = None,
    ) -> DomainMap:
        """The law's domain on a slice of initial apexes (``slipc domain``), e.g.
        ``slice={"x": (-4, 4), "y": (-4, 4)}`` (bounds in SI or as quantities, ``"-5cm"``).
        Releases the GIL; Ctrl-C stops it within a level of the exploration (well under a
        second). ``progress``: True (tqdm, or a line on stderr), a ``(done, total)`` callable
        or a tqdm-like object; silent by default. ``figure`` writes the bitmap (PNG or SVG by
        the extension), ``csv`` every point; ``sheets`` the sheets the figure draws, e.g.
        ``[1, 3]`` (Fig. 7; ``None`` in the list: the unnamed). ``checkpoint`` is the state
        file written as the map goes (every 2 s, and when it ends or is interrupted);
        ``resume`` continues from it; ``shard=(i, n)`` computes stripes i, i+n, … only, its
        result in ``checkpoint``, for :func:`domain_merge` (``slipc domain --shard``).

        ``executor`` (any :class:`concurrent.futures.Executor`: Dask's
        ``Client.get_executor()``, a ``ProcessPoolExecutor``, Ray's) computes the ``stripes`` in
        shards of ``shard_size`` stripes (default ``slipc.executors.DOMAIN_SHARD_STRIPES``) on
        its workers, ``threads`` each, and merges them: the same map as without it, byte for
        byte. A shard whose worker died is sent again up to ``retries`` times (default
        ``slipc.executors.RETRIES``); ``progress`` counts shards (docs/python.md, "On a
        cluster")."""
        if slice is None:
            slice = {"x": (-0.5, 0.5), "y": (-0.5, 0.5)}
        return _domain_map(
            self, slice, grid, stripes, threads, progress, figure, csv, sheets, shard, checkpoint, resume,
            executor, shard_size, retries, figure_style,
        )

    def synergies(
        self,
        slice: Optional[Mapping[str, Tuple[Union[float, str], Union[float, str]]]] = None,
        grid: Tuple[int, int] = (41, 41),
        rank_by: str = "domain",
        top: Optional[int] = None,
        threads: Optional[int] = None,
        runs: int = 0,
        steps: int = 10,
        noise: Optional[Mapping[str, Union[float, str]]] = None,
        seed: int = 1,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        shard: Optional[Tuple[int, int]] = None,
        out: Union[None, str, "os.PathLike[str]"] = None,
        executor: Optional[Any] = None,
        shard_size: Optional[int] = None,
        retries: Optional[int] = None,
        progress: _ProgressLike = False,
        figure_style: Optional[Mapping[str, Any]] = None,
    ) -> SynergyReport:
        """The synergy search of the problem's ``family { … }`` (``slipc synergies --json``):
        every candidate with its conditions, Appendix C properties and, with ``slice``, its
        domain on that slice; with ``runs`` and ``noise``, its robustness; ranked by
        ``rank_by``. ``figure`` writes the small multiples, ``csv`` the ranked rows.
        ``shard=(i, n)`` evaluates candidates i-1, i-1+n, … only, its result in ``out``, for
        :func:`synergies_merge`.

        ``executor`` (any :class:`concurrent.futures.Executor`) evaluates the candidates in
        shards of ``shard_size`` (default ``slipc.executors.SYNERGY_SHARD_CANDIDATES``) on its
        workers and merges them: the same report as without it, byte for byte; ``retries`` and
        ``progress`` (shards done, candidates per second) as for :meth:`domain`."""
        if executor is not None:
            if shard is not None or out is not None:
                raise UsageError(_error("usage", "executor: shards are the executor's; shard and out are for one process"))
            from . import executors as _ex

            return _ex.synergies(
                self, executor, slice, grid, rank_by, top, threads, runs, steps, noise, seed, figure, csv,
                progress, shard_size, _ex.RETRIES if retries is None else retries, figure_style=figure_style,
            )
        if shard_size is not None or retries is not None or progress not in (False, None):
            raise UsageError(_error("usage", "shard_size, retries and progress need an executor"))
        bounds = lambda v: v if isinstance(v, str) else float(v)
        sl = {str(k): (bounds(v[0]), bounds(v[1])) for k, v in slice.items()} if slice else None
        text = _slipc._synergies(
            self._p, sl, _grid(grid), rank_by, top, threads, int(runs), int(steps),
            dict(noise) if noise else None, int(seed), _paths(figure), _path(csv),
            None if shard is None else (int(shard[0]), int(shard[1])), _path(out),
            figure_style=_style(figure_style),
        )
        return SynergyReport(_json.loads(text))

    def fit(
        self,
        data: Union[str, "os.PathLike[str]"],
        sigma: Optional[Union[str, "os.PathLike[str]"]] = None,
        starts: int = 3,
        max_iterations: int = 50,
        compare: Optional[Sequence[Union["Problem", "DeclaredProblem"]]] = None,
        executor: Optional[Any] = None,
        retries: Optional[int] = None,
        progress: _ProgressLike = False,
    ) -> Union[FitReport, FitComparison]:
        """Fit the problem's ``fit { … }`` parameters to the observed maneuvers in the CSV
        file ``data`` (``slipc fit SPEC DATA --json``; docs/fitting.md): estimates with
        standard errors, correlations, chi-square, AIC, BIC, identifiability, residuals.
        ``sigma`` is the optional file of standard deviations. A bad file raises
        :class:`ObservationsError` (code ``data``) at its line and column; no law for any
        observation raises :class:`FitError`. With ``compare`` (other problems), every one is
        fitted to the same data and ranked by AIC and BIC (``--compare``).

        ``executor`` (any :class:`concurrent.futures.Executor`) runs each start of the
        multi-start as a task and makes the report from their outcomes: the same report as
        without it, bit for bit; ``retries`` and ``progress`` (starts done) as for
        :meth:`domain`."""
        if executor is not None:
            if compare:
                raise UsageError(_error("usage", "executor: a comparison (compare=…) runs in one process"))
            from . import executors as _ex

            return _ex.fit(
                self, executor, data, sigma, starts, max_iterations, progress,
                _ex.RETRIES if retries is None else retries,
            )
        if retries is not None or progress not in (False, None):
            raise UsageError(_error("usage", "retries and progress need an executor"))
        others = [q._p for q in compare] if compare else None
        text = _slipc._fit(self._p, _os.fspath(data), _path(sigma), int(starts), int(max_iterations), others)
        return FitComparison(_json.loads(text)) if others else FitReport(_json.loads(text))

    def synthesize(
        self,
        count: int,
        truth: Optional[Mapping[str, float]] = None,
        observe: Optional[Sequence[str]] = None,
        noise: Optional[Mapping[str, float]] = None,
        spread: Optional[Mapping[str, float]] = None,
        seed: int = 1,
        out: Union[None, str, "os.PathLike[str]"] = None,
    ) -> str:
        """``slipc fit --synthesize N``: the CSV text of ``count`` synthetic maneuvers from the
        problem's law with parameters ``truth`` (default: their starts), observing
        ``observe`` (default: every control), with observation ``noise`` per kind of quantity
        and initial apexes spread by ``spread`` (standard deviations). ``out`` also writes it."""
        pairs = lambda m: [(str(k), float(v)) for k, v in m.items()] if m else None
        text = _slipc._synthesize(
            self._p, int(count), pairs(truth), list(observe) if observe else None, pairs(noise), pairs(spread), int(seed)
        )
        if out is not None:
            _slipc._write_text(_os.fspath(out), text)
        return text

    def reach(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        samples: int = 2000,
        seed: int = 1,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        figure_style: Optional[Mapping[str, Any]] = None,
    ) -> Reach:
        """The apexes one step can reach from the reference apex plus ``perturb``, sampled
        over every control of the first step (``slipc reach --json``; docs/actuation.md,
        Appendix A). ``reached`` is a numpy array with one row per reached apex and the
        columns named in ``reached_columns``; ``figure`` and ``csv`` write the CLI's files."""
        text, rows = _slipc._reach(
            self._p, dict(perturb) if perturb else None, int(samples), int(seed), _paths(figure), _path(csv),
            figure_style=_style(figure_style),
        )
        return Reach(_json.loads(text), rows)

    def timelaw(
        self,
        ground: str,
        table_at: str = "apex",
        tolerance: Optional[float] = None,
        terrain: Union[None, str, "os.PathLike[str]"] = None,
        steps: int = 20,
        survival: Optional[Sequence[Union[float, str]]] = None,
        seeds: int = 20,
        csv: Union[None, str, "os.PathLike[str]"] = None,
        figure: Union[None, str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]] = None,
        figure_style: Optional[Mapping[str, Any]] = None,
        world_set: Optional[Mapping[str, Any]] = None,
    ) -> TimeLaw:
        """The time-based law over the ground heights ``ground`` (``"-30cm:6cm:1cm"``):
        where it exists, the table and its bounds (``slipc timelaw --json``;
        docs/terrain.md). ``terrain`` (a profile file or ``"random:uniform:5cm:seed=7"``)
        runs it on ground it does not see beside fixed-control leg placement; ``survival``
        (amplitudes, numbers in m or lengths) counts the runs of ``seeds`` terrains that
        survive ``steps`` steps; ``csv`` writes the table; ``figure`` (with ``survival``)
        draws the survival of both policies against amplitude, as ``--figure`` (with
        ``terrain``: the run over the ground). ``world_set`` (``{"human.mass": "88kg"}``, as
        ``load(set=…)``) is ``--world-set``: the runs take place in that model while the
        controller's table, targets and leg placement are the spec's. ``table_at`` is
        ``--table-at``: ``"apex"``, ``"reachable"`` (at every apex, over the heights its law
        reaches) or ``"reference"``. A law of more than one step, or along a maneuver
        (``specs/time_based_lane_change.slip``), is re-planned at every apex and each step
        judged against its plan's next apex on the ground it met (``aim_distance``); leg
        placement then follows the maneuver as planned on flat ground."""
        amplitudes = None if survival is None else [str(a) for a in survival]
        text, status = _slipc._timelaw(
            self._p,
            str(ground),
            str(table_at),
            None if tolerance is None else float(tolerance),
            _path(terrain),
            int(steps),
            amplitudes,
            int(seeds),
            _path(csv),
            _paths(figure),
            figure_style=_style(figure_style),
            world_set=_overrides(world_set),
        )
        return TimeLaw(_json.loads(text), status)

    def target_map(self) -> TargetMap:
        """The lowered target map with ``residual(x0, U)`` and ``jacobian(x0, U)``."""
        return self._p.target_map()

    def model(self) -> Model:
        """The problem's model at its integrator accuracy, for :func:`map`."""
        return self._p.model()

    def __repr__(self) -> str:
        return repr(self._p)


def __dir__() -> List[str]:
    return sorted(__all__ + ["__version__"])


del Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union
