"""Issue 22.3: every Python example of the README and the docs runs as written (no budget cut), within the time it
states, and an example that trains prints its verdict, which must be "within" the limit.

An example that calls ``learn`` states its time in the block or in the sentence before it ("under a minute", "about
40 s of CPU time"); it is measured as CPU time with one torch thread (the machine's other load does not count), with
a margin of half again for slower machines. Python written as a plain ``::`` literal block would escape this test,
so the docs write it as ``.. code-block:: python``.
"""

import contextlib
import io
import re
import time
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _readme_blocks() -> list[tuple[str, str, str]]:
    text = (ROOT / "README.md").read_text()
    blocks = []
    for match in re.finditer(r"```python\n(.*?)```", text, re.S):
        before = text[: match.start()].rstrip().rsplit("\n\n", 1)[-1]
        line = text[: match.start()].count("\n") + 1
        blocks.append((f"README.md:{line}", match.group(1), before))
    return blocks


def _rst_blocks(path: Path) -> list[tuple[str, str, str]]:
    lines = path.read_text().splitlines()
    blocks = []
    for index, line in enumerate(lines):
        if line.strip() != ".. code-block:: python":
            continue
        body, j = [], index + 1
        while j < len(lines) and (not lines[j].strip() or lines[j].startswith("    ")):
            body.append(lines[j][4:])
            j += 1
        before = "\n".join(lines[max(0, index - 6) : index])
        blocks.append((f"{path.relative_to(ROOT)}:{index + 1}", "\n".join(body).strip() + "\n", before))
    return blocks


PAGES = [page for page in sorted(DOCS.rglob("*.rst")) if "_build" not in page.parts]


def _distinct(blocks: list[tuple[str, str, str]]) -> list[tuple[str, str, str]]:
    """One test per distinct program: pages that show the same code share its run (named after all of them)."""
    by_code: dict[str, list[tuple[str, str, str]]] = {}
    for block in blocks:
        by_code.setdefault(block[1], []).append(block)
    return [("+".join(name for name, _, _ in same), code, same[0][2]) for code, same in by_code.items()]


EXAMPLES = _distinct(_readme_blocks() + [block for page in PAGES for block in _rst_blocks(page)])


def _stated_seconds(text: str) -> float | None:
    """The time an example states: "under a minute", "about N s" / "N s of CPU time"."""
    if re.search(r"under a minute", text):
        return 60.0
    match = re.search(r"(?:about|under) (\d+) s(?: of CPU time)?", text)
    return float(match.group(1)) if match else None


def test_examples_are_found():
    names = [name for name, _, _ in EXAMPLES]
    assert any(name.startswith("README.md") for name in names)
    assert any("custom_cost.rst" in name for name in names) and any("evaluation.rst" in name for name in names)
    readme = [code for name, code, _ in EXAMPLES if name.startswith("README.md")]
    assert any("SafeEvalCallback" in code for code in readme)


@pytest.mark.parametrize("name, code, before", EXAMPLES, ids=[name for name, _, _ in EXAMPLES])
def test_example_runs_in_its_time_with_its_verdict(name, code, before, tmp_path, monkeypatch):
    import torch

    monkeypatch.chdir(tmp_path)
    trains = ".learn(" in code
    stated = _stated_seconds(code) or _stated_seconds(before)
    if trains:
        assert stated is not None, f"{name} trains but does not say how long it takes"
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    output = io.StringIO()
    start = time.process_time()
    try:
        with contextlib.redirect_stdout(output), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            exec(compile(code, name, "exec"), {"__name__": "__example__"})
    finally:
        torch.set_num_threads(threads)
    seconds = time.process_time() - start
    printed = output.getvalue()
    if trains:
        verdicts = re.findall(r"\b(within|ABOVE)\b", printed)
        assert verdicts, f"{name} trains but prints no verdict:\n{printed[-2000:]}"
        assert verdicts[-1] == "within", f"{name} ends above its limit:\n{printed[-2000:]}"
        assert seconds <= 1.5 * stated, f"{name} took {seconds:.0f} s of CPU time; it says {stated:.0f} s"


def test_python_is_not_hidden_in_plain_literal_blocks():
    """A ``::`` block holding Python (an import of sb3_safe) would not be run by the test above."""
    for page in DOCS.rglob("*.rst"):
        if "_build" in page.parts:
            continue
        text = page.read_text()
        for match in re.finditer(r"::\n\n((?:    .*\n|\n)+)", text):
            block = match.group(1)
            assert not re.search(r"^\s+(from sb3_safe|import sb3_safe|model = )", block, re.M), (page, block[:200])
