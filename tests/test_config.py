"""Run files: every key validated with a clear error; flags override the file."""

import numpy as np
import pytest

from gelphase import ParameterError
from gelphase.config import load_run_config, parse_run_config

GOOD = {
    "parameters": {"phi_mean": 0.4, "chi": 3.0, "G": 0.01, "K": 0.01, "ell": 2.0},
    "grid": {"L": 100.0, "dx": 0.5},
    "time": {"t_end": 1e3},
    "initial": {"seed": 3, "noise": 1e-3},
    "solver": {"name": "bdf", "rtol": 1e-6, "atol": 1e-8},
}


def _with(table, key, value):
    data = {k: dict(v) for k, v in GOOD.items()}
    data[table][key] = value
    return data


def test_good_config_builds_a_simulation():
    from gelphase import Simulation

    cfg = parse_run_config(GOOD)
    sim = Simulation(cfg.params, **cfg.simulation_kwargs())
    assert sim.grid.N == 200 and sim.seed == 3 and sim.t_end == 1e3
    assert sim.times[0] == 0.0 and len(sim.times) == 32


@pytest.mark.parametrize(
    "data, message",
    [
        (_with("grid", "dy", 1.0), "run configuration: unknown key 'dy' in [grid]"),
        (_with("solver", "method", "rk"), "run configuration: unknown key 'method' in [solver]"),
        ({**GOOD, "output": {}}, "run configuration: unknown key 'output' in the top level"),
        (_with("parameters", "kappa", 1.0), "run configuration: [parameters] unknown parameter(s) 'kappa'"),
        (_with("parameters", "phi_mean", 1.2), "run configuration: [parameters] phi_mean = 1.2 is out of range"),
        (_with("grid", "dx", -0.5), "run configuration: grid.dx = -0.5: input should be greater than 0"),
        (_with("time", "t_end", 0.0), "run configuration: time.t_end = 0.0: input should be greater than 0"),
        (_with("time", "per_decade", 0), "run configuration: time.per_decade = 0: input should be greater than or equal to 1"),
        (_with("initial", "seed", -1), "run configuration: initial.seed = -1: input should be greater than or equal to 0"),
        (_with("initial", "noise", "big"), "run configuration: initial.noise = 'big': input should be a valid number"),
        (_with("solver", "name", "euler"), "run configuration: solver.name = 'euler': input should be 'bdf' or 'ida'"),
        (_with("solver", "rtol", 1.5), "run configuration: solver.rtol = 1.5: input should be less than 1"),
        ({k: v for k, v in GOOD.items() if k != "grid"}, "run configuration: missing key 'grid'"),
    ],
)
def test_bad_config_messages(data, message):
    with pytest.raises(ParameterError) as err:
        parse_run_config(data)
    assert str(err.value).startswith(message), str(err.value)


def test_overrides_replace_file_values(run_file):
    cfg = load_run_config(run_file, {"parameters": {"chi": 2.5}, "grid": {"dx": 0.25}})
    assert cfg.params.chi == 2.5 and cfg.grid.dx == 0.25 and cfg.grid.L == 50.0
    assert cfg.params.G == 0.01 and cfg.initial.seed == 4
    kwargs = cfg.simulation_kwargs()
    assert kwargs["times"][-1] == pytest.approx(1000.0)


def test_file_errors(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load_run_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid\nL = 1")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_run_config(bad)


def test_explicit_times():
    cfg = parse_run_config({**GOOD, "time": {"times": [0.0, 1.0, 10.0]}})
    assert np.array_equal(cfg.simulation_kwargs()["times"], [0.0, 1.0, 10.0])
