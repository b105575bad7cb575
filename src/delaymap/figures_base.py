"""The figures' shared pieces: the Agg backend, atomic saving, the fixed colours of labels and
fate groups.

Importing this module selects matplotlib's Agg backend (no display needed) before pyplot
loads; every figure module takes ``plt`` from here. :func:`save_figure` writes PNG (and PDF
where asked) atomically; :data:`LABEL_COLOURS` and :data:`GROUP_COLOURS` are the same in
every figure and model.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save_figure(fig, path: str | Path, pdf: bool = False) -> None:
    """Write ``fig`` to ``path`` (PNG) and, with ``pdf``, beside it as PDF, each atomically."""
    from .atomic import atomic_open

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_open(path) as f:
            fig.savefig(f, format="png", dpi=130)
        if pdf:
            # The PNG's draw laid the figure out; keep that layout for the PDF rather than
            # have a layout engine solve it again (a third of a constrained figure's time).
            fig.set_layout_engine("none")
            with atomic_open(path.with_suffix(".pdf")) as f:
                fig.savefig(f, format="pdf", metadata={"CreationDate": None})  # reproducible
    finally:
        plt.close(fig)


LABEL_COLOURS = {
    "converging": "#2b83ba",
    "periodic": "#fdae61",
    "divergent": "#d7191c",
    "undetermined": "#bababa",
}


# One fixed colour per fate group (delaymap.attractor.FATE_GROUPS), the same in every figure
# and model, whatever a survey holds.
GROUP_COLOURS = {
    "not final": "#d9d9d9",
    "back to +e1": "#1a9850",
    "primary cycle (symmetric, about +-e1)": "#2166ac",
    "other cycle about an axis": "#67a9cf",
    "cycle crossing the equator": "#01665e",
    "period-k cycle": "#762a83",
    "rest on another axis": "#bf812d",
    "chaotic": "#d73027",
    "quasi-periodic": "#fdae61",
    "singular (the solution ends)": "#e7298a",
    "no solution followed": "#000000",
    "undecided": "#878787",
}


def fate_colours(fates) -> dict[str, str]:
    """The colour of each fate name: its group's (:func:`delaymap.attractor.fate_group`)."""
    from .attractor import fate_group

    return {f: GROUP_COLOURS[fate_group(f)] for f in fates}


def fate_legend(fates) -> list:
    """Legend patches of the groups the fate names fall in, in the groups' order."""
    from matplotlib.patches import Patch

    from .attractor import FATE_GROUPS, fate_group

    present = {fate_group(f) for f in fates}
    return [Patch(color=GROUP_COLOURS[g], label=g) for g, _ in FATE_GROUPS if g in present]
