"""Shared matplotlib style of gelphase's paper figures (a ``rc_context`` dictionary)."""

from __future__ import annotations

from typing import Any

__all__ = ["PAPER_STYLE"]

#: rc parameters for figures sized for a journal column
PAPER_STYLE: dict[str, Any] = {
    "font.size": 8,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 7,
    "xtick.labelsize": 7.5,
    "ytick.labelsize": 7.5,
    "lines.linewidth": 1.2,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "savefig.dpi": 200,
    "mathtext.fontset": "cm",
}
