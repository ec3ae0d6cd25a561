"""Tables of the model choices, written from gelphase's registries at every build.

The project declares each name once: a parameter in its ``NumberSpec``/``ChoiceSpec``, a network
law, a flux form or an integrator in its own file, which registers it. This extension reads the
registries when the build starts and writes one reStructuredText table per registry into
``docs/_generated/`` (not under version control), which ``docs/reference.md`` includes. A new
law, flux form, integrator or parameter therefore appears in the documentation without editing
any page.

Run as a script to print the tables: ``PYTHONPATH=src python docs/_ext/gelphase_tables.py``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

#: where the tables are written (relative to the documentation source directory)
GENERATED = "_generated"


# ---------------------------------------------------------------------------- formatting
def _text(value: str) -> str:
    """Plain text (a registry's description or rule) escaped for reStructuredText."""
    out = []
    for ch in str(value):
        if ch in "\\*`|_[]<>":
            out.append("\\" + ch)
        else:
            out.append(ch)
    return "".join(out)


def _literal(value: str) -> str:
    return f"``{value}``"


def _class_ref(cls: type) -> str:
    return f":class:`~{cls.__module__}.{cls.__qualname__}`"


def _number(value: float) -> str:
    return _literal(f"{value:g}")


def _list_table(header: Sequence[str], rows: Iterable[Sequence[str]],
                widths: Sequence[int]) -> str:
    """A ``list-table`` directive; every cell is one line of inline reStructuredText."""
    lines = [
        ".. list-table::",
        "   :header-rows: 1",
        f"   :widths: {' '.join(str(w) for w in widths)}",
        "",
    ]
    for row in [tuple(header), *rows]:
        if len(row) != len(header):
            raise ValueError(f"row {row!r} does not have {len(header)} cells")
        for i, cell in enumerate(row):
            cell = str(cell).strip() or "—"
            if "\n" in cell:
                raise ValueError(f"table cell {cell!r} is not one line")
            lines.append(f"   {'*' if i == 0 else ' '} - {cell}")
    lines.append("")
    return "\n".join(lines)


def _first_line(obj: object) -> str:
    """First paragraph of an object's docstring, joined to one line (it is reStructuredText)."""
    doc = inspect.getdoc(obj) or ""
    paragraph = doc.split("\n\n", 1)[0]
    return " ".join(line.strip() for line in paragraph.splitlines())


def _yes_no(flag: bool) -> str:
    return "yes" if flag else "no"


# ---------------------------------------------------------------------------- the tables
def parameters_table() -> str:
    """Every model parameter: :func:`gelphase.parameters.parameter_specs`."""
    from gelphase.model.specs import REQUIRED, ChoiceSpec
    from gelphase.model import get_law
    from gelphase.parameters import law_parameter_owner, parameter_specs

    rows = []
    for name, spec in parameter_specs().items():
        owner = law_parameter_owner(name)
        if isinstance(spec, ChoiceSpec):
            default = _literal(repr(spec.default))
            valid = "one of " + ", ".join(_literal(repr(c)) for c in spec.choices())
        else:
            if spec.default is REQUIRED:
                default = "required"
            elif spec.default is None:
                default = f"none: required exactly when ``rheology = {owner!r}``"
            else:
                default = _number(spec.default)
            valid = _text(spec.rule) if spec.rule else "any finite real number"
        owned_by = "all laws" if owner is None else f"{_literal(repr(owner))} " \
            f"({_class_ref(get_law(owner))})"
        shown = _literal(name)
        if spec.symbol != name:
            shown += f" ({_text(spec.symbol)})"
        rows.append((shown, _text(spec.description), default, valid, owned_by))
    return _list_table(
        ("name", "meaning", "default", "valid values", "used by"),
        rows, (12, 32, 16, 26, 14),
    )


def laws_table() -> str:
    """The registered network laws: :func:`gelphase.model.registered_laws`."""
    from gelphase.model import get_law, registered_laws

    rows = []
    for name in registered_laws():
        law = get_law(name)
        own = ", ".join(_literal(p.name) for p in law.parameters) or "none"
        example = ", ".join(f"{_literal(k)} = {_number(v)}" for k, v in law.example.items())
        treatments = "; ".join(f"{_literal(repr(t))}: {_class_ref(c)}"
                               for t, c in law.treatments.items())
        rows.append((_literal(repr(name)), _class_ref(law), _text(law.description), own,
                     example, _literal(law.admissible_rule), treatments))
    return _list_table(
        ("rheology", "class", "description", "own parameters", "example values",
         "admissible states", "stress treatments"),
        rows, (10, 12, 26, 10, 10, 10, 22),
    )


def fluxes_table() -> str:
    """The registered flux forms: :func:`gelphase.model.registered_fluxes`."""
    from gelphase.model import get_flux, registered_fluxes

    rows = []
    for name in registered_fluxes():
        form = get_flux(name)
        rows.append((_literal(repr(name)), _class_ref(form), _text(form.description),
                     _yes_no(form.gradient_flow)))
    return _list_table(
        ("flux", "class", "description", "gradient flow of F"),
        rows, (8, 14, 58, 12),
    )


def integrators_table() -> str:
    """The registered integrators: :func:`gelphase.integrators.registered_integrators`."""
    from gelphase.integrators import registered_integrators

    rows = []
    for name in registered_integrators():
        cls = _registered_integrator(name)
        rows.append((_literal(repr(name)), _class_ref(cls), _first_line(cls),
                     _yes_no(cls.exact_restart)))
    return _list_table(
        ("solver", "class", "description", "bit-identical resume"),
        rows, (8, 16, 58, 12),
    )


def _registered_integrator(name: str) -> type:
    # the class as registered, without ``get_integrator``'s ``ensure_available``: an integrator
    # whose optional dependency is not installed where the documentation is built is listed too
    from gelphase.integrators.base import Integrator

    return Integrator._registry[name]


#: file name (without suffix) -> function returning the table
TABLES: dict[str, Callable[[], str]] = {
    "parameters": parameters_table,
    "laws": laws_table,
    "fluxes": fluxes_table,
    "integrators": integrators_table,
}


def write_tables(directory: Path) -> list[Path]:
    """Write every table into ``directory``; files whose content is unchanged are kept as is."""
    directory.mkdir(parents=True, exist_ok=True)
    header = ".. generated by docs/_ext/gelphase_tables.py from gelphase's registries; " \
        "do not edit\n\n"
    written = []
    for name, make in TABLES.items():
        path = directory / f"{name}.rst"
        text = header + make()
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
        written.append(path)
    return written


# ---------------------------------------------------------------------------- Sphinx hook
def _builder_inited(app) -> None:
    write_tables(Path(app.srcdir) / GENERATED)


def setup(app):
    app.connect("builder-inited", _builder_inited)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


if __name__ == "__main__":  # pragma: no cover - manual inspection
    for make in TABLES.values():
        print(make())
