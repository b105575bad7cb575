"""How :func:`delaymap.backend.ensure_backend` starts Taichi: without its version check's call
to a web server, unless the user asks for it."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

# In a fresh process: start Taichi and say whether its version check ran (the check, patched
# here, would ask https://metadata.taichi.graphics in a thread).
SCRIPT = """
import threading
import taichi._version_check as check
ran = []
check.try_check_version = lambda: ran.append(True)
from delaymap.backend import ensure_backend
ensure_backend("cpu")
for t in threading.enumerate():
    if t is not threading.main_thread():
        t.join(5)
print("checked" if ran else "not checked")
"""


def version_check(env: dict) -> str:
    return subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                          text=True, timeout=120, check=True).stdout


@pytest.mark.parametrize("user", [None, "ON"])
def test_taichi_starts_without_its_version_check(user):
    env = {k: v for k, v in os.environ.items() if k != "TI_SKIP_VERSION_CHECK"}
    if user is not None:
        env["TI_SKIP_VERSION_CHECK"] = user
    assert version_check(env) == "not checked\n"


def test_a_user_who_sets_the_check_on_gets_it():
    # the same script sees the check run when the user turns it back on, so the test above
    # can fail (Taichi runs it unless TI_SKIP_VERSION_CHECK is "ON")
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="OFF")
    assert version_check(env) == "checked\n"


def importlib_frame_lookups(tmp_path, name: bool) -> tuple[list, int]:
    """In a fresh process: what inspect says of a frame of importlib's that applies a
    decorator during an import, as Taichi's ``_inside_class`` asks it (``name``: after
    :func:`delaymap.backend.name_importlibs_frames`), and how many modules getmodule walked."""
    (tmp_path / "decorated.py").write_text(
        "import inspect, sys\n"
        "frame = sys._getframe(3)\n"  # as Taichi's ti.func decorator looks
        "FILE = frame.f_code.co_filename\n"
        "INFO = inspect.getframeinfo(frame)[3]\n")
    script = (
        "import inspect, sys\n"
        f"sys.path.insert(0, {str(tmp_path)!r})\n"
        "from delaymap.backend import name_importlibs_frames\n"
        f"{'name_importlibs_frames()' if name else ''}\n"
        "walked = []\n"
        "real = inspect.getabsfile\n"
        "inspect.getabsfile = lambda *a: walked.append(a) or real(*a)\n"
        "def decorate():\n"
        "    import decorated\n"
        "    return decorated\n"
        "mod = decorate()\n"
        "print(repr([mod.FILE, mod.INFO]), len(walked))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60, check=True).stdout.rsplit(" ", 1)
    return out[0], int(out[1])


def test_importlibs_frames_are_named_without_walking_every_module(tmp_path):
    named, walked_named = importlib_frame_lookups(tmp_path, True)
    plain, walked_plain = importlib_frame_lookups(tmp_path, False)
    assert "<frozen importlib._bootstrap>" in named
    assert named == plain  # the same answer: no source lines for a frozen module
    assert walked_plain > 100  # without the name, getmodule looks at every module's file
    assert walked_named < 5


def creation_site(traceback_of) -> str:
    """What ``traceback_of(1)`` records when called from here (this frame left out, as a
    Taichi ndarray's constructor leaves itself out)."""
    return traceback_of(1)


def header_lines(text: str) -> list[str]:
    """The ``File "...", line N, in name`` lines of a formatted stack."""
    return [line for line in text.splitlines() if line.startswith("  File ")]


def test_ndarray_tracebacks_keep_every_frame_without_reading_sources(monkeypatch):
    import linecache

    from taichi.lang.util import get_traceback

    from delaymap.backend import frames_without_source

    taichi_text, ours = [creation_site(f) for f in (get_traceback, frames_without_source)]
    assert header_lines(taichi_text) == header_lines(ours)  # the same frames, lines, names
    assert len(header_lines(ours)) > 5 and "test_backend_start.py" in ours
    assert "creation_site" not in ours  # the frames asked to be left out are
    assert ours.count("\n") == len(header_lines(ours))  # and no source text
    looked_up = []
    monkeypatch.setattr(linecache, "getline", lambda *a, **k: looked_up.append(a) or "")
    monkeypatch.setattr(linecache, "checkcache", lambda *a, **k: looked_up.append(a))
    creation_site(frames_without_source)
    assert not looked_up
    creation_site(get_traceback)
    assert looked_up  # Taichi's own reads every frame's source line


def test_taichi_ndarrays_are_created_without_their_stacks_source(monkeypatch):
    import traceback

    from delaymap.backend import ensure_backend

    ensure_backend("cpu")
    import taichi as ti

    extracted = []
    real = traceback.extract_stack
    monkeypatch.setattr(traceback, "extract_stack",
                        lambda *a, **k: extracted.append(a) or real(*a, **k))
    scalar = ti.ndarray(ti.f64, shape=(3, 2))
    vector = ti.Vector.ndarray(3, ti.f64, shape=(2,))
    assert not extracted
    assert scalar.to_numpy().shape == (3, 2) and vector.to_numpy().shape == (2, 3)


def test_a_stack_shallower_than_asked_gives_nothing_as_taichis_does():
    from taichi.lang.util import get_traceback

    from delaymap.backend import frames_without_source

    assert frames_without_source(10_000) == get_traceback(10_000) == ""
