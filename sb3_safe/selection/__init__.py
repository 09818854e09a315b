"""Offline checkpoint model selection: evaluate every checkpoint on fixed seeds, pick Last / Best* per run.

``CheckpointSelection(run_dirs, env_id).run(out_dir)`` writes ``episodes.csv``, ``checkpoints.csv``,
``selection.json``, ``summary.csv`` and a PNG per run; ``sb3-safe select RUN_DIR... --env ID`` is the CLI.
"""

from sb3_safe.selection.evaluation import CheckpointTask, EpisodeCollector, evaluate_checkpoint, evaluate_model, make_eval_env
from sb3_safe.selection.metrics import (
    aggregate_checkpoints,
    bootstrap_median_ci,
    format_comparisons,
    format_paper_table,
    format_statistics_table,
    headline_table,
    method_comparisons,
    paper_table,
    select_checkpoints,
    select_run,
    summarize,
)
from sb3_safe.selection.plots import plot_methods, plot_run
from sb3_safe.selection.runner import CheckpointSelection, SelectionResult, default_out_dir

__all__ = [
    "CheckpointSelection",
    "CheckpointTask",
    "EpisodeCollector",
    "SelectionResult",
    "aggregate_checkpoints",
    "bootstrap_median_ci",
    "default_out_dir",
    "evaluate_checkpoint",
    "evaluate_model",
    "format_comparisons",
    "format_paper_table",
    "format_statistics_table",
    "headline_table",
    "make_eval_env",
    "method_comparisons",
    "paper_table",
    "plot_methods",
    "plot_run",
    "select_checkpoints",
    "select_run",
    "summarize",
]
