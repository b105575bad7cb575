"""Exact stability theory of the steady rotations m e_k of eq. (6.6): what reports compare against.

``axis=k`` (keyword, default 1) picks the rotation about e_k (k = 1, 2, 3); axis 1 is the
paper's M1 = (m, 0, 0).

- :func:`characteristic_coefficients`, :func:`paper_coefficients`: a, b, c of (6.10), derived
  and as printed in (6.13); :func:`paper_thresholds`: tau_c (6.11), omega0 / tau0 (6.14)/(6.15).
- :func:`crossings`, :func:`stability_intervals`, :func:`tau_star`: exact imaginary-axis
  crossings of all root families, stability switches, the first loss of stability.
- :func:`spectral_abscissa`, :func:`rightmost_roots`: Chebyshev pseudospectral collocation of
  the infinitesimal generator (Breda-Maset-Vermiglio), vectorised and cached.
- :func:`hopf_coefficients`, :func:`predicted_cycle`: the Hopf normal form at tau* and the
  cycle near it.
- :func:`member_theory`: all of it per survey member; :func:`axis_theory`: the abscissa and
  predicted stability of the rotation about a given axis per member; :func:`errata_table`:
  paper vs truth; :func:`theory_report`: the summary ``delaymap theory`` prints.
- :func:`precession_form`, :func:`closed_form_intervals`, :func:`delay_stabilisation_bound`:
  the reduction of every axis to one equation in (omega0 tau, +-alpha |m|, rho) and its
  stability windows in closed form (``axes``).
"""

from .axes import (
    PrecessionForm,
    closed_form_intervals,
    delay_stabilisation_bound,
    precession_form,
)
from .coefficients import characteristic_coefficients, paper_coefficients, paper_thresholds
from .crossings import Crossing, crossings, dlambda_dtau, stability_intervals, tau_star
from .errata import errata_table
from .hopf import HopfCoefficients, hopf_coefficients, predicted_cycle
from .members import axis_theory, member_theory
from .spectrum import rightmost_roots, spectral_abscissa
from .summary import axis_kind, theory_report

__all__ = [
    "Crossing",
    "HopfCoefficients",
    "PrecessionForm",
    "axis_kind",
    "axis_theory",
    "characteristic_coefficients",
    "closed_form_intervals",
    "crossings",
    "delay_stabilisation_bound",
    "dlambda_dtau",
    "errata_table",
    "hopf_coefficients",
    "member_theory",
    "paper_coefficients",
    "paper_thresholds",
    "precession_form",
    "predicted_cycle",
    "rightmost_roots",
    "spectral_abscissa",
    "stability_intervals",
    "tau_star",
    "theory_report",
]
