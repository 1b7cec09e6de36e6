"""The Python package against the command line it wraps: the same numbers as `suspgpu eval
--designs` (bit for bit on the CPU path), shapes and dtypes, the GIL released during a batch,
the command line's error messages, the GPU path (lavapipe in CI) and the pymoo example."""

import csv
import io
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import suspgpu

ROOT = Path(__file__).resolve().parents[2]
# A small MR workload: 2 speeds, 3 roads of 20 m.
SMALL = dict(speeds=[10.0, 20.0], roads=3, length=20.0, seed=7)
SMALL_FLAGS = ["--speeds", "10,20", "--roads", "3", "--length", "20", "--seed", "7"]


def small_flags(*overrides):
    """SMALL_FLAGS with some flags (pairs of flag, value) replaced or added."""
    flags = dict(zip(SMALL_FLAGS[::2], SMALL_FLAGS[1::2]))
    flags.update(zip(overrides[::2], overrides[1::2]))
    return [x for pair in flags.items() for x in pair]
METRICS = {
    "J": "J_N",
    "J1": "J1_N",
    "J2": "J2_N",
    "travel_rms": "travel_rms_m",
    "travel_peak": "travel_peak_m",
    "lift_off_fraction": "lift_off_fraction",
}


def required(what):
    """Whether a missing `what` must fail (CI) rather than skip."""
    return os.environ.get("CI") == "true" or os.environ.get(what) == "1"


def binary():
    """The suspgpu command-line binary the package is compared with."""
    for candidate in [os.environ.get("SUSPGPU_BIN"), ROOT / "target/release/suspgpu",
                      shutil.which("suspgpu")]:
        if candidate and Path(candidate).is_file():
            return str(candidate)
    message = "no suspgpu binary (cargo build --release, or set SUSPGPU_BIN)"
    if required("SUSPGPU_REQUIRE_PYTHON"):
        pytest.fail(message)
    pytest.skip(message)


def cli(*args, stdin=None, check=True):
    """Runs the binary; returns the completed process."""
    env = {k: v for k, v in os.environ.items() if k != "SUSPGPU_BACKEND"}
    p = subprocess.run([binary(), *args], input=stdin, capture_output=True, text=True, env=env)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def cli_rows(table, *flags):
    """`eval --designs -` on `table`: its CSV rows as dicts of strings."""
    out = cli("eval", "--designs", "-", *flags, stdin=table).stdout
    return list(csv.DictReader(io.StringIO(out)))


def cli_error(*flags, stdin=None):
    """The message of the command line's `error:` line for `flags`."""
    p = cli(*flags, stdin=stdin, check=False)
    assert p.returncode == 2, p.stderr
    (line,) = [l for l in p.stderr.splitlines() if l.startswith("error: ")]
    return line[len("error: "):]


def assert_equal_to_cli(results, rows, designs, exact):
    """Every (design, speed) mean, and every road, equals the CLI's CSV row."""
    speeds = list(results.speeds)
    assert len([r for r in rows if r["road"] == ""]) == designs * len(speeds)
    same = (lambda a, b: a == b) if exact else (lambda a, b: np.isclose(a, b, rtol=1e-9))
    for row in rows:
        d, s = int(row["design"]), speeds.index(float(row["speed_m_s"]))
        mean = row["road"] == ""
        for name, column in METRICS.items():
            got = getattr(results, name)[d, s] if mean else \
                getattr(results.per_road, name)[d, s, int(row["road"])]
            assert same(got, float(row[column])), (name, d, s, row["road"], got, row[column])
        if mean:
            assert results.failed[d, s] == int(row["failed"])
            assert same(results.J_stderr[d, s], float(row["J_stderr_N"]))
        else:
            assert results.per_road.failed[d, s, int(row["road"])] == bool(int(row["failed"]))


