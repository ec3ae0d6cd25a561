"""Run configuration files (TOML) with strict validation.

A run file has the tables ``[parameters]`` (the fields of :class:`~gelphase.Parameters`),
``[grid]``, ``[time]``, ``[initial]`` and ``[solver]``::

    [parameters]
    phi_mean = 0.4
    chi = 3.0
    G = 0.01
    K = 0.01
    ell = 2.0

    [grid]
    L = 1000.0
    dx = 0.5

    [time]
    t_end = 1e5
    per_decade = 10        # log-spaced output times (plus t = 0); or: times = [...]
    field_times = "all"    # or a list of output times at which phi and sigma are kept

    [initial]
    seed = 1
    noise = 1e-3

    [solver]
    name = "bdf"
    rtol = 1e-6
    atol = 1e-8
    checkpoint_interval = 60.0
    fast_forward = false   # true: fast-forward arrested runs (gelphase.fastforward); or a table:

    [solver.fast_forward]  # options of the fast-forward (any of them; the others default)
    window = 1.0
    rate_tol = 1e-9

Every key is checked before any work: unknown keys and bad values raise
:class:`~gelphase.ParameterError` naming the key, the value and what is allowed.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, ValidationError, field_validator
from pydantic_core import PydanticCustomError

from .parameters import ParameterError, Parameters

__all__ = ["RunConfig", "load_run_config", "parse_run_config"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class GridConfig(_Strict):
    L: float = Field(gt=0, description="domain length")
    dx: float = Field(0.5, gt=0, description="grid spacing")


class TimeConfig(_Strict):
    t_end: float | None = Field(None, gt=0, description="final time")
    per_decade: int = Field(10, ge=1, le=1000, description="output times per decade")
    t_first: float = Field(1.0, gt=0, description="first positive output time")
    times: list[float] | None = Field(None, description="explicit output times")
    field_times: Literal["all"] | list[float] = "all"

    @field_validator("t_end", "t_first")
    @classmethod
    def _finite(cls, v: float | None) -> float | None:
        if v is not None and not math.isfinite(v):
            raise ValueError("must be finite")
        return v


class InitialConfig(_Strict):
    seed: int | None = Field(0, ge=0)
    noise: float = Field(1e-3, ge=0, allow_inf_nan=False)


class SolverConfig(_Strict):
    name: str = "bdf"
    rtol: float = Field(1e-6, gt=0, lt=1)
    atol: float = Field(1e-8, gt=0, lt=1)
    checkpoint_interval: float = Field(60.0, ge=0, allow_inf_nan=False)
    options: dict[str, Any] = Field(default_factory=dict)
    fast_forward: StrictBool | dict[str, Any] = False

    @field_validator("fast_forward", mode="before")
    @classmethod
    def _fast_forward(cls, v: Any) -> Any:
        from .fastforward import FastForward

        try:
            FastForward.from_value(v)
        except ParameterError as exc:
            raise PydanticCustomError("fast_forward", "{message}", {"message": str(exc)}) from None
        return v

    @field_validator("name")
    @classmethod
    def _registered(cls, v: str) -> str:
        from .integrators import registered_integrators

        names = [repr(n) for n in registered_integrators()]
        if v not in registered_integrators():
            choices = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
            raise PydanticCustomError("integrator", "input should be {choices}",
                                      {"choices": choices})
        return v


class RunConfig(_Strict):
    """A validated run file."""

    parameters: dict[str, Any]
    grid: GridConfig
    time: TimeConfig
    initial: InitialConfig = InitialConfig()
    solver: SolverConfig = SolverConfig()

    @field_validator("parameters")
    @classmethod
    def _parameters(cls, v: dict[str, Any]) -> dict[str, Any]:
        Parameters.from_dict(v)  # raises ParameterError with the precise message
        return v

    @property
    def params(self) -> Parameters:
        return Parameters.from_dict(self.parameters)

    def simulation_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :class:`gelphase.Simulation` (besides params and output)."""
        from .simulation import default_output_times

        t = self.time
        if t.times is not None:
            times = t.times
        elif t.t_end is not None:
            times = default_output_times(t.t_end, t.per_decade, t.t_first)
        else:
            raise ParameterError("[time]: give t_end (and optionally per_decade) or times")
        return dict(
            L=self.grid.L,
            dx=self.grid.dx,
            t_end=t.t_end,
            times=times,
            field_times=t.field_times,
            seed=self.initial.seed,
            noise=self.initial.noise,
            solver=self.solver.name,
            rtol=self.solver.rtol,
            atol=self.solver.atol,
            checkpoint_interval=self.solver.checkpoint_interval,
            solver_options=self.solver.options,
            fast_forward=self.solver.fast_forward,
        )


def _format_errors(exc: ValidationError, source: str) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        if err["type"] == "extra_forbidden":
            table, _, key = loc.rpartition(".")
            where = f"[{table}]" if table else "the top level"
            lines.append(f"unknown key {key!r} in {where}")
        elif err["type"] == "missing":
            lines.append(f"missing key {loc!r}")
        elif err["type"] == "value_error" and isinstance(err.get("ctx", {}).get("error"), ParameterError):
            lines.append(f"[parameters] {err['ctx']['error']}")
        elif err["type"] == "fast_forward":
            lines.append(f"[solver] {err['msg']}")
        else:
            lines.append(f"{loc} = {err.get('input')!r}: {err['msg'].lower()}")
    return f"{source}: " + "; ".join(lines)


def _merge(base: dict[str, Any], overrides: dict[str, dict[str, Any]]) -> dict[str, Any]:
    merged = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for table, values in overrides.items():
        merged.setdefault(table, {})
        merged[table].update({k: v for k, v in values.items() if v is not None})
    return merged


def parse_run_config(data: dict[str, Any], overrides: dict[str, dict[str, Any]] | None = None,
                     source: str = "run configuration") -> RunConfig:
    """Validate a run configuration given as nested dictionaries (plus overrides)."""
    data = _merge(data, overrides or {})
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        raise ParameterError(_format_errors(exc, source)) from None


def load_run_config(path: str | Path, overrides: dict[str, dict[str, Any]] | None = None) -> RunConfig:
    """Read and validate a TOML run file; ``overrides`` replace values table by table."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f"run file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    return parse_run_config(data, overrides, source=str(path))
