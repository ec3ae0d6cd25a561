"""How the API reference documents gelphase's names: each object once, where it is defined.

gelphase's packages re-export the names of their modules (``gelphase.patterns.steady_state`` is
``gelphase.patterns.newton.steady_state``, ``gelphase.Parameters`` is
``gelphase.parameters.Parameters``) and the docstrings refer to either spelling, often relative
to the module they are in (``:func:`steady_state``` in ``gelphase.patterns``). This extension

* documents each function and class only on the page of the module that defines it (autodoc
  would otherwise repeat it on every page whose ``__all__`` lists it), and each member with the
  class that defines it, except that a class shows the members of its private bases
  (``Parameters`` has its methods from ``_ParametersMethods``);
* resolves a reference that names a gelphase object by another path (a re-export, a name
  imported into the module, an attribute inherited from a base class, a name of the enclosing
  package) to the place where that object is documented;
* renders a reference to a gelphase object that exists but has no entry of its own (an internal
  module or class, a class its module does not export, a special method, an instance attribute)
  as plain text, without a warning. A reference to a name that does not exist still warns.
"""

from __future__ import annotations

import importlib
import inspect
import sys
import types
from typing import Any

PACKAGE = "gelphase"

_listing: dict[str, str] = {}


# ---------------------------------------------------------------------------- which members
def _note_module(app, what, name, obj, options, lines) -> None:
    # fired for a module's docstring before autodoc lists the module's members
    if what == "module":
        _listing["module"] = name


def _is_private_base(cls: type) -> bool:
    return cls.__module__.split(".")[0] == PACKAGE and cls.__name__.startswith("_")


