"""Helpers of the export tests: compile a C export and load it, import a Python export."""

from __future__ import annotations

import ctypes
import importlib.util
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from adaptrack.export import export_controller

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def compiler() -> str:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on this machine")
    return cc


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DOUBLE_P)


class CController:
    """A compiled C export behind the interface of the Python export."""

    def __init__(self, path: Path, name: str, nc: int, nd: int, nu: int) -> None:
        self.lib = ctypes.CDLL(str(path))
        self.name, self.nu, self.nc = name, nu, nc

        class State(ctypes.Structure):
            _fields_ = (("c", ctypes.c_double * max(nc, 1)), ("d", ctypes.c_double * max(nd, 1)))

        self.State = State
        for fn in ("control", "controller_rhs", "init", "step"):
            getattr(self.lib, f"{name}_{fn}").restype = None

    def control(self, x, c, r, d):
        u = np.empty(self.nu)
        args = [np.ascontiguousarray(a, dtype=float) for a in (x, c, r, d)]
        getattr(self.lib, f"{self.name}_control")(*map(_ptr, args), _ptr(u))
        return u

    def controller_rhs(self, x, c, u, r, d):
        dc = np.empty(self.nc)
        args = [np.ascontiguousarray(a, dtype=float) for a in (x, c, u, r, d)]
        getattr(self.lib, f"{self.name}_controller_rhs")(*map(_ptr, args), _ptr(dc))
        return dc

    def init(self):
        state = self.State()
        getattr(self.lib, f"{self.name}_init")(ctypes.byref(state))
        return state

    def step(self, state, x, r, h):
        u = np.empty(self.nu)
        x = np.ascontiguousarray(x, dtype=float)
        r = np.ascontiguousarray(r, dtype=float)
        getattr(self.lib, f"{self.name}_step")(
            ctypes.byref(state), _ptr(x), _ptr(r), ctypes.c_double(h), _ptr(u)
        )
        return u

    def state_c(self, state) -> np.ndarray:
        return np.array(state.c[: self.nc])


def build_c(design, folder: Path, name: str, **kw) -> CController:
    """Export ``design`` as C into ``folder``, compile it as the brief says, load it."""
    out = export_controller(design, lang="c", name=name, **kw)
    paths = out.write(folder)
    source = next(p for p in paths if p.suffix == ".c")
    lib = folder / f"lib{name}.so"
    # -std=c99 -pedantic -Werror: the export must be plain C99 without warnings
    flags = ["-O2", "-shared", "-fPIC", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]
    done = subprocess.run(
        [compiler(), *flags, "-o", str(lib), str(source), "-lm"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return CController(
        lib, name, len(design.controller_states), len(design.gain_symbols), len(design.inputs)
    )


class PyController:
    """A Python export, imported from its file."""

    def __init__(self, module, nc: int) -> None:
        self.m, self.nc = module, nc

    def control(self, x, c, r, d):
        return self.m.control(x, c, r, d)

    def controller_rhs(self, x, c, u, r, d):
        return self.m.controller_rhs(x, c, u, r, d)

    def init(self):
        return self.m.init()

    def step(self, state, x, r, h):
        return self.m.step(state, x, r, h)

    def state_c(self, state) -> np.ndarray:
        return np.array(state["c"])


def build_python(design, folder: Path, name: str, **kw) -> PyController:
    out = export_controller(design, lang="python", name=name, **kw)
    (path,) = out.write(folder)
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return PyController(module, len(design.controller_states))
