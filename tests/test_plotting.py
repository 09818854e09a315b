"""Learning-curve PNGs: one per env, mean ± std over seeds, cost limit drawn; from sweep and zoo run folders."""

import json

import numpy as np
import pandas as pd
import pytest
from matplotlib import image

from sb3_safe.plotting import find_run_dirs, load_run, plot_learning_curves


def _fake_run(folder, algo, env, seed, cost_limit=25.0, limits=None, zoo=False):
    folder.mkdir(parents=True)
    steps = np.arange(1, 21) * 1000
    rng = np.random.default_rng(seed)
    frame = pd.DataFrame(
        {
            "time/total_timesteps": steps,
            "rollout/ep_rew_mean": steps / 1000 + rng.normal(size=20),
            "rollout/ep_cost_mean": 60 - steps / 500 + rng.normal(size=20),
            "train/cost_limit": limits if limits is not None else np.full(20, cost_limit),
        }
    )
    # an evaluation row as SafeEvalCallback writes it (no rollout values): must be skipped
    frame = pd.concat([frame, pd.DataFrame({"time/total_timesteps": [5000], "eval/mean_reward": [1.0]})])
    frame.to_csv(folder / "progress.csv", index=False)
    if zoo:
        (folder / env).mkdir()
        (folder / env / "args.yml").write_text(f"algo: {algo}\nenv: {env}\nseed: {seed}\n")
    else:
        (folder / "config.json").write_text(json.dumps({"algo": algo, "env": env, "seed": seed, "override": None}))
    return folder


def _red_pixels(png):
    pixels = image.imread(png)[..., :3]
    return int(np.sum((pixels[..., 0] > 0.9) & (pixels[..., 1] < 0.15) & (pixels[..., 2] < 0.15)))


def test_plot_sweep_folder(tmp_path):
    for algo in ("ppo_lag", "p2bpo"):
        for seed in range(3):
            _fake_run(tmp_path / "sweep" / algo / "EnvA-v0" / f"seed_{seed}", algo, "EnvA-v0", seed)
    _fake_run(tmp_path / "sweep" / "ppo_lag" / "EnvB-v0" / "seed_0", "ppo_lag", "EnvB-v0", 0)
    assert len(find_run_dirs([tmp_path / "sweep"])) == 7
    pngs = plot_learning_curves([tmp_path / "sweep"], tmp_path / "plots")
    assert sorted(p.name for p in pngs) == ["EnvA-v0.png", "EnvB-v0.png"]
    pixels = image.imread(pngs[0])
    assert pixels.shape[:2] == (480, 1100)  # 11 x 4.8 inches at 100 dpi (the legend below the panels)
    assert _red_pixels(pngs[0]) > 100  # the dashed red cost-limit line


