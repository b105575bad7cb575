"""The model's case for the contract suite (tests/test_model_contract.py): members with one
stable at its delay (its exact spectral abscissa for the exponent check) and members past the
first loss of stability."""

import pandas as pd

from . import theory


def case():
    """(members table, index of the stable member, its spectral abscissa [1/time])."""
    rows = pd.DataFrame(dict(tau=[0.0, 0.3, 0.5, 0.7], gamma=1.0, **{"lambda": 0.3}, B=2.0,
                             branch=-1.0, m=1.5, eps=0.05, psi=0.3))
    r0 = rows.iloc[1]
    lam = float(theory.spectral_abscissa(r0.tau, r0.gamma, r0["lambda"], r0.B, r0.m, r0.branch))
    return rows, 1, lam
