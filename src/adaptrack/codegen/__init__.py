"""Design -> compiled numeric kernels and the closed-loop integrator (cached on disk).

See ``docs/simulation.md`` for the closed loop, the integrator and the cache.
"""

from ._cache import CODEGEN_VERSION as CODEGEN_VERSION
from ._cache import CacheFolderError as CacheFolderError
from ._cache import default_cache_dir as default_cache_dir
from ._compile import compile_kernels as compile_kernels
from ._engine import STATUS_CODES as STATUS_CODES
from ._kernels import Integrator as Integrator
from ._kernels import Kernels as Kernels
from ._numba_backend import warmup as warmup
from ._printer import CodegenError as CodegenError
from ._specs import TIME as TIME

__all__ = [
    "CODEGEN_VERSION",
    "STATUS_CODES",
    "TIME",
    "CacheFolderError",
    "CodegenError",
    "Integrator",
    "Kernels",
    "compile_kernels",
    "default_cache_dir",
    "warmup",
]
