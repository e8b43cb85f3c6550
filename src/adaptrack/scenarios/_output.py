"""The run folder of a scenario: resolved config, manifest, data, metrics, claims.

Layout of ``<out>/<scenario>/`` (figures and ``report.html`` are added by the
report layer)::

    config.json        the resolved scenario (Scenario.to_dict)
    manifest.json      versions, platform, git revision, kernel cache keys, seeds, timings
    data/<label>.nc    one NetCDF file per run (Trajectory.save); sweep runs in data/sensitivity/
    metrics.json       {"scenario", "tail_fraction", "tail_definition", "runs": [...]}
    claims.json        one {"scenario", "claim", "verdict", "evidence"} record per claim
    sensitivity.json   the sweep: settings, status, tail metrics, claim verdicts per point

JSON files hold plain JSON only: a non-finite number (an infinite Lyapunov
rise of a diverged run) is written as null.

Nothing is left half-written: :func:`write_results` fills a temporary sibling
folder and moves it into place at the end, and :func:`staged` does the same for
a whole command (run folder, figures and report): a failure or Ctrl-C removes
the temporary folder and leaves any earlier results as they were.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._version import __version__

if TYPE_CHECKING:
    from ._run import ScenarioResult

__all__ = [
    "PARTIAL_PREFIX",
    "clean_json",
    "dump_json",
    "git_revision",
    "manifest",
    "staged",
    "write_results",
]

#: Name prefix of the temporary folders that hold output until it is complete.
PARTIAL_PREFIX = ".adaptrack-partial-"


def _temporary(parent: Path) -> Path:
    """A new empty folder in ``parent`` with the permissions of a plain ``mkdir``."""
    tmp = Path(tempfile.mkdtemp(prefix=PARTIAL_PREFIX, dir=parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private (0700); the results are not
    return tmp


def _replace(new: Path, target: Path) -> None:
    """Move the folder ``new`` to ``target``, replacing what was there."""
    if target.is_dir() and not target.is_symlink():
        old = Path(tempfile.mkdtemp(prefix=PARTIAL_PREFIX, dir=target.parent))
        target.rename(old / "old")
        new.rename(target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        if target.exists() or target.is_symlink():
            target.unlink()
        new.rename(target)


@contextlib.contextmanager
def staged(out_dir: str | Path) -> Iterator[Path]:
    """A temporary folder inside ``out_dir`` whose entries replace those of ``out_dir`` at the end.

    Parameters
    ----------
    out_dir : str or Path
        The output folder (created when missing).

    Yields
    ------
    Path
        The temporary folder to write into (on the same file system, so the move
        is a rename). When the block ends normally each entry moves into
        ``out_dir``, replacing an entry of the same name; when it raises
        (Ctrl-C included) the temporary folder is removed and ``out_dir`` keeps
        what it had.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> with staged(out) as tmp:
    ...     _ = (tmp / "run").mkdir()
    >>> sorted(p.name for p in out.iterdir())
    ['run']
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"{out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    tmp = _temporary(out)
    try:
        yield tmp
        for entry in sorted(tmp.iterdir()):
            _replace(entry, out / entry.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def clean_json(value: Any) -> Any:
    """``value`` with tuples/arrays as lists, NumPy scalars as numbers, inf/NaN as None."""
    if isinstance(value, dict):
        return {str(k): clean_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return clean_json(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return repr(value)


def dump_json(path: Path, value: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        json.dumps(clean_json(value), indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )
    return path


def git_revision() -> str | None:
    """``git rev-parse HEAD`` of the working tree adaptrack is imported from, or None.

    Read-only and silent: no git, no repository or any failure gives None.
    """
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    rev = out.stdout.strip()
    return rev if out.returncode == 0 and rev else None


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        module = sys.modules.get(dist)
        return getattr(module, "__version__", None)


def manifest(result: ScenarioResult) -> dict[str, Any]:
    """Versions, platform, git revision, kernel cache keys, seeds and timings of a result."""
    import numpy
    import sympy

    packages = {"adaptrack": __version__, "numpy": numpy.__version__, "sympy": sympy.__version__}
    for dist in ("numba", "scipy", "xarray", "matplotlib"):
        packages[dist] = _version(dist)
    runs = [*result.runs, *(p.run for p in result.sensitivity)]
    return {
        "scenario": result.scenario.name,
        "scenario_file": result.scenario.path,
        "quick": result.scenario.quick,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "versions": packages,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "git_revision": git_revision(),
        "kernel_cache_keys": {r.label: r.kernel_key for r in runs},
        "seeds": {},
        "seeds_note": "no random numbers are drawn: every run is deterministic",
        "seconds": {"total": result.seconds, **{r.label: r.seconds for r in runs}},
        "solver_work": {
            r.label: {"nfev": int(r.trajectory.nfev), "nsteps": int(r.trajectory.nsteps)}
            for r in runs
        },
        "data_files": data_files(result),
    }


def data_files(result: ScenarioResult) -> dict[str, str]:
    """Run label -> path of its NetCDF file, relative to the run folder."""
    out = {r.label: f"data/{r.spec.slug}.nc" for r in result.runs}
    for p in result.sensitivity:
        out[p.run.label] = f"data/sensitivity/{p.run.spec.slug}.nc"
    return out


def sensitivity_json(result: ScenarioResult) -> dict[str, Any] | None:
    sens = result.scenario.sensitivity
    if sens is None:
        return None
    points = []
    for p in result.sensitivity:
        m = p.run.metrics
        points.append(
            {
                "label": p.run.label,
                "Gamma": p.Gamma,
                "P0_scale": p.P0_scale,
                "status": m.status,
                "status_reason": m.status_reason,
                "rms_e1": m.rms_e1,
                "rms_e1_tail": m.rms_e1_tail,
                "max_abs_e1_tail": m.max_abs_e1_tail,
                "final_phat": m.final_phat,
                "lyapunov_ok": p.run.lyapunov.ok,
                "claims": p.verdicts,
            }
        )
    return {
        "scenario": result.scenario.name,
        "design": sens.design,
        "tail_definition": "last 20 % of the run",
        "points": points,
    }


def write_results(result: ScenarioResult, out_dir: str | Path) -> Path:
    """Write the run folder ``out_dir/<scenario name>/`` (see the module docstring).

    The files are written into a temporary sibling folder that replaces the run
    folder only once every file is complete.

    Parameters
    ----------
    result
        The scenario's runs, metrics and claim verdicts (:func:`run_scenario`).
    out_dir
        The folder that receives ``<scenario name>/``; created if missing.
    """
    final = Path(out_dir) / result.scenario.name
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temporary(final.parent)
    try:
        _write_folder(result, tmp)
        _replace(tmp, final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final


def _write_folder(result: ScenarioResult, folder: Path) -> None:
    dump_json(folder / "config.json", result.scenario.to_dict())
    files = data_files(result)
    for r in [*result.runs, *(p.run for p in result.sensitivity)]:
        path = folder / files[r.label]
        path.parent.mkdir(parents=True, exist_ok=True)
        r.trajectory.save(path)
    dump_json(folder / "metrics.json", result.metrics_json())
    dump_json(folder / "claims.json", result.claim_records())
    sens = sensitivity_json(result)
    if sens is not None:
        dump_json(folder / "sensitivity.json", sens)
    dump_json(folder / "manifest.json", manifest(result))
