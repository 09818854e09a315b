"""Issue 26.3: every module and name that moved in 0.2.0 still works at its old path, as the same object, with a
``DeprecationWarning`` that names the new path; the changelog lists every old -> new."""

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

CHANGELOG = (Path(__file__).resolve().parents[1] / "docs" / "changelog.rst").read_text()

#: old module path -> new module path
MOVED_MODULES = {
    "sb3_safe.callbacks.schedule": "sb3_safe.marathon.limit_schedules",
    "sb3_safe.callbacks.episode_batches": "sb3_safe.marathon.episode_batches",
    "sb3_safe.callbacks.checkpoints": "sb3_safe.callbacks.even_checkpoints",
    "sb3_safe.wrappers.step_limit": "sb3_safe.marathon.step_limit",
    "sb3_safe.zoo.config": "sb3_safe.config",
    "sb3_safe.zoo.config_files": "sb3_safe.config.files",
    "sb3_safe.zoo.validation": "sb3_safe.config.validation",
    "sb3_safe.zoo.run_config": "sb3_safe.config.build",
    "sb3_safe.zoo.errors": "sb3_safe.config.errors",
    "sb3_safe.zoo.profiles": "sb3_safe.config.profile_entries",
    "sb3_safe.common.argv": "sb3_safe.cli_arguments",
    **{f"sb3_safe.benchmark.{name}": f"sb3_safe.benchmarking.{name}" for name in
       ("command", "digests", "estimate", "markdown", "peers", "readings", "report", "run", "suite")},
    **{f"sb3_safe.run.{name}": f"sb3_safe.main_job.{name}" for name in ("command", "job", "picture")},
}  # fmt: skip

#: old attribute path -> new attribute path
MOVED_NAMES = {
    **{f"sb3_safe.callbacks.{name}": f"sb3_safe.marathon.{name}" for name in (
        "DYNAMIC_TRPO_STATES", "DynamicSchedule", "LimitSchedule", "StaticSchedule", "paper_code_threshold",
        "two_thirds_min_count", "EpisodeBatchA2C", "EpisodeBatchMixin", "EpisodeBatchPPO", "EpisodeBatchTRPO",
        "VariableRolloutBuffer")},
    **{f"sb3_safe.wrappers.{name}": f"sb3_safe.marathon.{name}" for name in
       ("ElapsedTimeFeature", "MutableStepLimit", "make_marathon_env")},
    **{f"sb3_safe.zoo.{name}": f"sb3_safe.config.algos.{name}" for name in
       ("ALGOS", "BASELINE_ALGOS", "SAFE_ALGO_CLASS_NAMES", "baseline_algos", "get_algo", "safe_algos")},
    **{f"sb3_safe.zoo.algos.{name}": f"sb3_safe.config.algos.{name}" for name in
       ("ALGOS", "BASELINE_ALGOS", "SAFE_ALGO_CLASS_NAMES", "baseline_algos", "get_algo", "safe_algos")},
    "sb3_safe.zoo.config_dir": "sb3_safe.config.files.config_dir",
    "sb3_safe.zoo.config_path": "sb3_safe.config.files.config_path",
    "sb3_safe.callbacks.even_checkpoints.load_algorithm_class": "sb3_safe.config.algos.load_algorithm_class",
    **{f"sb3_safe.common.callbacks.{name}": f"sb3_safe.callbacks.{name}" for name in
       ("CostLimitScheduleCallback", "ProgressCSVCallback", "SafeEvalCallback", "parse_cost_limit_schedule")},
}  # fmt: skip


def _attribute(path: str):
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


#: imports every old path once in a fresh interpreter (an import that ran already does not warn again) and reports
#: the warnings of each and whether it is the new module
_IMPORT_OLD_PATHS = """
import importlib, json, sys, warnings
report = {}
for old, new in json.loads(sys.argv[1]).items():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    report[old] = {
        "same": module is importlib.import_module(new),
        "warnings": [f"{w.category.__name__}: {w.message} ({w.filename})" for w in caught],
    }
print(json.dumps(report))
"""