def test_mr_values_equal_the_command_line_bit_for_bit():
    ks, scale = [16000.0, 8000.0, 40000.0, 25000.0], [1.0, 0.5, 3.0, 1.5]
    table = "ks,damper_scale\n" + "".join(f"{k},{s}\n" for k, s in zip(ks, scale))
    rows = cli_rows(table, "--backend", "cpu", "--per-road", *SMALL_FLAGS)
    r = suspgpu.Evaluator(backend="cpu", **SMALL).evaluate(np.array(ks), damper_scale=scale)
    assert_equal_to_cli(r, rows, designs=4, exact=True)


def test_linear_values_equal_the_command_line_in_both_domains():
    ks, c = [16000.0, 12000.0, 30000.0], [1425.0, 900.0, 4000.0]
    table = "ks,c\n" + "".join(f"{k},{x}\n" for k, x in zip(ks, c))
    flags = ["--backend", "cpu", "--model", "linear", *SMALL_FLAGS]
    time_rows = cli_rows(table, "--method", "time", "--per-road", *flags)
    ev = suspgpu.Evaluator(model="linear", backend="cpu", **SMALL)
    assert_equal_to_cli(ev.evaluate(ks, c=c), time_rows, designs=3, exact=True)
    freq_rows = cli_rows(table, "--method", "freq", *flags)
    freq = suspgpu.frequency_domain(ks, c, speeds=SMALL["speeds"])
    assert freq.per_road is None
    assert_equal_to_cli(freq, freq_rows, designs=3, exact=True)


def test_own_vehicle_and_damper_match_the_flags():
    # The MR model's damping is the damper's: the car's own c applies to the linear model only.
    vehicle = {"sprung_mass": 420.0, "tyre_stiffness": 180000.0}
    damper = {"c0": 6000.0, "alpha": 80000.0}
    rows = cli_rows("ks\n16000\n", "--backend", "cpu", *SMALL_FLAGS, "--sprung-mass", "420",
                    "--tyre-stiffness", "180000", "--damper-c0", "6000",
                    "--damper-alpha", "80000")
    ev = suspgpu.Evaluator(backend="cpu", vehicle=vehicle, damper=damper, **SMALL)
    r = ev.evaluate([16000.0])
    assert [float(x["J_N"]) for x in rows] == list(r.J[0])
    assert not np.array_equal(r.J, suspgpu.Evaluator(backend="cpu", **SMALL).evaluate([16000.0]).J)


def test_shapes_and_dtypes():
    ev = suspgpu.Evaluator(backend="cpu", **SMALL)
    assert (ev.backend, ev.roads, list(ev.speeds)) == ("cpu", 3, [10.0, 20.0])
    assert "CPU" in ev.device and "backend cpu" in ev.backend_line
    r = ev.evaluate(np.linspace(8000, 30000, 5), damper_scale=np.ones(5))
    for name in ["J", "J1", "J2", "J_stderr", "travel_rms", "travel_peak", "lift_off_fraction"]:
        a = getattr(r, name)
        assert a.shape == (5, 2) and a.dtype == np.float64, name
        assert np.all(np.isfinite(a)), name
        if name != "lift_off_fraction":
            assert np.all(a > 0), name
    assert r.failed.shape == (5, 2) and r.failed.dtype == np.int64 and not r.failed.any()
    for name in METRICS:
        a = getattr(r.per_road, name)
        assert a.shape == (5, 2, 3) and a.dtype == np.float64, name
    assert r.per_road.failed.dtype == np.bool_ and r.per_road.failed.shape == (5, 2, 3)
    np.testing.assert_allclose(r.J, 0.15 * r.J1 + 0.85 * r.J2, rtol=1e-12)
    np.testing.assert_allclose(r.J, r.per_road.J.mean(axis=2), rtol=1e-12)
    assert np.array_equal(r.travel_peak, r.per_road.travel_peak.max(axis=2))
    # Lists, integer arrays and strided views are accepted; results do not depend on the form.
    again = ev.evaluate([8000, 13500, 19000, 24500, 30000])
    assert np.array_equal(again.J, r.J)
    strided = ev.evaluate(np.array([[8000.0, 0], [30000.0, 0]])[:, 0])
    assert np.array_equal(strided.J, r.J[[0, 4]])
    t, x, z = suspgpu.road(10.0, length=30.0, seed=1)
    assert t.shape == x.shape == z.shape == (3001,) and t.dtype == np.float64


