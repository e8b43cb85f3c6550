"""Trajectory as a pandas DataFrame, an xarray Dataset, and NetCDF, Parquet and CSV files.

pandas, xarray and pyarrow are imported inside the functions, so importing adaptrack
does not load them; they are needed only by whoever calls these views.

File layout (NetCDF3 through ``xarray``'s ``scipy`` engine, so no extra
dependency): dimensions ``time, state, input, output, controller, parameter,
error, reference`` with the names as coordinates; one variable per array
(``x, c, u, y, y_d, r, e, phat, V, guard``); metadata in global attributes,
JSON-encoded where not a plain string or number. NetCDF3 allows a single
zero-length dimension only, so zero-width arrays (phat of a non-adaptive
design, c of a static controller) and a missing V are left out of the file and
rebuilt from the names on load.
"""

from __future__ import annotations

import enum
import json
from collections.abc import Mapping
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._trajectory import Status, Trajectory, TrajectoryError

if TYPE_CHECKING:
    import pandas as pd
    import xarray as xr

__all__ = [
    "column_labels",
    "from_xarray",
    "jsonable",
    "load",
    "save",
    "to_csv",
    "to_pandas",
    "to_parquet",
    "to_xarray",
]

FORMAT = "adaptrack.Trajectory"
FORMAT_VERSION = 1
# NetCDF3 integers are 32-bit
_INT32 = (-(2**31), 2**31 - 1)

