"""Taichi backend selection: the one place where arch and dtype choices are made.

Taichi keeps one runtime per process. :func:`ensure_backend` starts it on the requested arch
the first time and restarts it (dropping compiled kernels) only when a different arch is asked
for. Kernels are compiled once per (arch, dtype, model) by the factories in ``delaymap.kernels``.

Backend-dependent choices, all made here:

- ``BLOCK_STEPS``: steps advanced per kernel launch. On the CPU a launch costs microseconds, on
  GPUs (and Mesa's llvmpipe Vulkan) tens of microseconds plus a host sync, so GPU-like backends
  take longer blocks.
- ``MAX_BUFFER_ENTRIES``: limit on the history nodes of one chunk, per launch. Vulkan storage
  buffers are limited in size (llvmpipe: 2**31 bytes), so a chunk's ring buffers must stay below it.
- ``kernel``: the kernel layout. "lanes" (cpu): members in SIMD lanes of 8 (float64) or 16
  (float32) per thread with a lane-minor ring buffer per group, compiled with vector code
  generation; "scalar" (GPU arches): one member per thread, one flat ring-buffer table with
  per-member offsets. ``integrate_ensemble(layout=...)`` picks the other one (for side-by-side
  benchmarks and tests); both layouts give a member the same result bits.
- float64 on Vulkan needs the device's shaderFloat64 feature (llvmpipe has it, Metal does not).
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import warnings
from dataclasses import dataclass

from .choices import ARCHES, DTYPES
from .errors import BackendUnavailableError
from .validation import choice

# Taichi prints a banner on import and a line on ti.init to stdout; stdout is ours (--json).
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")



@dataclass(frozen=True)
class BackendLimits:
    """Per-arch choices: steps per launch, largest ring-buffer table per launch, kernel layout."""

    block_steps: int
    max_buffer_entries: int
    kernel: str = "scalar"


_LIMITS = {
    "cpu": BackendLimits(block_steps=500, max_buffer_entries=2**31 - 1, kernel="lanes"),
    "cuda": BackendLimits(block_steps=2000, max_buffer_entries=2**31 - 1),
    # 6 values x 8 bytes per node; keep one storage buffer below 2 GiB.
    "vulkan": BackendLimits(block_steps=2000, max_buffer_entries=2**31 // 48 - 1),
    "metal": BackendLimits(block_steps=2000, max_buffer_entries=2**31 // 48 - 1),
}

# Fewest member-steps a CPU launch carries by default: a small ensemble (or a chunk's late
# blocks of a few members) takes longer blocks, so the fixed cost of a launch (about 1 to 3 ms
# of Taichi's Python front end and argument setup) stays small against its work. 2**22 is
# about 0.03 s of float64 work (0.1 s with the exponents) on the 2-core benchmark machine, so a
# progress bar and a stop request polled between blocks are still served several times a
# second; 2**22 / block_steps members or more keep the arch's block_steps.
LAUNCH_MEMBER_STEPS = 2**22

_current_arch: str | None = None


def check_arch(arch: str) -> str:
    """Validate an arch name; returns it."""
    return choice(arch, "arch", ARCHES)


def check_dtype(dtype: str) -> str:
    """Validate a dtype name; returns it."""
    return choice(dtype, "dtype", DTYPES)


def limits(arch: str) -> BackendLimits:
    """Tuning constants for ``arch``."""
    return _LIMITS[check_arch(arch)]


# Ensembles of at most this many members run in the scalar layout by default on the CPU too:
# their one group of SIMD lanes would be mostly empty, and the scalar kernel's Python front
# end (Taichi turning the kernel into IR, every process) takes about 0.4 s against 2 s for
# the lane kernel: `delaymap simulate` of one member 3.2 s -> 1.5 s (benchmarks/cli_latency.py).
# Both layouts give the same bits (tests/test_model_contract.py).
SCALAR_MAX_MEMBERS = 4


def default_layout(arch: str, n_members: int | None = None) -> str:
    """The kernel layout ``arch`` runs by default: "lanes" on the CPU ("scalar" for an
    ensemble of at most :data:`SCALAR_MAX_MEMBERS` members), "scalar" on GPUs."""
    if n_members is not None and n_members <= SCALAR_MAX_MEMBERS:
        return "scalar"
    return limits(arch).kernel


def started_arch() -> str | None:
    """The arch Taichi runs on in this process, None before :func:`ensure_backend`."""
    return _current_arch


def ensure_backend(arch: str = "cpu") -> None:
    """Start Taichi on ``arch`` unless it already runs there.

    Raises:
        BackendUnavailableError: when Taichi cannot start on ``arch`` (it falls back silently to
            the CPU; we refuse instead, so a user never benchmarks the wrong device).
    """
    global _current_arch
    check_arch(arch)
    if _current_arch == arch:
        return
    taichi_home()  # before taichi is imported: it aborts without a usable HOME
    # ti.init asks a web server for Taichi's latest version (in a thread; every process again
    # while no answer comes: offline nodes, CI): a survey's processes make no web request.
    # A TI_SKIP_VERSION_CHECK the user set wins.
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    name_importlibs_frames()
    import taichi as ti

    light_ndarray_tracebacks()
    from . import ndarray_pool
    from .kernels import core, lanes, scalar

    if _current_arch is not None:
        ndarray_pool.pool().forget()  # its tables belong to the program reset here
        ti.reset()
        for factory in (core.scalar_funcs, lanes.get_lane_kernel, scalar.get_scalar_kernel):
            factory.cache_clear()
    threads = os.environ.get("DELAYMAP_THREADS")
    kwargs = {"cpu_max_num_threads": int(threads)} if threads else {}
    with contextlib.redirect_stdout(io.StringIO()):  # "[Taichi] Starting on arch=..."
        ti.init(
            arch=getattr(ti, "x64" if arch == "cpu" else arch),
            default_fp=ti.f64,
            default_ip=ti.i32,
            # On the CPU compiled kernels are cached on disk across processes. Not on GPU
            # arches: one CI run on Vulkan (Mesa llvmpipe) failed a launch with Taichi's
            # "argument not found" for a kernel the same suite had run fine, which points at
            # its on-disk cache; the kernels compile once per process there instead.
            offline_cache=arch == "cpu",
            log_level=ti.ERROR,
            **kwargs,
        )
    started = ti.lang.impl.current_cfg().arch
    wanted = ti.x64 if arch == "cpu" else getattr(ti, arch)
    if arch != "cpu" and started != wanted:
        ti.reset()
        _current_arch = None
        raise BackendUnavailableError(
            f"arch = {arch!r}: Taichi could not start this backend on this machine "
            f"(it would fall back to {started}); use arch='cpu' or install the {arch} driver"
        )
    _current_arch = arch


_FLOAT64_OK: set[str] = set()


def check_float64(arch: str) -> None:
    """Refuse float64 on a GPU arch whose device has no 64-bit float math, before anything
    is written: a tiny float64 kernel is compiled and run there once per process.

    Raises:
        BackendUnavailableError: the device cannot run it (the message says to use
            dtype='float32').
    """
    if arch == "cpu" or arch in _FLOAT64_OK:
        return
    ensure_backend(arch)
    try:
        _run_float64_probe()
    except Exception as exc:  # noqa: BLE001 - whatever the backend raises: one line
        raise BackendUnavailableError(
            f"arch = {arch!r}: this device cannot run 64-bit float kernels "
            f"({type(exc).__name__}); use dtype='float32' there") from None
    _FLOAT64_OK.add(arch)


def _run_float64_probe() -> None:
    import taichi as ti

    x = ti.field(ti.f64, shape=4)

    @ti.kernel
    def probe():
        for i in x:
            x[i] = x[i] * 2.0 + 1.0

    probe()
    ti.sync()


def name_importlibs_frames() -> None:
    """Tell :mod:`inspect` which module importlib's frozen frames belong to, before Taichi is
    imported. Each ``ti.func`` and ``ti.kernel`` decorator asks for the source lines of the
    frame three levels up (Taichi's ``_inside_class``). For the decorators a module applies
    while it is imported, that frame is importlib's, whose file "<frozen
    importlib._bootstrap>" :func:`inspect.getmodule` cannot map, so every such call scanned
    all of ``sys.modules``: 366 calls in one ``delaymap simulate``. With the mapping it would
    find itself if that module had a file, the answer is the same (a frozen module has no
    source lines) and the scan is skipped."""
    import inspect

    inspect.modulesbyfile.setdefault("<frozen importlib._bootstrap>", "importlib._bootstrap")


def light_ndarray_tracebacks() -> None:
    """Record where each Taichi ndarray is created without reading source files. Every
    ``ti.ndarray`` and ``ti.Vector.ndarray`` keeps the Python stack of its creation for
    Taichi's error messages, through ``traceback.extract_stack``, which looks up and formats
    the source line of every frame: about 120 us an ndarray at a survey's stack depth, four
    times the creation itself (a default survey makes about 1,300). :func:`frames_without_source`
    keeps the same frames, files, lines and functions. Taichi versions whose modules do not
    name ``get_traceback`` are left as they are."""
    import taichi.lang._ndarray as scalar_ndarrays
    import taichi.lang.matrix as matrix_ndarrays

    for module in (scalar_ndarrays, matrix_ndarrays):
        if hasattr(module, "get_traceback"):
            module.get_traceback = frames_without_source


def frames_without_source(stacklevel: int = 1) -> str:
    """Taichi's ``get_traceback(stacklevel)`` without the source lines: the stack above the
    caller's ``stacklevel`` innermost frames, outermost first, one ``File "...", line N, in
    name`` line a frame, as :func:`traceback.format_list` writes them."""
    try:
        frame = sys._getframe(1 + stacklevel)
    except ValueError:  # a stack shallower than that: nothing above it (as Taichi's gives)
        return ""
    lines = []
    while frame is not None:
        code = frame.f_code
        lines.append(f'  File "{code.co_filename}", line {frame.f_lineno}, in {code.co_name}\n')
        frame = frame.f_back
    return "".join(reversed(lines))


def taichi_home() -> str:
    """Taichi's offline-cache directory, made usable before Taichi starts: with HOME unset
    (Taichi aborts on import) HOME becomes a temporary directory; a cache location that is
    not writable (``TI_OFFLINE_CACHE_FILE_PATH``, or ~/.cache/taichi/ticache under a
    read-only HOME: Taichi would crash at exit) is replaced by a temporary one. Each
    fallback says so in one line (a UserWarning)."""
    if not os.environ.get("HOME"):
        os.environ["HOME"] = tempfile.mkdtemp(prefix="delaymap-home-")
        warnings.warn(f"HOME is not set: using {os.environ['HOME']} for Taichi", stacklevel=3)
    path = os.environ.get("TI_OFFLINE_CACHE_FILE_PATH") or os.path.join(
        os.environ["HOME"], ".cache", "taichi", "ticache")
    if not _writable_dir(path):
        fallback = tempfile.mkdtemp(prefix="delaymap-ticache-")
        warnings.warn(f"Taichi's kernel cache {path} is not writable: caching in {fallback} "
                      f"for this run (kernels compile anew)", stacklevel=3)
        path = fallback
        os.environ["TI_OFFLINE_CACHE_FILE_PATH"] = path  # where Taichi looks for it
    return path


def _writable_dir(path: str) -> bool:
    """True when ``path`` is (or can be made) a directory a file can be created in."""
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError:
        return False
    return True


def current_arch() -> str | None:
    """The arch Taichi runs on in this process, or None before the first start."""
    return _current_arch


def launch_steps(arch: str, members: int) -> int:
    """Default steps per launch for ``members`` members on ``arch``: the arch's block_steps,
    or on the CPU more for a small ensemble: at least LAUNCH_MEMBER_STEPS member-steps a
    launch, with or without a ``callback`` (progress, stop requests between blocks). The split
    of a run into launches does not change a member's bits on the CPU (tested)."""
    base = limits(arch).block_steps
    if arch != "cpu":
        return base
    return max(base, -(-LAUNCH_MEMBER_STEPS // max(int(members), 1)))
