"""Issue 22.6: Ctrl-C keeps every model trained: the finished model is saved as soon as ``learn`` returns, and a run
interrupted in training saves the model it has (``error.txt`` says which); the ``started.json`` phase says when
training is over."""

import json

import pytest

from sb3_safe import PPOLag
from sb3_safe.sweep import run_one
from sb3_safe.sweep.runner import read_result
from tests.interrupt_helpers import RecordPhases


def _spec(tmp_path, callback):
    hyperparams = {
        "n_timesteps": 1024, "policy": "MlpPolicy", "n_steps": 256, "batch_size": 64, "n_epochs": 2,
        "policy_kwargs": "dict(net_arch=[16])", "callback": [callback],
    }  # fmt: skip
    return {"algo": "ppo_lag", "env": "SafeToySpeed-v0", "seed": 0, "hyperparams": hyperparams, "run_dir": str(tmp_path / "r")}


def test_a_run_interrupted_in_training_keeps_its_model(tmp_path):
    spec = _spec(tmp_path, {"tests.interrupt_helpers.InterruptAt": {"steps": 300}})
    with pytest.raises(KeyboardInterrupt):
        run_one(spec)
    run = tmp_path / "r"
    assert read_result(run) is None and not (run / "started.json").exists()
    model = PPOLag.load(run / "model.zip")
    assert model.num_timesteps == 300
    assert "model.zip is the model after 300 env steps (not evaluated)" in (run / "error.txt").read_text()
    assert not list(run.glob(".*.tmp"))  # the save went through a temporary file, nothing of it is left


def test_the_model_is_saved_before_the_evaluation(tmp_path, monkeypatch):
    """Ctrl-C during the evaluation (after training) finds model.zip already written; error.txt says it is the trained
    model."""
    import sb3_safe.sweep.runner as runner

    def interrupted_evaluation(*args, **kwargs):
        assert (tmp_path / "r" / "model.zip").is_file()
        assert json.loads((tmp_path / "r" / "started.json").read_text())["phase"] == "evaluating"
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "evaluate_run", interrupted_evaluation)  # run_one calls it by this module's name
    with pytest.raises(KeyboardInterrupt):
        run_one(_spec(tmp_path, {"tests.interrupt_helpers.RecordPhases": {}}))
    assert PPOLag.load(tmp_path / "r" / "model.zip").num_timesteps == 1024
    assert "model.zip is the trained model" in (tmp_path / "r" / "error.txt").read_text()
    assert RecordPhases.seen[-1] == "training"  # while learn() runs, the phase is training