# (variable, dimension, field of names or None, stem of generated labels, long name)
_ARRAYS = (
    ("x", "state", "state_names", "x", "plant state"),
    ("c", "controller", "controller_names", "c", "controller state"),
    ("u", "input", "input_names", "u", "applied input"),
    ("y", "output", "output_names", "y", "output h(x)"),
    ("y_d", "output", "output_names", "y", "desired output"),
    ("r", "reference", None, "r", "reference vector (y_d and its derivatives)"),
    ("e", "error", None, "e", "tracking error yhat - Y_d"),
    ("phat", "parameter", "parameter_names", "p", "parameter estimate"),
)
_DIMS = ("state", "input", "output", "controller", "parameter", "error", "reference")
_NAME_FIELDS = (
    "state_names",
    "input_names",
    "output_names",
    "controller_names",
    "parameter_names",
)
# the fast variable eta of a full-order run (absent otherwise, and from older files)
_ETA = ("eta", "fast", "fast_names", "eta", "fast variable eta = z - theta (7.3.1)")
_SCALAR_ATTRS = ("reason", "label", "plant", "design")


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON types: arrays and tuples to lists, NumPy scalars
    to Python numbers, enums to their names, mapping keys to strings.

    What JSON cannot hold (a callable reference, an arbitrary object) becomes
    its ``repr``, so saving a run never fails on a setting; it comes back as
    that string.

    Examples
    --------
    >>> jsonable({"gains": np.array([1.0, 2.0]), 3: (True, None)})
    {'gains': [1.0, 2.0], '3': [True, None]}
    """
    if isinstance(value, enum.Enum):
        return value.name
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | float):
        return value
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        items = sorted(value, key=repr) if isinstance(value, set | frozenset) else value
        return [jsonable(v) for v in items]
    if isinstance(value, PathLike):
        return str(Path(value))
    return repr(value)


def column_labels(names: tuple[str, ...] | None, width: int, stem: str) -> list[str]:
    """The names when they label every column, else ``stem1 ... stemW``."""
    if names is not None and len(names) == width:
        return [str(n) for n in names]
    return [f"{stem}{i + 1}" for i in range(width)]


def _columns(traj: Trajectory, var: str) -> np.ndarray:
    arr = np.asarray(getattr(traj, var), dtype=float)
    return arr.reshape(arr.shape[0], -1) if arr.ndim != 2 else arr


def _versions() -> dict[str, str]:
    from .._version import __version__

    try:
        import sympy

        sympy_version = sympy.__version__
    except ImportError:  # sympy is a dependency; only a broken install lacks it
        sympy_version = "unavailable"
    return {
        "adaptrack_version": __version__,
        "numpy_version": np.__version__,
        "sympy_version": sympy_version,
    }


def _metadata(traj: Trajectory) -> dict[str, Any]:
    """Metadata as Python objects (for DataFrame.attrs)."""
    meta: dict[str, Any] = {
        "status": Status(traj.status).name,
        "t_stop": float(traj.t_stop),
        "nfev": int(traj.nfev),
        "nsteps": int(traj.nsteps),
    }
    meta.update({k: str(getattr(traj, k)) for k in _SCALAR_ATTRS})
    meta["true_parameters"] = [float(v) for v in traj.true_parameters]
    meta["names"] = {k: [str(n) for n in getattr(traj, k)] for k in _NAME_FIELDS}
    if traj.eta is not None:
        meta["names"]["fast_names"] = [str(n) for n in traj.fast_names]
    meta["settings"] = dict(traj.settings)
    return meta


def _netcdf_number(value: int) -> int | float:
    # a count beyond int32 would not fit a NetCDF3 attribute; as float64 it is
    # exact up to 2**53, far beyond any solver's work count
    return value if _INT32[0] <= value <= _INT32[1] else float(value)


def _true_parameter_columns(traj: Trajectory) -> dict[str, np.ndarray]:
    """``p_true:<name>`` beside ``phat:<name>``: the simulated plant's value of each
    estimated parameter at every time (p(t) where ``parameter_drift`` set one)."""
    names, values = traj.parameter_names, traj.true_parameters
    width = _columns(traj, "phat").shape[1]
    if width == 0 or width != len(values) or len(names) != len(values):
        return {}
    t = np.asarray(traj.t, dtype=float)
    drift = (traj.settings or {}).get("parameter_drift") or {}
    out = {}
    for name, value in zip(names, values, strict=True):
        column = np.full(t.shape, float(value))
        if name in drift:
            import sympy as sp

            from ..codegen import TIME
            from ..model._expr import parse_expression

            expr = parse_expression(str(drift[name]), {"t": TIME}, field=f"drift {name}")
            column = np.broadcast_to(sp.lambdify(TIME, expr, "numpy")(t), t.shape).astype(float)
        out[f"p_true:{name}"] = column
    return out


def to_pandas(traj: Trajectory) -> pd.DataFrame:
    """One column per signal, indexed by time; see :meth:`Trajectory.to_pandas`."""
    import pandas as pd

    data: dict[str, np.ndarray] = {}
    for var, _dim, names_field, stem, _long in _ARRAYS:
        arr = _columns(traj, var)
        names = getattr(traj, names_field) if names_field else None
        for j, label in enumerate(column_labels(names, arr.shape[1], stem)):
            data[f"{var}:{label}"] = arr[:, j]
    data.update(_true_parameter_columns(traj))
    if traj.eta is not None:
        for j, label in enumerate(column_labels(traj.fast_names, traj.eta.shape[1], "eta")):
            data[f"eta:{label}"] = np.asarray(traj.eta[:, j], dtype=float)
    if traj.V is not None:
        data["V"] = np.asarray(traj.V, dtype=float)
    data["guard"] = np.asarray(traj.guard, dtype=float)
    df = pd.DataFrame(data, index=pd.Index(np.asarray(traj.t, dtype=float), name="t"))
    df.attrs.update(_metadata(traj))
    return df


def to_xarray(traj: Trajectory) -> xr.Dataset:
    """The run as a labelled Dataset; see :meth:`Trajectory.to_xarray`."""
    import xarray as xr

    t = np.asarray(traj.t, dtype=float)
    variables: dict[str, Any] = {}
    coords: dict[str, Any] = {"time": ("time", t, {"long_name": "time"})}
    coords.update({dim: None for dim in _DIMS})
    for var, dim, names_field, stem, long_name in _ARRAYS:
        arr = _columns(traj, var)
        names = getattr(traj, names_field) if names_field else None
        if coords[dim] is None:
            coords[dim] = (dim, np.asarray(column_labels(names, arr.shape[1], stem), dtype=str))
        variables[var] = (("time", dim), arr, {"long_name": long_name})
    if traj.eta is not None:
        var, dim, _names, stem, long_name = _ETA
        labels = column_labels(traj.fast_names, traj.eta.shape[1], stem)
        coords[dim] = (dim, np.asarray(labels, dtype=str))
        variables[var] = (
            ("time", dim),
            np.asarray(traj.eta, dtype=float),
            {"long_name": long_name},
        )
    if traj.V is not None:
        variables["V"] = ("time", np.asarray(traj.V, dtype=float), {"long_name": "Lyapunov V"})
    variables["guard"] = (
        "time",
        np.asarray(traj.guard, dtype=float),
        {"long_name": "guard: beta_hat or det S_hat"},
    )
    meta = _metadata(traj)
    attrs: dict[str, Any] = {"format": FORMAT, "format_version": FORMAT_VERSION}
    attrs["status"] = meta["status"]
    attrs.update({k: meta[k] for k in _SCALAR_ATTRS})
    attrs["t_stop"] = meta["t_stop"]
    attrs["nfev"] = _netcdf_number(meta["nfev"])
    attrs["nsteps"] = _netcdf_number(meta["nsteps"])
    attrs["true_parameters"] = json.dumps(meta["true_parameters"])
    attrs["names"] = json.dumps(meta["names"], ensure_ascii=False)
    attrs["settings"] = json.dumps(jsonable(traj.settings), ensure_ascii=False)
    attrs.update(_versions())
    return xr.Dataset(variables, coords=coords, attrs=attrs)


def save(traj: Trajectory, path: str | PathLike[str]) -> Path:
    """Write the run to NetCDF3; see :meth:`Trajectory.save`."""
    ds = to_xarray(traj)
    # NetCDF3 allows one zero-length dimension only (the record dimension)
    empty = [d for d, n in ds.sizes.items() if n == 0 and d != "time"]
    ds = ds.drop_dims(empty)
    path = Path(path)
    ds.to_netcdf(path, engine="scipy", format="NETCDF3_64BIT")
    return path


def _attr_json(attrs: Mapping[str, Any], key: str, path: object) -> Any:
    try:
        return json.loads(attrs[key])
    except (KeyError, TypeError, ValueError) as err:
        raise TrajectoryError(
            f"{path}: attribute {key!r} is missing or not JSON ({err}); the file was not "
            "written by Trajectory.save or was edited"
        ) from err


def from_xarray(ds: xr.Dataset, *, source: object = "dataset") -> Trajectory:
    """Rebuild a Trajectory from :func:`to_xarray`'s layout (zero-width arrays optional)."""
    attrs = ds.attrs
    if attrs.get("format") != FORMAT:
        raise TrajectoryError(
            f"{source}: not an adaptrack trajectory (attribute format = "
            f"{attrs.get('format')!r}, expected {FORMAT!r}); write it with Trajectory.save"
        )
    if int(attrs.get("format_version", 0)) > FORMAT_VERSION:
        raise TrajectoryError(
            f"{source}: trajectory format version {attrs['format_version']} is newer than "
            f"this adaptrack reads ({FORMAT_VERSION}); upgrade adaptrack"
        )
    names = _attr_json(attrs, "names", source)
    t = np.asarray(ds["time"].values, dtype=float)
    arrays: dict[str, Any] = {}
    for var, dim, _names_field, _stem, _long in _ARRAYS:
        if var in ds.variables:
            arrays[var] = np.asarray(ds[var].transpose("time", dim).values, dtype=float)
        else:  # a zero-width array, left out of the file
            arrays[var] = np.empty((t.size, 0))
    try:
        status = Status[attrs["status"]]
    except KeyError as err:
        raise TrajectoryError(
            f"{source}: unknown status {attrs.get('status')!r}; expected one of "
            f"{[s.name for s in Status]}"
        ) from err
    return Trajectory(
        t=t,
        **arrays,
        V=np.asarray(ds["V"].values, dtype=float) if "V" in ds.variables else None,
        guard=np.asarray(ds["guard"].values, dtype=float),
        status=status,
        reason=str(attrs.get("reason", "")),
        t_stop=float(attrs["t_stop"]),
        **{k: tuple(names[k]) for k in _NAME_FIELDS},  # type: ignore[arg-type]
        true_parameters=tuple(float(v) for v in _attr_json(attrs, "true_parameters", source)),
        label=str(attrs.get("label", "")),
        plant=str(attrs.get("plant", "")),
        design=str(attrs.get("design", "")),
        nfev=int(attrs.get("nfev", 0)),
        nsteps=int(attrs.get("nsteps", 0)),
        settings=_attr_json(attrs, "settings", source),
        eta=np.asarray(ds["eta"].transpose("time", "fast").values, dtype=float)
        if "eta" in ds.variables
        else None,
        fast_names=tuple(names.get("fast_names", ())),
    )


