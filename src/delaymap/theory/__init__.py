"""Exact stability theory of M1 = (m, 0, 0) for eq. (6.6): what the reports compare against.

- :func:`characteristic_coefficients`, :func:`paper_coefficients`: a, b, c of (6.10), derived
  and as printed in (6.13); :func:`paper_thresholds`: tau_c (6.11), omega0 / tau0 (6.14)/(6.15).
- :func:`crossings`, :func:`stability_intervals`, :func:`tau_star`: exact imaginary-axis
  crossings of all root families, stability switches, the first loss of stability.
- :func:`spectral_abscissa`, :func:`rightmost_roots`: Chebyshev pseudospectral collocation of
  the infinitesimal generator (Breda-Maset-Vermiglio), vectorised and cached.
- :func:`hopf_coefficients`, :func:`predicted_cycle`: the Hopf normal form at tau* and the
  cycle near it.
- :func:`member_theory`: all of it per survey member; :func:`errata_table`: paper vs truth.
"""

from .coefficients import characteristic_coefficients, paper_coefficients, paper_thresholds
from .crossings import Crossing, crossings, dlambda_dtau, stability_intervals, tau_star
from .errata import errata_table
from .hopf import HopfCoefficients, hopf_coefficients, predicted_cycle
from .members import member_theory
from .spectrum import rightmost_roots, spectral_abscissa

__all__ = [
    "Crossing",
    "HopfCoefficients",
    "characteristic_coefficients",
    "crossings",
    "dlambda_dtau",
    "errata_table",
    "hopf_coefficients",
    "member_theory",
    "paper_coefficients",
    "paper_thresholds",
    "predicted_cycle",
    "rightmost_roots",
    "spectral_abscissa",
    "stability_intervals",
    "tau_star",
]
