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
