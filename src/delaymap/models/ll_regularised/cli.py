"""The command-line module of the regularised Landau-Lifshitz variant (``delaymap simulate``
and ``delaymap theory`` with ``--model landau_lifshitz_regularised``), reached through
:data:`delaymap.choices.MODEL_CLI`.

Its flags are those of (2.4) (``FLAGS_FROM``: the parser adds them once, for both models).
It imports nothing; :func:`theory_report` and :func:`theory_table` import the theory when a
command runs.
"""

from __future__ import annotations

# What ``--model``'s help says of this model.
EQUATION = "a regularised eq. 2.4, not the paper's"
# What ``delaymap theory``'s description says it computes for this model.
THEORY_OF = ("the equilibrium M = +-m B/|B| and the precession cones of the regularised "
             "(2.4)")
# The arguments a command refuses to run without (argparse cannot: they depend on --model).
REQUIRED = ("lam", "B")
# The model whose flags this one takes (added to the parser by that model's module).
FLAGS_FROM = "landau_lifshitz"


def simulate_arguments(args) -> dict:
    """The keyword arguments of :func:`delaymap.simulate.simulate_member` for this model."""
    return {"gamma": args.gamma, "lam": args.lam, "B": args.B, "branch": args.branch}


def theory_report(args) -> dict:
    """``delaymap theory --model landau_lifshitz_regularised``:
    :func:`.summary.regularised_theory_report`'s dict."""
    from .summary import regularised_theory_report

    return regularised_theory_report(args.gamma, args.lam, args.B,
                                     1.0 if args.m is None else args.m, args.branch,
                                     args.tau_max, args.tau)


def theory_table(r: dict) -> str:
    """The report of :func:`theory_report` as readable text."""
    from .summary import regularised_theory_table

    return regularised_theory_table(r)