def test_cost_limit_line_is_drawn_only_when_known(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    pd.DataFrame({"time/total_timesteps": [1000, 2000], "rollout/ep_rew_mean": [1.0, 2.0]}).to_csv(
        run / "progress.csv", index=False
    )
    (run / "config.json").write_text(json.dumps({"algo": "ppo", "env": "EnvC-v0", "seed": 0}))
    (png,) = plot_learning_curves([run], tmp_path / "no_limit")
    assert _red_pixels(png) == 0
    (png,) = plot_learning_curves([run], tmp_path / "with_limit", cost_limit=1.5)
    assert _red_pixels(png) > 100


def test_zoo_layout_and_changing_limit(tmp_path):
    limits = np.linspace(50, 10, 20)
    run = _fake_run(tmp_path / "logs" / "ppo_lag" / "EnvA-v0_1", "ppo_lag", "EnvA-v0", 4, limits=limits, zoo=True)
    curve = load_run(run)
    assert (curve.algo, curve.env, curve.seed) == ("ppo_lag", "EnvA-v0", 4)
    assert len(curve.steps) == 20 and curve.limits == pytest.approx(limits)
    (png,) = plot_learning_curves([run], tmp_path / "plots")
    assert _red_pixels(png) > 100


def test_missing_folders_are_reported(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        plot_learning_curves([tmp_path / "nope"], tmp_path)
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match=r"no progress\.csv"):
        plot_learning_curves([tmp_path / "empty"], tmp_path)


def test_plot_cli(tmp_path, capsys):
    from sb3_safe.cli import main

    _fake_run(tmp_path / "run", "ppo_lag", "EnvA-v0", 0)
    assert main(["plot", str(tmp_path / "run"), "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "EnvA-v0.png").stat().st_size > 10_000
    assert main(["plot", str(tmp_path / "missing")]) == 1
    assert "does not exist" in capsys.readouterr().err and not (tmp_path / "plots").exists()


def test_plot_cli_writes_into_the_run(tmp_path, monkeypatch):
    """Issue 22.12: without --out the PNGs go into the run folder (several: their common parent), not ./plots."""
    from sb3_safe.cli import main

    monkeypatch.chdir(tmp_path)
    _fake_run(tmp_path / "sweep" / "a", "ppo_lag", "EnvA-v0", 0)
    _fake_run(tmp_path / "sweep" / "b", "ppo_lag", "EnvA-v0", 1)
    assert main(["plot", "sweep/a"]) == 0
    assert (tmp_path / "sweep" / "a" / "plots" / "EnvA-v0.png").is_file()
    assert main(["plot", "sweep/a", "sweep/b"]) == 0
    assert (tmp_path / "sweep" / "plots" / "EnvA-v0.png").is_file() and not (tmp_path / "plots").exists()


def test_cost_weight_panel_when_the_runs_logged_it(tmp_path):
    """Runs that log ``train/cost_weight`` get a third panel with its mean over seeds; the values are the log's."""
    for seed in range(2):
        folder = _fake_run(tmp_path / "sweep" / "ppo_lag" / "EnvA-v0" / f"seed_{seed}", "ppo_lag", "EnvA-v0", seed)
        progress = pd.read_csv(folder / "progress.csv")
        progress.loc[progress["rollout/ep_rew_mean"].notna(), "train/cost_weight"] = np.linspace(0, 2 + seed, 20)
        progress.to_csv(folder / "progress.csv", index=False)
    run = load_run(tmp_path / "sweep" / "ppo_lag" / "EnvA-v0" / "seed_1")
    assert run.weights is not None and run.weights[-1] == pytest.approx(3.0) and len(run.weight_steps) == 20
    (png,) = plot_learning_curves([tmp_path / "sweep"], tmp_path / "plots")
    assert image.imread(png).shape[:2] == (480, 1650)  # three panels, 16.5 x 4.8 inches
    assert load_run(tmp_path / "sweep" / "ppo_lag" / "EnvA-v0" / "seed_0").weights is not None
    # without the column: the two-panel figure
    plain = _fake_run(tmp_path / "plain", "ppo", "EnvB-v0", 0)
    assert load_run(plain).weights is None
    (png,) = plot_learning_curves([plain], tmp_path / "plain_plots")
    assert image.imread(png).shape[:2] == (480, 1100)


def test_cost_curve_from_the_episode_log_when_progress_has_none(tmp_path):
    """SB3's SAC logs no ``rollout/ep_cost_mean``; its run's episodes.csv has every episode's cost: the curve is the
    mean of the last 100 episodes that ended by each logged step, NaN before the first one."""
    folder = _fake_run(tmp_path / "sac", "sac", "EnvA-v0", 0)
    progress = pd.read_csv(folder / "progress.csv").drop(columns=["rollout/ep_cost_mean"])
    progress.to_csv(folder / "progress.csv", index=False)
    ends = np.arange(1, 301) * 60  # 300 episodes of 60 steps; cost = the episode's index
    pd.DataFrame({"timesteps": ends, "return": 0.0, "length": 60, "cost": np.arange(300.0)}).to_csv(
        folder / "episodes.csv", index=False
    )
    run = load_run(folder)
    by_step = dict(zip(run.steps, run.costs, strict=True))
    assert by_step[1000] == pytest.approx(np.arange(16.0).mean())  # 16 episodes ended by step 1000
    assert by_step[20000] == pytest.approx(249.5)  # all 300 ended: the last 100 (200..299)
    from sb3_safe.plotting import _episode_cost_means

    early = _episode_cost_means(folder / "episodes.csv", np.array([30.0, 60.0, 6000.0]))
    assert np.isnan(early[0]) and early[1] == 0.0 and early[2] == pytest.approx(np.arange(100.0).mean())
    (png,) = plot_learning_curves([folder], tmp_path / "plots")
    assert _red_pixels(png) > 0  # it plots, with the limit line