def _public_modules() -> list[types.ModuleType]:
    import pkgutil

    package = importlib.import_module(PACKAGE)
    modules = [package]
    for info in pkgutil.walk_packages(package.__path__, PACKAGE + "."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            modules.append(importlib.import_module(info.name))
    return modules


def inherited_from_elsewhere() -> set[str]:
    """Names of every base class of a gelphase class, except gelphase's private ones.

    Given as autodoc's ``inherited-members`` option, it means: a class shows the members it
    defines and those of its private bases (``Parameters`` has its methods from
    ``_ParametersMethods``); a member inherited from any other class is documented there.
    """
    names = {"object"}
    for module in _public_modules():
        for value in vars(module).values():
            if inspect.isclass(value) and value.__module__.split(".")[0] == PACKAGE:
                names.update(b.__name__ for b in value.__mro__[1:] if not _is_private_base(b))
    return names


def _config_inited(app, config) -> None:
    options = dict(config.autodoc_default_options)
    options["inherited-members"] = ",".join(sorted(inherited_from_elsewhere()))
    config.autodoc_default_options = options


def _skip_member(app, what, name, obj, skip, options) -> bool | None:
    if skip:
        return None
    if what != "module":
        return None
    if isinstance(obj, types.GenericAlias):
        # a type alias such as ``CheckpointState = dict[str, Any]``: autodoc takes it for a
        # class and fails to format its signature
        return True
    if inspect.isclass(obj) or inspect.isfunction(obj):
        home = getattr(obj, "__module__", None)
        if home and home != _listing.get("module"):
            return True  # a re-export: documented on its own module's page
    return None


def _process_bases(app, name, obj, options, bases: list) -> None:
    # "Bases: _ParametersMethods" says nothing to a reader: show a private base's own bases
    i = 0
    while i < len(bases):
        base = bases[i]
        if inspect.isclass(base) and _is_private_base(base):
            bases[i:i + 1] = [b for b in base.__bases__ if b is not object]
        else:
            i += 1
    if not bases:
        bases.append(object)


# ---------------------------------------------------------------------------- references
def _import_module(path: list[str]) -> tuple[types.ModuleType, int] | None:
    """The longest importable gelphase module prefix of ``path`` and its length."""
    for i in range(len(path), 0, -1):
        name = ".".join(path[:i])
        if name != PACKAGE and not name.startswith(PACKAGE + "."):
            continue
        module = sys.modules.get(name)
        if module is None:
            try:
                module = importlib.import_module(name)
            except ImportError:
                continue
        return module, i
    return None


def _data_home(module: types.ModuleType, name: str, value: Any) -> str:
    """Dotted name of the module variable ``value`` where it is assigned with a doc comment."""
    from sphinx.pycode import ModuleAnalyzer

    for modname, other in sorted(sys.modules.items()):
        if not (modname == PACKAGE or modname.startswith(PACKAGE + ".")):
            continue
        if getattr(other, name, None) is not value:
            continue
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:  # noqa: BLE001 - no source: not the home
            continue
        if ("", name) in docs:
            return f"{modname}.{name}"
    return f"{module.__name__}.{name}"


def _instance_attribute_owner(cls: type, name: str) -> type | None:
    """The class of ``cls.__mro__`` that annotates ``name`` or assigns ``self.name``."""
    from sphinx.pycode import ModuleAnalyzer

    for c in cls.__mro__:
        if c.__module__.split(".")[0] != PACKAGE:
            continue
        if name in vars(c).get("__annotations__", {}):
            return c
        try:
            analyzer = ModuleAnalyzer.for_module(c.__module__)
            analyzer.analyze()
        except Exception:  # noqa: BLE001 - no source to read
            continue
        if f"{c.__qualname__}.{name}" in analyzer.tagorder:
            return c
    return None


def canonical_name(dotted: str) -> str | None:
    """Where the gelphase object named ``dotted`` is defined, or None if there is no such object."""
    parts = dotted.split(".")
    found = _import_module(parts)
    if found is None:
        return None
    obj, start = found
    canon = obj.__name__
    rest = parts[start:]
    for i, name in enumerate(rest):
        if inspect.isclass(obj):
            owner = next((c for c in obj.__mro__ if name in vars(c)), None)
            if owner is None:
                owner = _instance_attribute_owner(obj, name)
                if owner is None:
                    return None
                # an instance attribute (a dataclass field, ``self.name = ...``): it exists,
                # autodoc has no entry for it; nothing can be looked up below it
                if i != len(rest) - 1:
                    return None
                return f"{owner.__module__}.{owner.__qualname__}.{name}"
            canon = f"{owner.__module__}.{owner.__qualname__}.{name}"
            obj = vars(owner)[name]
        elif inspect.ismodule(obj):
            if not hasattr(obj, name):
                return None
            value = getattr(obj, name)
            if inspect.ismodule(value):
                canon = value.__name__
            elif (inspect.isclass(value) or inspect.isfunction(value)) \
                    and hasattr(value, "__qualname__"):
                canon = f"{value.__module__}.{value.__qualname__}"
            else:
                canon = _data_home(obj, name, value)
            obj = value
        else:
            return None
    return canon


def _candidates(node) -> list[str]:
    """The paths a reference may mean, most specific first (as the Python domain looks)."""
    target = node["reftarget"].lstrip(".~")
    modname = node.get("py:module")
    clsname = node.get("py:class")
    out = []
    if modname:
        if clsname:
            out.append(f"{modname}.{clsname}.{target}")
        parts = modname.split(".")
        for i in range(len(parts), 0, -1):  # the module, then its enclosing packages
            out.append(".".join(parts[:i] + [target]))
    out.append(target)
    return out


def _missing_reference(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    domain = env.get_domain("py")
    exists = False
    for path in _candidates(node):
        try:
            canon = canonical_name(path)
        except Exception:  # noqa: BLE001 - an import failing while looking: not this path
            canon = None
        if canon is None:
            continue
        exists = True
        if canon in domain.objects:
            new = node.deepcopy()
            new["reftarget"] = canon
            new.attributes.pop("refspecific", None)
            return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"],
                                       canon, new, contnode)
    if exists:
        return contnode  # a real object without an entry of its own: plain text
    return None


def setup(app):
    app.connect("config-inited", _config_inited)
    app.connect("autodoc-process-docstring", _note_module)
    app.connect("autodoc-skip-member", _skip_member)
    app.connect("autodoc-process-bases", _process_bases)
    app.connect("missing-reference", _missing_reference)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
