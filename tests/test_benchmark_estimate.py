"""Issue 22.7 and 22.12: a benchmark's size and time before it runs (``--dry-run``), and the progress of the runs while
they run (``sb3-safe benchmark`` and ``sb3-safe run``)."""

import json
import math
import time

from rich.console import Console

from sb3_safe.benchmarking import BenchmarkSuite
from sb3_safe.benchmarking.estimate import describe, estimate, probe_hyperparams, total_seconds
from sb3_safe.cli import main
from sb3_safe.sweep.progress import RunProgress, format_duration, run_budget

TOY_SUITE = {
    "envs": ["SafeToySpeed-v0", "SafeToySpeedDiscrete-v0"],
    "seeds": 2,
    "n_timesteps": 3000,
    "eval_episodes": 2,
    "reference": None,
    "configs": [{"label": "PPOLag", "algo": "ppo_lag"}, {"label": "P2BPO", "algo": "p2bpo"}],
}


def _finish(spec, steps_per_second):
    run_dir = spec["run_dir"]
    import os

    os.makedirs(run_dir, exist_ok=True)
    with open(f"{run_dir}/result.json", "w") as handle:
        json.dump({"n_timesteps": run_budget(spec), "steps_per_second": steps_per_second}, handle)


def test_estimate_from_finished_runs_and_probes(tmp_path):
    suite = BenchmarkSuite.from_dict(TOY_SUITE, "toy")
    specs = suite.runs(tmp_path, 3000)
    assert len(specs) == 8 and all(run_budget(s) == 3000 for s in specs)  # 3 rollouts of 4 x 250
    _finish(specs[0], 1500.0)  # PPOLag on SafeToySpeed-v0, seed 0
    pairs = estimate(specs, probe=False)
    by_pair = {(p.label, p.env): p for p in pairs}
    measured = by_pair[("PPOLag", "SafeToySpeed-v0")]
    assert measured.rate == 1500.0 and measured.source.startswith("measured") and measured.remaining_runs == 1
    assert math.isnan(by_pair[("P2BPO", "SafeToySpeed-v0")].rate)
    # one probe per env for the first configuration and per configuration on the first env; the fourth pair is scaled
    pairs = estimate(specs)
    by_pair = {(p.label, p.env): p for p in pairs}
    assert by_pair[("PPOLag", "SafeToySpeed-v0")].rate == 1500.0
    assert by_pair[("P2BPO", "SafeToySpeed-v0")].source == "probe"
    assert by_pair[("PPOLag", "SafeToySpeedDiscrete-v0")].source == "probe"
    assert by_pair[("P2BPO", "SafeToySpeedDiscrete-v0")].source.startswith("scaled")
    assert all(p.rate > 0 for p in pairs)
    lines = describe(pairs, workers=2)
    assert lines[0].startswith("estimate: 8 runs (1 finished), 24,000 env steps in all; the 7 runs to go take about")
    expected = sum(p.remaining_runs * 3000 / p.rate for p in pairs) / 2
    assert total_seconds(pairs, 2) == expected and format_duration(expected) in lines[0]


def test_probe_cuts_the_rollout_and_keeps_the_minibatch_counts():
    hp = {"n_timesteps": 15_000_000, "n_envs": 10, "n_steps": 3000, "critic_batch_size": 1875, "batch_size": 64}
    cut = probe_hyperparams(hp, 2048)
    assert cut["n_steps"] == 205 and cut["n_timesteps"] == 2050
    assert cut["critic_batch_size"] == round(1875 * 2050 / 30000) and cut["critic_batch_size"] * 16 <= 2050 + 16


def test_dry_run_prints_the_estimate(tmp_path, capsys):
    suite_file = tmp_path / "toy.yml"
    suite_file.write_text(json.dumps({**TOY_SUITE, "envs": ["SafeToySpeed-v0"], "configs": TOY_SUITE["configs"][:1]}))
    assert main(["benchmark", str(suite_file), "--dry-run", "--out", str(tmp_path / "B")]) == 0
    output = capsys.readouterr().out
    assert "2 runs (1 configurations x 1 envs x 2 seeds), up to 3,000 env steps each, 6,000 in all" in output
    assert "estimate: 2 runs, 6,000 env steps in all; the 2 runs to go take about" in output
    assert "PPOLag on SafeToySpeed-v0" in output and "env steps/s (probe)" in output


def _runs(tmp_path, states):
    specs = []
    for index, (state, steps) in enumerate(states):
        run_dir = tmp_path / f"run{index}"
        run_dir.mkdir()
        spec = {"run_dir": str(run_dir), "env": "E", "label": f"L{index}", "seed": 0,
                "hyperparams": {"n_timesteps": 100_000, "n_steps": 400, "n_envs": 10}}  # fmt: skip
        if state == "done":
            _finish(spec, 1000.0)
        elif state != "pending":
            (run_dir / "started.json").write_text(json.dumps({"num_timesteps": steps, "phase": state}))
        specs.append(spec)
    return specs


