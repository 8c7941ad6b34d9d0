"""ntsu: vibration of a no-till planter row unit, from Python.

The same simulator as the `ntsu` command line, through the same C++ library: a run gives the same
metrics, bit for bit, as `ntsu simulate` with the same inputs. Units are SI or the study's, as in
the CLI (velocity m/s, SSC N/mm, cone index MPa, durations s); the time-series arrays carry the
units of their names (`frame_y_mm`, `handle_force_N`).

    >>> import ntsu
    >>> run = ntsu.simulate(velocity=1.94, ssc=6, cone_index=0.18)
    >>> run.metrics["max_amplitude_mm"]
    >>> run.timeseries["frame_y_mm"]          # numpy array, one value per sample
    >>> table = ntsu.doe(design="paper")      # the study's 19 runs
    >>> table.to_pandas()                      # where pandas is installed

Bad input raises ValueError naming the option or card key and its allowed range; a failed
computation raises RuntimeError. The GIL is released while a run computes, so Python threads can
run several at once.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import tomllib
from typing import Any, Iterable, Mapping

import numpy as np

from . import _core

__version__ = _core.version()
__all__ = ["Run", "Table", "simulate", "doe", "rsm", "cone", "field", "sensitivity", "validate", "default_unit", "default_soil", "load_unit_card",
           "load_soil_card", "metric_names", "__version__"]

# Run settings beyond the named arguments (the CLI's option, without the dashes).
_SETTINGS = {
    "settle": "start of the stable phase for the metrics (s), < duration; default 1.0",
    "roughness": "ISO 8608 roughness class 'A'-'H', or 'none'; default 'B'",
    "heterogeneity": "lognormal cone-index heterogeneity along the travel (bool); default True",
    "integrator": "'cvode' (BDF, default) or 'gsl' (RK8PD cross-check)",
    "contact_law": "arm-handle contact law; default: the unit card's",
    "sample_rate": "output sample rate (Hz); default 1000",
    "rtol": "relative tolerance of the integrator; default 1e-5",
    "max_step": "largest integrator step (s); default 5e-3",
}


def metric_names() -> list[str]:
    """The metric names of a run (summary.json's keys, MODEL.md section 6), in their order."""
    return list(_core.metric_names())


class Run:
    """One run of the unit.

    Attributes:
        metrics:    dict of the summary's metrics (seeding_intensity_mm, vertical_force_N,
                    max_amplitude_mm, main_frequency_Hz, ...), as in summary.json.
        timeseries: dict of numpy arrays, one per channel of timeseries.csv (time_s first), in the
                    units of their names; empty when simulate(timeseries=False).
        columns:    the channel names, in timeseries.csv's order.
        events:     list of dicts (time_s, event, approach_velocity_m_per_s, peak_force_N,
                    link_angle_deg, arm_angle_deg), as in events.csv.
        inputs:     the provenance: cards, settings and seed that made the run.
        seed, ntsu_version, wall_time_s.
    """

    def __init__(self, raw: dict):
        self.metrics: dict[str, float] = raw["metrics"]
        self.inputs: dict[str, Any] = raw["inputs"]
        self.events: list[dict[str, Any]] = raw["events"]
        self.timeseries: dict[str, np.ndarray] = raw.get("timeseries", {})
        self.columns: list[str] = raw.get("columns", [])
        self.seed: int = raw["seed"]
        self.ntsu_version: str = raw["ntsu_version"]
        self.wall_time_s: float = raw["wall_time_s"]

    def __repr__(self) -> str:
        m = self.metrics
        return (f"<ntsu.Run v={self.inputs.get('velocity_m_per_s')} m/s, SSC {self.inputs.get('ssc_N_per_mm')} N/mm, "
                f"cone index {self.inputs.get('cone_index_MPa'):.3g} MPa: seeding {m['seeding_intensity_mm']:.2f} mm, "
                f"vertical force {m['vertical_force_N']:.1f} N, max amplitude {m['max_amplitude_mm']:.2f} mm>")


class Table:
    """A table of runs (ntsu doe's results.csv): a dict of columns, numeric ones as numpy float
    arrays (NaN where a failed run has no value), text ones as lists of str.

    `table["vertical_force_N"]`, `table.columns`, `len(table)`, `table.to_pandas()`.
    `comments` holds the provenance lines of results.csv (version, design, inputs, seeding).
    """

    def __init__(self, columns: Mapping[str, Any], order: Iterable[str] | None = None,
                 comments: Iterable[str] = ()):
        self.columns: list[str] = list(order) if order is not None else list(columns)
        self._data = {c: columns[c] for c in self.columns}
        self.comments: list[str] = list(comments)

    def __getitem__(self, column: str):
        return self._data[column]

    def __contains__(self, column: str) -> bool:
        return column in self._data

    def __len__(self) -> int:
        return len(next(iter(self._data.values()))) if self._data else 0

    def __repr__(self) -> str:
        return f"<ntsu.Table {len(self)} rows x {len(self.columns)} columns: {', '.join(self.columns[:6])}, ...>"

    def to_dict(self) -> dict[str, Any]:
        """The columns as a plain dict (name -> numpy array or list)."""
        return dict(self._data)

    def to_pandas(self):
        """The table as a pandas.DataFrame. Raises ImportError, saying how to install pandas, where it is
        not installed."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError("ntsu.Table.to_pandas() needs pandas, which is not installed "
                              "(Debian: apt-get install python3-pandas); Table.to_dict() gives the columns "
                              "without it") from e
        return pd.DataFrame({c: self._data[c] for c in self.columns})

    def to_csv_text(self) -> str:
        """The table as CSV text (shortest round-trip numbers, empty cells for NaN)."""
        def cell(v):
            if isinstance(v, (float, np.floating)):
                return "" if np.isnan(v) else repr(float(v))
            s = str(v)
            return '"' + s.replace('"', '""') + '"' if any(ch in s for ch in ',"\n') else s
        rows = [",".join(self.columns)]
        for i in range(len(self)):
            rows.append(",".join(cell(self._data[c][i]) for c in self.columns))
        return "\n".join(rows) + "\n"


# ---- cards as dicts ------------------------------------------------------------------------------

def _toml_value(v: Any, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x, where) for x in v) + "]"
    raise ValueError(f"{where}: a card value must be a number, bool, string or list (got {type(v).__name__})")


def _card_toml(card: Mapping[str, Any], what: str) -> str:
    """A card dict ({section: {key: value}}) as TOML text, for the same parser as a card file."""
    if not isinstance(card, Mapping):
        raise ValueError(f"{what}: a card is a dict of sections ({{'frame': {{'mass_kg': 84.0}}, ...}}) or a path")
    lines = []
    for section, keys in card.items():
        if not isinstance(keys, Mapping):
            raise ValueError(f"{what}: section '{section}' must be a dict of keys")
        lines.append(f"[{section}]")
        for k, v in keys.items():
            lines.append(f"{k} = {_toml_value(v, f'{what}: {section}.{k}')}")
    return "\n".join(lines) + "\n"


def default_unit() -> dict[str, dict[str, Any]]:
    """The built-in default unit card (field_data/calibrated/unit.toml: the reference unit with the
    frame mass that ntsu fit found) as a dict of sections.
    Change a value and pass it back: ntsu.simulate(unit=card)."""
    return tomllib.loads(_core.default_unit_toml())


def default_soil(cone_index: float = 0.18) -> dict[str, dict[str, Any]]:
    """The built-in (calibrated) loam card of the nearest level, scaled to `cone_index` (MPa), as a dict."""
    return tomllib.loads(_core.default_soil_toml(float(cone_index)))


def load_unit_card(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """A unit card file as a dict, checked as `ntsu simulate --unit` checks it (ValueError naming the
    file, key and allowed range)."""
    text = open(path, encoding="utf-8").read()
    _core.check_unit_toml(text, os.fspath(path))
    return tomllib.loads(text)


def load_soil_card(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """A soil card file as a dict, checked as `ntsu simulate --soil` checks it."""
    text = open(path, encoding="utf-8").read()
    _core.check_soil_toml(text, os.fspath(path))
    return tomllib.loads(text)


def _card_args(unit, soil) -> dict[str, Any]:
    args: dict[str, Any] = {}
    for name, card in (("unit", unit), ("soil", soil)):
        if card is None:
            continue
        if isinstance(card, (str, os.PathLike)):
            args[name + "_path"] = os.fspath(card)
        else:
            args[name + "_toml"] = _card_toml(card, name)
    return args


def _settings(settings: Mapping[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(settings) - set(_SETTINGS))
    if unknown:
        allowed = "; ".join(f"{k}: {v}" for k, v in _SETTINGS.items())
        raise ValueError(f"unknown setting(s) {', '.join(unknown)}; allowed: {allowed}")
    return dict(settings)


@contextlib.contextmanager
def _output_dir(out, what: str):
    """The directory a command writes into: `out`, or a temporary one removed afterwards."""
    if out is not None:
        yield os.fspath(out)
        return
    tmp = tempfile.mkdtemp(prefix=f"ntsu-{what}-")
    try:
        yield os.path.join(tmp, what)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# ---- runs ----------------------------------------------------------------------------------------

def simulate(velocity: float = 1.94, ssc: float | None = None, cone_index: float | None = None,
             duration: float = 2.5, seed: int = 1, unit=None, soil=None, soil_model: str = "surrogate",
             timeseries: bool = True, **settings) -> Run:
    """One run of the row unit, as `ntsu simulate` (same defaults, same validation, same metrics).

    Args:
        velocity:   working velocity (m/s), 0.1-10.
        ssc:        downforce-spring stiffness coefficient (N/mm), 0-1000; None: the unit card's (6).
        cone_index: cone index (MPa) of the built-in loam, 0 < ci <= 5; None: 0.18 (or `soil`'s).
        duration:   simulated time (s).
        seed:       seed of the roughness and heterogeneity fields, >= 0.
        unit:       a unit card: a path, a dict (from default_unit() or load_unit_card()), or None
                    for the built-in reference unit.
        soil:       a soil card: a path or a dict; exclusive with cone_index.
        soil_model: 'surrogate' (the full DEM mode runs from the command line).
        timeseries: False skips building the arrays (metrics, events and inputs only).
        **settings: settle, roughness, heterogeneity, integrator, contact_law, sample_rate, rtol,
                    max_step (the CLI's options of the same names).

    Returns:
        Run: .metrics, .timeseries, .columns, .events, .inputs.

    Raises:
        ValueError for bad input (naming the option or card key and its allowed range),
        RuntimeError when the solver fails.
    """
    kw = dict(velocity=velocity, ssc=ssc, cone_index=cone_index, duration=duration, seed=seed,
              soil_model=soil_model, timeseries=timeseries)
    kw.update(_card_args(unit, soil))
    kw.update(_settings(settings))
    return Run(_core.simulate(**kw))


def doe(design: str = "paper", factors: str | os.PathLike | None = None, jobs: int = 0, samples: int = 20,
        centre_points: int = 3, design_seed: int | None = None, seed_per_run: bool = False,
        out: str | os.PathLike | None = None, ssc: float | None = None, cone_index: float | None = None,
        duration: float = 2.5, seed: int = 1, unit=None, soil=None, **settings) -> Table:
    """A design of runs, as `ntsu doe` (same designs, factors, seeding and results).

    Args:
        design:        'paper' (the study's 19 runs), 'box-behnken', 'full-factorial', 'lhs', or the
                       path of a CSV of runs.
        factors:       a factors file (TOML); None: the study's Table 5 (velocity, SSC, cone index).
        jobs:          threads (0: all cores); results do not depend on it.
        samples, centre_points, design_seed: for lhs and box-behnken.
        seed_per_run:  run seed = seed + test - 1 (default: one seed for all runs).
        out:           keep the sweep's files (results.csv, results.json, runs/) in this directory;
                       None: a temporary directory, removed afterwards.
        ssc, cone_index, duration, seed, unit, soil, **settings: every run's base, as in simulate().

    Returns:
        Table: test, the factors, every metric, seed, status, error, source; a failed run keeps its
        row with status 'failed' and its error.
    """
    kw = dict(ssc=ssc, cone_index=cone_index, duration=duration, seed=seed)
    kw.update(_card_args(unit, soil))
    kw.update(_settings(settings))
    with _output_dir(out, "doe") as out_dir:
        raw = _core.doe(design, None if factors is None else os.fspath(factors), samples, centre_points,
                        design_seed, jobs, seed_per_run, out_dir, **kw)
    return Table(raw["columns"], raw["order"], raw["comments"])


def rsm(table: Table | Mapping[str, Any], factors: Iterable[str], responses: Iterable[str]) -> dict[str, Any]:
    """Second-order response surfaces with ANOVA, as `ntsu rsm` (rsm.json's content): per response the
    coefficients (coded and actual), their t and p values, the ANOVA, R^2, adjusted and predicted R^2,
    and the lack of fit where the design has replicates. `table` is an ntsu.Table (from doe()) or a
    dict of columns; rows whose status is not 'ok' are left out."""
    t = table if isinstance(table, Table) else Table(table)
    if "status" in t:
        keep = [i for i, s in enumerate(t["status"]) if s == "ok"]
        t = Table({c: [t[c][i] for i in keep] for c in t.columns}, t.columns)
    cols = ["test"] if "test" in t else []
    cols += [c for c in list(factors) + list(responses) if c not in cols]
    missing = [c for c in cols if c not in t]
    if missing:
        raise ValueError(f"table: no column {', '.join(missing)} (columns: {', '.join(t.columns)})")
    sub = Table({c: t[c] for c in cols}, cols)
    return _core.rsm(sub.to_csv_text(), list(factors), list(responses))


def cone(set: str = "calibrated", params: str | os.PathLike | None = None, bond_scale: float | None = None,
         particles: int | None = None, bed_height_mm: float | None = None,
         bin_mm: tuple[float, float, float] | None = None, max_depth_mm: float | None = None, threads: int = 0,
         seed: int = 1, out: str | os.PathLike | None = None) -> dict[str, Any]:
    """The virtual cone-penetrometer test of a bonded particle bed in the embedded mini-DEM, as
    `ntsu cone` (same defaults: the study's set, a 300 x 300 mm bin; minutes on 2 threads).

    Args:
        set:           'calibrated' (Table 2), 'scaled_1' or 'scaled_2' (Table 3); or give `params`.
        params:        a DEM parameter file (TOML) instead of a set.
        bond_scale, particles, bed_height_mm, bin_mm (length, width, height), max_depth_mm: as the CLI's
                       --bond-scale, --particles, --bed-height, --bin, --max-depth.
        threads:       DEM threads (0: every core); results are deterministic for a thread count.
        seed:          the packing's seed.
        out:           keep cone_index.csv and summary.json there; None: a temporary directory.

    Returns:
        dict: depth_mm, ci_MPa, ci_smoothed_MPa (numpy arrays along the penetration),
        reading_depth_mm and reading_ci_MPa (the readings every 25 mm), mean_0_100mm_MPa, summary.
    """
    with _output_dir(out, "cone") as out_dir:
        return _core.cone(set, None if params is None else os.fspath(params), bond_scale, particles, bed_height_mm,
                          None if bin_mm is None else [float(x) for x in bin_mm], max_depth_mm, threads, seed,
                          out_dir)


def field(record, rate: float | None = None, columns: Iterable[str] | None = None, unit: str = "m/s2",
          lowpass: float = 50.0, highpass: float = 1.0, window: tuple[float, float] | None = None,
          velocity: float | None = None) -> dict[str, Any]:
    """A field accelerometer record processed as `ntsu field` does: detrended, band-passed and
    integrated twice in the frequency domain, its stable phase detected (or `window`), and the
    metrics of `ntsu simulate` over it.

    Args:
        record:   a CSV file (a time_s column and channel columns, as ntsu field reads), or the
                  accelerations themselves: a 1-D array (one channel), a 2-D array [samples, channels]
                  or a dict name -> 1-D array; arrays need `rate`.
        rate:     sample rate (Hz); required for arrays and files without a time column.
        columns:  the channels to use (default every column but the time).
        unit:     'm/s2' or 'g'.
        lowpass, highpass: the zero-phase filters' cutoffs (Hz).
        window:   the stable phase (start, end) in s; None: detected.
        velocity: the record's working velocity (m/s), recorded for validation.

    Returns:
        dict: summary (field.json's content: max_amplitude_mm, main_frequency_Hz, ..., channels),
        time_s, displacement_mm (per channel and 'mean'), spectrum_frequency_Hz, spectrum_mm.
    """
    with _output_dir(None, "field") as tmp:
        if isinstance(record, (str, os.PathLike)):
            path = os.fspath(record)
        else:
            if rate is None:
                raise ValueError("rate: required when the record is an array (Hz)")
            if isinstance(record, Mapping):
                names, data = list(record), [np.asarray(record[k], dtype=float) for k in record]
            else:
                a = np.asarray(record, dtype=float)
                if a.ndim == 1:
                    a = a[:, None]
                if a.ndim != 2:
                    raise ValueError(f"record: an array of accelerations must be 1-D or [samples, channels] (got {a.ndim}-D)")
                names, data = [f"a{i + 1}" for i in range(a.shape[1])], [a[:, i] for i in range(a.shape[1])]
            if len({len(d) for d in data}) != 1:
                raise ValueError("record: every channel needs the same number of samples")
            os.makedirs(tmp, exist_ok=True)
            path = os.path.join(tmp, "record.csv")
            with open(path, "w") as f:
                f.write(",".join(names) + "\n")
                for row in zip(*data):
                    f.write(",".join(repr(float(x)) for x in row) + "\n")
        return _core.field(path, rate, list(columns or []), unit, float(lowpass), float(highpass),
                           None if window is None else (float(window[0]), float(window[1])), velocity)


def sensitivity(factors: str | os.PathLike | None = None, samples: int = 1024, bootstrap: int = 100,
                sobol_seed: int = 1, jobs: int = 0, second_order: bool = True, out: str | os.PathLike | None = None,
                ssc: float | None = None, cone_index: float | None = None, duration: float = 2.5, seed: int = 1,
                unit=None, soil=None, **settings) -> dict[str, Any]:
    """Sobol indices of every metric over the factors' ranges, as `ntsu sensitivity` (sensitivity.json's
    content): first-order, total and second-order indices with bootstrap intervals, a convergence
    table, the inputs and seeds. N = `samples` (a power of 2) gives N (2k + 2) runs, N (k + 2) without
    second order. `factors`: a factors file (TOML); None: the study's three over Table 5's ranges."""
    kw = dict(ssc=ssc, cone_index=cone_index, duration=duration, seed=seed)
    kw.update(_card_args(unit, soil))
    kw.update(_settings(settings))
    with _output_dir(out, "sensitivity") as out_dir:
        _core.sensitivity(None if factors is None else os.fspath(factors), samples, bootstrap, sobol_seed, jobs,
                          second_order, out_dir, **kw)
        with open(os.path.join(out_dir, "sensitivity.json")) as f:
            return json.load(f)


def validate(against: str = "field", results: str | os.PathLike | None = None,
             field: Iterable[str | os.PathLike] = (), sim: Iterable[str | os.PathLike] = (), jobs: int = 0,
             out: str | os.PathLike | None = None, **run_options) -> dict[str, Any]:
    """Validation, as `ntsu validate` (its JSON's content).

    against='dem': the surrogate on the runs of a DEM-mode table (`results`, e.g.
    field_data/reference/dem_mode_results.csv), compared run for run and metric by metric, with
    issue 11's goals; run_options (duration, seed, unit, soil, settle, ...) set the surrogate's runs.
    against='field': `sim` (ntsu simulate output directories) against `field` (field.json files or
    record CSVs), or the study's own figures without `field`.
    """
    kw: dict[str, Any] = {}
    if run_options:
        unit, soil = run_options.pop("unit", None), run_options.pop("soil", None)
        for k in ("ssc", "cone_index", "duration", "seed"):
            if k in run_options:
                kw[k] = run_options.pop(k)
        kw.update(_card_args(unit, soil))
        kw.update(_settings(run_options))
    if against == "field" and kw:
        raise ValueError(f"{', '.join(kw)}: run options are for against='dem'")
    with _output_dir(out, "validate") as out_dir:
        _core.validate(against, None if results is None else os.fspath(results), [os.fspath(f) for f in field],
                       [os.fspath(d) for d in sim], jobs, out_dir, **kw)
        name = "validation_dem.json" if against == "dem" else "validation.json"
        with open(os.path.join(out_dir, name)) as f:
            return json.load(f)
