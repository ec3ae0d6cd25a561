"""The model parameters at each point of a collated sweep, and which points are linearly unstable.

A collated sweep (:func:`gelphase.ensembles.collate`) keeps its sweep as JSON in the attribute
``sweep``: the base values (``parameters``) and the axes. Once one value of every other axis is
selected (flux, chi, ...), the full parameters of each point along ``G`` are the base values,
overridden by every parameter-named coordinate that is a scalar (the selected axis values) and
by every parameter-named coordinate along ``G`` (``G`` itself and, for a tied axis ``"G=K"``,
``K``). Parameters stored as attributes of the dataset under their own names (as in run files,
:meth:`gelphase.parameters.Parameters.from_attrs`) serve as base values as well.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from ..parameters import ParameterError, Parameters

__all__ = ["point_parameters", "linearly_unstable"]

_FIELDS = tuple(f.name for f in dataclasses.fields(Parameters))


def _plain(value: Any) -> Any:
    """A Python scalar from a numpy scalar, 0-d array or bytes."""
    if isinstance(value, (np.ndarray, np.generic)):
        value = value.item()
    if isinstance(value, bytes):
        value = value.decode()
    return value


def _base_values(ds: xr.Dataset) -> dict[str, Any]:
    """Parameter values that hold at every point: attributes, then the sweep's base values."""
    base = {name: _plain(ds.attrs[name]) for name in _FIELDS if name in ds.attrs}
    sweep = json.loads(ds.attrs.get("sweep", "{}"))
    base.update(sweep.get("parameters", {}))
    return base


def _describes_model(ds: xr.Dataset) -> bool:
    sweep = json.loads(ds.attrs.get("sweep", "{}"))
    return "parameters" in sweep or any(name in ds.attrs for name in _FIELDS)


def point_parameters(ds: xr.Dataset, dim: str = "G", **overrides: Any) -> list[Parameters]:
    """The full :class:`~gelphase.parameters.Parameters` of each point along ``dim``.

    Parameters
    ----------
    ds : xarray.Dataset
        A collated sweep (or a selection of it) with one value selected along every axis but
        ``dim``.
    dim : str
        The dimension whose points are returned (a parameter name, default ``"G"``).
    **overrides
        Parameter values that replace those of the dataset at every point.

    Raises
    ------
    ParameterError
        If a parameter of a point is not determined (e.g. an axis with several values left) or
        out of range.
    """
    if dim not in ds.coords:
        raise ParameterError(f"the dataset has no coordinate {dim!r}")
    base = _base_values(ds)
    fixed: dict[str, Any] = {}
    along: dict[str, NDArray] = {}
    for name in _FIELDS:
        if name in ds.coords:
            coord = ds.coords[name]
            if coord.ndim == 0:
                fixed[name] = _plain(coord.values)
            elif coord.dims == (dim,):
                along[name] = coord.values
    out = []
    for i in range(ds.sizes[dim]):
        data = {**base, **fixed, **{name: _plain(v[i]) for name, v in along.items()}, **overrides}
        try:
            out.append(Parameters.from_dict(data))
        except ParameterError as exc:
            raise ParameterError(
                f"point {dim} = {_plain(ds[dim].values[i])!r} of the dataset: {exc} (select one "
                "value along every other axis first)"
            ) from None
    return out


def linearly_unstable(ds: xr.Dataset, flux: str | None = None, chi: float | None = None
                      ) -> NDArray[np.bool_]:
    """Mask over ``ds["G"]``: True where the homogeneous state is linearly unstable.

    Where it is stable the initial noise decays, and the few 'droplets' that the threshold
    still finds in it are no pattern; such points are left out of L_patt. The growth rates are
    those of the full parameters of each point (:func:`point_parameters`: stress law, ``phi0``,
    ``K`` and every other field as simulated). A dataset that does not describe its model (no
    sweep parameters, no parameter attributes) masks nothing: every point counts as unstable.

    Parameters
    ----------
    ds : xarray.Dataset
        A collated sweep with one value selected along every axis but ``G``.
    flux : {"A", "B"}, optional
        Flux form (default: that of the dataset).
    chi : float, optional
        Interaction parameter (default: that of the dataset).
    """
    from .. import stability as st

    if not _describes_model(ds):
        return np.ones(ds.sizes["G"], bool)
    overrides = {name: value for name, value in (("flux", flux), ("chi", chi)) if value is not None}
    return np.array([float(st.most_unstable_wavenumber(p)[1]) > 0
                     for p in point_parameters(ds, "G", **overrides)], bool)
