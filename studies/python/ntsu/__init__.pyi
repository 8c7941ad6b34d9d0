"""Type stubs of the Python module ntsu (studies/python/ntsu/__init__.py)."""
import os
from typing import Any, Iterable, Mapping

import numpy as np

__version__: str

Card = Mapping[str, Mapping[str, Any]]
CardArg = str | os.PathLike[str] | Card | None

def metric_names() -> list[str]: ...

class Run:
    metrics: dict[str, float]
    timeseries: dict[str, np.ndarray]
    columns: list[str]
    events: list[dict[str, Any]]
    inputs: dict[str, Any]
    seed: int
    ntsu_version: str
    wall_time_s: float

class Table:
    columns: list[str]
    comments: list[str]
    def __init__(self, columns: Mapping[str, Any], order: Iterable[str] | None = ...,
                 comments: Iterable[str] = ...) -> None: ...
    def __getitem__(self, column: str) -> np.ndarray | list[str]: ...
    def __contains__(self, column: str) -> bool: ...
    def __len__(self) -> int: ...
    def to_dict(self) -> dict[str, np.ndarray | list[str]]: ...
    def to_pandas(self) -> Any: ...
    def to_csv_text(self) -> str: ...

def default_unit() -> dict[str, dict[str, Any]]: ...
def default_soil(cone_index: float = ...) -> dict[str, dict[str, Any]]: ...
def load_unit_card(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]: ...
def load_soil_card(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]: ...

def simulate(velocity: float = 1.94, ssc: float | None = None, cone_index: float | None = None,
             duration: float = 2.5, seed: int = 1, unit: CardArg = None, soil: CardArg = None,
             soil_model: str = "surrogate", timeseries: bool = True, *, settle: float = ...,
             roughness: str = ..., heterogeneity: bool = ..., integrator: str = ..., contact_law: str = ...,
             sample_rate: float = ..., rtol: float = ..., max_step: float = ...) -> Run: ...

def doe(design: str = "paper", factors: str | os.PathLike[str] | None = None, jobs: int = 0, samples: int = 20,
        centre_points: int = 3, design_seed: int | None = None, seed_per_run: bool = False,
        out: str | os.PathLike[str] | None = None, ssc: float | None = None, cone_index: float | None = None,
        duration: float = 2.5, seed: int = 1, unit: CardArg = None, soil: CardArg = None, *,
        settle: float = ..., roughness: str = ..., heterogeneity: bool = ..., integrator: str = ...,
        contact_law: str = ..., sample_rate: float = ..., rtol: float = ..., max_step: float = ...) -> Table: ...

def rsm(table: Table | Mapping[str, Any], factors: Iterable[str], responses: Iterable[str]) -> dict[str, Any]: ...

def cone(set: str = "calibrated", params: str | os.PathLike[str] | None = None, bond_scale: float | None = None,
         particles: int | None = None, bed_height_mm: float | None = None,
         bin_mm: tuple[float, float, float] | None = None, max_depth_mm: float | None = None, threads: int = 0,
         seed: int = 1, out: str | os.PathLike[str] | None = None) -> dict[str, Any]: ...

def field(record: str | os.PathLike[str] | np.ndarray | Mapping[str, np.ndarray], rate: float | None = None,
          columns: Iterable[str] | None = None, unit: str = "m/s2", lowpass: float = 50.0, highpass: float = 1.0,
          window: tuple[float, float] | None = None, velocity: float | None = None) -> dict[str, Any]: ...

def sensitivity(factors: str | os.PathLike[str] | None = None, samples: int = 1024, bootstrap: int = 100,
                sobol_seed: int = 1, jobs: int = 0, second_order: bool = True, out: str | os.PathLike[str] | None = None,
                ssc: float | None = None, cone_index: float | None = None, duration: float = 2.5, seed: int = 1,
                unit: CardArg = None, soil: CardArg = None, **settings: Any) -> dict[str, Any]: ...

def validate(against: str = "field", results: str | os.PathLike[str] | None = None,
             field: Iterable[str | os.PathLike[str]] = (), sim: Iterable[str | os.PathLike[str]] = (), jobs: int = 0,
             out: str | os.PathLike[str] | None = None, **run_options: Any) -> dict[str, Any]: ...
