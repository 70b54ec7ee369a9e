"""The exceptions of the `slipc` package, one per kind of failure of the command line.

Every exception is built from the error object that `slipc ... --json` prints on failure
(``code``, ``message``, ``line``, ``column``, ``hint``, ``detail``); :func:`from_failure` picks the
class from the code. The compiled module calls it, so the classes live in Python and can be
caught, subclassed and pickled like any exception.
"""

from __future__ import annotations

import json
from typing import Any, Dict, Optional

__all__ = [
    "SlipcError",
    "SpecError",
    "UsageError",
    "SolveError",
    "DomainError",
    "DomainMapError",
    "FileError",
    "ObservationsError",
    "FitError",
    "InternalError",
    "from_failure",
]


class SlipcError(Exception):
    """Base class: ``code``, ``message``, ``line``, ``column``, ``hint`` and ``detail`` as in
    the CLI's JSON error object; ``str(e)`` is what the CLI prints on a terminal (the message,
    or a spec diagnostic rendered with its source line)."""

    def __init__(self, error: Dict[str, Any], rendered: Optional[str] = None):
        self.error = dict(error)
        self.rendered = rendered
        self.code: str = error.get("code", "")
        self.message: str = error.get("message", "")
        self.line: Optional[int] = error.get("line")
        self.column: Optional[int] = error.get("column")
        self.hint: Optional[str] = error.get("hint")
        self.detail: Optional[Dict[str, Any]] = error.get("detail")
        super().__init__(self.message)

    def __str__(self) -> str:
        return self.rendered if self.rendered else self.error.get("message", "")

    def __reduce__(self):
        return (type(self), (self.error, self.rendered))

    def to_dict(self) -> Dict[str, Any]:
        """The CLI's ``error`` object."""
        return dict(self.error)


class SpecError(SlipcError, ValueError):
    """The spec is wrong (a diagnostic ``E0xxx``, or a gait that cannot be solved, code
    ``gait``). ``message`` is the diagnostic's own sentence; ``str(e)`` the rendered
    diagnostic with the source line underlined (what the CLI prints)."""

    def __init__(self, error: Dict[str, Any], rendered: Optional[str] = None):
        super().__init__(error, rendered)
        self.diagnostics = (self.detail or {}).get("diagnostics") or []


class UsageError(SlipcError, ValueError):
    """An argument is wrong (``usage``, ``usage.problem``, ``usage.tolerance``, ...)."""


class SolveError(SlipcError):
    """No deadbeat controls: the continuation stopped at a fold, at the map's domain edge or
    without convergence (codes ``solve.fold``, ``solve.domain``, ``solve.no_convergence``), or
    the problem is not square (``condition.1``). ``reached`` is the fraction of the path from
    the reference that the law was continued along, ``boundary`` the class of the stop
    (``fold``, ``domain``, ``no_convergence`` or ``condition.1``), ``u`` the last solution
    (scaled unknowns)."""

    def __init__(self, error: Dict[str, Any], rendered: Optional[str] = None):
        super().__init__(error, rendered)
        d = self.detail or {}
        stop = d.get("stop") or {}
        self.reached: float = float(d.get("reached", 0.0))
        self.stop: Dict[str, Any] = stop
        self.boundary: str = stop.get("kind", self.code.split(".", 1)[-1] if self.code.startswith("solve.") else self.code)
        self.u = d.get("u")
        self.stats = d.get("stats")


class DomainError(SlipcError):
    """The return map left its domain (code ``domain.<class>``: ``leg_collapse``,
    ``touchdown_unreachable``, ...). ``step`` is the 0-based step, ``leave`` the class."""

    def __init__(self, error: Dict[str, Any], rendered: Optional[str] = None):
        super().__init__(error, rendered)
        d = self.detail or {}
        self.step: Optional[int] = d.get("step")
        self.leave: str = self.code.split(".", 1)[-1]


class DomainMapError(SlipcError):
    """A domain map cannot be made (code ``domain``): the reference cannot start it, or the
    slice is wrong."""


class FileError(SlipcError, OSError):
    """A file cannot be read (code ``io``)."""


class ObservationsError(SlipcError, ValueError):
    """An observations file of :meth:`Problem.fit` is wrong (code ``data``): a missing column,
    a non-number, NaN, an apex outside the gait's domain. ``line`` and ``column`` locate it in
    the CSV (fields from 1)."""


class FitError(SlipcError):
    """No fit (code ``fit``): no observation has a law at any start."""


class InternalError(SlipcError):
    """A broken invariant of slipc (code ``internal``): a bug, please report it."""


def from_failure(text: str, rendered: Optional[str] = None) -> SlipcError:
    """The exception for the CLI's JSON error object ``text``; ``rendered`` is what the CLI
    prints on a terminal, when that is more than the message."""
    error = json.loads(text)
    code: str = error.get("code", "")
    if (code[:1] == "E" and code[1:].isdigit()) or code == "gait":
        return SpecError(error, rendered)
    if code == "usage" or code.startswith("usage."):
        return UsageError(error, rendered)
    if code.startswith("solve.") or code == "condition.1":
        return SolveError(error, rendered)
    if code.startswith("domain."):
        return DomainError(error, rendered)
    if code == "domain":
        return DomainMapError(error, rendered)
    if code == "io":
        return FileError(error, rendered)
    if code == "data":
        return ObservationsError(error, rendered)
    if code == "fit":
        return FitError(error, rendered)
    return InternalError(error, rendered)
