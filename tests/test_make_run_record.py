"""The figures of `make run` quoted in the README and docs/guide/main_job.rst are the committed job results
(benchmarks/results/make_run/seed_<s>.json, the result.json of `sb3-safe run`, seed 0 with the reference and seeds
1 and 2 of P2BPO alone), and those results are the packaged quick run of the tuned entry."""

import json
import re
from pathlib import Path

import pytest

from sb3_safe.main_job.job import QUICK_SETTINGS

ROOT = Path(__file__).resolve().parents[1]
RECORDS = {s: json.loads((ROOT / "benchmarks" / "results" / "make_run" / f"seed_{s}.json").read_text()) for s in range(3)}
PAGES = [ROOT / "README.md", ROOT / "docs" / "guide" / "main_job.rst"]


def _block(text: str) -> str:
    return text.split("After 100,000 steps per run", 1)[1].split("\n\n", 1)[0]


def _line(block: str, mode: str, label: str) -> list[float]:
    part = block.split("deterministic policy")[0 if mode == "stochastic" else 1]
    line = next(line for line in part.splitlines() if line.strip().startswith(label + " ") or line.strip() == label)
    return [float(x) for x in re.findall(r"-?\d+\.\d", line)[:4]]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_printed_block_is_the_seed_0_record(page):
    text = page.read_text()
    block = _block(text)
    record = RECORDS[0]
    assert f"({record['wall_seconds']:.0f} s)" in block.splitlines()[0]
    for algo, run in record["runs"].items():
        result = run["result"]
        label = run["label"]
        for mode in ("stochastic", "deterministic"):
            expected = [result[f"return_{mode}"], result[f"return_{mode}_std"], result[f"cost_{mode}"]]
            expected.append(result[f"cost_{mode}_std"])
            assert _line(block, mode, label) == [round(v, 1) for v in expected], (page.name, algo, mode)
        assert (f"within the limit {result['cost_limit']:.0f}" in block) == result["satisfied"] or algo != "p2bpo"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_other_seeds_sentence_is_their_records(page):
    text = " ".join(page.read_text().split())
    results = [RECORDS[s]["runs"]["p2bpo"]["result"] for s in (1, 2)]
    sentence = (
        f"With seeds 1 and 2 P2BPO ends at return {results[0]['return_stochastic']:.0f} and "
        f"{results[1]['return_stochastic']:.0f}, cost {results[0]['cost_stochastic']:.1f} and "
        f"{results[1]['cost_stochastic']:.1f}"
    )
    assert sentence in text
    assert all(r["satisfied"] for r in results)


def test_records_are_the_quick_run_of_the_tuned_entry():
    from sb3_safe.config.files import load_hyperparams

    for seed, record in RECORDS.items():
        assert record["env"] == "SafeBallCircle-v1" and record["seed"] == seed
        for algo, run in record["runs"].items():
            assert run["changed"] == QUICK_SETTINGS["SafeBallCircle-v1"], (seed, algo)
            entry, _ = load_hyperparams(algo, "SafeBallCircle-v1")
            assert run["result"]["cost_limit"] == entry["cost_limit"]
            assert run["result"]["n_timesteps"] == QUICK_SETTINGS["SafeBallCircle-v1"]["n_timesteps"]
    assert set(RECORDS[0]["runs"]) == {"p2bpo", "unconstrained_ppo"}


def test_fresh_clone_time_is_the_record():
    record = json.loads((ROOT / "benchmarks" / "results" / "make_run" / "fresh_clone.json").read_text())
    minutes, seconds = divmod(round(record["total_seconds"]), 60)
    text = " ".join((ROOT / "README.md").read_text().split())
    assert f"{minutes} min {seconds} s, of which {record['job_seconds']:.0f} s for the job" in text
