"""Private: everything that reaches into scikit-sundae beyond its public Python API.

:mod:`gelphase.integrators.sundials` reads as integrator logic; the details of how it talks to
scikit-sundae and SUNDIALS are here:

* the import of scikit-sundae (an optional dependency: a clear :class:`ImportError` saying what
  to install when it is missing);
* :func:`new_solver`, the construction of scikit-sundae's IDA solver object;
* :class:`IDAMemory`, direct ``ctypes`` calls into the IDA memory of such a solver.

Why :class:`IDAMemory` exists: scikit-sundae exposes only the residual and Jacobian counts of
IDA, and neither ``IDASetSuppressAlg``, a constraint on phi alone, the current step size nor an
error handler. On CPython/Linux with a scikit-sundae release whose solver object has been
verified (1.2.x), :meth:`IDAMemory.attach` reads the IDA memory pointer of the scikit-sundae
solver (checked against the SUNDIALS context it must contain) and calls the SUNDIALS library
that scikit-sundae loaded (found in ``/proc/self/maps``) for the remaining counters (steps,
error test and nonlinear failures, Newton iterations, linear setups), the step size,
``IDASetSuppressAlg``, ``IDASetConstraints`` and an error handler that keeps IDA's messages.
Anywhere else it returns None and the integrator falls back to counting for itself.
"""

from __future__ import annotations

import ctypes
import math
import sys
import warnings
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

try:
    import sksundae
    from sksundae.ida import IDA as SksundaeIDA
except ImportError as exc:  # pragma: no cover - depends on the installation
    raise ImportError(
        "the SUNDIALS IDA integrator ('ida') needs scikit-sundae: install the 'sundials' "
        "extra: pip install gelphase[sundials]"
    ) from exc

__all__ = ["IDAMemory", "SksundaeIDA", "new_solver"]