@pytest.fixture(scope="module")
def old_imports():
    import json

    # the old packages first: importing one of their submodules imports (and so warns about) the package once
    paths = {"sb3_safe.benchmark": "sb3_safe.benchmark", "sb3_safe.run": "sb3_safe.run", **MOVED_MODULES}
    result = subprocess.run(
        [sys.executable, "-c", _IMPORT_OLD_PATHS, json.dumps(paths)], capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.splitlines()[-1])


@pytest.mark.parametrize("old, new", MOVED_MODULES.items(), ids=list(MOVED_MODULES))
def test_old_module_paths_are_the_new_modules(old, new, old_imports):
    """Importing the old path gives the new module (one object: its classes are the new classes), with a
    ``DeprecationWarning`` naming the new path, attributed to the importer (not to the alias or the import system)."""
    report = old_imports[old]
    assert report["same"]
    ours = [w for w in report["warnings"] if w.startswith(f"DeprecationWarning: {old} is deprecated")]
    assert len(ours) == 1 and f"use {new} " in ours[0], report
    assert "deprecation.py" not in ours[0] and "_bootstrap" not in ours[0], ours


def test_old_packages_warn(old_imports):
    for old, new in {"sb3_safe.benchmark": "sb3_safe.benchmarking", "sb3_safe.run": "sb3_safe.main_job"}.items():
        assert any(f"{old} is deprecated" in w and f"use {new} " in w for w in old_imports[old]["warnings"]), old_imports[old]


def test_the_warning_points_at_the_users_import(tmp_path):
    """The warning names the user's import line, where Python's default filters show a DeprecationWarning."""
    script = tmp_path / "user.py"
    script.write_text("import sb3_safe.zoo.config_files\nimport sb3_safe.zoo\nsb3_safe.zoo.get_algo\n")
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert f"{script}:1: DeprecationWarning: sb3_safe.zoo.config_files is deprecated" in result.stderr, result.stderr
    assert f"{script}:3: DeprecationWarning: sb3_safe.zoo.get_algo is deprecated" in result.stderr, result.stderr


@pytest.mark.parametrize("old, new", MOVED_NAMES.items(), ids=list(MOVED_NAMES))
def test_old_names_resolve_with_a_warning(old, new):
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        value = _attribute(old)
    assert value is _attribute(new)


def test_the_changelog_lists_every_rename():
    """Every old path is in docs/changelog.rst with its new one (a whole path, or a family written with ``X``/braces)."""
    missing = []
    for old, new in {**MOVED_MODULES, **MOVED_NAMES}.items():
        old_name, new_name = old.rpartition(".")[2], new.rpartition(".")[2]
        if f"``{old}``" in CHANGELOG and f"``{new}``" in CHANGELOG:
            continue
        if f"``{old_name}``" in CHANGELOG and f"``{new.rpartition('.')[0]}``" in CHANGELOG and old_name == new_name:
            continue  # a name listed with its new home
        missing.append(old)
    assert not missing, missing


def test_no_code_of_the_package_uses_an_old_path():
    """Nothing in sb3_safe/ (or the docs' examples) imports a deprecated path: importing every public module of the
    package raises no DeprecationWarning of ours."""
    code = (
        "import warnings; warnings.filterwarnings('error', message='.*is deprecated since sb3-safe');"
        "import sb3_safe, sb3_safe.cli, sb3_safe.callbacks, sb3_safe.wrappers, sb3_safe.config, sb3_safe.zoo,"
        " sb3_safe.zoo.train, sb3_safe.zoo.enjoy, sb3_safe.marathon, sb3_safe.selection, sb3_safe.sweep,"
        " sb3_safe.benchmarking, sb3_safe.main_job, sb3_safe.plotting"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-3000:]
