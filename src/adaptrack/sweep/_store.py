"""A sweep's folder: ``manifest.json`` and one Parquet part file per finished task.

::

    <out>/<name>/manifest.json       the spec, the seed, the content hash, versions
    <out>/<name>/parts/<key>.parquet  the rows of one task, written atomically
    <out>/<name>/summary.json         critical values or success rates (at the end)

A part file appears whole or not at all (written beside and renamed), and its name
is the task's deterministic key, so a resumed sweep skips what exists and never
writes a row twice.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._errors import AdaptrackError
from ._spec import ROW_METRICS, SweepSpec

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

__all__ = ["Store", "SweepError", "read_rows"]


class SweepError(AdaptrackError, ValueError):
    """A sweep cannot run here: its folder holds another sweep, or a cluster is unreachable."""


def schema(spec: SweepSpec) -> pa.Schema:
    """The columns of every row of ``spec`` (fixed, so that part files always agree)."""
    import pyarrow as pa

    coords = [a.target for a in spec.axes] + [r.target for r in spec.random]
    if spec.bisection is not None:
        coords.append(spec.bisection.target)
    fields = [
        pa.field("design", pa.string()),
        pa.field("run", pa.int64()),
        pa.field("point", pa.int64()),
        pa.field("round", pa.int64()),
        pa.field("criterion", pa.string()),
        *(pa.field(c, pa.float64()) for c in coords if c != "Ts"),
    ]
    if "Ts" in coords:
        fields.append(pa.field("Ts", pa.float64()))
    fields += [
        pa.field("status", pa.string()),
        pa.field("reason", pa.string()),
        pa.field("t_stop", pa.float64()),
        *(pa.field(m, pa.float64()) for m in ROW_METRICS),
        pa.field("lyapunov_ok", pa.bool_()),
        *(pa.field(f"failed_{c.kind}", pa.bool_()) for c in spec.criteria),
    ]
    return pa.schema(fields)


def _atomic_write(path: Path, write: Any) -> None:
    fd, tmp = tempfile.mkstemp(prefix=".partial-", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


class Store:
    """The folder of one sweep (see the module docstring).

    Parameters
    ----------
    folder
        ``<out>/<name>``; created.
    manifest
        What ``manifest.json`` holds; its ``content_hash`` must equal that of a
        manifest already there (else :class:`SweepError`: another sweep's folder).
    spec
        The sweep (for the column schema).
    """

    def __init__(self, folder: str | Path, manifest: dict[str, Any], spec: SweepSpec) -> None:
        self.folder = Path(folder)
        self.parts = self.folder / "parts"
        self.schema = schema(spec)
        path = self.folder / "manifest.json"
        if path.exists():
            try:
                old = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise SweepError(
                    f"{path}: unreadable manifest ({exc}); delete the folder"
                ) from None
            if old.get("content_hash") != manifest["content_hash"]:
                raise SweepError(
                    f"{self.folder} holds another sweep (content hash {old.get('content_hash')}, "
                    f"this one {manifest['content_hash']}); choose another --out or delete it"
                )
        self.parts.mkdir(parents=True, exist_ok=True)
        if not path.exists():
            self.write_json("manifest.json", manifest)

    def write_json(self, name: str, data: Any) -> Path:
        """Write ``name`` in the folder atomically (sorted keys, indented)."""
        path = self.folder / name
        text = json.dumps(data, indent=2, sort_keys=True, default=str) + "\n"
        _atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
        return path

    def done(self) -> set[str]:
        """The keys of the tasks whose part file exists."""
        return {p.name[: -len(".parquet")] for p in self.parts.glob("*.parquet")}

    def write(self, key: str, rows: Sequence[dict[str, Any]]) -> None:
        """Write one task's rows as ``parts/<key>.parquet`` (whole or not at all)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(list(rows), schema=self.schema)
        _atomic_write(self.parts / f"{key}.parquet", lambda tmp: pq.write_table(table, tmp))

    def read(self, keys: Iterable[str]) -> list[dict[str, Any]]:
        """The rows of the given finished tasks."""
        import pyarrow.parquet as pq

        out: list[dict[str, Any]] = []
        for key in keys:
            out += pq.read_table(self.parts / f"{key}.parquet", schema=self.schema).to_pylist()
        return out


def read_rows(folder: str | Path) -> pd.DataFrame:
    """Every row of a sweep folder as a DataFrame, ordered by design, round, point and run.

    Parameters
    ----------
    folder
        ``<out>/<name>`` of :func:`adaptrack.sweep.run_sweep`.

    Returns
    -------
    pandas.DataFrame
        One row per run (``docs/sweeps.md`` lists the columns); empty when no task
        has finished.
    """
    import pandas as pd
    import pyarrow.parquet as pq

    parts = sorted((Path(folder) / "parts").glob("*.parquet"))
    if not parts:
        return pd.DataFrame()
    frames = [pq.read_table(p).to_pandas() for p in parts]
    df = pd.concat(frames, ignore_index=True)
    return df.sort_values(["design", "round", "point", "run"], kind="stable").reset_index(drop=True)
