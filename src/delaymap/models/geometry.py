"""The state geometry a model hands the kernel core: dimension, invariant, deviation, sections.

The kernels integrate any state y in R^n (n = :attr:`Geometry.dim`); what they measure along the
way is the model's to say, through the hooks below, written in component form (see
:mod:`delaymap.models.base`: plain arithmetic on tuples, :func:`~delaymap.models.base.where` for
a select, so one definition runs in numpy and in both kernel layouts with the same bits).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Geometry:
    """How the kernel core measures a model's state (the *equations* part of the contract).

    Attributes:
        dim: n, the number of state components.
        names: the components' names, n strings (feature and trajectory columns).
        invariant: (y) -> one component, a conserved quantity of the motion; the kernels track
            q = invariant(y) / reference (its min and max: the invariant check, and q above
            ``status.BLOWUP_NORM2`` marks a blow-up).
        reference: (m: array (k,)) -> array (k,): the invariant's value on the initial history
            of members with size parameter m (m^2 for |M|^2).
        deviation_key: (y, two, zero) -> one component in [0, 2], increasing in the angle
            between the state and the reference equilibrium on [0, pi] (its window maxima are
            the deviation the classifier reads; ``result.key_to_angle`` inverts it).
        deviation: words for that angle (what it is measured between).
        amplitudes: (y) -> two components whose largest absolute values over the last window
            are kept (named by ``amplitude_names``).
        amplitude_names: the two amplitudes' names.
        sections: ((c, (a, b)), (c', (a', b'))): the two Poincare sections, the upward zero
            crossings of component c (then c'), where the components a, b (a', b') are kept.
        tangential: (y, u) -> u without its components normal to the invariant level set
            through y (the neutral directions of the conserved quantities).
        tangential_pair: (y, f, u, l) -> (u_t, l_t): :attr:`tangential` of u and the matching
            change of its time derivative l (f = dy/dt at y, or h f with h l).
        initial_state: (m, eps, psi) -> array (k, n): the constant initial history of members
            with size m, tilt eps [rad] and azimuth psi [rad] (arrays (k,)).
        initial_tangents: (y0: array (k, n)) -> array (k, 2, n): two orthonormal directions in
            the level set's tangent space at y0 (the start of the tangent pair).
        observed: three components forming a vector on a sphere that the attractor analysis
            reads (its rest axis, cycle amplitude and symmetry: ``delaymap.attractor``).
        observed_radius: (m: array (k,)) -> array (k,): that sphere's radius.
    """

    dim: int
    names: tuple[str, ...]
    invariant: Callable[..., object]
    reference: Callable[..., object]
    deviation_key: Callable[..., object]
    deviation: str
    amplitudes: Callable[..., tuple]
    amplitude_names: tuple[str, str]
    sections: tuple[tuple[int, tuple[int, int]], tuple[int, tuple[int, int]]]
    tangential: Callable[..., tuple]
    tangential_pair: Callable[..., tuple]
    initial_state: Callable[..., object]
    initial_tangents: Callable[..., object]
    observed: tuple[int, int, int]
    observed_radius: Callable[..., object]
