r"""Compiled kernels of the semi-discrete model, built from a law, a treatment and a flux form.

:func:`compiled_kernels` is a kernel factory (as py-pde's ``_make_pde_rhs_numba``): it binds
the pointwise functions of the chosen :class:`~gelphase.model.laws.base.NetworkLaw`, its
:class:`~gelphase.model.laws.base.Treatment` (or the local law for ``ell = 0``) and the
:class:`~gelphase.model.fluxes.base.FluxForm` into the stencil of
:mod:`gelphase.discretisation.stencil` and compiles it with numba: no branch on the modelling
choice is left inside a loop. The numerical values (``chi``, ``ell``, ``phi0``, the law's
arguments ``a``) are run-time arguments, so one compilation serves every parameter value.

Compiled code is cached on disk, like the rest of gelphase's numba code: for each combination a
small module binding the names and holding the stencil is written to the cache directory
(``$GELPHASE_CACHE_DIR``, else ``$XDG_CACHE_HOME/gelphase`` or ``~/.cache/gelphase``, under
``kernels/``) and compiled with ``numba.njit(cache=True)``. Its file name carries a hash of the
stencil, of the source files of the law, treatment and flux form (with their base classes) and of
the numba and Python versions, so any change compiles afresh. A combination whose classes cannot
be imported by name (e.g. defined inside a function), or an unwritable cache directory, is
compiled in memory instead (the same code, not cached). Within a process the kernels are
memoised.

:mod:`gelphase.discretisation.reference` writes the same residual with numpy array operations,
and the tests compare the two.

Kernel signatures::

    rhs(y, out, b, n, dx, chi, ell, phi0, a)
    jacobian(y, blocks, b, n, dx, chi, ell, phi0, a)

with ``b`` unknowns per point, ``n`` points and ``blocks[i, d + 2, r, q] = d f_{i,r} /
d y_{(i+d) mod n, q}``.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import inspect
import os
import re
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np

from ..model.laws.base import BulkOnly
from . import stencil

__all__ = ["Kernels", "compiled_kernels", "kernel_cache_directory"]

#: the names the stencil expects, and where each comes from: (owner, attribute)
_BINDINGS: tuple[tuple[str, str, str], ...] = (
    ("energy", "law", "energy"),
    ("stress", "law", "stress"),
    ("stiffness", "law", "stiffness"),
    ("mobility", "flux", "mobility"),
    ("mobility_dphi", "flux", "mobility_dphi"),
    ("mu_weight", "flux", "mu_weight"),
    ("mu_weight_dphi", "flux", "mu_weight_dphi"),
    ("source", "treatment", "source"),
    ("source_dJ", "treatment", "source_dJ"),
    ("source_daux", "treatment", "source_daux"),
    ("nl_stress", "treatment", "stress"),
    ("nl_stress_daux", "treatment", "stress_daux"),
)


class Kernels(NamedTuple):
    """The compiled residual and Jacobian of one (law, treatment, flux) combination."""

    rhs: object
    jacobian: object


def kernel_cache_directory() -> Path:
    """Directory of the generated kernel modules and their numba caches."""
    root = os.environ.get("GELPHASE_CACHE_DIR")
    if root:
        return Path(root) / "kernels"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "gelphase" / "kernels"


def _importable(cls) -> bool:
    module = sys.modules.get(cls.__module__)
    obj = module
    for part in cls.__qualname__.split("."):
        obj = getattr(obj, part, None)
    return obj is cls and "<locals>" not in cls.__qualname__


def _source_files(*classes) -> list[str]:
    files = set()
    for cls in classes:
        for klass in cls.__mro__:
            if klass is object:
                continue
            try:
                files.add(inspect.getsourcefile(klass))
            except TypeError:
                pass
    return sorted(f for f in files if f)


def _module_text(law, treatment, flux, local: bool, pressure: bool) -> str:
    owners = {"law": law, "treatment": treatment, "flux": flux}
    lines = [
        f'"""gelphase kernels for {law.name} / {treatment.__name__} / flux {flux.name}; '
        'generated from gelphase/discretisation/stencil.py."""',
        "import numba",
        "import numpy as np",
    ]
    for role, cls in owners.items():
        lines.append(f"from {cls.__module__} import {cls.__qualname__.split('.')[0]} as _{role}_root")
        lines.append(f"_{role} = _{role}_root" + "".join(
            f".{p}" for p in cls.__qualname__.split(".")[1:]))
    lines += [f"LOCAL = {local}", f"PRESSURE = {pressure}", "_jit = numba.njit(cache=True)"]
    lines += [f"{name} = _jit(_{role}.{attr})" for name, role, attr in _BINDINGS]
    body = Path(stencil.__file__).read_text()
    body = body.split("import numpy as np", 1)[1]
    body = re.sub(r"^def ", "@_jit\ndef ", body, flags=re.MULTILINE)
    return "\n".join(lines) + "\n" + body


def _load_cached(law, treatment, flux, local: bool, pressure: bool):
    """The generated, disk-cached kernel module, or None where that is not possible."""
    if not all(_importable(c) for c in (law, treatment, flux)):
        return None
    text = _module_text(law, treatment, flux, local, pressure)
    digest = hashlib.sha256(text.encode())
    for path in _source_files(law, treatment, flux):
        digest.update(Path(path).read_bytes())
    digest.update(f"{numba.__version__} {sys.version}".encode())
    tag = re.sub(r"\W", "_", f"{law.name}_{treatment.__name__}_{flux.name}")
    name = f"gelphase_kernels_{tag}_{digest.hexdigest()[:16]}"
    directory = kernel_cache_directory()
    path = directory / f"{name}.py"
    try:
        if not path.exists():
            directory.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=directory, suffix=".tmp")
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
            os.replace(tmp, path)
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    except OSError:
        return None
    return module


def _compile_in_memory(law, treatment, flux, local: bool, pressure: bool):
    owners = {"law": law, "treatment": treatment, "flux": flux}
    jit = numba.njit(cache=False)
    namespace = {"np": np, "LOCAL": local, "PRESSURE": pressure}
    namespace.update({name: jit(getattr(owners[role], attr)) for name, role, attr in _BINDINGS})
    source = Path(stencil.__file__).read_text()
    exec(compile(source, stencil.__file__, "exec"), namespace)  # noqa: S102 - our own stencil
    for name in ("potentials", "rhs", "jacobian"):
        namespace[name] = jit(namespace[name])
    return namespace


@functools.cache
def compiled_kernels(law, treatment, flux) -> Kernels:
    """Compiled ``f(y)`` and ``df/dy`` for a law, its treatment (None: local) and a flux form."""
    local = treatment is None
    pressure = bool(flux.pressure_form) and local
    # for the local law the treatment functions are never called (their branches are compiled
    # away); the shear-free treatment stands in so that every name has a compiled function
    treatment = BulkOnly if local else treatment
    module = _load_cached(law, treatment, flux, local, pressure)
    if module is not None:
        return Kernels(module.rhs, module.jacobian)
    namespace = _compile_in_memory(law, treatment, flux, local, pressure)
    return Kernels(namespace["rhs"], namespace["jacobian"])
