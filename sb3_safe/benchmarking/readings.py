"""Readings whose numbers come from the data: a small template language and the accessors of a benchmark folder.

A reading (the prose beside a results table, e.g. in ``benchmarks/README.md``) is written as a template: every
measured number is a placeholder ``{{ expression | format }}`` evaluated on the committed results, so the text
cannot drift from the data. ``render`` fills a template; ``replace_generated`` writes the result between the
markers of a target file, and a test compares the committed text with a fresh rendering.

Formats: a Python format spec (``.1f``, ``,.0f``, ``+.1f``), ``k`` (thousands: ``152k``; ``k1``: ``10.9k``), or a
range of a pair or an array, ``r`` followed by a spec (``r.1f`` → ``0.004–1.72`` style ``lo–hi``); a string
value is inserted as it is. Literal numbers left in the prose (settings such as the limit 25) must be listed in
the template's ``literals`` comment: :func:`prose_numbers` finds the others, so that a test can refuse them.
"""

from __future__ import annotations

import math
import re
import textwrap
from collections.abc import Callable, Iterable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

PLACEHOLDER = re.compile(r"\{\{(.*?)\}\}", re.S)
#: a number in prose: not part of an identifier (SafePointGoal1-v0, R1, P3O, 3e-4 in code spans are stripped first)
NUMBER = re.compile(r"(?<![\w.\-/])[-−]?\d(?:[\d,]*\d)?(?:\.\d+)?(?![\w])")
#: a line of the template's allowed literal numbers: ``<!-- literals: 25 10 0.2 -->`` or ``.. literals: 25 10``
LITERALS = re.compile(r"^(?:<!--\s*literals:(.*?)-->|\.\.\s*literals:(.*))\n", re.M)


def format_value(value: Any, spec: str) -> str:
    """One placeholder's text: ``value`` formatted with ``spec`` (see the module docstring)."""
    if isinstance(value, str):
        return value
    spec = spec.strip()
    if spec.startswith("r"):
        values = np.asarray(list(value) if not isinstance(value, np.ndarray) else value, dtype=float)
        low, high = format_value(float(np.nanmin(values)), spec[1:]), format_value(float(np.nanmax(values)), spec[1:])
        return low if low == high else f"{low}–{high}"
    if spec.startswith("k"):
        digits = int(spec[1:] or 0)
        return f"{float(value) / 1000:,.{digits}f}k"
    if isinstance(value, (float, np.floating)) and not math.isfinite(float(value)):
        return "–"
    return format(value, spec) if spec else str(value)


def render(template: str, namespace: dict[str, Any]) -> str:
    """Fill every ``{{ expression | format }}`` of ``template``; an expression that fails names itself."""

    def fill(match: re.Match[str]) -> str:
        body = match.group(1)
        expression, _, spec = body.rpartition("|") if "|" in body else (body, "", "")
        try:
            value = eval(expression.strip(), {"np": np, "math": math, **namespace})
        except Exception as error:
            raise ValueError(f"placeholder {{{{{body}}}}}: {type(error).__name__}: {error}") from error
        return format_value(value, spec)

    return reflow(PLACEHOLDER.sub(fill, LITERALS.sub("", template)))


#: the width the rendered prose is wrapped to (the repository's line length, less a margin)
WIDTH = 117
_KEEP = "\x00"  # stands for a space inside a code span while wrapping (never broken there)


def _verbatim(block: list[str]) -> bool:
    first = block[0]
    return (
        first.startswith(("|", "    ", "#", "<", "![", ".. ", "   :"))
        or re.fullmatch(r"=+( +=+)*", first.strip()) is not None
        or any(line.startswith(("|", "    ")) for line in block)
    )


