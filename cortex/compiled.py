"""The one switch for the optional compiled (numba) kernels of both models.

numba is used when it is installed (``pip install -e ".[fast]"``) and the environment variable
``CORTEX_NUMBA`` is not ``0`` (or ``false``/``no``/``off``); otherwise every caller takes its numpy
path, with the same results to round-off.  The kernel modules (:mod:`cortex.axisym.kernels`,
:mod:`cortex.kernels`) ask :func:`load` for their compiled module on their first call only.

>>> import os
>>> enabled() == (os.environ.get("CORTEX_NUMBA", "1").strip().lower() not in OFF and _importable())
True
"""

from __future__ import annotations

import functools
import importlib
import os

#: values of CORTEX_NUMBA that turn the compiled kernels off
OFF = ("0", "false", "no", "off")
#: 3D meshes below this many nodes take the numpy path (the force and fit kernels): there a step
#: saves less than 0.5 ms, and the first compiled call of a process costs ~0.5 s (numba's import
#: and cached kernels), more than a 162-node validation job's whole solve
MIN_NODES = 600


def _importable() -> bool:
    try:
        importlib.import_module("numba")
    except Exception:  # missing, or its llvmlite cannot load
        return False
    return True


def enabled() -> bool:
    """Whether compiled kernels are used: numba importable and CORTEX_NUMBA not off (read now)."""
    return os.environ.get("CORTEX_NUMBA", "1").strip().lower() not in OFF and _importable()


@functools.lru_cache(maxsize=None)
def _load(module: str):
    try:
        return importlib.import_module(module)
    except Exception:  # numba unusable for this module: the numpy path
        return None


def load(module: str):
    """The compiled module ``module`` (imported once, numba's on-disk cache), or None when the
    compiled kernels are off or it cannot be built."""
    return _load(module) if enabled() else None