def test_road_equals_the_road_command(tmp_path):
    out = tmp_path / "road.csv"
    cli("road", "--speeds", "20", "--length", "30", "--seed", "5", "--realisation", "1",
        "--out", str(out))
    rows = list(csv.DictReader(out.open()))
    t, x, z = suspgpu.road(20.0, realisation=1, length=30.0, seed=5)
    assert [float(r["t_s"]) for r in rows] == list(t)
    assert [float(r["x_m"]) for r in rows] == list(x)
    assert [float(r["z_m"]) for r in rows] == list(z)
    # The road command's output reads back as a measured profile.
    ev = suspgpu.Evaluator(backend="cpu", speeds=[20.0], length=30.0, road_profile=str(out))
    assert ev.roads == 1 and np.isfinite(ev.evaluate([16000.0]).J).all()


def test_the_gil_is_released_during_a_batch():
    ev = suspgpu.Evaluator(backend="cpu", speeds=[10.0], roads=8, length=100.0)
    ks = np.linspace(5000, 40000, 2000)
    ticks, stop = [0], threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1

    worker = threading.Thread(target=count)
    worker.start()
    try:
        time.sleep(0.05)
        before = ticks[0]
        start = time.perf_counter()
        ev.evaluate(ks)
        wall = time.perf_counter() - start
        during = ticks[0] - before
    finally:
        stop.set()
        worker.join()
    assert wall > 0.2, f"the batch took {wall:.3f} s: too short to tell"
    # Holding the GIL, the counting thread would not run at all during the call.
    assert during > 10_000, f"the other thread counted {during} in {wall:.2f} s"


def test_errors_are_value_errors_with_the_command_line_message():
    cases = [
        (dict(roads=0), ["--roads", "0"]),
        (dict(speeds=[-1.0]), ["--speeds", "-1"]),
        (dict(dt=0.0), ["--dt", "0"]),
        (dict(length=-5.0), ["--length", "-5"]),
        (dict(road_class="Z"), None),
        (dict(precision="f16"), None),
        (dict(integrator="euler"), None),
        (dict(vehicle={"sprung_mass": -1.0}), ["--sprung-mass", "-1"]),
        (dict(damper={"n": 3.0}), ["--damper-n", "3"]),
        (dict(damper={"c0": 0.0}), ["--damper-c0", "0"]),
        (dict(road_profile="/nonexistent/road.csv"), ["--road-profile", "/nonexistent/road.csv"]),
    ]
    for kwargs, flags in cases:
        with pytest.raises(ValueError) as e:
            suspgpu.Evaluator(backend="cpu", **{**SMALL, **kwargs})
        if flags:
            expected = cli_error("eval", "--backend", "cpu", *small_flags(*flags))
            assert str(e.value) == expected, kwargs
    for kwargs in [dict(vehicle={"mass": 1.0}), dict(model="quarter"), dict(backend="tpu")]:
        with pytest.raises(ValueError, match="mass|model|backend"):
            suspgpu.Evaluator(**{**SMALL, **kwargs})
    # A bad design: the same words as the command line's, with its index for the line.
    ev = suspgpu.Evaluator(model="linear", backend="cpu", **SMALL)
    line = cli_error("eval", "--designs", "-", "--backend", "cpu", "--model", "linear",
                     *SMALL_FLAGS, stdin="ks,c\n16000,1000\n16000,-5\n")
    assert line.endswith("column c: invalid c = -5: must be a finite number >= 0 N s/m"), line
    with pytest.raises(ValueError, match=r"^invalid c\[1\] = -5: must be a finite number >= 0 N s/m$"):
        ev.evaluate([16000.0, 16000.0], c=[1000.0, -5.0])
    with pytest.raises(ValueError, match=r"invalid ks\[0\] = NaN"):
        ev.evaluate([np.nan])
    with pytest.raises(ValueError, match="one value per design"):
        ev.evaluate([16000.0, 9000.0], c=[1000.0])
    with pytest.raises(ValueError, match="at least one design"):
        ev.evaluate([])