def reflow(text: str, width: int = WIDTH) -> str:
    """Wrap the paragraphs and list items (``- `` or ``* ``) of rendered Markdown or rst to ``width``; tables, code
    blocks, headings, directives and HTML are left as they are; code spans are never broken."""
    blocks, current = [], []
    for line in text.split("\n"):
        if line.strip():
            current.append(line)
        else:
            blocks.append(current)
            current = []
    blocks.append(current)
    out = []
    for block in filter(None, blocks):
        if _verbatim(block):
            out.append("\n".join(block))
            continue
        items: list[list[str]] = []
        for line in block:
            if line.startswith(("- ", "* ")) or not items:
                items.append([line])
            else:
                items[-1].append(line.strip())
        lines = []
        for item in items:
            bullet = item[0][:2] if item[0].startswith(("- ", "* ")) else ""
            joined = " ".join([item[0][len(bullet) :].strip(), *item[1:]]).strip()
            joined = re.sub(r"(``?)(.+?)\1", lambda m: m.group(0).replace(" ", _KEEP), joined)
            wrapped = textwrap.fill(
                joined, width, initial_indent=bullet, subsequent_indent=" " * len(bullet), break_long_words=False,
                break_on_hyphens=False,
            )  # fmt: skip
            lines.append(wrapped.replace(_KEEP, " "))
        out.append("\n".join(lines))
    return "\n\n".join(out) + "\n"


def prose_numbers(template: str) -> list[str]:
    """The numbers of ``template``'s prose that are neither placeholders nor listed as literals (code spans, link
    targets, headings' ids and identifiers are not prose)."""
    allowed = {item for match in LITERALS.finditer(template) for item in (match.group(1) or match.group(2)).split()}
    text = LITERALS.sub("", template)
    text = PLACEHOLDER.sub(" ", text)
    text = re.sub(r"^    .*$", " ", text, flags=re.M)  # indented code blocks (commands)
    text = re.sub(r"`[^`]*`", " ", text)  # code spans and rst literals
    text = re.sub(r"\]\([^)]*\)", "]", text)  # Markdown link targets
    text = re.sub(r":(?:doc|ref|class|func|mod|meth|attr|math):`[^`]*`", " ", text)
    return [n for n in NUMBER.findall(text) if n.replace("−", "-") not in allowed and n not in allowed]


def generated_markers(template_name: str, style: str) -> tuple[str, str]:
    """The begin and end markers of a generated region (``style`` "md" or "rst")."""
    note = f"generated from benchmarks/readings/{template_name} by `python benchmarks/readings.py`: edit the template"
    if style == "rst":
        return f".. {note}", ".. end of the generated text"
    return f"<!-- {note} -->", "<!-- end of the generated text -->"


def generated_region(text: str, template_name: str, style: str) -> tuple[int, int]:
    """The character span of the generated region of ``template_name`` in ``text`` (between its markers).

    :raises ValueError: when the markers are missing
    """
    begin, end = generated_markers(template_name, style)
    start = text.find(begin)
    stop = text.find(end, start + 1)
    if start < 0 or stop < 0:
        raise ValueError(f"no generated region of {template_name} (markers {begin!r} ... {end!r})")
    return start + len(begin) + 1, stop


def generated_text(path: str | Path, template_name: str) -> str:
    """The generated region of ``template_name`` in the file ``path``, without its surrounding blank lines."""
    path = Path(path)
    text = path.read_text()
    start, stop = generated_region(text, template_name, "rst" if path.suffix == ".rst" else "md")
    return text[start:stop].strip("\n")


def replace_generated(path: str | Path, template_name: str, content: str) -> bool:
    """Write ``content`` into the generated region of ``template_name`` in ``path``; True when the file changed."""
    path = Path(path)
    style = "rst" if path.suffix == ".rst" else "md"
    text = path.read_text()
    start, stop = generated_region(text, template_name, style)
    body = content.strip("\n")
    new = text[:start] + ("\n" + body + "\n\n" if style == "rst" else body + "\n") + text[stop:]
    if new != text:
        path.write_text(new)
    return new != text


