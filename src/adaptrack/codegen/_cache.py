"""The on-disk kernel cache: one module file per generated source, named by its hash.

numba's ``cache=True`` works only for functions defined in a real module file
(numba's documentation: caching needs a file to key on), so generated kernels are written to
``<cache_dir>/adaptrack_k_<sha256[:20]>.py`` and imported from that path; numba
then keeps its compiled machine code next to it in ``__pycache__`` and a second
process that generates the same source loads it instead of compiling.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import stat
import sys
import tempfile
from pathlib import Path
from types import ModuleType

from .._errors import AdaptrackError

__all__ = [
    "CODEGEN_VERSION",
    "CacheFolderError",
    "default_cache_dir",
    "import_module_file",
    "module_key",
    "private_folder",
    "write_atomic",
]

#: bumped whenever the generated code changes meaning (part of the cache key)
CODEGEN_VERSION = "3"

PREFIX = "adaptrack_k_"


def default_cache_dir() -> Path:
    """``$ADAPTRACK_CACHE_DIR`` if set, else ``~/.cache/adaptrack/kernels``.

    Examples
    --------
    >>> import os
    >>> default_cache_dir() == (
    ...     Path(os.environ["ADAPTRACK_CACHE_DIR"]).expanduser()
    ...     if os.environ.get("ADAPTRACK_CACHE_DIR")
    ...     else Path.home() / ".cache" / "adaptrack" / "kernels"
    ... )
    True
    """
    env = os.environ.get("ADAPTRACK_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    return Path.home() / ".cache" / "adaptrack" / "kernels"


class CacheFolderError(AdaptrackError, PermissionError):
    """The kernel cache folder is not private to the user (adaptrack executes its files)."""


_CHECKED: set[Path] = set()


def private_folder(folder: Path) -> Path:
    """Create ``folder`` (and its parents) for the kernel cache, user-only (0o700), or
    check that an existing one is safe to execute modules from; return it.

    The cache holds generated Python modules that are imported, so a folder another
    user can write to would let them run code as this user: on POSIX systems the
    folder must belong to the user and must not be writable by the group or others.

    Raises
    ------
    CacheFolderError
        When the folder belongs to someone else or others may write to it.

    Examples
    --------
    >>> import tempfile
    >>> d = private_folder(Path(tempfile.mkdtemp()) / "kernels")
    >>> oct(d.stat().st_mode & 0o777)
    '0o700'
    """
    folder = Path(folder)
    if folder in _CHECKED:
        return folder
    created = not folder.exists()
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    if os.name == "posix":
        if created:
            folder.chmod(0o700)  # mkdir's mode is reduced by the umask
        info = folder.stat()
        owner_ok = info.st_uid == os.getuid()
        shared = info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
        if not owner_ok or shared:
            why = "belongs to another user" if not owner_ok else "is writable by others"
            raise CacheFolderError(
                f"kernel cache folder {folder} {why} (mode {oct(info.st_mode & 0o777)}); "
                "adaptrack imports the modules it generates there: use a folder of your own "
                f"(chmod go-w {folder}, or set ADAPTRACK_CACHE_DIR to a private folder)"
            )
    _CHECKED.add(folder)
    return folder


def module_key(source: str, *versions: str) -> str:
    """First 20 hex digits of the SHA-256 of the source and the versions it depends on."""
    text = "\x1f".join((source, *versions))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def write_atomic(path: Path, text: str) -> bool:
    """Write ``text`` to ``path`` unless it already holds exactly that; True if written.

    The text goes to a temporary file in the same folder first and is moved in
    place with ``os.replace`` (atomic on POSIX and Windows), so a parallel
    process sees either no file or the whole file, never a torn one. An
    existing identical file is left alone: rewriting it would change its
    mtime and make numba discard the compiled code cached for it.
    """
    try:
        if path.read_text(encoding="utf-8") == text:
            return False
    except OSError:
        pass
    private_folder(path.parent)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return True


def import_module_file(path: Path, name: str) -> ModuleType:
    """Import the module file at ``path`` as ``name`` (reused if already imported)."""
    module = sys.modules.get(name)
    if module is not None and getattr(module, "__file__", None) == str(path):
        return module
    private_folder(path.parent)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:  # pragma: no cover - a .py path always has one
        raise ImportError(f"cannot import generated kernels from {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module
