"""The readings of the committed results are generated from the data (issue 28): the text between the markers in
``benchmarks/README.md``, ``README.md``, ``docs/tools/benchmark.rst`` and ``docs/marathon.rst`` is the rendering of
its template in ``benchmarks/readings/``, every measured number of a template is a placeholder, and its qualitative
claims are checked on the data at every rendering. No training."""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sb3_safe.benchmarking.readings import format_value, generated_text, prose_numbers, render
from tests.tables import compare_tables, markdown_tables, rst_tables

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("readings_script", ROOT / "benchmarks" / "readings.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


READINGS = _script()


def test_every_template_has_a_target():
    assert sorted(p.name for p in READINGS.TEMPLATES.iterdir()) == sorted(READINGS.TARGETS)


@pytest.mark.parametrize("template", sorted(READINGS.TARGETS))
def test_committed_text_is_the_rendering(template):
    """Edit the template and run ``python benchmarks/readings.py``; a number changed by hand in the target fails."""
    target = READINGS.TARGETS[template]
    assert generated_text(target, template) == READINGS.rendered(template).strip("\n"), (
        f"{target.relative_to(ROOT)} is not the rendering of benchmarks/readings/{template}: run python benchmarks/readings.py"
    )


@pytest.mark.parametrize("template", sorted(READINGS.TARGETS))
def test_prose_numbers_are_placeholders(template):
    """A number typed into a template's prose must be a setting listed in its ``literals`` line."""
    assert prose_numbers((READINGS.TEMPLATES / template).read_text()) == []


def test_template_language():
    assert format_value(0.12345, ".2f") == "0.12" and format_value(152220.3, "k") == "152k"
    assert format_value(10898.0, "k1") == "10.9k" and format_value([0.004, 1.72, 0.5], "r.2f") == "0.00–1.72"
    assert format_value([2.0, 2.0], "r.1f") == "2.0" and format_value("within", ".1f") == "within"
    assert render("a {{ x * 2 | .1f }} b {{ ', '.join(str(i) for i in y) }}", {"x": 1.5, "y": [1, 2]}) == "a 3.0 b 1, 2\n"
    with pytest.raises(ValueError, match="placeholder"):
        render("{{ missing }}", {})
    with pytest.raises(ValueError, match="contradicts the claim: seed 2 lowest"):  # the placeholder names itself
        render("{{ check(False, 'seed 2 lowest') }}", {"check": READINGS.check})
    template = "<!-- literals: 25 -->\nlimit 25, return 247.0 of SafePointGoal1-v0 (R1), `n_steps 30000`, {{ 3 }}.\n"
    assert prose_numbers(template) == ["247.0"]
    assert "literals" not in render(template, {})


def test_docs_tables_are_the_csv():
    """The rst tables of docs/marathon.rst and docs/tools/benchmark.rst, cell by cell, against the CSV files."""
    marathon = (ROOT / "docs" / "marathon.rst").read_text()
    expected = rst_tables(READINGS.marathon_rst_table("median") + "\n\n" + READINGS.marathon_rst_table("statistics"))
    expected += rst_tables(READINGS.marathon_rst_comparisons())
    compare_tables(rst_tables(marathon), expected, "docs/marathon.rst")
    table = pd.read_csv(READINGS.LEARNING / "table.csv")
    median_row = rst_tables(READINGS.marathon_rst_table("median"))[0][4]  # Distance, baseline
    medians = pd.read_csv(READINGS.MARATHON / "table.csv").set_index(["metric", "method"]).loc[("Distance", "baseline")]
    assert median_row[2] == f"{medians['Last_median']:,.0f} ({medians['Last_min']:,.0f}–{medians['Last_max']:,.0f})"
    docs = (ROOT / "docs" / "tools" / "benchmark.rst").read_text()
    found = rst_tables(docs)
    compare_tables(
        found,
        rst_tables(READINGS.learning_rst_table("BC") + "\n\n" + READINGS.learning_rst_table("PG")),
        "docs/tools/benchmark.rst",
    )
    for row in found[0][1:]:  # and the cells are table.csv's
        data = table[(table["env"] == "SafeBallCircle-v1") & (table["label"] == row[0])].iloc[0]
        assert row[1].startswith(f"{data['return_stochastic_mean']:,.1f} ± {data['return_stochastic_std']:,.1f} [")
        assert row[3] == data["verdict"]


def test_marathon_readme_tables_are_the_csv():
    """The marathon tables of benchmarks/README.md against their table.csv / comparisons.csv, cell by cell."""
    readme = (ROOT / "benchmarks" / "README.md").read_text()
    trpo = readme.split("## Marathon with TRPO", 1)[1].split("\n## ", 1)[0]
    compare_tables(markdown_tables(trpo), markdown_tables(READINGS.marathon_tables()), "benchmarks/README.md, TRPO marathon")
    table = pd.read_csv(READINGS.MARATHON / "table.csv")
    first = markdown_tables(trpo)[0]
    for row in first[1:]:
        data = table[(table["metric"] == row[0]) & (table["method"] == row[1])].iloc[0]
        d = 2 if row[0] == "Speed" else 0
        assert row[3] == f"{data['Last_median']:,.{d}f} ({data['Last_min']:,.{d}f}–{data['Last_max']:,.{d}f})"
    ppo = readme.split("## Marathon with PPO", 1)[1]
    csv = pd.read_csv(READINGS.MARATHON_PPO / "table.csv")
    rows = markdown_tables(ppo)[0][1:]
    assert len(rows) == len(csv)
    for row, (_, data) in zip(rows, csv.iterrows(), strict=True):
        assert row == [
            data["method"],
            data["rule"],
            f"{data['Speed']:.2f}",
            f"{data['Distance']:,.0f}",
            f"{data['Steps']:,.0f}",
        ]
    assert np.isfinite(csv[["Speed", "Distance", "Steps"]].to_numpy()).all()
