"""The documented install is enough for every shipped task: a fresh venv with only torch, sb3-safe and its
``[bullet]`` extra (no test, zoo or docs extras, nothing borrowed from this venv) makes every registered id (the
robotics ids, which need the ``robotics`` extra, fail with an error naming it), runs
the quickstart's ``CostWrapper`` on Hopper-v5, and has the ``sb3-safe`` command.

It runs pip for real for sb3-safe and everything it declares. torch alone, with its own dependencies, is borrowed
from this venv (a folder of links to exactly those distributions, on the new venv's path): the Makefile installs
torch separately anyway (``TORCH_SPEC``), and unpacking its wheel again would take minutes. So a dependency that
sb3-safe uses but does not declare (imageio, issue 22.1) is missing here as on a fresh machine. ``-m "not install"``
deselects the test.
"""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _torch_version() -> str:
    from importlib import metadata

    return metadata.version("torch").split("+")[0]


CHECK = """
import gymnasium as gym
import numpy as np
import sb3_safe
from sb3_safe.tasks.registration import all_tasks
from sb3_safe.wrappers import CostWrapper

made, need_extra = [], []
for task in all_tasks():
    if task.entry_point.startswith("sb3_safe.tasks.robotics."):  # extra `robotics`: a clear error naming it
        try:
            gym.make(task.id)
        except gym.error.DependencyNotInstalled as error:
            assert "sb3-safe[robotics]" in str(error), error
            need_extra.append(task.id)
            continue
        raise AssertionError(f"{task.id} was made without gymnasium-robotics")
    env = gym.make(task.id)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.close()
    made.append(task.id)
env = CostWrapper(gym.make("Hopper-v5"), lambda obs, action, next_obs, info: abs(info["x_velocity"]))
env.reset(seed=0)
_, _, _, _, info = env.step(env.action_space.sample())
assert np.isfinite(info["cost"])
for name in ("pytest", "rl_zoo3", "sphinx"):  # the base install only
    try:
        __import__(name)
    except ImportError:
        continue
    raise AssertionError(f"{name} is importable: the venv is not a base install")
assert need_extra, "no robotics id registered"
print("made", len(made), "ids:", " ".join(made), "; refused naming the robotics extra:", len(need_extra))
"""


def _borrow_torch(folder: Path) -> None:
    """Link torch and the distributions it requires (recursively), and nothing else, from this venv into ``folder``."""
    from importlib import metadata

    from packaging.requirements import Requirement

    todo, seen = ["torch"], set()
    while todo:
        name = todo.pop()
        dist = metadata.distribution(name)
        key = dist.metadata["Name"].lower().replace("_", "-")
        if key in seen:
            continue
        seen.add(key)
        for requirement in map(Requirement, dist.requires or []):
            if requirement.marker is None or requirement.marker.evaluate({"extra": ""}):
                todo.append(requirement.name)
        for top in {Path(str(file)).parts[0] for file in dist.files or []}:
            source = Path(str(dist.locate_file(top)))
            if top not in ("..", "__pycache__") and source.exists() and not (folder / top).exists():
                (folder / top).symlink_to(source)


def _run(command: list[str], timeout: float, **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, **kwargs)
    assert result.returncode == 0, f"{' '.join(map(str, command))}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result


@pytest.mark.slow
@pytest.mark.install
def test_base_install_with_bullet_makes_every_registered_id(tmp_path):
    start = time.time()
    source = tmp_path / "src"  # a copy: the install builds in it, the work tree gets no build/ or egg-info
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, source / name)
    shutil.copytree(REPO / "sb3_safe", source / "sb3_safe", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], timeout=300)
    python = str(venv / "bin" / "python")
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "VIRTUAL_ENV")}
    pip = [python, "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    borrowed = tmp_path / "torch_only"
    borrowed.mkdir()
    _borrow_torch(borrowed)
    purelib = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], timeout=60).stdout.strip()
    (Path(purelib) / "borrowed_torch.pth").write_text(f"{borrowed}\n")
    _run([python, "-c", f"import torch; assert torch.__version__.startswith('{_torch_version()}')"], timeout=300, env=env)
    _run([*pip, f"{source}[bullet]"], timeout=900, env=env)
    installed = time.time() - start
    run_dir = tmp_path / "run"  # not the repository: `import sb3_safe` must find the installed package
    run_dir.mkdir()
    env.update(OMP_NUM_THREADS="1")
    where = _run([python, "-c", "import sb3_safe; print(sb3_safe.__file__)"], timeout=300, cwd=run_dir, env=env)
    assert str(venv) in where.stdout, where.stdout
    result = _run([python, "-c", CHECK], timeout=600, cwd=run_dir, env=env)
    from sb3_safe.tasks.registration import all_tasks

    robotics = sum(task.entry_point.startswith("sb3_safe.tasks.robotics.") for task in all_tasks())
    assert f"made {len(all_tasks()) - robotics} ids" in result.stdout, result.stdout
    assert f"refused naming the robotics extra: {robotics}" in result.stdout, result.stdout
    version = _run([str(venv / "bin" / "sb3-safe"), "--version"], timeout=300, cwd=run_dir, env=env)
    assert (REPO / "sb3_safe" / "version.txt").read_text().strip() in version.stdout
    print(f"base install {installed:.0f} s, checks {time.time() - start - installed:.0f} s")
