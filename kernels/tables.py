"""Column layouts of the kernels' per-member tables, declared once; offsets are derived.

Both kernel layouts use the same columns: the scalar layout holds one row per member
(``table[i, column]``), the lane layout one row of lane vectors per group
(``table[g, column][lane]``). Names are looked up with :meth:`Columns.at` at compile time
(``ti.static``) and by the drivers when they fill the tables.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass


@dataclass(frozen=True)
class Columns:
    """Named column blocks: ``Columns.of(("alpha", 1), ("w_mid", 4), ...)``."""

    names: tuple[str, ...]
    widths: tuple[int, ...]

    @classmethod
    def of(cls, *blocks: tuple[str, int]) -> Columns:
        return cls(tuple(b[0] for b in blocks), tuple(b[1] for b in blocks))

    @property
    def size(self) -> int:
        """Total number of columns."""
        return sum(self.widths)

    def at(self, name: str) -> int:
        """First column of block ``name``."""
        i = self.names.index(name)
        return sum(self.widths[:i])

    def span(self, name: str) -> slice:
        """The columns of block ``name`` as a slice."""
        a = self.at(name)
        return slice(a, a + self.widths[self.names.index(name)])


def float_params(model) -> Columns:
    """Per-member float parameters: the model's parameters, the step h [time], the final step
    [time], 1 / m^2, the start of the attractor's time span [time], the prepared delayed term
    of the constant history and the history itself, and the Hermite weights (multiplying y_a,
    h f_a, y_b, h f_b) of the delayed midpoint of a full step and of the delayed midpoint and
    end point of the final, shorter step."""
    return Columns.of(("model", len(model.params)), ("h", 1), ("last", 1), ("m2inv", 1),
                      ("t_att", 1),
                      ("d_hist", model.n_prepared), ("y_hist", model.geometry.dim), ("w_mid", 4),
                      ("w_mid_last", 4), ("w_end_last", 4))


# Per-member int parameters: delay steps N, steps to T, recording slot (-1: none), first step
# of the run (0 from t = 0; k > 0 continues from grid node k, its history ring restored).
INT_PARAMS = Columns.of(("delay", 1), ("steps", 1), ("rec", 1), ("first", 1))
# Scalar layout only: first ring row and ring length (N + 2) of the member's history.
SCALAR_RING = Columns.of(("offset", 1), ("ring", 1))
# Lane layout only, one int per group: first ring row, ring length (N_max + 2), N_max, whether
# lanes have N_max - 1 as well (mixed), a tau = 0 group, steps of the longest lane, any recorded,
# the first step of the earliest lane.
GROUP_SCALARS = Columns.of(("offset", 1), ("ring", 1), ("n_max", 1), ("mixed", 1), ("ode", 1),
                           ("steps", 1), ("rec", 1), ("first", 1))
# Running accumulators: max deviation key of the current window, the largest absolute values of
# the model's two amplitudes since the current window began, min and max of the invariant ratio
# q; and the time [time] a failed member stopped (NaN while it runs): for a singular one the
# crossing of the model's singular observable located inside the step, else the step's start.
ACCUMULATORS = Columns.of(("key", 1), ("amp2", 1), ("amp3", 1), ("qmin", 1), ("qmax", 1),
                          ("t_stop", 1))
# Poincare sections: the upward zero crossings of the model's first section component (times in
# the crossing ring, its two kept components there here; the rigid body: M2, keeping M1, M3) and
# of its second (times and the two kept components; the rigid body: M3, keeping M1, M2); rings
# of C entries each, slot = crossing index mod C.
def section_columns(n_crossings: int) -> Columns:
    """Columns of the section table for C = n_crossings."""
    c = n_crossings
    return Columns.of(("p2", 2 * c), ("t3", c), ("p3", 2 * c))


# Window tracking (int): current window, step from which a window change is looked for.
WINDOW_TRACK = Columns.of(("cur", 1), ("switch", 1))
# The Lyapunov exponents as least-squares slopes of the cumulative log growth L_q(t) of the
# two orthonormalised tangent vectors (q = 1, 2) against the time t of the renormalisations in
# the attractor's span [t_att, T] (float parameter t_att: the late half of a run from t = 0,
# whose first half is the transient; the whole span of a continued block): ``cum`` holds L_1,
# L_2 since the run's start; for each of LYAP_PARTS equal sub-spans of [t_att, T] the sums
# (n, sum x, sum x^2, sum L_1, sum x L_1, sum L_2, sum x L_2) with x = t - t_att [time].
# The sums of all parts give the slopes over the span, the parts' own slopes their spread.
# A slope, unlike the mean rate between two renormalisations, is not moved by the bounded
# oscillation of the tangent norm along a cycle.
LYAP_PARTS = 4
LYAP_SUMS = 7
LYAP_FIT = Columns.of(("cum", 2), ("sums", LYAP_PARTS * LYAP_SUMS))


@dataclass(frozen=True)
class StateTables:
    """The tables whose widths follow the state dimension n (:func:`state_tables`).

    state: carried between launches: y (n) and dy/dt (n) at the current node; y and dy/dt at
        the start of the final (shorter) step, the last node on the member's step grid, from
        which a longer horizon continues (see delaymap.horizon).
    attractor: the attractor over the last part of the run (from t_att on): sum of h y and of
        h (the time), componentwise min and max of y.
    tangent_state: with ``lyapunov=True``, the two tangent vectors and their derivatives at the
        current node, their values in the constant history (renormalised with the rest), and
        the vectors and derivatives at the last node of the step grid (from which a longer
        horizon continues, as the state's y_grid, f_grid).
    tangent_row: a row of the tangent ring (same rows as the state's ring): (u1, h du1/dt, u2,
        h du2/dt).
    ring_width: values in a row of the state's ring, (y, h dy/dt): 2 n.
    """

    dim: int
    state: Columns
    attractor: Columns
    tangent_state: Columns
    tangent_row: Columns

    @property
    def ring_width(self) -> int:
        return 2 * self.dim


@functools.cache
def state_tables(dim: int) -> StateTables:
    """The :class:`StateTables` of an n = ``dim`` component state."""
    n = dim
    return StateTables(
        dim=n,
        state=Columns.of(("y", n), ("f", n), ("y_grid", n), ("f_grid", n)),
        attractor=Columns.of(("msum", n), ("span", 1), ("mmin", n), ("mmax", n)),
        tangent_state=Columns.of(("u1", n), ("l1", n), ("u2", n), ("l2", n), ("u1_hist", n),
                                 ("u2_hist", n), ("u1_grid", n), ("l1_grid", n),
                                 ("u2_grid", n), ("l2_grid", n)),
        tangent_row=Columns.of(("u1", n), ("hl1", n), ("u2", n), ("hl2", n)),
    )
