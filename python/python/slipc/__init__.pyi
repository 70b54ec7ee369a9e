"""Type stubs of the `slipc` package (docs/python.md)."""

import concurrent.futures
import os
from typing import Any, Callable, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str
APEX: Tuple[str, str, str, str, str]
CONTROLS: Tuple[str, str, str, str]

ArrayLike = npt.ArrayLike
Deltas = Mapping[str, Union[float, str]]
PathLike = Union[str, "os.PathLike[str]"]
Figures = Union[None, PathLike, Sequence[PathLike]]
#: The figure options (docs/figures.md): ``range`` (axis name to ``(lo, hi)``), ``aspect``
#: (``"equal"`` or ``"auto"``), ``color_range`` (``(lo, hi)``), ``font_size`` (pixels).
FigureStyle = Mapping[str, Any]
Overrides = Mapping[str, Union[str, float]]
ProgressLike = Union[None, bool, Callable[[int, int], Any], Any]

class SlipcError(Exception):
    error: Dict[str, Any]
    code: str
    message: str
    line: Optional[int]
    column: Optional[int]
    hint: Optional[str]
    detail: Optional[Dict[str, Any]]
    rendered: Optional[str]
    def __init__(self, error: Dict[str, Any], rendered: Optional[str] = ...) -> None: ...
    def to_dict(self) -> Dict[str, Any]: ...

class SpecError(SlipcError, ValueError):
    diagnostics: List[Dict[str, Any]]

class UsageError(SlipcError, ValueError): ...

class SolveError(SlipcError):
    reached: float
    boundary: str
    stop: Dict[str, Any]
    u: Optional[List[float]]
    stats: Optional[Dict[str, int]]

class DomainError(SlipcError):
    step: Optional[int]
    leave: str

class DomainMapError(SlipcError): ...
class FileError(SlipcError, OSError): ...
class ObservationsError(SlipcError, ValueError): ...
class FitError(SlipcError): ...
class InternalError(SlipcError): ...

