"""Writing figures to files: the one place for what every PNG and PDF proxexp writes needs."""

from __future__ import annotations

from pathlib import Path

import matplotlib
from matplotlib.figure import Figure

# Fonts in PDFs as TrueType (42) rather than matplotlib's default Type 3, which IEEE's PDF
# checks and most venues refuse. Set only while saving, so a user's own rcParams stand.
PDF_FONT_RC = {"pdf.fonttype": 42}


def save_figure_file(fig: Figure, path: Path, **savefig_kwargs) -> Path:
    """``fig.savefig(path, **savefig_kwargs)`` with fonts embedded as TrueType; returns path."""
    with matplotlib.rc_context(PDF_FONT_RC):
        fig.savefig(path, **savefig_kwargs)
    return Path(path)
