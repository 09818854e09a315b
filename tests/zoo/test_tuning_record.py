"""The tuning record in benchmarks/tuning/ and the tuned entries it produced agree.

The journals are the raw record; trials.csv and the README's table are regenerated from them by
benchmarks/tuning/summarize.py; the README names the chosen trials, and the packaged default set must hold
their values (the only change allowed: a minibatch rounded to divide the rollout).
"""

from __future__ import annotations

import ast
import csv
import importlib.util
import json
import re
from pathlib import Path

import pytest

from sb3_safe.config.files import load_hyperparams
from sb3_safe.zoo.hyperparams_opt import NET_ARCHS

optuna = pytest.importorskip("optuna")

TUNING = Path(__file__).resolve().parents[2] / "benchmarks" / "tuning"
PPO_LOOP = ("ppo_lag", "cppo_pid", "ipo", "p3o", "p2bpo", "focops", "unconstrained_ppo")
TRUST_REGION_LOOP = ("trpo_lag", "cpo", "pcpo")


def _summarize():
    spec = importlib.util.spec_from_file_location("tuning_summarize", TUNING / "summarize.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def _rows_from_journals() -> list[dict]:
    summarize = _summarize()
    return [row for journal in sorted((TUNING / "studies").glob("*.log")) for row in summarize.study_rows(journal)]


def _chosen(study: str) -> int:
    match = re.search(rf"`{study}` trial (\d+), the best score of its study", (TUNING / "README.md").read_text())
    assert match, f"benchmarks/tuning/README.md names no chosen trial of {study}"
    return int(match.group(1))


def test_trials_csv_and_readme_table_are_the_journals():
    summarize = _summarize()
    rows = _rows_from_journals()
    assert rows, "no trials in benchmarks/tuning/studies/"
    with (TUNING / "trials.csv").open() as handle:
        stored = list(csv.DictReader(handle))
    assert len(stored) == len(rows)
    for row, saved in zip(rows, stored, strict=True):
        assert {k: str("" if v is None else v) for k, v in row.items()} == saved
    readme = TUNING / "README.md"
    assert summarize.render_readme(rows, readme) == readme.read_text(), "run python benchmarks/tuning/summarize.py"


def test_readme_counts_match_the_journals():
    rows = _rows_from_journals()
    text = " ".join((TUNING / "README.md").read_text().split())
    counts = {study: sum(row["study"] == study for row in rows) for study in ("ppo_lag_circle", "trpo_lag_circle")}
    planned = {}
    for study in counts:
        storage = optuna.storages.JournalStorage(
            optuna.storages.journal.JournalFileBackend(str(TUNING / "studies" / f"{study}.log"))
        )
        command = optuna.load_study(study_name=study, storage=storage).user_attrs["command"]
        planned[study] = int(re.search(r"--max-total-trials (\d+)", command).group(1))
    expected = (
        f"{counts['ppo_lag_circle']} of {planned['ppo_lag_circle']} planned PPO trials and "
        f"{counts['trpo_lag_circle']} of {planned['trpo_lag_circle']} trust-region trials"
    )
    assert expected in text
    for study in counts:  # "the last of each unfinished"
        last = [row for row in rows if row["study"] == study][-1]
        assert last["state"] == "RUNNING"
    assert all(row["seed"] == 100 + row["trial"] for row in rows), "trial k trains with seed 100 + k"


@pytest.mark.parametrize("study", ["ppo_lag_circle", "trpo_lag_circle"])
def test_chosen_trial_is_the_best_of_its_study(study):
    rows = [row for row in _rows_from_journals() if row["study"] == study and row["state"] == "COMPLETE"]
    best = max(rows, key=lambda row: row["score"])
    assert best["trial"] == _chosen(study)


def _trial_params(study: str) -> dict:
    rows = [row for row in _rows_from_journals() if row["study"] == study]
    return ast.literal_eval(next(row for row in rows if row["trial"] == _chosen(study))["params"])


@pytest.mark.parametrize(("study", "algos"), [("ppo_lag_circle", PPO_LOOP), ("trpo_lag_circle", TRUST_REGION_LOOP)])
def test_shipped_circle_entries_are_the_chosen_trial(study, algos):
    params = _trial_params(study)
    for algo in algos:
        for env_id in ("SafeBallCircle-v1", "SafeCarCircle-v1"):
            entry, _ = load_hyperparams(algo, env_id)
            for key in ("n_steps", "gae_lambda", "target_kl", "n_epochs", "n_critic_updates"):
                if key in params:
                    assert entry[key] == params[key], (algo, env_id, key)
            assert entry["learning_rate"] == pytest.approx(params["learning_rate"], rel=0.02), (algo, env_id)
            rollout = entry["n_steps"] * entry["n_envs"]
            assert rollout % entry["batch_size"] == 0, "the shipped minibatch divides the rollout"
            assert -(-rollout // entry["batch_size"]) == -(-rollout // params["batch_size"]), "same minibatches"
            assert str(NET_ARCHS[params["net_arch"]]).replace(" ", "") in entry["policy_kwargs"].replace(" ", "")
            assert entry["cost_limit"] == 10.0
    if study == "trpo_lag_circle":  # PPOLag's multiplier is the penalty study's (the test below)
        assert load_hyperparams("trpo_lag", "SafeBallCircle-v1")[0]["multiplier_lr"] == pytest.approx(
            params["multiplier_lr"], rel=0.01
        )


def test_shipped_ppo_lag_multiplier_is_the_penalty_studys_choice():
    """PPOLag's Circle penalty rule is the one the latest penalty study names as chosen (benchmarks/tuning/README.md,
    "The cost advantages' scale and the bound on J_c"; the first study's choice is named as it was), with that rule's
    settings in the study's suite, and the study's runs are those settings."""
    import yaml

    readme = (TUNING / "README.md").read_text()
    assert len(re.findall(r"PPOLag: the chosen rule is ", readme)) == 1, "one current PPOLag rule, the others as they were"
    match = re.search(r"PPOLag: the chosen rule is (\S+)\*\*", readme)
    assert match, "benchmarks/tuning/README.md names no chosen PPOLag rule"
    suite = yaml.safe_load((TUNING / "penalty_scale" / "ppo_lag_circle_cost_scale.yml").read_text())
    chosen = next(config for config in suite["configs"] if config["label"] == match.group(1))
    assert chosen["algo"] == "ppo_lag" and chosen["hyperparams"]
    for env_id in ("SafeBallCircle-v1", "SafeCarCircle-v1"):
        entry, _ = load_hyperparams("ppo_lag", env_id)
        for key, value in chosen["hyperparams"].items():
            assert entry[key] == value, (env_id, key)
        assert entry.get("multiplier_optimizer", "Adam") == chosen["hyperparams"].get("multiplier_optimizer", "Adam")
    results = TUNING / "penalty_scale" / "results" / "runs" / "SafeBallCircle-v1" / match.group(1)
    for run in sorted(results.glob("seed_*")):
        hyperparams = json.loads((run / "config.json").read_text())["hyperparams"]
        assert all(hyperparams[key] == value for key, value in chosen["hyperparams"].items()), run
