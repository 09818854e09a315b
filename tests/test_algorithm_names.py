"""The docs index and the package description name every algorithm sb3_safe exports (tests/algos.py derives the
list from ``sb3_safe.__all__``, so a new algorithm must be named in both before this passes)."""

import re
import tomllib
from pathlib import Path

import pytest

from tests.algos import ALGOS, EXPORTED_IDS, OFF_POLICY_ALGOS

ROOT = Path(__file__).resolve().parents[1]


def _names_in(text: str) -> set[str]:
    """The words of ``text`` as class names: hyphens dropped and "Lagrangian" shortened ("PPO-Lagrangian",
    "PPO-Lag" → PPOLag; "CPPO-PID" → CPPOPID), so that prose may spell an algorithm as its paper does."""
    return set(re.findall(r"\w+", text.replace("-", "").replace("Lagrangian", "Lag")))


def _index_intro() -> str:
    """The docs index's opening paragraph (before the first toctree), where the algorithms are listed."""
    return (ROOT / "docs" / "index.rst").read_text().split(".. toctree::")[0]


def _description() -> str:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["description"]


def test_the_list_is_every_exported_algorithm():
    assert len(ALGOS) >= 10 and {"UnconstrainedPPO", "CPO", "FOCOPS", "SACLag"} <= set(EXPORTED_IDS)
    assert len(OFF_POLICY_ALGOS) == 3


@pytest.mark.parametrize("source", [_index_intro, _description], ids=["docs/index.rst", "pyproject description"])
def test_every_algorithm_is_named(source):
    missing = sorted(set(EXPORTED_IDS) - _names_in(source()))
    assert not missing, f"{source.__doc__ or source.__name__} does not name {missing}"


def test_a_missing_name_is_found():
    """The check can fail: "PCPO" does not name CPO, and a dropped algorithm is reported."""
    assert "CPO" not in _names_in("PPO-Lag and PCPO")
    assert {"PPOLag", "TRPOLag", "CPPOPID"} <= _names_in("PPO-Lagrangian, TRPO-Lag and CPPO-PID")
