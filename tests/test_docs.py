"""The documentation: its tables follow the registries, and the site builds without warnings.

The build needs the ``docs`` extra (``pip install -e ".[docs]"``, which ``make docs`` installs);
without it the build test is skipped. ``make docs`` runs the same build into docs/_build/html.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from gelphase.integrators import registered_integrators
from gelphase.model import get_law, registered_laws
from gelphase.model.fluxes import FluxForm
from gelphase.parameters import parameter_specs

REPOSITORY = Path(__file__).resolve().parents[1]
DOCS = REPOSITORY / "docs"

_BUILD_MODULES = ("sphinx", "numpydoc", "myst_parser")
_MISSING = [m for m in _BUILD_MODULES if importlib.util.find_spec(m) is None]


def _load_tables():
    spec = importlib.util.spec_from_file_location(
        "gelphase_tables", DOCS / "_ext" / "gelphase_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def flux_z():
    """A flux form defined here, as a new file under model/fluxes/ would define it."""

    class FluxZ(FluxForm):
        name = "Z"
        description = "test flux form for the documentation tables"
        gradient_flow = False

    yield FluxZ
    del FluxForm._registry["Z"]


def test_tables_list_every_registered_name(flux_z):
    tables = _load_tables()
    parameters = tables.parameters_table()
    for name in parameter_specs():
        assert f"``{name}``" in parameters
    laws = tables.laws_table()
    for name in registered_laws():
        assert f"``{name!r}``" in laws and f".{get_law(name).__qualname__}`" in laws
    for name in registered_integrators():
        assert f"``{name!r}``" in tables.integrators_table()
    # a flux form registered after import shows up, without editing any page
    fluxes = tables.fluxes_table()
    assert "``'Z'``" in fluxes and "test flux form for the documentation tables" in fluxes
    assert "FluxZ" in fluxes


def test_tables_are_written_only_when_they_change(tmp_path):
    tables = _load_tables()
    paths = tables.write_tables(tmp_path)
    assert {p.name for p in paths} == {f"{name}.rst" for name in tables.TABLES}
    mtimes = [p.stat().st_mtime_ns for p in paths]
    tables.write_tables(tmp_path)
    assert [p.stat().st_mtime_ns for p in paths] == mtimes


@pytest.mark.skipif(bool(_MISSING), reason=(
    f"Sphinx and its extensions are not installed (missing: {', '.join(_MISSING)}); "
    "they are in the docs extra: pip install -e '.[docs]' (make docs installs it)"))
def test_docs_build_without_warnings(tmp_path):
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-E", "-q",
           "-b", "html", "-d", str(tmp_path / "doctrees"), str(DOCS), str(tmp_path / "html")]
    result = subprocess.run(cmd, cwd=REPOSITORY, capture_output=True, text=True)
    assert result.returncode == 0, f"sphinx-build failed:\n{result.stderr}\n{result.stdout}"
    assert (tmp_path / "html" / "index.html").is_file()
    assert (tmp_path / "html" / "reference.html").is_file()
