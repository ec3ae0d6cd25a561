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
    L = 1000.0             # a 2D run: L = [L1, L2], the reference cell (docs/twod.md)
    dx = 0.5               # 2D: one spacing or [dx1, dx2]
    # base = "isotropic"   # 2D only: the mean deformation, "isotropic" or "confined"
    # couple_modulus = 1.0 # 2D only: network rotation-gradient modulus (docs/model2d.md s. 9)
    # scheme = "spectral"  # 2D only: the discretisation, "spectral" or "local" (model2d.md s. 11)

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
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel, ConfigDict, Field, StrictBool, TypeAdapter, ValidationError, field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .parameters import ParameterError, Parameters
from .twod.integrator import SOLVERS_2D
from .twod.schemes import DEFAULT_SCHEME, registered_schemes, scheme_settings

__all__ = ["RunConfig", "load_run_config", "parse_run_config"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


def _grid_error(message: str) -> PydanticCustomError:
    return PydanticCustomError("grid", "{message}", {"message": message})


def _positive(name: str, value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _grid_error(f"[grid] {name} = {value!r} is not a number: it must be a finite {what} > 0")
    if not (math.isfinite(value) and value > 0):
        raise _grid_error(f"[grid] {name} = {value!r} is out of range: it must be a finite {what} > 0")
    return float(value)


_POSITIVE = TypeAdapter(Annotated[float, Field(gt=0)])


def _length_or_pair(name: str, value: Any, what: str) -> float | tuple[float, float]:
    if not isinstance(value, (list, tuple)):  # one length: pydantic's own check and message
        try:
            return _POSITIVE.validate_python(value)
        except ValidationError as exc:
            err = exc.errors()[0]
            raise PydanticCustomError(err["type"], "{message}", {"message": err["msg"]}) from None
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise _grid_error(
                f"[grid] {name} = {list(value)!r} is not a pair: give one {what} (1D) or two, "
                f"[{name}1, {name}2] (2D)"
            )
        return (_positive(f"{name}[0]", value[0], what), _positive(f"{name}[1]", value[1], what))
    return _positive(name, value, what)


class GridConfig(_Strict):
    """The ``[grid]`` table: ``L`` (1D: domain length; 2D: the reference cell ``[L1, L2]``),
    ``dx`` (a spacing, or a pair in 2D) and, in 2D only, ``base`` (the mean deformation of the
    cell, ``"isotropic"`` or ``"confined"``; default ``"isotropic"``)."""

    L: Any = Field(description="domain length, or the reference cell [L1, L2] of a 2D run")
    dx: Any = Field(0.5, description="grid spacing (a pair [dx1, dx2] allowed in 2D)")
    base: Any = Field(None, description="2D base state: 'isotropic' or 'confined'")
    couple_modulus: Any = Field(None, description="2D only: couple-stress modulus of the network "
                                "rotation gradient (docs/model2d.md section 9; default 1)")
    scheme: Any = Field(None, description="2D only: the discretisation, 'spectral' (default) or "
                        "'local' (docs/model2d.md section 11)")
    swelling_penalty: Any = Field(None, description="2D local scheme only: its swelling penalty "
                                  "beta (default 0.1)")
    linear_solver: Any = Field(None, description="2D local scheme only: its sparse LU, 'superlu' "
                               "(default) or 'pardiso'")
    factor_precision: Any = Field(None, description="2D local scheme only: precision of its step "
                                  "factorisations, 'single' (default) or 'double'")
    preconditioner: Any = Field(None, description="2D local scheme only: what it factorises, "
                                "'coarse-smoothing' (default) or 'extended'")

    @field_validator("L", mode="before")
    @classmethod
    def _L(cls, v: Any) -> Any:
        return _length_or_pair("L", v, "length")

    @field_validator("dx", mode="before")
    @classmethod
    def _dx(cls, v: Any) -> Any:
        return _length_or_pair("dx", v, "spacing")

    @field_validator("base", mode="before")
    @classmethod
    def _base(cls, v: Any) -> Any:
        if v is not None and v not in ("isotropic", "confined"):
            raise _grid_error(
                f"[grid] base = {v!r} is not a known base state: choose 'isotropic' "
                "(Fbar = sqrt(J) I) or 'confined' (Fbar = diag(J, 1))"
            )
        return v

    @field_validator("scheme", mode="before")
    @classmethod
    def _scheme(cls, v: Any) -> Any:
        if v is not None and v not in registered_schemes():
            others = " or ".join(repr(name) for name in registered_schemes() if name != DEFAULT_SCHEME)
            raise _grid_error(
                f"[grid] scheme = {v!r} is not a 2D discretisation: choose {DEFAULT_SCHEME!r} (the "
                f"default) or {others}"
            )
        return v

    @model_validator(mode="after")
    def _dimensions(self) -> "GridConfig":
        if self.dims == 1:
            if isinstance(self.dx, tuple):
                raise _grid_error(
                    f"[grid] dx = {list(self.dx)!r} is a pair, but L = {self.L!r} is one length: "
                    "a pair of spacings needs a 2D cell, L = [L1, L2]"
                )
            if self.base is not None:
                raise _grid_error(
                    f"[grid] base = {self.base!r} is a setting of 2D runs: give L = [L1, L2], "
                    "or drop base for a 1D run"
                )
            for name in ("couple_modulus", "scheme", *scheme_settings()):
                if getattr(self, name) is not None:
                    raise _grid_error(
                        f"[grid] {name} = {getattr(self, name)!r} is a setting of 2D runs: "
                        f"give L = [L1, L2], or drop {name} for a 1D run"
                    )
        for name, owner in scheme_settings().items():
            if getattr(self, name) is not None and (self.scheme or DEFAULT_SCHEME) != owner:
                raise _grid_error(
                    f"[grid] {name} = {getattr(self, name)!r} is a setting of the {owner} scheme: "
                    f"give scheme = {owner!r}, or drop {name}"
                )
        return self

    @property
    def dims(self) -> int:
        """1 (``L`` one length) or 2 (``L = [L1, L2]``)."""
        return 2 if isinstance(self.L, tuple) else 1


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


#: integrators of 2D runs
_SOLVERS_2D = SOLVERS_2D


def check_dimensions(grid: GridConfig, solver: "SolverConfig", field_times: Any = "all") -> None:
    """The solver settings that depend on the dimension of the cell (ParameterError otherwise)."""
    name = solver.name
    if grid.dims == 1 and name in _SOLVERS_2D:
        raise ParameterError(
            f"[solver] name = {name!r} is the integrator of 2D runs: a 1D run (one length L) "
            "uses 'bdf' or 'ida'; give L = [L1, L2] for a 2D run"
        )
    if grid.dims == 2:
        if name not in (*_SOLVERS_2D, "bdf"):  # "bdf", the default: the 2D NDF/BDF integrator
            raise ParameterError(
                f"[solver] name = {name!r} is not an integrator of 2D runs: use "
                f"{' or '.join(map(repr, _SOLVERS_2D))} (or leave name out)"
            )
        if solver.fast_forward is not False:
            raise ParameterError(
                f"[solver] fast_forward = {solver.fast_forward!r}: fast-forward is not available "
                "for 2D runs; use fast_forward = false"
            )
        if field_times not in ("all", None, []):
            raise ParameterError(
                f"[time] field_times = {field_times!r}: 2D runs store the fields at every output "
                'time; leave field_times out (or "all")'
            )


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

        known = [*registered_integrators(), *_SOLVERS_2D]
        names = [repr(n) for n in registered_integrators()]
        if v not in known:
            choices = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
            choices += f" (1D runs), or {' or '.join(map(repr, _SOLVERS_2D))} (2D runs)"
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

    @model_validator(mode="after")
    def _dimensions(self) -> "RunConfig":
        try:
            check_dimensions(self.grid, self.solver, self.time.field_times)
        except ParameterError as exc:
            raise PydanticCustomError("dimensions", "{message}", {"message": str(exc)}) from None
        return self

    @property
    def dims(self) -> int:
        """1 or 2: the dimension of the run (``[grid] L`` one length or a pair)."""
        return self.grid.dims

    @property
    def params(self) -> Parameters:
        return Parameters.from_dict(self.parameters)

    @property
    def run_parameters(self) -> Parameters | dict[str, Any]:
        """The parameters to run with: :attr:`params` in 1D; in 2D the table as a mapping (so
        that ``stress`` defaults to ``"variational"``, :func:`gelphase.twod.model.resolve_parameters`)."""
        return dict(self.parameters) if self.dims == 2 else self.params

    def make_simulation(self, **kwargs: Any) -> Any:
        """The :class:`gelphase.Simulation` (1D) or :class:`gelphase.twod.Simulation2D` (2D)
        of this run file; ``kwargs`` (``output``, ``progress``, ...) are passed on."""
        if self.dims == 2:
            from .twod.simulation import Simulation2D

            return Simulation2D(self.run_parameters, **kwargs, **self.simulation_kwargs())
        from .simulation import Simulation

        return Simulation(self.params, **kwargs, **self.simulation_kwargs())

    def simulation_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :class:`gelphase.Simulation` (besides params and output);
        of :class:`gelphase.twod.Simulation2D` for a 2D run file."""
        from .simulation import default_output_times

        t = self.time
        if t.times is not None:
            times = t.times
        elif t.t_end is not None:
            times = default_output_times(t.t_end, t.per_decade, t.t_first)
        else:
            raise ParameterError("[time]: give t_end (and optionally per_decade) or times")
        if self.dims == 2:
            return dict(
                L=self.grid.L,
                dx=self.grid.dx,
                base=self.grid.base or "isotropic",
                **{name: getattr(self.grid, name)
                   for name in ("couple_modulus", "scheme", *scheme_settings())
                   if getattr(self.grid, name) is not None},
                t_end=t.t_end,
                times=times,
                seed=self.initial.seed,
                noise=self.initial.noise,
                solver=SOLVERS_2D[0],
                rtol=self.solver.rtol,
                atol=self.solver.atol,
                checkpoint_interval=self.solver.checkpoint_interval,
                solver_options=self.solver.options,
            )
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
        elif err["type"] in ("grid", "dimensions"):
            lines.append(err["msg"])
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