def test_the_car_damping_under_the_mr_model_is_refused_as_the_command_line_refuses_c():
    # The MR model's damping is the damper's: `--c` with `--model mr` is refused, so is this.
    with pytest.raises(ValueError) as e:
        suspgpu.Evaluator(backend="cpu", vehicle={"damping": 2000.0}, **SMALL)
    assert str(e.value) == cli_error("eval", "--backend", "cpu", *small_flags("--c", "2000"))
    assert "the MR model's damping is the damper's" in str(e.value)
    # The linear model reads it.
    ev = suspgpu.Evaluator(model="linear", backend="cpu", vehicle={"damping": 2000.0}, **SMALL)
    assert ev.evaluate([16000.0]).J.shape == (1, 2)


def test_a_design_whose_every_road_fails_is_an_error_naming_it_and_the_speed(tmp_path):
    # A measured road of ±3 m steps every 4 cm: the suspension travel passes 1 m on it.
    road = tmp_path / "road.csv"
    road.write_text("x_m,z_m\n" + "".join(f"{i / 25},{3.0 * (-1) ** i}\n" for i in range(5000)))
    ev = suspgpu.Evaluator(backend="cpu", speeds=[10.0], length=20.0, road_profile=str(road))
    flags = ["--backend", "cpu", "--speeds", "10", "--length", "20", "--road-profile", str(road)]
    p = cli("eval", "--designs", "-", *flags, stdin="ks\n16000\n", check=False)
    assert p.returncode == 1, p.stderr
    (line,) = [l for l in p.stderr.splitlines() if l.startswith("error: ")]
    assert "design 0 (the design k_s = 1.6e4 N/m, damper scale 1e0) at 10 m/s" in line, line
    with pytest.raises(ValueError) as e:
        ev.evaluate([16000.0])
    assert str(e.value) == line[len("error: "):]


def test_gpu_backend_on_lavapipe_matches_the_cpu_and_the_command_line():
    try:
        gpu = suspgpu.Evaluator(backend="gpu", **SMALL)
    except ValueError as e:
        if os.environ.get("SUSPGPU_REQUIRE_GPU") == "1":
            pytest.fail(f"SUSPGPU_REQUIRE_GPU=1 but the GPU backend does not open: {e}")
        pytest.skip(f"no GPU adapter: {e}")
    assert gpu.backend == "gpu"
    ks, scale = [16000.0, 8000.0, 40000.0], [1.0, 0.5, 3.0]
    r = gpu.evaluate(ks, damper_scale=scale)
    cpu = suspgpu.Evaluator(backend="cpu", **SMALL).evaluate(ks, damper_scale=scale)
    # f32 on both, different instruction orders: close, not equal.
    np.testing.assert_allclose(r.J1, cpu.J1, rtol=2e-3)
    np.testing.assert_allclose(r.J2, cpu.J2, rtol=2e-3)
    np.testing.assert_allclose(r.travel_rms, cpu.travel_rms, rtol=2e-3)
    table = "ks,damper_scale\n" + "".join(f"{k},{s}\n" for k, s in zip(ks, scale))
    rows = cli_rows(table, "--backend", "gpu", "--per-road", *SMALL_FLAGS)
    assert_equal_to_cli(r, rows, designs=3, exact=False)


def test_pymoo_example_runs_at_a_small_size():
    pytest.importorskip("pymoo")
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples/pymoo_pareto.py"), "--population", "8",
         "--generations", "3", "--roads", "2", "--length", "20", "--backend", "cpu",
         "--suspgpu", binary()],
        capture_output=True, text=True, timeout=600,
    )
    assert p.returncode == 0, p.stderr
    assert "Pareto front at 20.0 m/s" in p.stdout, p.stdout
    assert "weighted optimum of `suspgpu run`" in p.stdout, p.stdout
    front = [l.split() for l in p.stdout.splitlines()[2:] if l.strip()[:1].isdigit()]
    assert front, p.stdout
    for ks, scale, *_ in front:
        assert 4000 <= float(ks) <= 60000 and 0.25 <= float(scale) <= 4.0


