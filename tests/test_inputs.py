"""Bad input raises ValueError naming the parameter and value; the CLI prints one line, exit 2."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import PAPER_INERTIA

from delaymap import DelaymapInputError, integrate_ensemble, make_members
from delaymap.cli import main

GOOD = dict(tau=0.5, alpha=0.3, m=1.5, inertia=PAPER_INERTIA)


@pytest.mark.parametrize(
    "change, name, value",
    [
        ({"tau": -0.1}, "tau", "-0.1"),
        ({"m": 0.0}, "m", "0.0"),
        ({"m": -2.0}, "m", "-2.0"),
        ({"alpha": float("nan")}, "alpha", "nan"),
        ({"tau": float("inf")}, "tau", "inf"),
        ({"inertia": (0.8, 0.0, 0.4)}, "I2", "0.0"),
        ({"inertia": (0.8, 0.5)}, "inertia", "0.8"),
        ({"tau": [0.1, 0.2], "alpha": [0.1, 0.2, 0.3]}, "members", "lengths"),
        ({"eps": "big"}, "eps", "big"),
    ],
)
def test_bad_member_parameters(change, name, value):
    with pytest.raises(ValueError) as info:
        make_members(**{**GOOD, **change})
    assert isinstance(info.value, DelaymapInputError)
    msg = str(info.value)
    assert msg.startswith(f"{name} = ") and value in msg and "must be" in msg


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"T": 0.0}, "T"),
        ({"T": -5.0}, "T"),
        ({"T": float("nan")}, "T"),
        ({"h": 0.0}, "h"),
        ({"h": -0.01}, "h"),
        ({"dtype": "float16"}, "dtype"),
        ({"arch": "tpu"}, "arch"),
        ({"n_windows": 1}, "n_windows"),
        ({"record": [5]}, "record"),
    ],
)
def test_bad_integration_arguments(kwargs, name):
    members = make_members(**GOOD)
    with pytest.raises(DelaymapInputError, match=f"^{name} = "):
        integrate_ensemble(members, **{"T": 1.0, **kwargs})


def test_tiny_delay_refused_with_rule():
    with pytest.raises(DelaymapInputError, match=r"^tau = 1e-07: must be 0 or >= "):
        integrate_ensemble(make_members(**{**GOOD, "tau": 1e-7}), T=1.0, h=0.01)


def test_members_from_frame_and_broadcast():
    import pandas as pd

    df = pd.DataFrame({"tau": [0.0, 1.0], "alpha": 0.3, "m": 1.5, "I1": 0.8, "I2": 0.5,
                       "I3": 0.4})
    mem = make_members(df)
    assert len(mem) == 2 and np.all(mem.eps == 0.05)
    with pytest.raises(DelaymapInputError, match="columns"):
        make_members(df.drop(columns="I3"))


@pytest.mark.parametrize(
    "args, name",
    [
        (["--tau", "-1"], "tau"),
        (["--m", "0"], "m"),
        (["--T", "-3"], "T"),
        (["--h", "0"], "h"),
        (["--alpha", "nan"], "alpha"),
        (["--inertia", "1", "-1", "1"], "I2"),
    ],
)
def test_cli_one_line_exit_2(args, name, capsys):
    base = {"--tau": "0.5", "--alpha": "0.3", "--m": "1.5", "--T": "1", "--h": "0.01"}
    argv = ["simulate"]
    given = dict(zip(args[::2], args[1::2], strict=True)) if args[0] != "--inertia" else {}
    for k, v in base.items():
        argv += [k, given.get(k, v)]
    if args[0] == "--inertia":
        argv += args
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith(f"delaymap: error: {name} = ")


def test_unavailable_backend_is_refused_not_fallen_back(capsys):
    """Taichi would fall back to the CPU silently; delaymap refuses with a clear message."""
    from delaymap import BackendUnavailableError, backend

    try:
        backend.ensure_backend("cuda")
    except BackendUnavailableError as exc:
        assert str(exc).startswith("arch = 'cuda': Taichi could not start this backend")
        present = False
    else:  # a CUDA device is present here: the command must run on it
        present = True
    finally:
        backend.ensure_backend("cpu")
    code = main(["simulate", "--tau", "0.5", "--alpha", "0.3", "--m", "1.5", "--T", "1",
                 "--arch", "cuda"])
    err = capsys.readouterr().err
    if present:
        assert code == 0
    else:
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and "arch = 'cuda'" in lines[0]


def test_cli_smoke_in_a_subprocess():
    """The one subprocess test of the CLI's error path: the real entry point, exit 2, one
    line on stderr, no traceback."""
    proc = subprocess.run([sys.executable, "-m", "delaymap", "simulate", "--tau", "-1",
                           "--alpha", "0.3", "--m", "1.5", "--T", "1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("delaymap: error: tau = -1.0")