class BenchmarkResults:
    """The committed files of a ``sb3-safe benchmark`` folder, for readings: ``table.csv``, ``runs.csv``,
    ``comparisons.csv`` and each run's ``progress.csv`` and ``episodes.csv(.gz)``.

    :param folder: the benchmark folder (``benchmarks/results/learning/paper``)
    :param aliases: short names of the envs for templates (``{"BC": "SafeBallCircle-v1"}``)
    """

    def __init__(self, folder: str | Path, aliases: dict[str, str] | None = None):
        self.folder = Path(folder)
        self.aliases = dict(aliases or {})
        self.table = pd.read_csv(self.folder / "table.csv")
        self.runs = pd.read_csv(self.folder / "runs.csv")
        self.comparisons = pd.read_csv(self.folder / "comparisons.csv")

    def env(self, env: str) -> str:
        return self.aliases.get(env, env)

    def t(self, env: str, label: str, column: str) -> Any:
        """A cell of ``table.csv``."""
        rows = self.table[(self.table["env"] == self.env(env)) & (self.table["label"] == label)]
        if len(rows) != 1:
            raise KeyError(f"table.csv has no row ({self.env(env)}, {label})")
        return rows.iloc[0][column]

    def run(self, env: str, label: str, seed: int, column: str) -> Any:
        """A cell of ``runs.csv``."""
        rows = self.runs[(self.runs["env"] == self.env(env)) & (self.runs["label"] == label) & (self.runs["seed"] == seed)]
        if len(rows) != 1:
            raise KeyError(f"runs.csv has no run ({self.env(env)}, {label}, seed {seed})")
        return rows.iloc[0][column]

    def seeds(self, env: str, label: str, column: str) -> np.ndarray:
        """A column of ``runs.csv`` for every seed of (env, label), in seed order."""
        rows = self.runs[(self.runs["env"] == self.env(env)) & (self.runs["label"] == label)].sort_values("seed")
        return rows[column].to_numpy()

    def cmp(self, env: str, a: str, b: str, metric: str, field: str = "p") -> Any:
        """A field of the comparison ``a − b`` (``comparisons.csv`` holds each pair once: the other order is
        mirrored: ``diff`` and the interval change sign)."""
        c = self.comparisons
        env = self.env(env)
        rows = c[(c["env"] == env) & (c["a"] == a) & (c["b"] == b) & (c["metric"] == metric)]
        sign = 1.0
        if rows.empty:
            rows, sign = c[(c["env"] == env) & (c["a"] == b) & (c["b"] == a) & (c["metric"] == metric)], -1.0
        if len(rows) != 1:
            raise KeyError(f"comparisons.csv has no comparison {a} − {b} of {metric} on {env}")
        row = rows.iloc[0]
        if field in ("diff", "t"):
            return sign * row[field]
        if field in ("ci_low", "ci_high") and sign < 0:
            return -row["ci_high" if field == "ci_low" else "ci_low"]
        return row[field]

    def run_dir(self, env: str, label: str, seed: int) -> Path:
        """The run's folder (a constraint ``"<env> · cost <i>"`` of a k-constraint run: the run's own folder)."""
        return self.folder / "runs" / self.env(env).split(" · cost ")[0] / label / f"seed_{seed}"

    def progress(self, env: str, label: str, seed: int) -> pd.DataFrame:
        """The run's ``progress.csv`` (one row per iteration; ``train/*`` of update i is in row i)."""
        return _read_csv(self.run_dir(env, label, seed) / "progress.csv")

    def episodes(self, env: str, label: str, seed: int) -> pd.DataFrame:
        """The run's training episodes (``episodes.csv``, gzipped in an export)."""
        folder = self.run_dir(env, label, seed)
        path = folder / "episodes.csv.gz" if (folder / "episodes.csv.gz").is_file() else folder / "episodes.csv"
        return _read_csv(path)

    def over_seeds(self, env: str, label: str, function: Callable[[int], Any]) -> np.ndarray:
        """``function(seed)`` for every seed of (env, label), stacked."""
        return np.asarray([function(int(s)) for s in self.seeds(env, label, "seed")])

    def label_rows(self, env: str) -> Iterable[str]:
        return list(self.table.loc[self.table["env"] == self.env(env), "label"])


@cache
def _read_csv(path: Path) -> pd.DataFrame:
    return pd.read_csv(path)
