"""The model's case for the contract suite (tests/test_model_contract.py): members with one
stable at its delay (its exact spectral abscissa for the exponent check) and members past the
first loss of stability."""

import pandas as pd

from . import theory


def case():
    """(members table, index of the stable member, its spectral abscissa [1/time])."""
    rows = pd.DataFrame(dict(tau=[0.0, 0.3, 0.6, 0.9], m=3.0, eps=0.05, psi=0.3, alpha=0.1,
                             I1=0.5, I2=0.45, I3=0.8, c=1.0))
    r0 = rows.iloc[1]
    lam = theory.spectral_abscissa(r0.tau, r0.alpha, (r0.I1, r0.I2, r0.I3), r0.m, r0.c)
    return rows, 1, lam