def load(path: str | PathLike[str]) -> Trajectory:
    """Read a file written by :func:`save`; see :meth:`Trajectory.load`."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise TrajectoryError(f"{path}: no such file; give the path Trajectory.save wrote")
    try:
        ds = xr.load_dataset(path, engine="scipy")
    except (OSError, ValueError, TypeError) as err:
        raise TrajectoryError(
            f"{path}: not a readable NetCDF3 file ({err}); Trajectory.load reads the files "
            "Trajectory.save writes"
        ) from err
    return from_xarray(ds, source=path)


def to_parquet(traj: Trajectory, path: str | PathLike[str]) -> Path:
    """Write :func:`to_pandas` to Parquet (pyarrow), its metadata in the file's schema.

    The metadata of ``DataFrame.attrs`` (status, reason, names, settings, versions) is
    stored as one JSON text under the schema key ``b"adaptrack"``, so ``pandas.read_parquet``
    gives the columns and ``pyarrow.parquet.read_schema(path).metadata[b"adaptrack"]`` the
    rest.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    df = to_pandas(traj)
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, **_versions()}
    meta.update(jsonable(df.attrs))
    df.attrs = {}  # pandas would store its own copy of attrs; ours is the JSON below
    table = pa.Table.from_pandas(df, preserve_index=True)
    schema_meta = dict(table.schema.metadata or {})
    schema_meta[b"adaptrack"] = json.dumps(meta, ensure_ascii=False).encode("utf-8")
    path = Path(path)
    pq.write_table(table.replace_schema_metadata(schema_meta), path)
    return path


def to_csv(traj: Trajectory, path: str | PathLike[str]) -> Path:
    """Write :func:`to_pandas` as CSV: a header row, then one row per time point.

    Floats are written with ``repr`` precision (17 significant digits where needed),
    so the numbers read back exactly. CSV holds no metadata: use NetCDF or Parquet
    to keep the status, names and settings with the data.
    """
    path = Path(path)
    to_pandas(traj).to_csv(path, float_format=None)
    return path
