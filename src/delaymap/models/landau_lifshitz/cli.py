"""The command-line flags of the Landau-Lifshitz model (``delaymap simulate`` and ``delaymap
theory`` with ``--model landau_lifshitz``), reached through :data:`delaymap.choices.MODEL_CLI`.

Building the parser imports this module: it imports nothing (argparse hands it the parser), so
``delaymap --help`` starts without numpy; :func:`theory_report` and :func:`theory_table` import
the theory when a command runs.
"""

from __future__ import annotations

# What ``--model``'s help says of this model.
EQUATION = "eq. 2.4"
# What ``delaymap theory``'s description says it computes for this model.
THEORY_OF = "the equilibrium M = +-m B/|B| of eq. (2.4)"
# The arguments a command refuses to run without (argparse cannot: they depend on --model).
REQUIRED = ("lam", "B")


def add_arguments(p) -> None:
    """The Landau-Lifshitz parameters of ``simulate`` and ``theory`` (--model landau_lifshitz)."""
    p.add_argument("--gamma", type=float, default=1.0, help="Landau-Lifshitz: gamma (default 1)")
    p.add_argument("--lambda", dest="lam", type=float, default=None,
                   help="Landau-Lifshitz: delayed damping lambda (required, != 0)")
    p.add_argument("--B", type=float, default=None, help="Landau-Lifshitz: |B| (required, > 0)")
    p.add_argument("--branch", type=float, default=None,
                   help="Landau-Lifshitz: +1 (M parallel to B) or -1; default the branch "
                        "stable at tau = 0")


def simulate_arguments(args) -> dict:
    """The keyword arguments of :func:`delaymap.simulate.simulate_member` for this model."""
    return {"gamma": args.gamma, "lam": args.lam, "B": args.B, "branch": args.branch}


def theory_report(args) -> dict:
    """``delaymap theory --model landau_lifshitz``: :func:`.summary.ll_theory_report`'s dict."""
    from .summary import ll_theory_report

    return ll_theory_report(args.gamma, args.lam, args.B, 1.0 if args.m is None else args.m,
                            args.branch, args.tau_max, args.tau)


def theory_table(r: dict) -> str:
    """The report of :func:`theory_report` as readable text."""
    from .summary import ll_theory_table

    return ll_theory_table(r)
