"""numba's array functions, loaded without SciPy's linear algebra.

`numba.np.arraymath`, which numba loads before it compiles a function or loads one from
its cache, imports `scipy.linalg.cython_blas` only to learn whether its `np.correlate`
and `np.convolve` may call BLAS. The kernel calls neither, and that import (SciPy's
array-API layer, its docstring tools and pydoc) was about 0.4 s of every run's start.
Loaded here with that module hidden, arraymath gives those two functions its own loop;
numba's other linear algebra (`np.dot`, `np.linalg`) imports SciPy itself when a
function using it is compiled, as it always does. It runs once, when panc_cli.engine is
first imported: a thread importing SciPy's linear algebra at that moment would be refused.
"""

from __future__ import annotations

import importlib
import importlib.abc
import sys
from collections.abc import Sequence
from importlib.machinery import ModuleSpec
from types import ModuleType

# What arraymath's BLAS probe imports: hidden while arraymath is loaded.
HIDDEN = ("scipy.linalg", "scipy.linalg.cython_blas")


class _Hide(importlib.abc.MetaPathFinder):
    """Refuses to find the HIDDEN modules, as if SciPy had no linear algebra."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> ModuleSpec | None:
        if fullname in HIDDEN:
            raise ImportError(f"{fullname} is not loaded with numba's array functions")
        return None


def load_arraymath() -> None:
    """Import `numba.np.arraymath` (and numba) with HIDDEN unfindable, unless SciPy's
    linear algebra or arraymath is loaded already (then it changes nothing)."""
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    hide = _Hide()
    sys.meta_path.insert(0, hide)
    try:
        importlib.import_module("numba.np.arraymath")
    finally:
        sys.meta_path.remove(hide)