def test_progress_bars_fit_80_columns_and_show_the_phase(tmp_path):
    """Issue 22.12: ``sb3-safe run``'s bars show the whole total (``100,000/100,000``, not cut) and the phase."""
    specs = _runs(tmp_path, [("evaluating", 100_000), ("training", 52_000)])
    console = Console(width=80, record=True, force_terminal=False)
    with RunProgress(specs, labels=["P2BPO", "UnconstrainedPPO (reference)"], every_run=True, console=console, poll=0.05):
        time.sleep(0.2)
    lines = [line for line in console.export_text().splitlines() if line.strip()]
    assert any(line.startswith("P2BPO") and "100,000/100,000" in line and line.endswith("evaluating") for line in lines)
    assert any("UnconstrainedPPO (reference)" in line and " 52,000/100,000" in line and "training" in line for line in lines)
    assert max(len(line.rstrip()) for line in lines) <= 80


def test_benchmark_progress_summary_and_log_lines(tmp_path):
    specs = _runs(tmp_path, [("done", 0), ("training", 30_000), ("pending", 0), ("pending", 0)])
    console = Console(width=100, record=True, force_terminal=False)
    with RunProgress(specs, console=console, poll=0.05, log_every=0.1) as bars:
        assert bars.summary().startswith("1/4 runs finished, 130,000/400,000 env steps (32 %), about unknown left")
        (tmp_path / "run1" / "started.json").write_text(json.dumps({"num_timesteps": 60_000, "phase": "training"}))
        time.sleep(0.4)
        assert "about" in bars.summary() and "unknown" not in bars.summary()  # a rate now: 30 000 steps this session
    text = console.export_text()
    assert "progress: 1/4 runs finished" in text  # the line a log file gets (the console is no terminal)
    assert "all runs" in text and "L1" in text and "L2" not in text  # bars for the runs in flight only


def test_the_documented_sizes_of_the_paper_suite():
    """The README and docs/tools/benchmark.rst size `benchmark paper --timesteps 300000 --seeds 2`: 140 runs, 42M steps."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    suite = BenchmarkSuite.load("paper")
    assert (len(suite.configs), len(suite.envs), len(suite.seeds)) == (10, 7, 3)
    suite.seeds = [0, 1]
    specs = suite.runs("/tmp/unused", 300_000)
    assert len(specs) == 140 and sum(run_budget(s) for s in specs) == 42_000_000
    assert "140 runs, 42M env steps" in (root / "README.md").read_text()
    docs = " ".join((root / "docs" / "tools" / "benchmark.rst").read_text().split())
    assert "10 × 7 × 3 = 210 runs" in docs and "140 runs of 300 000 steps, 42 M env steps" in docs
    assert "ten configurations" in docs


def test_off_policy_probe_times_its_own_update_cycles(monkeypatch):
    """An off-policy config has no rollout to cut: the probe keeps its train_freq and gradient_steps, warms up one
    cycle and times k and 3k cycles (it once set ``n_steps``, which SACLag refuses)."""
    from sb3_safe.benchmarking import estimate as estimate_module
    from sb3_safe.benchmarking.estimate import off_policy_cycle_steps, off_policy_probe_hyperparams, probe_rate

    hp = {"n_timesteps": 300_000, "n_envs": 2, "train_freq": 200, "gradient_steps": 80, "learning_starts": 400}
    assert off_policy_cycle_steps(hp) == 400
    assert off_policy_cycle_steps({**hp, "train_freq": [3, "step"]}) == 6
    cut = off_policy_probe_hyperparams(hp, 2)
    assert cut["learning_starts"] == 400 and cut["n_timesteps"] == 1200 and cut["gradient_steps"] == 80
    her = off_policy_probe_hyperparams({**hp, "learning_starts": 1500, "replay_buffer_class": "HerReplayBuffer"}, 2)
    assert her["learning_starts"] == 1500 and her["n_timesteps"] == 2300  # HER samples finished episodes only
    monkeypatch.setattr(estimate_module, "PROBE_SMALL", 128)  # k = 1 cycle of 128 steps: a quick probe
    spec = {"algo": "sac_lag", "env": "SafeToySpeed-v0", "label": "SACLag"}
    spec["hyperparams"] = {"n_timesteps": 5000, "policy": "MlpPolicy", "train_freq": 128, "gradient_steps": 1}
    spec["hyperparams"].update(batch_size=32, policy_kwargs="dict(net_arch=[16])")
    cheap = probe_rate(spec)
    spec["hyperparams"]["gradient_steps"] = 32
    assert 0 < probe_rate(spec) < cheap  # 32 times the gradient steps per cycle: clearly slower