def test_defaults_are_the_command_lines():
    """A setting left out is the library's default: the Evaluator's speeds and roads are those of
    `suspgpu run`, and its numbers those of `eval --designs` with no flags but the backend."""
    ev = suspgpu.Evaluator(backend="cpu", length=20.0)
    assert list(ev.speeds) == [10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
    assert ev.roads == 8
    rows = cli_rows("ks\n16000\n", "--backend", "cpu", "--per-road", "--length", "20")
    assert_equal_to_cli(ev.evaluate(np.array([16000.0])), rows, designs=1, exact=True)
    t, x, z = suspgpu.road(20.0, length=30.0)
    t1, x1, z1 = suspgpu.road(20.0, length=30.0, seed=1)
    assert np.array_equal(z, z1) and len(z) > 10


def test_arrays_of_the_wrong_shape_are_value_errors_naming_the_shape():
    ev = suspgpu.Evaluator(backend="cpu", **SMALL)
    with pytest.raises(ValueError, match=r"invalid ks: an array of shape \[2, 3\]; expected a 1-D"):
        ev.evaluate(np.full((2, 3), 16000.0))
    with pytest.raises(ValueError, match=r"invalid c: an array of shape \[1, 1\]; expected a 1-D"):
        ev.evaluate([16000.0], c=[[1000.0]])
    with pytest.raises(ValueError, match=r"invalid speeds: an array of shape \[2, 1\]"):
        suspgpu.Evaluator(backend="cpu", speeds=np.array([[10.0], [20.0]]))
    with pytest.raises(ValueError, match=r"invalid speeds: an array of shape \[\]"):
        suspgpu.frequency_domain([16000.0], speeds=10.0)
    # Speeds are numbers, passed as numbers: a numpy array of them works like a list.
    ev = suspgpu.Evaluator(backend="cpu", **{**SMALL, "speeds": np.array([10.0, 20.0])})
    assert list(ev.speeds) == [10.0, 20.0]


# The half car: a car unlike the default in every value (so that a keyword that does not arrive,
# or lands on the other axle, changes the numbers), as keywords and as the command line's flags.
HALF_CAR = dict(body_mass=820.0, pitch_inertia=1300.0, front_distance=1.05, rear_distance=1.55,
                seat_offset=0.35, front_unsprung_mass=55.0, rear_unsprung_mass=68.0,
                front_tyre_stiffness=190000.0, rear_tyre_stiffness=230000.0)
HALF_CAR_FLAGS = ["--vehicle", "half-car"] + [
    x for k, v in HALF_CAR.items() for x in ("--" + k.replace("_", "-"), repr(v))]
HALF_METRICS = {
    "J": "J_N", "J1": "J1_N", "J2": "J2_N", "a_w": "a_w_m_s2", "heave_rms": "heave_rms_m_s2",
    "pitch_rms": "pitch_rms_rad_s2",
}
AXLE_METRICS = {
    "body_force_rms": "body_force_rms_{}_N", "tyre_load_rms": "tyre_load_rms_{}_N",
    "travel_rms": "travel_rms_{}_m", "travel_peak": "travel_peak_{}_m",
    "lift_off_fraction": "lift_off_fraction_{}",
}


def half_car_table(**columns):
    """A half car's design table of the columns given (lists of one length)."""
    names = list(columns)
    rows = zip(*columns.values())
    return ",".join(names) + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows)


