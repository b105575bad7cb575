"""How the ``delaymap`` process ends: its work flushed and saved, without the interpreter's
teardown.

A short command (``delaymap simulate`` of one member: about a second) spent another 0.1 to
0.2 s after its last line, tearing down the interpreter: collecting pandas', Taichi's and
LLVM's modules and objects one by one, which saves nothing. :func:`quick_exit` does what that
teardown would do for us and ends the process at once:

1. flushes stdout and stderr;
2. finalises Taichi's program where one was started, which writes its offline cache of
   compiled kernels (Taichi would otherwise write it when the program is destroyed at
   teardown; the next process loads its kernels from there);
3. runs the ``atexit`` handlers (logging's shutdown, temporary folders' cleanup, tqdm's);
4. ends with ``os._exit(code)``.

Every file delaymap writes is written, flushed and renamed into place before its function
returns, so nothing is left for a finaliser. Where other threads still run (a Dask client's,
say) it exits the ordinary way instead, which waits for them.
"""

from __future__ import annotations

import atexit
import os
import sys
import threading


def quick_exit(code: int) -> None:
    """End the process with status ``code`` as described in the module docstring."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed or broken stream: nothing more reaches it
            pass
    if threading.active_count() > 1:
        sys.exit(code)
    finalise_taichi()
    atexit._run_exitfuncs()  # CPython's own: the handlers a normal exit runs
    os._exit(code)


def finalise_taichi() -> None:
    """Finalise Taichi's program where this process started one: writes its offline cache of
    compiled kernels (step 2 of the module docstring)."""
    from . import backend

    if backend.started_arch() is not None:
        import taichi as ti

        ti.reset()
