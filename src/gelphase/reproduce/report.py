"""The report of a reproduction: ``report.md`` and ``report.html`` (:func:`write_report`)."""

from __future__ import annotations

import dataclasses
import html
import math
import os
from collections.abc import Sequence
from pathlib import Path

from .claim import NOT_SUPPORTED, PARTLY, SUPPORTED, Claim
from .scales import Scale

__all__ = ["write_report", "ReportSection"]


def _md_number(claim: Claim) -> str:
    """The deciding number as markdown (a code span, so that ``*`` and ``_`` stay literal)."""
    number = claim.deciding_number()
    return number if number == "-" else f"`{number}`"


def _meaning(claim: Claim) -> str:
    return claim.meaning if math.isfinite(claim.value) else ""


@dataclasses.dataclass(frozen=True)
class ReportSection:
    """A section of the report beyond the paper's claims: paragraphs and an optional table."""

    title: str
    paragraphs: Sequence[str] = ()
    header: Sequence[str] = ()
    rows: Sequence[Sequence[str]] = ()
    figure: str = ""


def write_report(directory: str | os.PathLike, claims: Sequence[Claim], *, scale: Scale | None = None,
                 figures: Sequence[str] = (), flux: Sequence[str] = ("A",),
                 extra: str = "", sections: Sequence[ReportSection] = ()) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` (figures inline as relative images) to ``directory``.

    Parameters
    ----------
    directory : path
    claims : sequence of Claim
    scale : Scale, optional
        The scale the data come from (its sizes and limits are stated).
    figures : sequence of str
        File stems of the figures written (PNG files in ``directory``).
    flux : sequence of str
        Flux forms simulated.
    extra : str
        Further markdown appended (e.g. run statistics).
    sections : sequence of ReportSection
        Results beyond the paper (e.g. strain stiffening), after the claims.

    Returns
    -------
    (Path, Path)
        The markdown and HTML files.
    """
    directory = Path(directory)
    md: list[str] = ["# gelphase: reproduction of Paulin, Qiang & Zwicker (2025)", ""]
    if scale is not None:
        md += [f"**Scale:** `{scale.name}` — {scale.describe()}.", "",
               f"**Limits of this scale:** {scale.limits}.", ""]
    md += [f"**Flux forms simulated:** {', '.join(flux)}. Form A is the flux the paper writes "
           "(eq. jDef, a gradient flow of the free energy); form B is the one whose linearisation "
           "is the paper's printed dispersion relation. They differ by a factor 1/phi_mean (2.5 "
           "at phi_mean = 0.4) in the effective stiffness.", "",
           "## Summary", "", "| # | claim | verdict | deciding number | what it is |",
           "|---|---|---|---|---|"]
    for i, c in enumerate(claims, 1):
        md.append(f"| {i} | {c.title} | **{c.verdict}** | {_md_number(c)} | {_meaning(c)} |")
    md += ["", "## Claims", ""]
    for i, c in enumerate(claims, 1):
        md += [f"### {i}. {c.title} — {c.verdict}", "", f"*Paper:* {c.paper}", "",
               f"*gelphase:* {c.finding}", ""]
        if math.isfinite(c.value):
            md += [f"*Deciding number:* {_md_number(c)}" + (f" ({c.meaning})" if c.meaning else ""), ""]
        if c.note:
            md += [f"*Limits at this scale:* {c.note}", ""]
        if c.figure and (directory / f"{c.figure}.png").exists():
            md += [f"See `{c.figure}.png`.", ""]
    for sec in sections:
        md += [f"## {sec.title}", ""]
        for par in sec.paragraphs:
            md += [par, ""]
        if sec.header:
            md += ["| " + " | ".join(sec.header) + " |", "|" + "---|" * len(sec.header)]
            md += ["| " + " | ".join(row) + " |" for row in sec.rows] + [""]
        if sec.figure and (directory / f"{sec.figure}.png").exists():
            md += [f"See `{sec.figure}.png`.", ""]
    if figures:
        md += ["## Figures", ""]
        for stem in figures:
            md += [f"![{stem}]({stem}.png)", ""]
    if extra:
        md += [extra, ""]
    md_path = directory / "report.md"
    md_path.write_text("\n".join(md))

    def esc(s: str) -> str:
        return html.escape(s)

    css = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
           "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.2em .5em}"
           ".supported{color:#1a7f37}.not{color:#b42318}.partly{color:#b35c00}img{max-width:100%}")
    h = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>gelphase reproduction</title>",
         f"<style>{css}</style></head><body>",
         "<h1>gelphase: reproduction of Paulin, Qiang &amp; Zwicker (2025)</h1>"]
    if scale is not None:
        h += [f"<p><b>Scale:</b> <code>{esc(scale.name)}</code> — {esc(scale.describe())}.</p>",
              f"<p><b>Limits of this scale:</b> {esc(scale.limits)}.</p>"]
    h += [f"<p><b>Flux forms simulated:</b> {esc(', '.join(flux))}.</p>",
          "<h2>Summary</h2><table><tr><th>#</th><th>claim</th><th>verdict</th>"
          "<th>deciding number</th><th>what it is</th></tr>"]

    def cls(v: str) -> str:
        return {SUPPORTED: "supported", NOT_SUPPORTED: "not", PARTLY: "partly"}.get(v, "")

    for i, c in enumerate(claims, 1):
        h.append(f"<tr><td>{i}</td><td>{esc(c.title)}</td><td class='{cls(c.verdict)}'>"
                 f"<b>{esc(c.verdict)}</b></td><td>{esc(c.deciding_number())}</td>"
                 f"<td>{esc(_meaning(c))}</td></tr>")
    h.append("</table><h2>Claims</h2>")
    for i, c in enumerate(claims, 1):
        h += [f"<h3>{i}. {esc(c.title)} — <span class='{cls(c.verdict)}'>{esc(c.verdict)}</span></h3>",
              f"<p><i>Paper:</i> {esc(c.paper)}</p>", f"<p><i>gelphase:</i> {esc(c.finding)}</p>"]
        if math.isfinite(c.value):
            h.append(f"<p><i>Deciding number:</i> {esc(c.deciding_number())}"
                     + (f" ({esc(c.meaning)})" if c.meaning else "") + "</p>")
        if c.note:
            h.append(f"<p><i>Limits at this scale:</i> {esc(c.note)}</p>")
        if c.figure and (directory / f"{c.figure}.png").exists():
            h.append(f"<p><img src='{esc(c.figure)}.png' alt='{esc(c.figure)}'></p>")
    for sec in sections:
        h.append(f"<h2>{esc(sec.title)}</h2>")
        h += [f"<p>{esc(par)}</p>" for par in sec.paragraphs]
        if sec.header:
            h.append("<table><tr>" + "".join(f"<th>{esc(c)}</th>" for c in sec.header) + "</tr>")
            h += ["<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>" for row in sec.rows]
            h.append("</table>")
        if sec.figure and (directory / f"{sec.figure}.png").exists():
            h.append(f"<p><img src='{esc(sec.figure)}.png' alt='{esc(sec.figure)}'></p>")
    if figures:
        h.append("<h2>Figures</h2>")
        for stem in figures:
            h.append(f"<figure><img src='{esc(stem)}.png' alt='{esc(stem)}'>"
                     f"<figcaption>{esc(stem)}</figcaption></figure>")
    if extra:
        h.append(f"<pre>{esc(extra)}</pre>")
    h.append("</body></html>")
    html_path = directory / "report.html"
    html_path.write_text("\n".join(h))
    return md_path, html_path