class Model:
    def __init__(
        self,
        mass: Optional[Union[float, str]] = None,
        leg: Optional[Union[float, str]] = None,
        gravity: Optional[Union[float, str]] = None,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def mass(self) -> float: ...
    @property
    def leg(self) -> float: ...
    @property
    def gravity(self) -> float: ...
    @property
    def spring(self) -> str: ...

class TargetMap:
    @property
    def unknowns(self) -> List[str]: ...
    @property
    def scales(self) -> npt.NDArray[np.float64]: ...
    @property
    def row_scales(self) -> npt.NDArray[np.float64]: ...
    @property
    def equations(self) -> List[str]: ...
    @property
    def target(self) -> npt.NDArray[np.float64]: ...
    @property
    def reference_apex(self) -> npt.NDArray[np.float64]: ...
    def reference_unknowns(self, scaled: bool = False) -> npt.NDArray[np.float64]: ...
    def residual(self, x0: ArrayLike, u: npt.NDArray[np.float64], scaled: bool = False) -> npt.NDArray[np.float64]: ...
    def jacobian(
        self, x0: ArrayLike, u: npt.NDArray[np.float64], scaled: bool = False
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

@overload
def map(
    apex: ArrayLike,
    controls: ArrayLike,
    model: Optional[Model] = None,
    jacobian: Literal[True] = True,
    tolerance: Optional[float] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
@overload
def map(
    apex: ArrayLike,
    controls: ArrayLike,
    model: Optional[Model] = None,
    *,
    jacobian: Literal[False],
    tolerance: Optional[float] = None,
) -> npt.NDArray[np.float64]: ...
@overload
def map_many(
    apexes: npt.NDArray[np.float64],
    controls: npt.NDArray[np.float64],
    model: Optional[Model] = None,
    jacobian: Literal[False] = False,
    tolerance: Optional[float] = None,
    on_error: Literal["raise", "nan"] = "raise",
) -> npt.NDArray[np.float64]: ...
@overload
def map_many(
    apexes: npt.NDArray[np.float64],
    controls: npt.NDArray[np.float64],
    model: Optional[Model] = None,
    *,
    jacobian: Literal[True],
    tolerance: Optional[float] = None,
    on_error: Literal["raise", "nan"] = "raise",
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def load(path: PathLike, set: Optional[Overrides] = None) -> Spec: ...
def loads(text: str, path: str = "<string>", set: Optional[Overrides] = None) -> Spec: ...
def fmt(paths: Union[PathLike, Sequence[PathLike]], check: bool = False) -> FmtReport: ...
def domain_merge(
    shards: Sequence[PathLike],
    out: PathLike,
    figure: Figures = None,
    csv: Optional[PathLike] = None,
    sheets: Optional[Sequence[Union[int, str, None]]] = None,
    figure_style: Optional[FigureStyle] = None,
) -> DomainMap: ...
def synergies_merge(
    shards: Sequence[PathLike],
    rank_by: str = "domain",
    top: Optional[int] = None,
    figure: Figures = None,
    csv: Optional[PathLike] = None,
    figure_style: Optional[FigureStyle] = None,
) -> SynergyReport: ...

class Spec:
    @property
    def path(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def problems(self) -> List[str]: ...
    @property
    def gaits(self) -> List[str]: ...
    @property
    def models(self) -> List[str]: ...
    @property
    def declared_models(self) -> List[str]: ...
    def check(self) -> Any: ...
    def declared_step(
        self, name: str, coords: Sequence[float], controls: Sequence[float]
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def declared_problems(self) -> List[str]: ...
    @property
    def declared_gaits(self) -> List[str]: ...
    def declared_gait(self, name: str) -> Any: ...
    def declared_problem(self, name: str) -> DeclaredProblem: ...
    def problem(self, name: Optional[str] = None) -> Problem: ...
    def gait(self, name: str) -> Gait: ...
    def gait_sweep(
        self,
        name: str,
        start: Union[str, float],
        stop: Union[str, float],
        step: Union[str, float],
        csv: Optional[PathLike] = None,
    ) -> GaitSweep: ...
    def model(self, name: Optional[str] = None) -> Model: ...

class Gait:
    @property
    def name(self) -> str: ...
    @property
    def controls(self) -> npt.NDArray[np.float64]: ...
    @property
    def apex(self) -> npt.NDArray[np.float64]: ...
    model: str
    kind: str
    contact_time: float
    flight_time: float
    contact_speed: float
    step_length: float
    leg_compression: float
    peak_force: float
    flight_height: float
    touchdown_height: float
    turn: float
    centre: Optional[List[float]]
    def to_dict(self) -> Dict[str, Any]: ...

class GaitSweep:
    @property
    def sweep(self) -> Dict[str, Any]: ...
    @property
    def rows(self) -> List[Dict[str, Any]]: ...
    @property
    def end(self) -> Optional[Dict[str, Any]]: ...
    @property
    def gaits(self) -> List[Gait]: ...
    def to_dict(self) -> Dict[str, Any]: ...

class Condition:
    number: int
    holds: bool
    message: str

class Margin:
    name: str
    step: int
    value: float
    unit: str
    relative: float

class Blame:
    rows: List[str]
    columns: List[str]
    message: str

class CheckReport:
    problem: str
    holds: bool
    unknowns: int
    criteria: int
    synergies: int
    rank: Optional[int]
    least_horizon: Optional[int]
    @property
    def conditions(self) -> List[Condition]: ...
    @property
    def margins(self) -> List[Margin]: ...
    @property
    def singular_values(self) -> npt.NDArray[np.float64]: ...
    @property
    def blame(self) -> Optional[Blame]: ...
    @property
    def blocks(self) -> Optional[Dict[str, Any]]: ...
    def __bool__(self) -> bool: ...
    def to_dict(self) -> Dict[str, Any]: ...

class Solution:
    problem: str
    residual: float
    scaled_residual: float
    residuals: List[Dict[str, Any]]
    one_step_distance: float
    stats: Dict[str, int]
    @property
    def controls(self) -> npt.NDArray[np.float64]: ...
    @property
    def chart_controls(self) -> npt.NDArray[np.float64]: ...
    @property
    def apexes(self) -> npt.NDArray[np.float64]: ...
    @property
    def reference_apexes(self) -> npt.NDArray[np.float64]: ...
    @property
    def perturbation(self) -> npt.NDArray[np.float64]: ...
    @property
    def initial(self) -> npt.NDArray[np.float64]: ...
    def to_dict(self) -> Dict[str, Any]: ...

class AllSolutions:
    problem: str
    search: Dict[str, Any]
    straight_error: Optional[Dict[str, Any]]
    @property
    def solutions(self) -> List[Solution]: ...
    @property
    def parities(self) -> List[int]: ...
    @property
    def sheets(self) -> List[Optional[int]]: ...
    @property
    def one_step_distances(self) -> npt.NDArray[np.float64]: ...
    def to_dict(self) -> Dict[str, Any]: ...

class Run:
    problem: str
    policy: str
    completed: bool
    reason: Optional[str]
    stop: Optional[Dict[str, Any]]
    @property
    def initial(self) -> npt.NDArray[np.float64]: ...
    starts: npt.NDArray[np.float64]
    apexes: npt.NDArray[np.float64]
    references: npt.NDArray[np.float64]
    @property
    def distance(self) -> npt.NDArray[np.float64]: ...
    @property
    def controls(self) -> npt.NDArray[np.float64]: ...
    @property
    def times(self) -> npt.NDArray[np.float64]: ...
    @property
    def feet(self) -> npt.NDArray[np.float64]: ...
    @property
    def start_times(self) -> npt.NDArray[np.float64]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def plot(self, axes: Any = None, title: Optional[str] = None) -> Any: ...

class DomainMap:
    axes: Tuple[str, str]
    extent: Tuple[float, float, float, float]
    a: npt.NDArray[np.float64]
    b: npt.NDArray[np.float64]
    in_domain: npt.NDArray[np.bool_]
    distance: npt.NDArray[np.float64]
    solutions: npt.NDArray[np.int32]
    reference_sheet: npt.NDArray[np.bool_]
    controls: npt.NDArray[np.float64]
    boundary: npt.NDArray[np.int8]
    boundary_classes: Tuple[str, ...]
    summary: Dict[str, Any]
    def to_dict(self) -> Dict[str, Any]: ...
    def plot(
        self,
        ax: Any = None,
        sheets: Optional[Sequence[int]] = None,
        color_range: Optional[Tuple[float, float]] = None,
        title: Optional[str] = None,
    ) -> Any: ...

class DeclaredSolution:
    @property
    def controls(self) -> npt.NDArray[np.float64]: ...
    @property
    def sections(self) -> npt.NDArray[np.float64]: ...
    residual: float
    scaled_residual: float
    def to_dict(self) -> Dict[str, Any]: ...

class DeclaredAllSolutions:
    problem: str
    search: Dict[str, Any]
    straight_error: Optional[Dict[str, Any]]
    @property
    def solutions(self) -> List[DeclaredSolution]: ...
    @property
    def sheets(self) -> List[Optional[int]]: ...
    def to_dict(self) -> Dict[str, Any]: ...

class DeclaredRun:
    problem: str
    model: str
    policy: str
    completed: bool
    stop: Optional[Dict[str, Any]]
    coordinate_names: List[str]
    control_names: List[str]
    state_names: List[str]
    @property
    def initial(self) -> npt.NDArray[np.float64]: ...
    @property
    def starts(self) -> npt.NDArray[np.float64]: ...
    @property
    def sections(self) -> npt.NDArray[np.float64]: ...
    @property
    def references(self) -> npt.NDArray[np.float64]: ...
    @property
    def controls(self) -> npt.NDArray[np.float64]: ...
    @property
    def distance(self) -> npt.NDArray[np.float64]: ...
    @property
    def criteria_distance(self) -> npt.NDArray[np.float64]: ...
    @property
    def start_times(self) -> npt.NDArray[np.float64]: ...
    @property
    def durations(self) -> npt.NDArray[np.float64]: ...
    @property
    def trajectory(self) -> Optional[Dict[str, Any]]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def plot(self, axes: Any = None, title: Optional[str] = None) -> Any: ...

class DeclaredProblem:
    @property
    def name(self) -> str: ...
    @property
    def model(self) -> str: ...
    @property
    def horizon(self) -> int: ...
    @property
    def coordinates(self) -> List[str]: ...
    @property
    def control_names(self) -> List[str]: ...
    @property
    def reference_sections(self) -> npt.NDArray[np.float64]: ...
    def check(self, gains: bool = False, gains_csv: Optional[PathLike] = None) -> CheckReport: ...
    def compile(self) -> CompileReport: ...
    def solve(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        gains: bool = False,
        gains_csv: Optional[PathLike] = None,
    ) -> DeclaredSolution: ...
    def solve_all(
        self, perturb: Optional[Mapping[str, Union[float, str]]] = None, starts: Optional[int] = None
    ) -> DeclaredAllSolutions: ...
    def domain(
        self,
        slice: Mapping[str, Tuple[Union[float, str], Union[float, str]]],
        grid: Tuple[int, int] = (41, 41),
        stripes: int = 1,
        threads: Optional[int] = None,
        progress: ProgressLike = False,
        figure: Figures = None,
        csv: Optional[PathLike] = None,
        sheets: Optional[Sequence[Union[int, str, None]]] = None,
        shard: Optional[Tuple[int, int]] = None,
        checkpoint: Optional[PathLike] = None,
        resume: bool = False,
        executor: Optional[concurrent.futures.Executor] = None,
        shard_size: Optional[int] = None,
        retries: Optional[int] = None,
        figure_style: Optional[FigureStyle] = None,
    ) -> DomainMap: ...
    def simulate(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        steps: int = 6,
        policy: Optional[str] = None,
        disturb: Optional[Sequence[Tuple[int, Mapping[str, Union[float, str]]]]] = None,
        trajectory: bool = False,
        csv: Optional[PathLike] = None,
        trajectory_csv: Optional[PathLike] = None,
        figure: Figures = None,
        title: Optional[str] = None,
        figure_style: Optional[FigureStyle] = None,
        terrain: Optional[PathLike] = None,
    ) -> DeclaredRun: ...
    def synergies(
        self,
        slice: Optional[Mapping[str, Tuple[Union[float, str], Union[float, str]]]] = None,
        grid: Tuple[int, int] = (41, 41),
        rank_by: str = "domain",
        top: Optional[int] = None,
        threads: Optional[int] = None,
        figure: Figures = None,
        csv: Optional[PathLike] = None,
        shard: Optional[Tuple[int, int]] = None,
        out: Optional[PathLike] = None,
        figure_style: Optional[FigureStyle] = None,
        executor: Optional[concurrent.futures.Executor] = None,
        shard_size: Optional[int] = None,
        retries: Optional[int] = None,
        progress: ProgressLike = False,
        runs: int = 0,
        steps: int = 10,
        noise: Optional[Mapping[str, Union[float, str]]] = None,
        seed: int = 1,
    ) -> SynergyReport: ...
    def robustness(
        self,
        noise: Union[float, Mapping[str, Union[float, str]]],
        runs: int = 100,
        seed: int = 0,
        steps: int = 6,
        policy: Optional[str] = None,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        disturb: Optional[Sequence[Tuple[int, Mapping[str, Union[float, str]]]]] = None,
        terrain: Optional[PathLike] = None,
    ) -> StudyReport: ...
    def reach(
        self,
        perturb: Optional[Mapping[str, Union[float, str]]] = None,
        control_range: Optional[Mapping[str, Tuple[Union[float, str], Union[float, str]]]] = None,
        samples: int = 2000,
        seed: int = 1,
        axes: Optional[Tuple[str, str]] = None,
        figure: Figures = None,
        csv: Optional[PathLike] = None,
        figure_style: Optional[FigureStyle] = None,
    ) -> DeclaredReach: ...
    def fit(
        self,
        data: PathLike,
        sigma: Optional[PathLike] = None,
        starts: int = 3,
        max_iterations: int = 50,
        compare: Optional[Sequence[Union[Problem, DeclaredProblem]]] = None,
        executor: Optional[concurrent.futures.Executor] = None,
        retries: Optional[int] = None,
        progress: ProgressLike = False,
    ) -> Union[FitReport, FitComparison]: ...
    def synthesize(
        self,
        count: int,
        truth: Optional[Mapping[str, float]] = None,
        observe: Optional[Sequence[str]] = None,
        noise: Optional[Mapping[str, float]] = None,
        spread: Optional[Mapping[str, float]] = None,
        seed: int = 1,
        out: Optional[PathLike] = None,
    ) -> str: ...

class Problem:
    @property
    def name(self) -> str: ...
    @property
    def horizon(self) -> int: ...
    @property
    def chart(self) -> List[str]: ...
    @property
    def reference_apexes(self) -> npt.NDArray[np.float64]: ...
    def check(self, gains: bool = False, gains_csv: Optional[PathLike] = None) -> CheckReport: ...
    def compile(self) -> CompileReport: ...
    def solve(
        self, perturb: Optional[Deltas] = None, gains: bool = False, gains_csv: Optional[PathLike] = None
    ) -> Solution: ...
    def solve_all(
        self, perturb: Optional[Deltas] = None, starts: Optional[int] = None
    ) -> AllSolutions: ...
    def simulate(
        self,
        perturb: Optional[Deltas] = None,
        steps: int = 6,
        policy: Optional[Literal["first-step", "schedule"]] = None,
        disturb: Optional[Sequence[Tuple[int, Deltas]]] = None,
        trajectory: bool = False,
        csv: Optional[PathLike] = None,
        trajectory_csv: Optional[PathLike] = None,
        figure: Figures = None,
        title: Optional[str] = None,
        terrain: Optional[PathLike] = None,
        figure_style: Optional[FigureStyle] = None,
    ) -> Run: ...
    def robustness(
        self,
        noise: Union[float, Deltas],
        runs: int = 100,
        seed: int = 0,
        steps: int = 6,
        policy: Optional[Literal["first-step", "schedule", "both"]] = None,
        perturb: Optional[Deltas] = None,
        disturb: Optional[Sequence[Tuple[int, Deltas]]] = None,
        terrain: Optional[PathLike] = None,
    ) -> StudyReport: ...
    def domain(
        self,
        slice: Optional[Mapping[str, Tuple[Union[float, str], Union[float, str]]]] = None,
        grid: Tuple[int, int] = (201, 201),
        stripes: int = 1,
        threads: Optional[int] = None,
        progress: ProgressLike = False,
        figure: Figures = None,
        csv: Optional[PathLike] = None,
        sheets: Optional[Sequence[Union[int, str, None]]] = None,
        shard: Optional[Tuple[int, int]] = None,
        checkpoint: Optional[PathLike] = None,
        resume: bool = False,
        executor: Optional[concurrent.futures.Executor] = None,
        shard_size: Optional[int] = None,
        retries: Optional[int] = None,
        figure_style: Optional[FigureStyle] = None,
    ) -> DomainMap: ...
    def synergies(
        self,
        slice: Optional[Mapping[str, Tuple[Union[float, str], Union[float, str]]]] = None,
        grid: Tuple[int, int] = (41, 41),
        rank_by: str = "domain",
        top: Optional[int] = None,
        threads: Optional[int] = None,
        runs: int = 0,
        steps: int = 10,
        noise: Optional[Deltas] = None,
        seed: int = 1,
        figure: Figures = None,
        csv: Optional[PathLike] = None,
        shard: Optional[Tuple[int, int]] = None,
        out: Optional[PathLike] = None,
        executor: Optional[concurrent.futures.Executor] = None,
        shard_size: Optional[int] = None,
        retries: Optional[int] = None,
        progress: ProgressLike = False,
        figure_style: Optional[FigureStyle] = None,
    ) -> SynergyReport: ...
    def fit(
        self,
        data: PathLike,
        sigma: Optional[PathLike] = None,
        starts: int = 3,
        max_iterations: int = 50,
        compare: Optional[Sequence[Union[Problem, DeclaredProblem]]] = None,
        executor: Optional[concurrent.futures.Executor] = None,
        retries: Optional[int] = None,
        progress: ProgressLike = False,
    ) -> Union[FitReport, FitComparison]: ...
    def synthesize(
        self,
        count: int,
        truth: Optional[Mapping[str, float]] = None,
        observe: Optional[Sequence[str]] = None,
        noise: Optional[Mapping[str, float]] = None,
        spread: Optional[Mapping[str, float]] = None,
        seed: int = 1,
        out: Optional[PathLike] = None,
    ) -> str: ...
    def reach(
        self,
        perturb: Optional[Deltas] = None,
        samples: int = 2000,
        seed: int = 1,
        figure: Figures = None,
        csv: Optional[PathLike] = None,
        figure_style: Optional[FigureStyle] = None,
    ) -> Reach: ...
    def timelaw(
        self,
        ground: str,
        table_at: str = "apex",
        tolerance: Optional[float] = None,
        terrain: Optional[PathLike] = None,
        steps: int = 20,
        survival: Optional[Sequence[Union[float, str]]] = None,
        seeds: int = 20,
        csv: Optional[PathLike] = None,
        figure: Figures = None,
        figure_style: Optional[FigureStyle] = None,
        world_set: Optional[Overrides] = None,
    ) -> TimeLaw: ...
    def target_map(self) -> TargetMap: ...
    def model(self) -> Model: ...

class _Document:
    def to_dict(self) -> Dict[str, Any]: ...
    def __getattr__(self, key: str) -> Any: ...
    def _repr_html_(self) -> str: ...

class StudyReport(_Document): ...

class CompileReport(_Document):
    @property
    def jacobian(self) -> npt.NDArray[np.float64]: ...
    @property
    def singular_values(self) -> npt.NDArray[np.float64]: ...

class SynergyReport(_Document):
    def plot(self, ax: Any = None, top: int = 20, key: str = "domain_fraction") -> Any: ...
class FitReport(_Document): ...
class FitComparison(_Document): ...

class Reach(_Document):
    reached: npt.NDArray[np.float64]
    reached_columns: List[str]

class DeclaredReach(_Document):
    reached: npt.NDArray[np.float64]
    reached_columns: List[str]

class TimeLaw(_Document):
    status: int

class FmtReport(_Document):
    status: int