def assert_half_car_equal_to_cli(results, rows, designs, exact):
    """Every (design, speed) mean, and every road, of a half car equals the CLI's CSV row."""
    speeds = list(results.speeds)
    assert len([r for r in rows if r["road"] == ""]) == designs * len(speeds)
    same = (lambda a, b: a == b) if exact else (lambda a, b: np.isclose(a, b, rtol=1e-9))
    for row in rows:
        d, s = int(row["design"]), speeds.index(float(row["speed_m_s"]))
        mean, road = row["road"] == "", row["road"]
        source = results if mean else results.per_road
        at = (d, s) if mean else (d, s, int(road))
        for name, column in HALF_METRICS.items():
            got = getattr(source, name)[at]
            assert same(got, float(row[column])), (name, at, got, row[column])
        for name, column in AXLE_METRICS.items():
            for axle, axle_name in enumerate(["front", "rear"]):
                got = getattr(source, name)[at + (axle,)]
                want = float(row[column.format(axle_name)])
                assert same(got, want), (name, axle_name, at, got, want)
        if mean:
            assert results.failed[d, s] == int(row["failed"])
            assert same(results.J_stderr[d, s], float(row["J_stderr_N"]))
            for axle, axle_name in enumerate(["front", "rear"]):
                want = float(row[f"ride_frequency_{axle_name}_hz"])
                assert same(results.ride_frequency[d, axle], want)
        else:
            assert results.per_road.failed[at] == bool(int(row["failed"]))


def test_half_car_mr_values_equal_the_command_line_bit_for_bit():
    kf, kr = [16000.0, 9000.0, 40000.0], [22000.0, 30000.0, 12000.0]
    sf, sr = [1.0, 0.5, 3.0], [1.5, 2.0, 0.7]
    table = half_car_table(kf=kf, kr=kr, damper_scale_front=sf, damper_scale_rear=sr)
    rows = cli_rows(table, "--backend", "cpu", "--per-road", *SMALL_FLAGS, *HALF_CAR_FLAGS)
    ev = suspgpu.Evaluator(backend="cpu", vehicle="half-car", **SMALL, **HALF_CAR)
    assert ev.vehicle == "half-car"
    r = ev.evaluate(kf=np.array(kf), kr=kr, damper_scale_front=sf, damper_scale_rear=sr)
    assert isinstance(r, suspgpu.HalfCarResults)
    assert_half_car_equal_to_cli(r, rows, designs=3, exact=True)
    # The keywords reached the car: the default car gives other numbers.
    default = suspgpu.Evaluator(backend="cpu", vehicle="half-car", **SMALL)
    other = default.evaluate(kf=kf, kr=kr, damper_scale_front=sf, damper_scale_rear=sr)
    assert not np.array_equal(other.J, r.J)


def test_half_car_linear_values_equal_the_command_line_in_both_domains():
    kf, kr, cf, cr = [18000.0, 12000.0], [22500.0, 30000.0], [1300.0, 900.0], [1650.0, 4000.0]
    table = half_car_table(kf=kf, kr=kr, cf=cf, cr=cr)
    flags = ["--backend", "cpu", "--model", "linear", *SMALL_FLAGS, *HALF_CAR_FLAGS]
    time_rows = cli_rows(table, "--method", "time", "--per-road", *flags)
    ev = suspgpu.Evaluator(model="linear", backend="cpu", vehicle="half-car", **SMALL, **HALF_CAR)
    assert_half_car_equal_to_cli(ev.evaluate(kf=kf, kr=kr, cf=cf, cr=cr), time_rows, designs=2,
                                 exact=True)
    freq_rows = cli_rows(table, "--method", "freq", *flags)
    freq = suspgpu.frequency_domain(kf=kf, kr=kr, cf=cf, cr=cr, speeds=SMALL["speeds"],
                                    vehicle="half-car", **HALF_CAR)
    assert freq.per_road is None and isinstance(freq, suspgpu.HalfCarResults)
    assert_half_car_equal_to_cli(freq, freq_rows, designs=2, exact=True)
    # The frequency domain's travel peak is 3 σ, its standard error 0.
    np.testing.assert_array_equal(freq.travel_peak, 3.0 * freq.travel_rms)
    assert not freq.J_stderr.any()