def new_solver(residual: Any, **options: Any) -> SksundaeIDA:
    """scikit-sundae's IDA solver for ``residual(t, y, yp, res)`` with the given options.

    A user Jacobian on a sparsity pattern makes scikit-sundae warn that its own sparse
    difference-quotient Jacobian is not used; that warning is silenced.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Custom sparse Jacobian approximation.*")
        return SksundaeIDA(residual, **options)


class IDAMemory:
    """Direct calls into the IDA memory of a scikit-sundae solver (counters and options).

    scikit-sundae keeps the ``IDAMem`` pointer and the ``SUNContext`` as the first two C
    attributes of its solver object. Access is attempted only for a verified scikit-sundae
    release on CPython/Linux, only through the SUNDIALS library mapped into this process,
    and only after checking that the first field of the IDA memory is that context.
    """

    #: scikit-sundae releases whose object layout has been verified
    VERIFIED_RELEASES: ClassVar[tuple[str, ...]] = ("1.2",)
    _libs: ClassVar[tuple[Any, Any, Any] | None | bool] = None  # False: not found
    _handler_type = ctypes.CFUNCTYPE(
        None,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_char_p,
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_void_p,
        ctypes.c_void_p,
    )

    def __init__(self, mem: int, ctx: int, ida: Any, core: Any, nvec: Any):
        self.mem = ctypes.c_void_p(mem)
        self.ctx = ctypes.c_void_p(ctx)
        self._ida = ida
        self._core = core
        self._nvec = nvec
        self.messages: list[str] = []
        self._handler = None

    # ------------------------------------------------------------- discovery
    @classmethod
    def _load_libraries(cls) -> tuple[Any, Any, Any] | None:
        if cls._libs is not None:
            return cls._libs or None
        cls._libs = False
        try:
            from sksundae._cy_common import config
        except ImportError:
            return None
        index = {"int": ctypes.c_int, "int32_t": ctypes.c_int32, "long int": ctypes.c_long,
                 "int64_t": ctypes.c_int64}.get(str(config.get("SUNDIALS_INT_TYPE")))
        if index is None or config.get("SUNDIALS_FLOAT_TYPE") != "double":
            return None
        keys = ("libsundials_ida", "libsundials_core", "libsundials_nvecserial")
        paths: dict[str, str] = {}
        try:
            with open("/proc/self/maps", encoding="utf-8") as maps:
                for line in maps:
                    fields = line.split()
                    path = fields[-1] if len(fields) >= 6 else ""
                    name = path.rsplit("/", 1)[-1]
                    for key in keys:
                        if name.startswith(key) and name[len(key) : len(key) + 1] in ("-", "."):
                            paths.setdefault(key, path)
        except OSError:
            return None
        if len(paths) != len(keys):
            return None
        ida, core, nvec = (ctypes.CDLL(paths[key]) for key in keys)
        vp, pl, pd = ctypes.c_void_p, ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_double)
        for name in (
            "IDAGetNumSteps",
            "IDAGetNumResEvals",
            "IDAGetNumLinSolvSetups",
            "IDAGetNumErrTestFails",
            "IDAGetNumNonlinSolvIters",
            "IDAGetNumNonlinSolvConvFails",
            "IDAGetNumStepSolveFails",
            "IDAGetNumJacEvals",
            "IDAGetNumConstraintFails",
        ):
            getattr(ida, name).argtypes = [vp, pl]
            getattr(ida, name).restype = ctypes.c_int
        for name in ("IDAGetLastStep", "IDAGetCurrentStep", "IDAGetCurrentTime"):
            getattr(ida, name).argtypes = [vp, pd]
            getattr(ida, name).restype = ctypes.c_int
        ida.IDASetSuppressAlg.argtypes = [vp, ctypes.c_int]
        ida.IDASetSuppressAlg.restype = ctypes.c_int
        ida.IDASetConstraints.argtypes = [vp, vp]
        ida.IDASetConstraints.restype = ctypes.c_int
        nvec.N_VNew_Serial.argtypes = [index, vp]
        nvec.N_VNew_Serial.restype = vp
        core.N_VGetArrayPointer.argtypes = [vp]
        core.N_VGetArrayPointer.restype = ctypes.POINTER(ctypes.c_double)
        core.N_VDestroy.argtypes = [vp]
        core.N_VDestroy.restype = None
        core.SUNContext_ClearErrHandlers.argtypes = [vp]
        core.SUNContext_ClearErrHandlers.restype = ctypes.c_int
        core.SUNContext_PushErrHandler.argtypes = [vp, cls._handler_type, vp]
        core.SUNContext_PushErrHandler.restype = ctypes.c_int
        cls._libs = (ida, core, nvec)
        return cls._libs

    @classmethod
    def attach(cls, solver: SksundaeIDA) -> IDAMemory | None:
        """The IDA memory of an initialised scikit-sundae solver, or None if unreachable."""
        release = ".".join(getattr(sksundae, "__version__", "").split(".")[:2])
        if (
            release not in cls.VERIFIED_RELEASES
            or sys.implementation.name != "cpython"
            or not sys.platform.startswith("linux")
            or ctypes.sizeof(ctypes.c_void_p) != 8
        ):
            return None
        inner = getattr(solver, "_IDA__IDA", None)
        if inner is None or type(inner).__basicsize__ < 5 * 8:
            return None
        libs = cls._load_libraries()
        if libs is None:
            return None
        # PyObject_HEAD (refcount, type), the Cython vtable, then ``mem`` and ``ctx``
        base = id(inner) + 3 * 8
        mem = ctypes.c_void_p.from_address(base).value
        ctx = ctypes.c_void_p.from_address(base + 8).value
        if not mem or not ctx or mem % 8 or ctx % 8:
            return None
        if ctypes.c_void_p.from_address(mem).value != ctx:  # IDAMemRec starts with its context
            return None
        return cls(mem, ctx, *libs)

    # ------------------------------------------------------------- calls
    def _long(self, name: str) -> int:
        value = ctypes.c_long(0)
        if getattr(self._ida, name)(self.mem, ctypes.byref(value)) < 0:
            return 0
        return int(value.value)

    def _real(self, name: str) -> float:
        value = ctypes.c_double(0.0)
        if getattr(self._ida, name)(self.mem, ctypes.byref(value)) < 0:
            return math.nan
        return float(value.value)

    def counters(self) -> dict[str, int]:
        """IDA's cumulative counters since the last (re)initialisation."""
        return {
            "steps": self._long("IDAGetNumSteps"),
            "residuals": self._long("IDAGetNumResEvals"),
            "setups": self._long("IDAGetNumLinSolvSetups"),
            "error_test_failures": self._long("IDAGetNumErrTestFails"),
            "newton_iterations": self._long("IDAGetNumNonlinSolvIters"),
            "newton_failures": self._long("IDAGetNumNonlinSolvConvFails"),
            "step_solve_failures": self._long("IDAGetNumStepSolveFails"),
            "jacobians": self._long("IDAGetNumJacEvals"),
            "constraint_failures": self._long("IDAGetNumConstraintFails"),
        }

    def last_step(self) -> float:
        return self._real("IDAGetLastStep")

    def current_step(self) -> float:
        return self._real("IDAGetCurrentStep")

    def suppress_algebraic(self) -> bool:
        return self._ida.IDASetSuppressAlg(self.mem, 1) == 0

    def set_constraints(self, kinds: NDArray[np.float64]) -> bool:
        """``IDASetConstraints`` with one entry per unknown (0: none, 2: > 0, ...)."""
        vec = self._nvec.N_VNew_Serial(len(kinds), self.ctx)
        if not vec:
            return False
        try:
            np.ctypeslib.as_array(self._core.N_VGetArrayPointer(vec), (len(kinds),))[:] = kinds
            return self._ida.IDASetConstraints(self.mem, vec) == 0  # IDA keeps a copy
        finally:
            self._core.N_VDestroy(vec)

    def capture_errors(self) -> None:
        """Replace scikit-sundae's printing error handler by one that stores the messages."""

        def handler(line, func, file, msg, code, user_data, ctx):  # noqa: ARG001
            text = (msg or b"").decode("utf-8", "replace").replace(", ,", ",").strip()
            self.messages.append(f"{(func or b'').decode('utf-8', 'replace')}: {text}")

        self._handler = self._handler_type(handler)  # keep the C callback alive
        if self._core.SUNContext_ClearErrHandlers(self.ctx) == 0:
            self._core.SUNContext_PushErrHandler(self.ctx, self._handler, None)
