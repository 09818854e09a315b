"""Parsing the tables of Markdown and reStructuredText files, and comparing them cell by cell (issue 28's tests of the
tables printed in the READMEs and docs)."""

import re


def markdown_tables(text):
    """Every Markdown table of ``text``: a list of tables, each a list of rows (the header first), each a list of
    cells (stripped); the alignment row is dropped."""
    tables, current = [], []
    for line in text.splitlines():
        if line.startswith("|") and line.rstrip().endswith("|"):
            cells = [cell.strip() for cell in line.strip()[1:-1].split(" | ")]
            if not all(re.fullmatch(r":?-{3,}:?", c.strip()) for c in line.strip()[1:-1].split("|")):
                current.append(cells)
        elif current:
            tables.append(current)
            current = []
    if current:
        tables.append(current)
    return tables


def rst_tables(text):
    """Every rst simple table of ``text`` (``===`` rules): a list of tables, each a list of rows (the header first),
    the cells split at the columns of the rule."""
    lines = text.splitlines()
    tables, i = [], 0
    while i < len(lines):
        if re.fullmatch(r"=+( +=+)+", lines[i].strip()):
            spans = [m.span() for m in re.finditer(r"=+", lines[i])]
            rows, i = [], i + 1
            rules = 1
            while i < len(lines) and rules < 3:
                if re.fullmatch(r"=+( +=+)+", lines[i].strip()):
                    rules += 1
                elif lines[i].strip():
                    line = lines[i].ljust(spans[-1][1])
                    starts = [s for s, _ in spans] + [len(line) + 1]
                    rows.append([line[starts[k] : starts[k + 1]].strip() for k in range(len(spans))])
                i += 1
            tables.append(rows)
        else:
            i += 1
    return tables


def compare_tables(found, expected, where):
    """Assert that the tables ``found`` are ``expected``, naming the first differing cell."""
    assert len(found) == len(expected), f"{where}: {len(found)} tables, expected {len(expected)}"
    for t, (table, want) in enumerate(zip(found, expected, strict=True)):
        assert len(table) == len(want), f"{where}, table {t + 1}: {len(table)} rows, expected {len(want)}"
        header = want[0]
        for r, (row, want_row) in enumerate(zip(table, want, strict=True)):
            assert len(row) == len(want_row), f"{where}, table {t + 1}, row {r}: {row}"
            for c, (cell, want_cell) in enumerate(zip(row, want_row, strict=True)):
                assert cell == want_cell, (
                    f"{where}, table {t + 1} ({header[0]}...), row {r} ({row[0]}), column {header[c]!r}: "
                    f"{cell!r} is not the data's {want_cell!r}"
                )
