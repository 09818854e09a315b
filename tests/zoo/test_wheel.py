"""A wheel built by `pip wheel .` ships the zoo configs: installed in a fresh venv, `sb3-safe train` finds them."""

import importlib.util
import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

# find_spec, not importorskip: importing rl_zoo3 here would patch gymnasium's TimeLimit for every other test
if importlib.util.find_spec("rl_zoo3") is None:
    pytest.skip("rl-zoo3 is not installed (pip install -e '.[zoo]')", allow_module_level=True)

from tests.zoo.helpers import REPO


def _setuptools_builds_wheels() -> bool:
    from importlib import metadata

    try:
        version = tuple(int(part) for part in metadata.version("setuptools").split(".")[:2])
    except (metadata.PackageNotFoundError, ValueError):
        return False
    return version >= (70, 1)


@pytest.mark.slow
def test_wheel_ships_configs_and_trains(tmp_path):
    # build from a copy so the work tree gets no build/ or egg-info
    source = tmp_path / "src"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, source / name)
    shutil.copytree(REPO / "sb3_safe", source / "sb3_safe", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    pip = [sys.executable, "-m", "pip"]
    # offline and fast with this venv's setuptools when it can build wheels itself (>= 70.1 has bdist_wheel built in);
    # otherwise pip's isolated build fetches the build requirements of pyproject.toml
    isolation = [] if _setuptools_builds_wheels() else ["--use-pep517"]
    no_isolation = ["--no-build-isolation"] if not isolation else []
    build = subprocess.run(
        [*pip, "wheel", str(source), "--no-deps", *no_isolation, *isolation, "-w", str(tmp_path / "dist"), "-q"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    (wheel,) = (tmp_path / "dist").glob("sb3_safe-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for algo in ("p2bpo", "ppo_lag", "cppo_pid", "ipo", "p3o", "ppo", "trpo"):
        assert f"sb3_safe/zoo_configs/{algo}.yml" in names

    # a fresh venv holding only the wheel; its dependencies are borrowed from this venv (offline, fast) through a .pth
    # file written *after* the install, so pip never sees the editable sb3-safe of this venv
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    install = subprocess.run(
        [*pip, "--python", str(python), "install", "--no-deps", "--no-index", str(wheel), "-q"],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert install.returncode == 0, install.stdout + install.stderr
    new_site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    (new_site / "borrowed_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    where = subprocess.run(
        [str(python), "-c", "import sb3_safe; print(sb3_safe.__file__)"],
        cwd=run_dir,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert where.returncode == 0 and where.stdout.strip().startswith(str(new_site)), where.stdout + where.stderr
    train = subprocess.run(
        [
            str(venv / "bin" / "sb3-safe"),
            "train",
            "--algo",
            "ppo_lag",
            "--env",
            "SafeToySpeed-v0",
            "-n",
            "1000",
            "--eval-freq",
            "-1",
            "--seed",
            "0",
            "-f",
            "logs",
        ],
        cwd=run_dir,
        capture_output=True,
        text=True,
        timeout=180,
        env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"},
    )
    assert train.returncode == 0, train.stdout[-3000:] + train.stderr[-3000:]
    assert f"Loading hyperparameters from: {new_site}/sb3_safe/zoo_configs/ppo_lag.yml" in train.stdout
    assert (run_dir / "logs" / "ppo_lag" / "SafeToySpeed-v0_1" / "SafeToySpeed-v0.zip").is_file()
