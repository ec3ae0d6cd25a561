"""Command-line options shared by several sub-commands, derived from the parameter declarations
(:func:`gelphase.parameters.parameter_specs`): a law's new parameter becomes an option here
without editing this file."""

from __future__ import annotations

import argparse

from ..model.specs import ChoiceSpec
from ..parameters import Parameters, law_parameter_owner, parameter_specs

__all__ = [
    "add_parameter_arguments", "parameters_from_args", "parameter_flag", "parameter_overrides",
]


def parameter_flag(name: str) -> str:
    """The option of a parameter: ``phi_mean`` -> ``--phi-mean``."""
    return "--" + name.replace("_", "-")


def _help(name: str, spec, with_default: bool) -> str:
    text = spec.description
    if isinstance(spec, ChoiceSpec):
        if with_default:
            text += f" (default {spec.default})"
        return text
    owner = law_parameter_owner(name)
    if spec.rule:
        text += f"; {spec.rule}"
    if owner is not None:
        text += f" (rheology {owner} only)"
    elif with_default and not spec.required:
        text += f" (default {spec.default:g})"
    return text


def add_parameter_arguments(
    p: argparse.ArgumentParser | argparse._ArgumentGroup, *, defaults: bool = True
) -> None:
    """Every model parameter as an option.

    With ``defaults`` (the stability and pattern commands) the required parameters
    (``--phi-mean``, ``--chi``) are required options and the others take their defaults; without
    (``simulate``, where a run file may give them) every option defaults to None.
    """
    for name, spec in parameter_specs().items():
        flag = parameter_flag(name)
        kwargs: dict = {"dest": name, "help": _help(name, spec, defaults)}
        if isinstance(spec, ChoiceSpec):
            kwargs["choices"] = spec.choices()
            kwargs["default"] = spec.default if defaults else None
        else:
            kwargs["type"] = float
            if defaults and spec.required:
                kwargs["required"] = True
            else:
                kwargs["default"] = spec.default if defaults else None
        p.add_argument(flag, **kwargs)


def parameters_from_args(args: argparse.Namespace) -> Parameters:
    """:class:`~gelphase.Parameters` from the options of :func:`add_parameter_arguments`."""
    values = {name: getattr(args, name) for name in parameter_specs()}
    return Parameters(**{k: v for k, v in values.items() if v is not None})


def parameter_overrides(args: argparse.Namespace) -> dict:
    """The parameters given on the command line (options left at None are omitted)."""
    return {n: getattr(args, n) for n in parameter_specs() if getattr(args, n) is not None}
