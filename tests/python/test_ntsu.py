"""The Python module ntsu (issue 14), run by ctest (`ctest -R python`) with PYTHONPATH=build/python and
NTSU_EXE the built command line, whose results the module must equal bit for bit."""
import csv
import json
import os
import subprocess
import threading

import numpy as np
import pytest

import ntsu

NTSU = os.environ.get("NTSU_EXE", "build/studies/ntsu")
SHORT = dict(duration=1.2, settle=0.4)


def cli(tmp_path, *args):
    out = tmp_path / "cli"
    subprocess.run([NTSU, *args, "--out", str(out)], check=True, capture_output=True)
    return out


def test_simulate_equals_the_cli_bit_for_bit(tmp_path):
    run = ntsu.simulate(velocity=2.5, ssc=10, cone_index=0.25, seed=3, **SHORT)
    out = cli(tmp_path, "simulate", "--velocity", "2.5", "--ssc", "10", "--cone-index", "0.25", "--seed", "3",
              "--duration", "1.2", "--settle", "0.4")
    summary = json.load(open(out / "summary.json"))
    assert set(run.metrics) == set(ntsu.metric_names())
    for k, v in run.metrics.items():
        assert v == summary[k], k  # exact: the same pipeline, the same doubles
    assert run.inputs == summary["inputs"]
    assert run.seed == summary["seed"] == 3
    with open(out / "events.csv") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    assert len(run.events) == len(rows) - 1
    for e, r in zip(run.events, rows[1:]):
        assert e["event"] == r[1]
        assert abs(e["time_s"] - float(r[0])) <= 1e-9 * max(1.0, e["time_s"])


def test_timeseries_has_the_csv_columns_units_and_shape(tmp_path):
    run = ntsu.simulate(**SHORT)
    out = cli(tmp_path, "simulate", "--duration", "1.2", "--settle", "0.4")
    with open(out / "timeseries.csv") as f:
        lines = [line for line in f if not line.startswith("#")]
    header = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",")
    assert run.columns == header
    for i, c in enumerate(header):
        a = run.timeseries[c]
        assert a.dtype == np.float64 and a.shape == (data.shape[0],), c
        # the CSV holds the same values in the same units, to its printed digits
        assert np.allclose(a, data[:, i], rtol=1e-6, atol=1e-9), c
    # 1 kHz samples over 1.2 s; the frame's vertical position in millimetres
    assert data.shape[0] == 1201
    assert abs(np.mean(run.timeseries["frame_y_mm"])) < 1000.0
    no_series = ntsu.simulate(timeseries=False, **SHORT)
    assert no_series.timeseries == {} and no_series.metrics == run.metrics


def test_cards_as_dicts():
    unit = ntsu.default_unit()
    # the built-in default is the calibrated unit (field_data/calibrated/unit.toml: the frame mass
    # that ntsu fit found on the 12 published runs, 84 kg as assumed before it)
    assert 70.0 < unit["frame"]["mass_kg"] < 84.0
    base = ntsu.simulate(**SHORT)
    assert ntsu.simulate(unit=unit, **SHORT).metrics == base.metrics  # the dict is the built-in card
    assert ntsu.simulate(soil=ntsu.default_soil(0.18), **SHORT).metrics == base.metrics
    unit["frame"]["mass_kg"] = 120.0
    heavier = ntsu.simulate(unit=unit, **SHORT)
    assert heavier.metrics["seeding_intensity_mm"] > base.metrics["seeding_intensity_mm"]
    assert heavier.inputs["unit_card"] == "unit (dict)"


@pytest.mark.parametrize("kwargs, names", [
    (dict(velocity=20.0), ["velocity", "0.1"]),
    (dict(duration=0.5, settle=1.0), ["settle", "duration"]),
    (dict(cone_index=-1.0), ["cone-index"]),
    (dict(roughness="Z"), ["roughness"]),
    (dict(colour="red"), ["colour", "settle"]),
    (dict(soil_model="dem"), ["soil_model", "--bed"]),
])
def test_bad_input_raises_value_error_naming_the_key(kwargs, names):
    with pytest.raises(ValueError) as e:
        ntsu.simulate(**kwargs)
    for n in names:
        assert n in str(e.value), (n, str(e.value))


def test_bad_card_values_name_the_key():
    unit = ntsu.default_unit()
    unit["frame"]["mass_kg"] = -5.0
    with pytest.raises(ValueError, match="frame.mass_kg"):
        ntsu.simulate(unit=unit, **SHORT)
    unit = ntsu.default_unit()
    unit["frame"]["colour"] = 1.0
    with pytest.raises(ValueError, match="colour"):
        ntsu.simulate(unit=unit, **SHORT)
    with pytest.raises(ValueError, match="nonexistent"):
        ntsu.simulate(unit="/nonexistent/unit.toml")


