"""Models, runs and errors against the command line."""

from __future__ import annotations

import csv
import json
import math
import pathlib

import numpy as np
import pytest

import undulate


def read_trajectory(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    # The CLI writes shortest round-trip floats: float() reads them back to the same bits.
    data = np.array([[float(x) for x in r] for r in rows[1:]], dtype=np.float64)
    return header, data


def assert_same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert a.dtype == b.dtype == np.float64
    assert np.array_equal(a.view(np.uint64), b.view(np.uint64))


def strip_timings(info):
    info = json.loads(json.dumps(info))
    info.pop("wall_s", None)
    info.pop("outputs", None)
    info["solver"].pop("wall_s", None)
    # An elastic run's rod, integrated downstream of the network, has a time of its own.
    info["solver"].get("body", {}).pop("wall_s", None)
    return info


@pytest.mark.parametrize("sets", [[], [("coupling.gap", 0.07)], [("solver.method", "dopri5"), ("network.pairs", 6)]])
def test_run_equals_cli_bit_for_bit(cli, tmp_path, sets):
    m = undulate.Model()
    args = []
    for k, v in sets:
        m = m.set(k, v)
        args += ["--set", f"{k}={v}"]
    run = m.simulate()
    r = cli("simulate", *args, "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    header, data = read_trajectory(tmp_path / "trajectory.csv")
    assert header == ["t"] + run.columns
    assert_same_bits(run.t, data[:, 0])
    assert_same_bits(run.states, data[:, 1:])
    for j, col in enumerate(run.columns):
        name, var = col.rsplit("_", 1)
        series = run.v(name) if var == "v" else run.w(name)
        assert_same_bits(series, data[:, 1 + j])
    cli_info = json.loads((tmp_path / "run.json").read_text())
    assert cli_info["outputs"] == ["trajectory.csv"]
    assert strip_timings(run.info) == strip_timings(cli_info)


def test_arrays_are_views_without_copies():
    run = undulate.Model().set("simulation.t_end", 50, "simulation.samples", 501).simulate()
    t, v = run.t, run.v("V3")
    # Views of memory owned by the Run's native object, not numpy copies.
    assert not t.flags.owndata and not v.flags.owndata
    assert not t.flags.writeable and not v.flags.writeable
    assert np.shares_memory(run.v("V3"), v)
    with pytest.raises(ValueError):
        v[0] = 1.0
    assert run.states.shape == (501, 2 * len(run.names))
    assert run.states.flags.c_contiguous
    df = run.to_pandas()
    assert list(df.columns) == run.columns and df.index.name == "t"
    assert np.array_equal(df["V3_v"].to_numpy(), v)


def test_to_xarray():
    xr = pytest.importorskip("xarray")
    run = undulate.Model().set({"simulation.t_end": 20, "simulation.samples": 201}).simulate()
    ds = run.to_xarray()
    assert isinstance(ds, xr.Dataset)
    assert ds["v"].dims == ("time", "neuron") and ds["w"].dims == ("time", "neuron")
    assert list(ds["neuron"].values) == run.names
    assert np.array_equal(ds["v"].sel(neuron="D2").values, run.v("D2"))
    assert np.array_equal(ds["time"].values, run.t)


def test_model_values_and_immutability():
    m = undulate.Model()
    m2 = m.set("coupling.gap", 0.06)
    assert m["coupling.gap"] == 0.05 and m2["coupling.gap"] == 0.06
    assert m2 != m and m2 == undulate.Model().set({"coupling.gap": 0.06})
    assert m2.overrides == ["coupling.gap=0.06"]
    assert m["initial.V0"] == [1.0, -0.49]
    assert m["solver.method"] == "dop853"
    assert m["coupling.rectified"] is True
    assert m["network.pairs"] == 12 and isinstance(m["network.pairs"], int)
    keys = m.keys()
    assert "coupling.gap" in keys and "neurons.head.alpha" in keys and "muscles.sigma" in keys
    for k in keys:
        m[k]  # every listed key reads back
    with pytest.raises(AttributeError):
        m.foo = 1
    with pytest.raises(KeyError):
        m["coupling.gpa"]
    # to_toml reads back to the same model; the fingerprint is the CLI's.
    assert undulate.Model.from_toml(m2.to_toml()) == m2
    assert m.fingerprint == undulate.Model().fingerprint


def test_set_equals_cli_set(cli, tmp_path):
    m = undulate.Model().set("coupling.gap", 0.07, "neurons.body.alpha", 0.465, "solver.method", "dopri5")
    r = cli(
        "model", "show", "--set", "coupling.gap=0.07", "--set", "neurons.body.alpha=0.465",
        "--set", "solver.method=dopri5",
    )
    assert r.returncode == 0, r.stderr
    assert undulate.Model.from_toml(r.stdout) == m


def test_load_and_from_toml(tmp_path, cli):
    p = tmp_path / "worm.toml"
    p.write_text("[coupling]\ngap = 0.08\n[network]\npairs = 8\n")
    m = undulate.Model.load(p)
    assert m["coupling.gap"] == 0.08 and m.source == str(p)
    assert undulate.Model.from_toml(p.read_text()) == m
    run = m.simulate()
    r = cli("simulate", p, "--out", tmp_path / "o")
    assert r.returncode == 0, r.stderr
    _, data = read_trajectory(tmp_path / "o" / "trajectory.csv")
    assert_same_bits(run.states, data[:, 1:])


def cli_error(cli, *args):
    r = cli(*args)
    assert r.returncode != 0
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("error: ")
    return line[len("error: "):]


@pytest.mark.parametrize(
    "key,value,arg",
    [
        ("coupling.gpa", 0.1, "coupling.gpa=0.1"),  # unknown key, did you mean
        ("coupling.gap", "abc", "coupling.gap=abc"),  # wrong type
        ("simulation.samples", 1, "simulation.samples=1"),  # out of range
        ("network.pairs", 0, "network.pairs=0"),
        ("solver.method", "rk4", "solver.method=rk4"),  # no such method
        ("initial.V0.1", 0.5, "initial.V0.1=0.5"),  # array element
    ],
)
def test_set_errors_are_the_clis(cli, key, value, arg):
    with pytest.raises(undulate.ModelError) as e:
        undulate.Model().set(key, value)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == cli_error(cli, "model", "show", "--set", arg)


def test_file_errors_are_the_clis(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[coupling]\ngap = 0.1\ngpa = 3\n")
    with pytest.raises(undulate.ModelError) as e:
        undulate.Model.load(bad)
    assert str(e.value) == cli_error(cli, "model", "show", bad)
    syntax = tmp_path / "syntax.toml"
    syntax.write_text("[coupling\n")
    with pytest.raises(undulate.ModelError) as e:
        undulate.Model.load(syntax)
    assert str(e.value) == cli_error(cli, "model", "show", syntax)
    missing = tmp_path / "missing.toml"
    with pytest.raises(undulate.ModelError) as e:
        undulate.Model.load(missing)
    assert str(e.value) == cli_error(cli, "model", "show", missing)
    with pytest.raises(undulate.ModelError) as e:
        undulate.Model.from_toml("[coupling]\ngpa = 0.1\n", "typo.toml")
    assert str(e.value) == "typo.toml:2: unknown key `coupling.gpa` (did you mean `coupling.gap`?)"


def test_failed_solve_names_time_and_neuron(cli):
    sets = [("solver.max_steps", 50)]
    with pytest.raises(undulate.SolveError) as e:
        undulate.Model().set(*sets[0]).simulate()
    msg = str(e.value)
    assert msg == cli_error(cli, "simulate", "--set", "solver.max_steps=50", "--out", "/tmp/undulate-never")
    assert "t = " in msg
    # A value outside its key's range (here one that made the state blow up) is refused when
    # it is set, with the command line's message (the non-finite state's own message, naming
    # the component and the time, is tested in the Rust solver's tests).
    with pytest.raises(undulate.ModelError) as e2:
        undulate.Model().set("neurons.body.epsilon", 1e6)
    assert str(e2.value) == cli_error(
        cli, "simulate", "--set", "neurons.body.epsilon=1000000.0", "--out", "/tmp/undulate-never"
    )


def test_analyze_equals_cli(cli):
    for sets in ([], [("coupling.gap", 0.07)]):
        m = undulate.Model()
        args = []
        for k, v in sets:
            m = m.set(k, v)
            args += ["--set", f"{k}={v}"]
        got = m.simulate().analyze()
        r = cli("analyze", *args, "--json")
        assert r.returncode == 0, r.stderr
        assert got == json.loads(r.stdout)
    got = undulate.Model().simulate().analyze(t_min=800, lyapunov_time=0, exponents=2, frame_step=1.0)
    r = cli("analyze", "--json", "--t-min", "800", "--lyapunov-time", "0", "--exponents", "2", "--frame-step", "1")
    assert got == json.loads(r.stdout)
    with pytest.raises(ValueError, match="frame_step 0: must be a positive number"):
        undulate.Model().set("simulation.t_end", 50, "simulation.samples", 501).simulate().analyze(frame_step=0)


def test_muscles_and_posture(cli, tmp_path):
    sets = ("simulation.t_end", 200, "simulation.samples", 2001)
    run = undulate.Model().set(*sets).simulate()
    b = run.muscles()
    assert b.shape == (2001, 12)
    assert np.isfinite(b).all() and b.std(axis=0).min() > 0
    p = run.posture(step=1.0, t_min=100)
    idx = run.frame_indices(step=1.0, t_min=100)
    assert p.shape == (len(idx), 49, 2) and len(idx) == 101
    # The same skeletons as the CLI's WCON export (1 mm per body length, so x, y are in body
    # lengths; WCON writes them rounded to 1e-7).
    out = tmp_path / "worm.wcon"
    r = cli("export", "wcon", "--set", "simulation.t_end=200", "--set", "simulation.samples=2001",
            "--frame-step", "1", "--from", "100", "--mm-per-length", "1", "--out", out)
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())["data"]
    rec = data[0] if isinstance(data, list) else data
    assert np.allclose(p[:, :, 0], np.array(rec["x"]), rtol=0, atol=2e-7)
    assert np.allclose(p[:, :, 1], np.array(rec["y"]), rtol=0, atol=2e-7)
    assert np.allclose(run.t[idx] * 0.05, np.array(rec["t"]), rtol=1e-7)  # 0.05 s per time unit


def test_to_wcon_equals_cli(cli, tmp_path):
    sets = ("simulation.t_end", 300, "simulation.samples", 3001, "coupling.gap", 0.07)
    run = undulate.Model().set(*sets).simulate()
    assert run.to_wcon(tmp_path / "py.wcon", frame_step=2.0, t_from=100) == 101
    r = cli("export", "wcon", "--set", "simulation.t_end=300", "--set", "simulation.samples=3001",
            "--set", "coupling.gap=0.07", "--frame-step", "2", "--from", "100", "--out", tmp_path / "cli.wcon")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "py.wcon").read_bytes() == (tmp_path / "cli.wcon").read_bytes()
    with pytest.raises(ValueError, match="frame_step = 0: must be a positive number"):
        run.to_wcon(tmp_path / "never.wcon", frame_step=0)
    assert not (tmp_path / "never.wcon").exists()


def test_dynamics_and_lyapunov(cli):
    d = undulate.dynamics()
    r = cli("dynamics", "--json")
    want = json.loads(r.stdout)
    want.pop("note")
    assert d == want
    k = undulate.dynamics(neuron_model="keener")
    assert math.isclose(k["knee_alpha"], 1 - 2 * 0.8 / 3)
    # The logistic map at r = 4 has the exponent ln 2 per step.
    x = [0.3]
    for _ in range(3000):
        x.append(4 * x[-1] * (1 - x[-1]))
    res = undulate.lyapunov(x, 1.0, emb_dim=1, lag=1, min_tsep=10, trajectory_len=6)
    assert abs(res["lyapunov_max"] - math.log(2)) < 0.15
    with pytest.raises(ValueError):
        undulate.lyapunov([1.0, float("nan"), 2.0], 1.0)


def test_circuit(cli, tmp_path):
    text = undulate.circuit.netlist()
    r = cli("circuit", "netlist")
    assert r.returncode == 0, r.stderr
    assert text == r.stdout


SCOPE = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "data" / "oscilloscope"


@pytest.mark.skipif(not (SCOPE / "one_way_coupling_CH1.CSV").exists(), reason="no oscilloscope recordings in ../shared")
def test_circuit_compare_equals_cli(cli, tmp_path):
    ch1, ch2 = SCOPE / "one_way_coupling_CH1.CSV", SCOPE / "one_way_coupling_CH2.CSV"
    got = undulate.circuit.compare(ch1, ch2)
    r = cli("circuit", "compare", ch1, ch2, "--json", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    want = json.loads(r.stdout)
    for k in ("program", "version", "model_source", "overrides", "model_fingerprint", "experiment", "outputs"):
        want.pop(k, None)
    assert got == want
    t, v = undulate.circuit.read_scope(ch1)
    assert len(t) == len(v) > 1000 and np.all(np.diff(t) > 0)


def test_docstrings():
    import inspect

    import undulate.circuit
    import undulate.dask

    for mod in (undulate, undulate.dask, undulate.circuit):
        assert mod.__doc__
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                assert obj.__doc__, f"{mod.__name__}.{name} has no docstring"
    for cls in (undulate.Model, undulate.Run):
        for name, obj in vars(cls).items():
            if not name.startswith("_"):
                doc = obj.__doc__ if not isinstance(obj, property) else obj.fget.__doc__
                assert doc, f"{cls.__name__}.{name} has no docstring"
