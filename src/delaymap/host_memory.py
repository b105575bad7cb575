"""Host memory advice for delaymap's own processes (the CLI, the report worker).

numpy asks the kernel for transparent huge pages (``madvise(MADV_HUGEPAGE)``) on every array
of 4 MB or more. A survey makes and drops such arrays all the time (the classifier's tables,
history rows, read-backs), and each first touch of a fresh huge page is a 2 MB fault: on the
2-core VM this project is measured on (2026-12-21, ``python benchmarks/host_pages.py``, a
process that has run 2000 members), the first touch of a fresh 53 MB array took 357 to 781 ms
with the advice and 85 to 183 ms without it. The CLI and the report worker turn the advice off,
unless the user chose it with numpy's own ``NUMPY_MADVISE_HUGEPAGE``. A program calling
delaymap's functions keeps numpy's setting; it can call :func:`no_hugepage_advice` itself.
"""

from __future__ import annotations

import os


def no_hugepage_advice() -> bool:
    """Stop numpy from advising huge pages for new arrays in this process, unless
    ``NUMPY_MADVISE_HUGEPAGE`` is set. Returns whether the advice is now off."""
    if "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        return os.environ["NUMPY_MADVISE_HUGEPAGE"] == "0"
    from numpy._core import multiarray

    setter = getattr(multiarray, "_set_madvise_hugepage", None)
    if setter is None:  # a numpy without the advice
        return True
    setter(False)
    return True