def test_two_threads_give_the_sequential_results():
    settings = [dict(velocity=1.39, seed=1), dict(velocity=2.5, seed=2)]
    sequential = [ntsu.simulate(**s, **SHORT).metrics for s in settings]
    parallel = [None, None]

    def work(i):
        parallel[i] = ntsu.simulate(**settings[i], **SHORT).metrics

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert parallel == sequential


def test_doe_equals_the_cli_and_feeds_rsm(tmp_path):
    table = ntsu.doe(design="paper", jobs=2, **SHORT)
    assert len(table) == 19
    out = cli(tmp_path, "doe", "--duration", "1.2", "--settle", "0.4", "--jobs", "2", "--no-rsm")
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert table.columns == list(rows[0].keys())
    for c in ("test", "working_velocity_m_per_s", "seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"):
        assert list(table[c]) == [float(r[c]) for r in rows], c
    assert list(table["status"]) == ["ok"] * 19
    surfaces = ntsu.rsm(table, ["working_velocity_m_per_s", "spring_stiffness_N_per_mm", "cone_index_MPa"],
                        ["seeding_intensity_mm"])
    assert surfaces["runs"] == 19 and surfaces["responses"] == ["seeding_intensity_mm"]
    assert len(surfaces["surfaces"]) == 1 and surfaces["surfaces"][0]["response"] == "seeding_intensity_mm"


def test_to_pandas_works_or_says_how_to_install_it():
    table = ntsu.doe(design="full-factorial", **SHORT)
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="python3-pandas"):
            table.to_pandas()
        assert set(table.to_dict()) == set(table.columns)
    else:
        df = table.to_pandas()
        assert list(df.columns) == table.columns and len(df) == len(table)


def test_cone_equals_the_cli(tmp_path):
    small = dict(bin_mm=(70, 70, 400), particles=500, max_depth_mm=20, threads=1, seed=2)
    curve = ntsu.cone(**small)
    out = cli(tmp_path, "cone", "--bin", "70,70,400", "--particles", "500", "--max-depth", "20", "--threads", "1",
              "--seed", "2")
    with open(out / "cone_index.csv") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert len(curve["depth_mm"]) == len(rows) > 10
    # the CSV prints depths to 1e-4 mm, cone indices to 6 digits
    assert np.allclose(curve["depth_mm"], [float(r["depth_mm"]) for r in rows], rtol=1e-5, atol=1e-4)
    assert np.allclose(curve["ci_MPa"], [float(r["ci_MPa"]) for r in rows], rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="set"):
        ntsu.cone(set="granite", **small)


def test_field_recovers_a_known_sine_and_equals_the_cli(tmp_path):
    rate, f, amp_mm = 500.0, 5.0, 2.0
    t = np.arange(0, 10.0, 1.0 / rate)
    a = -(2 * np.pi * f) ** 2 * amp_mm * 1e-3 * np.sin(2 * np.pi * f * t)  # m/s2 of a 2 mm, 5 Hz motion
    r = ntsu.field({"z": a}, rate=rate, window=(2.0, 8.0))
    assert abs(r["summary"]["max_amplitude_mm"] - amp_mm) < 0.02 * amp_mm
    assert abs(r["summary"]["main_frequency_Hz"] - f) < 0.2
    assert r["time_s"].shape == t.shape and r["displacement_mm"]["mean"].shape == t.shape
    record = tmp_path / "record.csv"
    with open(record, "w") as fh:
        fh.write("time_s,z\n")
        for ti, ai in zip(t, a):
            fh.write(f"{ti!r},{ai!r}\n")
    out = cli(tmp_path, "field", "--input", str(record), "--window", "2:8")
    cli_summary = json.load(open(out / "field.json"))
    from_file = ntsu.field(record, window=(2.0, 8.0))["summary"]
    for k in ("max_amplitude_mm", "main_frequency_Hz", "frame_acceleration_rms_m_per_s2"):
        assert from_file[k] == cli_summary[k], k
    with pytest.raises(ValueError, match="rate"):
        ntsu.field(a)


def test_sensitivity_and_validate_against_dem():
    s = ntsu.sensitivity(samples=16, bootstrap=5, jobs=2, **SHORT)
    assert s["evaluations"] == 16 * 8 and [f["name"] for f in s["factors"]][0] == "working_velocity_m_per_s"
    with pytest.raises(ValueError, match="power of 2"):
        ntsu.sensitivity(samples=100)
    fixture = os.path.join(os.path.dirname(__file__), "..", "cli", "dem_results_fixture.csv")
    v = ntsu.validate(against="dem", results=fixture, jobs=2)
    assert v["against"] == "dem" and v["matched_runs"] == 3
    assert set(v["goals"]) == {"seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"}
    with pytest.raises(ValueError, match="results"):
        ntsu.validate(against="dem")