def test_half_car_shapes_and_dtypes():
    ev = suspgpu.Evaluator(backend="cpu", vehicle="half-car", **SMALL)
    r = ev.evaluate(kf=np.linspace(10000, 30000, 4), kr=np.full(4, 20000.0))
    for name in ["J", "J1", "J2", "J_stderr", "a_w", "heave_rms", "pitch_rms"]:
        a = getattr(r, name)
        assert a.shape == (4, 2) and a.dtype == np.float64 and np.all(np.isfinite(a)), name
    for name in AXLE_METRICS:
        a = getattr(r, name)
        assert a.shape == (4, 2, 2) and a.dtype == np.float64, name
        assert getattr(r.per_road, name).shape == (4, 2, 3, 2), name
    for name in HALF_METRICS:
        assert getattr(r.per_road, name).shape == (4, 2, 3), name
    assert r.ride_frequency.shape == (4, 2) and r.failed.dtype == np.int64
    assert r.per_road.failed.shape == (4, 2, 3) and r.per_road.failed.dtype == np.bool_
    np.testing.assert_allclose(r.J, 0.15 * r.J1 + 0.85 * r.J2, rtol=1e-12)
    np.testing.assert_allclose(r.J, r.per_road.J.mean(axis=2), rtol=1e-12)
    np.testing.assert_allclose(r.heave_rms, r.per_road.heave_rms.mean(axis=2), rtol=1e-12)
    assert np.array_equal(r.travel_peak, r.per_road.travel_peak.max(axis=2))
    # J1 and J2 are the RMS over the axles of their terms (MODEL.md §14).
    np.testing.assert_allclose(r.per_road.J2, np.sqrt((r.per_road.tyre_load_rms ** 2).mean(axis=3)),
                               rtol=1e-12)
    # The rear carries less body (m_r = m_b a/L < m_f): on the same spring it rides higher.
    assert r.ride_frequency[1, 1] > r.ride_frequency[1, 0]  # kf = 16 667, kr = 20 000 N/m


def test_half_car_errors_name_the_value_as_the_command_line_does():
    ev = suspgpu.Evaluator(backend="cpu", vehicle="half-car", **SMALL)
    flags = ["eval", "--designs", "-", "--backend", "cpu", *SMALL_FLAGS, "--vehicle", "half-car"]
    with pytest.raises(ValueError, match=r"^invalid kr: missing; the half car's designs need kf and kr"):
        ev.evaluate(kf=[16000.0])
    line = cli_error(*flags, stdin="kf\n16000\n")
    assert "no column kr" in line, line
    line = cli_error(*flags, stdin="kf,kr\n16000,NaN\n")
    assert line.endswith("column kr: invalid kr = NaN: must be a finite number > 0 N/m"), line
    with pytest.raises(ValueError, match=r"^invalid kr\[1\] = NaN: must be a finite number > 0 N/m$"):
        ev.evaluate(kf=[16000.0, 16000.0], kr=[16000.0, np.nan])
    line = cli_error(*flags, stdin="kf,kr,damper_scale_rear\n16000,16000,-2\n")
    assert "column damper_scale_rear: invalid damper_scale_rear = -2" in line, line
    with pytest.raises(ValueError, match=r"^invalid damper_scale_rear\[0\] = -2: "):
        ev.evaluate(kf=[16000.0], kr=[16000.0], damper_scale_rear=[-2.0])
    with pytest.raises(ValueError, match=r"^invalid cf\[0\] = 1000: the MR model's damping"):
        ev.evaluate(kf=[16000.0], kr=[16000.0], cf=[1000.0])
    with pytest.raises(ValueError, match="one value per design"):
        ev.evaluate(kf=[16000.0, 9000.0], kr=[1000.0])
    with pytest.raises(ValueError, match=r"^invalid ks: is the quarter car's gene"):
        ev.evaluate([16000.0])
    with pytest.raises(ValueError, match=r"invalid kr: an array of shape \[1, 1\]"):
        ev.evaluate(kf=[16000.0], kr=[[16000.0]])
    quarter = suspgpu.Evaluator(backend="cpu", **SMALL)
    with pytest.raises(ValueError, match=r"^invalid kf: sets an axle of the half car"):
        quarter.evaluate([16000.0], kf=[16000.0])
    # The car's keywords are refused or checked as their flags are.
    for kwargs, car_flags in [
        (dict(body_mass=820.0), ["--body-mass", "820"]),
        (dict(vehicle="half-car", body_mass=-1.0), ["--vehicle", "half-car", "--body-mass", "-1"]),
        (dict(vehicle="half-car", front_distance=0.0),
         ["--vehicle", "half-car", "--front-distance", "0"]),
        (dict(vehicle="half-car", seat_offset=float("nan")),
         ["--vehicle", "half-car", "--seat-offset", "NaN"]),
        (dict(vehicle="full-car"), ["--vehicle", "full-car"]),
    ]:
        with pytest.raises(ValueError) as e:
            suspgpu.Evaluator(backend="cpu", **{**SMALL, **kwargs})
        if kwargs.get("vehicle") != "full-car":
            expected = cli_error("eval", "--backend", "cpu", *small_flags(*car_flags))
            assert str(e.value) == expected, kwargs
        else:
            assert "invalid vehicle = full-car: one of quarter-car, half-car" in str(e.value)
    with pytest.raises(ValueError, match="invalid vehicle: 3"):
        suspgpu.Evaluator(backend="cpu", vehicle=3, **SMALL)


