"""Physical parameters of the gel model.

All quantities are non-dimensional: lengths in units of the interfacial width
sqrt(kappa), times in units of kappa nu / (Lambda k_B T) and stresses in units of
k_B T / nu (paper, section 2.5).

Every parameter is declared once, as a :class:`~gelphase.model.specs.NumberSpec` or
:class:`~gelphase.model.specs.ChoiceSpec`: the core ones in :data:`CORE_PARAMETERS`, a network
law's own ones in its file (e.g. ``Jm`` in ``model/laws/gent.py``). :class:`Parameters` is built
from these declarations, and so are the command-line options, run-file and sweep validation and
the stability analysis' checks (:func:`parameter_specs`).
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping
from typing import Any

import numpy as np
import tomli_w

from .model.fluxes import get_flux, registered_fluxes
from .model.laws import TREATMENTS, get_law, registered_laws
from .model.laws.base import NetworkLaw
from .model.specs import REQUIRED, ChoiceSpec, NumberSpec, ParameterError

__all__ = [
    "Parameters",
    "ParameterError",
    "CORE_PARAMETERS",
    "parameter_specs",
    "numeric_parameters",
    "law_parameter_owner",
    "FLUX_FORMS",
    "STRESS_LAWS",
    "RHEOLOGIES",
]

#: the model parameters every law shares, in the order of :class:`Parameters`' fields
CORE_PARAMETERS: tuple[NumberSpec | ChoiceSpec, ...] = (
    NumberSpec("phi_mean", "phi_mean", "mean network volume fraction of the homogeneous state",
               REQUIRED, rule="the mean network fraction must satisfy 0 < phi_mean < 1",
               valid=lambda v: (v > 0) & (v < 1)),
    NumberSpec("chi", "chi", "Flory interaction parameter between network and solvent",
               REQUIRED),
    NumberSpec("G", "G", "shear modulus of the network", 0.0, rule="G must be >= 0",
               valid=lambda v: v >= 0),
    NumberSpec("K", "K", "bulk modulus of the network", 0.0, rule="K must be >= 0",
               valid=lambda v: v >= 0),
    NumberSpec("ell", "ell", "non-locality length xi / sqrt(kappa) of the elastic kernel", 0.0,
               rule="ell must be >= 0", valid=lambda v: v >= 0),
    NumberSpec("phi0", "phi0", "relaxed network fraction (J = 1); J = phi0 / phi", 1.0,
               rule="the relaxed network fraction must satisfy 0 < phi0 <= 1",
               valid=lambda v: (v > 0) & (v <= 1)),
    ChoiceSpec("flux", "solvent-flux form (model/fluxes/)", "A", "flux form", registered_fluxes),
    ChoiceSpec("stress", "non-local treatment of the stress", "paper", "stress law",
               lambda: TREATMENTS),
    ChoiceSpec("rheology", "network law (model/laws/)", "neo-hookean", "network law",
               registered_laws),
)

FLUX_FORMS: tuple[str, ...] = registered_fluxes()
STRESS_LAWS: tuple[str, ...] = TREATMENTS
RHEOLOGIES: tuple[str, ...] = registered_laws()


def _law_specs() -> dict[str, tuple[str, NumberSpec]]:
    out: dict[str, tuple[str, NumberSpec]] = {}
    for name in registered_laws():
        for spec in get_law(name).parameters:
            out.setdefault(spec.name, (name, spec))
    return out


def parameter_specs() -> dict[str, NumberSpec | ChoiceSpec]:
    """Every model parameter's declaration by name: the core ones, then each law's own."""
    specs: dict[str, NumberSpec | ChoiceSpec] = {s.name: s for s in CORE_PARAMETERS}
    specs.update({name: spec for name, (_, spec) in _law_specs().items()})
    return specs


def numeric_parameters() -> tuple[str, ...]:
    """Names of the real-valued parameters (core and law parameters)."""
    return tuple(n for n, s in parameter_specs().items() if isinstance(s, NumberSpec))


def law_parameter_owner(name: str) -> str | None:
    """The law whose own parameter ``name`` is, or None for a core parameter."""
    owner = _law_specs().get(name)
    return None if owner is None else owner[0]


class _ParametersMethods:
    """Methods of :class:`Parameters` (its fields are generated from the declarations)."""

    __slots__ = ()

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        specs = parameter_specs()
        for name, spec in specs.items():
            value = getattr(self, name)
            if value is None and not spec.required and spec.default is None:
                continue
            set_(self, name, spec.check(value))
        law = get_law(self.rheology)
        own = {p.name for p in law.parameters}
        for name, (owner, _) in _law_specs().items():
            if name not in own and getattr(self, name) is not None:
                raise ParameterError(
                    f"{name} = {getattr(self, name):g} is a parameter of rheology = {owner!r}, "
                    f"not of rheology = {self.rheology!r}"
                )
        law.validate(self.to_dict())

    # ------------------------------------------------------------------ derived
    @property
    def is_local(self) -> bool:
        """True for local elasticity (ell = 0)."""
        return self.ell == 0.0

    @property
    def J_mean(self) -> float:
        """Swelling J_bar = phi0 / phi_mean of the homogeneous state."""
        return self.phi0 / self.phi_mean

    @property
    def law(self) -> type[NetworkLaw]:
        """The network law class selected by ``rheology``."""
        return get_law(self.rheology)

    @property
    def flux_form(self):
        """The flux-form class selected by ``flux``."""
        return get_flux(self.flux)

    @property
    def law_arguments(self) -> np.ndarray:
        """The law's numerical arguments ``(G, K, *own parameters)`` as a float array."""
        return np.array(self.law.arguments(self.to_dict()), dtype=float)

    @property
    def treatment(self):
        """The non-local treatment class of the stress (None for local elasticity)."""
        if self.ell == 0.0:
            return None
        return self.law.treatment(self.stress, self.G)

    @property
    def is_gradient_flow(self) -> bool:
        """True if the dynamics is a gradient flow of the free energy F (so dF/dt <= 0)."""
        t = self.treatment
        return bool(self.flux_form.gradient_flow and (t is None or t.variational))

    # -------------------------------------------------------------- conversion
    def replace(self, **changes: Any) -> "Parameters":
        """Return a copy with some fields changed (validated again).

        Changing ``rheology`` drops the previous law's own parameters unless they are given.
        """
        if "rheology" in changes and changes["rheology"] != self.rheology:
            new = get_law(changes["rheology"])
            keep = {p.name for p in new.parameters}
            for name in _law_specs():
                if name not in keep and name not in changes:
                    changes[name] = None
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary of all fields (a law's own parameters only when they are set)."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) is not None
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Parameters":
        """Build from a dictionary; unknown or missing keys raise :class:`ParameterError`."""
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(map(repr, unknown))}: valid names are "
                f"{', '.join(names)}"
            )
        required = [
            f.name
            for f in dataclasses.fields(cls)
            if f.default is dataclasses.MISSING and f.name not in data
        ]
        if required:
            raise ParameterError(f"missing required parameter(s): {', '.join(required)}")
        return cls(**data)

    @classmethod
    def from_attrs(cls, attrs: Mapping[str, Any]) -> "Parameters":
        """Rebuild the parameters from the attributes of a run's dataset (``ds.attrs``).

        Every parameter is stored as one attribute under its own name; other attributes are
        ignored. Missing optional parameters take their defaults, a missing required one raises
        :class:`ParameterError`.
        """
        names = [f.name for f in dataclasses.fields(cls)]
        data: dict[str, Any] = {}
        for name in names:
            if name not in attrs:
                continue
            value = attrs[name]
            if isinstance(value, bytes):
                value = value.decode()
            elif hasattr(value, "item") and getattr(value, "ndim", 0) == 0:
                value = value.item()
            if value == "" or value is None:
                continue
            data[name] = value
        return cls.from_dict(data)

    def to_toml(self) -> str:
        """TOML table text (``key = value`` lines) of all fields."""
        return tomli_w.dumps(self.to_dict())

    @classmethod
    def from_toml(cls, text: str) -> "Parameters":
        """Parse TOML text written by :meth:`to_toml` (or a hand-written table)."""
        return cls.from_dict(tomllib.loads(text))

    def __str__(self) -> str:
        text = (
            f"Parameters(phi_mean={self.phi_mean:g}, chi={self.chi:g}, G={self.G:g}, "
            f"K={self.K:g}, ell={self.ell:g}, phi0={self.phi0:g}, flux={self.flux!r}, "
            f"stress={self.stress!r}"
        )
        if self.rheology != "neo-hookean":
            text += f", rheology={self.rheology!r}"
            for spec in self.law.parameters:
                text += f", {spec.name}={getattr(self, spec.name):g}"
        return text + ")"


