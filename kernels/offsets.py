"""The column offsets and static switches both kernel layouts compile in, derived once.

Every per-member table's column layout is declared in :mod:`delaymap.kernels.tables`; this
module turns it, for one (model, lyapunov), into the integer offsets the kernels index with
(``o.F_H``: the float parameter ``h``; ``o.TS_U1``: the first component of the tangent vector
u1; ...) and the model's static facts (state dimension, sections, whether it has a singular
observable). Both layouts read the same names, so they index the same columns.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

from . import core
from .tables import (
    ACCUMULATORS,
    GROUP_SCALARS,
    INT_PARAMS,
    LYAP_FIT,
    SCALAR_RING,
    WINDOW_TRACK,
    float_params,
    state_tables,
)


@functools.cache
def kernel_offsets(model, lyapunov: bool) -> SimpleNamespace:
    """The offsets and switches of the kernels of ``model`` (with ``lyapunov``: the tangent
    pair's tables too); see the module docstring for the naming."""
    fpc = float_params(model)
    geo = model.geometry
    tabs = state_tables(geo.dim)
    st, att, ts, tr = tabs.state, tabs.attractor, tabs.tangent_state, tabs.tangent_row
    (s1, (s1a, s1b)), (s2, (s2a, s2b)) = geo.sections
    g = GROUP_SCALARS
    return SimpleNamespace(
        n=geo.dim, n_par=len(model.params), n_prep=model.n_prepared,
        S1=s1, S1A=s1a, S1B=s1b, S2=s2, S2A=s2a, S2B=s2b,
        HAS_SINGULAR=model.singular is not None,  # the model can be undefined somewhere
        FAILURE_SINGULAR=model.failure_is_singular,  # and every failed step is that
        P0=fpc.at("model"), D0=fpc.at("d_hist"), YH=fpc.at("y_hist"),
        F_H=fpc.at("h"), F_LAST=fpc.at("last"), F_M2INV=fpc.at("m2inv"), F_TATT=fpc.at("t_att"),
        W_MID=fpc.at("w_mid"), W_MID_LAST=fpc.at("w_mid_last"), W_END_LAST=fpc.at("w_end_last"),
        I_DELAY=INT_PARAMS.at("delay"), I_STEPS=INT_PARAMS.at("steps"),
        I_REC=INT_PARAMS.at("rec"), I_FIRST=INT_PARAMS.at("first"),
        R_OFF=INT_PARAMS.size + SCALAR_RING.at("offset"),
        R_RING=INT_PARAMS.size + SCALAR_RING.at("ring"),
        G_OFF=g.at("offset"), G_RING=g.at("ring"), G_NMAX=g.at("n_max"), G_MIXED=g.at("mixed"),
        G_ODE=g.at("ode"), G_STEPS=g.at("steps"), G_REC=g.at("rec"), G_FIRST=g.at("first"),
        A_KEY=ACCUMULATORS.at("key"), A_AMP2=ACCUMULATORS.at("amp2"),
        A_AMP3=ACCUMULATORS.at("amp3"), A_QMIN=ACCUMULATORS.at("qmin"),
        A_QMAX=ACCUMULATORS.at("qmax"), A_TSTOP=ACCUMULATORS.at("t_stop"),
        Y0=st.at("y"), F0=st.at("f"), YG=st.at("y_grid"), FG=st.at("f_grid"),
        W_CUR=WINDOW_TRACK.at("cur"), W_SWITCH=WINDOW_TRACK.at("switch"),
        TS_U1=ts.at("u1"), TS_L1=ts.at("l1"), TS_U2=ts.at("u2"), TS_L2=ts.at("l2"),
        TS_H1=ts.at("u1_hist"), TS_H2=ts.at("u2_hist"), TS_G1=ts.at("u1_grid"),
        TS_GL1=ts.at("l1_grid"), TS_G2=ts.at("u2_grid"), TS_GL2=ts.at("l2_grid"),
        TR_U1=tr.at("u1"), TR_L1=tr.at("hl1"), TR_U2=tr.at("u2"), TR_L2=tr.at("hl2"),
        TR_STRIDE=tr.at("u2") - tr.at("u1"),
        T_ROW=1 if lyapunov else 0,  # without lyapunov the tangent tables are one dummy row
        LF_CUM=LYAP_FIT.at("cum"), LF_SUMS=LYAP_FIT.at("sums"),
        AT_MSUM=att.at("msum"), AT_SPAN=att.at("span"), AT_MMIN=att.at("mmin"),
        AT_MMAX=att.at("mmax"),
        RENORM=core.RENORM_STEPS,
    )