def test_the_one_shot_memory_limit_counts_the_arrays_made_of_the_results():
    """A batch whose per-road metrics alone would fit the limit (2.15 GB) but not with the arrays
    made of them is refused up front, for both cars: 25 000 quarter-car designs × 1 000 roads are
    1.8 GB of metrics (72 B a road) and 3.0 GB with the arrays (49 B more); 8 000 half-car designs
    × 1 000 roads 1.9 GB (232 B) and 3.0 GB (145 B more)."""
    small = dict(speeds=[20.0], roads=1000, length=0.5, dt=5e-3, backend="cpu")
    for ev, genes in [
        (suspgpu.Evaluator(**small), dict(ks=np.full(25000, 16000.0))),
        (suspgpu.Evaluator(vehicle="half-car", **small),
         dict(kf=np.full(8000, 16000.0), kr=np.full(8000, 16000.0))),
    ]:
        with pytest.raises(ValueError, match=r"3\.0\d GB, above the limit of 2\.15 GB"):
            ev.evaluate(**genes)


def test_half_car_gpu_backend_matches_the_cpu_and_the_command_line():
    try:
        gpu = suspgpu.Evaluator(backend="gpu", vehicle="half-car", **SMALL)
    except ValueError as e:
        if os.environ.get("SUSPGPU_REQUIRE_GPU") == "1":
            pytest.fail(f"SUSPGPU_REQUIRE_GPU=1 but the GPU backend does not open: {e}")
        pytest.skip(f"no GPU adapter: {e}")
    assert gpu.backend == "gpu"
    kf, kr, sf = [16000.0, 8000.0, 40000.0], [20000.0, 12000.0, 30000.0], [1.0, 0.5, 3.0]
    r = gpu.evaluate(kf=kf, kr=kr, damper_scale_front=sf)
    cpu = suspgpu.Evaluator(backend="cpu", vehicle="half-car", **SMALL)
    c = cpu.evaluate(kf=kf, kr=kr, damper_scale_front=sf)
    # f32 on both, different instruction orders: close, not equal.
    for name in ["J1", "J2", "heave_rms", "pitch_rms", "travel_rms"]:
        np.testing.assert_allclose(getattr(r, name), getattr(c, name), rtol=2e-3, err_msg=name)
    table = half_car_table(kf=kf, kr=kr, damper_scale_front=sf)
    rows = cli_rows(table, "--backend", "gpu", "--per-road", *SMALL_FLAGS, "--vehicle", "half-car")
    assert_half_car_equal_to_cli(r, rows, designs=3, exact=False)
