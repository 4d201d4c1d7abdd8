"""
Which BLAS kernels this process computes with: the one numerical setting that differs by CPU.

The plant's 12x12 solves and products go through numpy to OpenBLAS, which picks its kernels
for the CPU it starts on: ``SkylakeX`` (AVX-512) on one machine of this project's kind,
``Zen`` or ``Haswell`` (AVX2 + FMA) on another. Their last digits differ, and a run near
instability turns a last-digit difference into a different trajectory. ``env.sh`` therefore
pins the kernel with ``OPENBLAS_CORETYPE`` = :data:`PINNED_CORE` (every x86-64 CPU with AVX2
and FMA runs it), which has to be set before numpy is imported; this module only reports
what the process got. ROS-free; no numpy import of its own.
"""

from __future__ import annotations

import ctypes
import glob
import os
from typing import Optional

#: The OpenBLAS kernel set ``env.sh`` pins (``OPENBLAS_CORETYPE``) on x86-64 with AVX2 + FMA.
PINNED_CORE = 'Haswell'
#: The environment variable OpenBLAS reads once, when numpy loads it.
CORETYPE_VARIABLE = 'OPENBLAS_CORETYPE'
#: Names of the "which kernel" query in the OpenBLAS builds numpy ships (64-bit scipy-openblas
#: wheels) and in a plain OpenBLAS.
_CORENAME_SYMBOLS = ('scipy_openblas_get_corename64_', 'scipy_openblas_get_corename',
                     'openblas_get_corename')


def blas_core() -> Optional[str]:
    """
    Return the name of the OpenBLAS kernel set numpy uses in this process.

    Returns
    -------
    str or None
        E.g. ``'Haswell'`` or ``'SkylakeX'``; None when numpy's BLAS is not an OpenBLAS this
        function can ask (another BLAS, or no shared library found).

    """
    import numpy  # the library is loaded with numpy; asking first would load another copy
    root = os.path.dirname(os.path.dirname(numpy.__file__))
    candidates = sorted(glob.glob(os.path.join(root, 'numpy.libs', '*openblas*.so*')))
    for path in candidates:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in _CORENAME_SYMBOLS:
            function = getattr(lib, symbol, None)
            if function is not None:
                function.restype = ctypes.c_char_p
                name = function()
                return name.decode() if name else None
    return None


def pinned() -> bool:
    """Whether this process computes with the pinned kernel set (:data:`PINNED_CORE`)."""
    return blas_core() == PINNED_CORE


def describe() -> str:
    """One line for logs and file headers: the kernel set and whether it is the pinned one."""
    core = blas_core()
    if core is None:
        return 'BLAS: not an OpenBLAS this project can ask (results may differ by CPU)'
    if core == PINNED_CORE:
        return f'BLAS: OpenBLAS {core} kernels (pinned: the same digits on every AVX2 CPU)'
    return (f'BLAS: OpenBLAS {core} kernels, not the pinned {PINNED_CORE} '
            f'({CORETYPE_VARIABLE} unset: source env.sh); last digits may differ by CPU')