def _docstring() -> str:
    lines = [
        "Parameters of the poroelastic phase-separation model (paper, sections 2-3).",
        "",
        "Built from the parameter declarations (:func:`parameter_specs`); frozen and validated",
        "on construction (:class:`ParameterError` names the parameter, its value and the valid",
        "range). A network law's own parameters (e.g. ``Jm`` of ``rheology='gent'``) default to",
        "None and must be given exactly when that law is selected.",
        "",
        "Parameters",
        "----------",
    ]
    for name, spec in parameter_specs().items():
        if isinstance(spec, ChoiceSpec):
            kind = "str"
            extra = f" One of {', '.join(map(repr, spec.choices()))}; default {spec.default!r}."
        else:
            kind = "float"
            owner = law_parameter_owner(name)
            if spec.required:
                extra = ""
            elif owner is not None:
                extra = f" Parameter of ``rheology={owner!r}`` (required there)."
            else:
                extra = f" Default {spec.default:g}."
            if spec.rule:
                extra = f" Valid: {spec.rule}." + extra
        lines += [f"{name} : {kind}", f"    {spec.description[0].upper()}{spec.description[1:]}."
                  + extra]
    return "\n".join(lines)


def _make_parameters_class() -> type:
    fields = []
    for name, spec in parameter_specs().items():
        if spec.required:
            fields.append((name, float))
        elif isinstance(spec, ChoiceSpec):
            fields.append((name, str, dataclasses.field(default=spec.default)))
        else:
            fields.append((name, float | None, dataclasses.field(default=spec.default)))
    cls = dataclasses.make_dataclass(
        "Parameters", fields, bases=(_ParametersMethods,), frozen=True, slots=True,
        namespace={"__module__": __name__},
    )
    cls.__doc__ = _docstring()
    cls.__qualname__ = "Parameters"
    return cls


Parameters = _make_parameters_class()
