"""Arrays as the compiled (numba) kernels take them: C-contiguous, writable, of one dtype.

Why writable, for arguments a kernel only reads: numba compiles a separate version of a kernel,
and of every kernel it calls, for each read-only/writable combination of its array arguments. A
read-only view (``np.broadcast_to`` of a shape it already has, an empty ``ascontiguousarray`` of
one) reaching the solver once compiled the whole iLQR tree again: three versions of ``ilqr_solve``
where one serves.
"""

from __future__ import annotations

import numpy as np


def kernel_array(a, dtype=float) -> np.ndarray:
    """``a`` as a C-contiguous, writable array of ``dtype``; copied only when it is not one already.

    Parameters
    ----------
    a: array-like, any shape. dtype: the kernel's element type (float64 unless said).
    """
    return np.require(a, dtype, ("C", "W"))
