"""The command-line flags of the heavy top (``delaymap simulate`` and ``delaymap theory`` with
``--model heavy_top``), reached through :data:`delaymap.choices.MODEL_CLI`.

The top shares ``--alpha``, ``--inertia`` and ``--m`` with the rigid body and adds ``--c``.
Building the parser imports this module: it imports nothing (argparse hands it the parser), so
``delaymap --help`` starts without numpy; :func:`theory_report` and :func:`theory_table` import
the theory when a command runs.
"""

from __future__ import annotations

# What ``--model``'s help says of this model.
EQUATION = "the heavy top, eq. 5.13"
# What ``delaymap theory``'s description says it computes for this model.
THEORY_OF = "the sleeping top M = m e3, Gamma = e3 of the heavy top (c < 0: hanging)"
# The arguments a command refuses to run without (argparse cannot: they depend on --model).
REQUIRED = ("alpha", "inertia", "m", "c")
# How ``simulate``'s table names the state and its invariant check.
STATE = "(M, Gamma)"
INVARIANT = "| |Gamma| - 1 | max (invariant check)"


def add_arguments(p) -> None:
    """The heavy top's own parameter of ``simulate`` and ``theory`` (--model heavy_top)."""
    p.add_argument("--c", type=float, default=None,
                   help="heavy top: c = M g l [energy] (required; > 0 upright, < 0 hanging)")


def simulate_arguments(args) -> dict:
    """The keyword arguments of :func:`delaymap.simulate.simulate_member` for this model."""
    return {"c": args.c}


def theory_report(args) -> dict:
    """``delaymap theory --model heavy_top``: :func:`.summary.top_theory_report`'s dict."""
    from .summary import top_theory_report

    return top_theory_report(args.alpha, args.inertia, args.m, args.c, args.tau_max, args.tau)


def theory_table(r: dict) -> str:
    """The report of :func:`theory_report` as readable text."""
    from .summary import top_theory_table

    return top_theory_table(r)
