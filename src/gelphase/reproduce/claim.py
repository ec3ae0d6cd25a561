"""One claim of the paper and what gelphase finds: :class:`Claim`, and the verdict words."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

__all__ = ["Claim", "SUPPORTED", "PARTLY", "NOT_SUPPORTED", "INCONCLUSIVE", "NOT_COMPUTED"]


#: verdict words used in the report
SUPPORTED, PARTLY, NOT_SUPPORTED, INCONCLUSIVE, NOT_COMPUTED = (
    "supported", "partly supported", "not supported", "inconclusive", "not computed")


@dataclasses.dataclass
class Claim:
    """One claim of the paper and what gelphase finds.

    Attributes
    ----------
    key : str
        Short identifier.
    title : str
        The claim in a few words.
    paper : str
        What the paper says (and where).
    finding : str
        What gelphase finds, with the deciding numbers.
    verdict : str
        ``supported``, ``partly supported``, ``not supported``, ``inconclusive`` or
        ``not computed``.
    value : float
        The number that decides it (NaN if none).
    note : str
        Limits of the evidence at this scale.
    figure : str
        File stem of the figure that shows it (may be empty).
    quantity : str
        Name of the deciding number (e.g. ``"t_arrest"``, ``"k*_min"``).
    unit : str
        Its unit; ``"%"`` marks a fraction shown in percent, ``""`` a pure number.
    meaning : str
        What the deciding number is, in a few words.
    """

    key: str
    title: str
    paper: str
    finding: str
    verdict: str
    value: float = math.nan
    note: str = ""
    figure: str = ""
    quantity: str = ""
    unit: str = ""
    meaning: str = ""

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def deciding_number(self) -> str:
        """The deciding number with its name and unit, e.g. ``"t_arrest = 3.98e+04"`` or
        ``"count drop = 44.9 %"``; ``"-"`` if there is none (NaN)."""
        if not math.isfinite(self.value):
            return "-"
        if self.unit == "%":
            number = f"{100.0 * self.value:.3g} %"
        else:
            number = f"{self.value:.3g}" + (f" {self.unit}" if self.unit else "")
        return f"{self.quantity} = {number}" if self.quantity else number


def _missing(key: str, title: str, paper: str, why: str = "the data were not computed "
             "(select the figures that need them)") -> Claim:
    return Claim(key, title, paper, why, NOT_COMPUTED)


def _g(v: float) -> str:
    return f"{v:.3g}"
