"""Issue 26.7: what importing sb3_safe does to the process besides defining names: the forkserver preload is
added to (never replaced), can be turned off, and is documented where users read first."""

import os
import subprocess
import sys
from pathlib import Path

import sb3_safe

ROOT = Path(__file__).resolve().parents[1]

_SHOW_PRELOAD = """
import multiprocessing, multiprocessing.forkserver
multiprocessing.set_forkserver_preload(["__main__", "json"])  # the program's own list, set before sb3_safe
import sb3_safe
print(multiprocessing.forkserver._forkserver._preload_modules)
"""


def _preload(**env: str) -> str:
    result = subprocess.run(
        [sys.executable, "-c", _SHOW_PRELOAD], capture_output=True, text=True, env={**os.environ, **env}, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout.strip().splitlines()[-1]


def test_import_adds_sb3_safe_to_the_forkserver_preload_and_keeps_the_programs_modules():
    assert _preload() == "['__main__', 'json', 'sb3_safe']"


def test_the_preload_can_be_turned_off():
    assert _preload(SB3_SAFE_FORKSERVER_PRELOAD="0") == "['__main__', 'json']"


def test_the_preload_is_documented_where_users_look():
    assert "forkserver preload" in sb3_safe.__doc__ and "SB3_SAFE_FORKSERVER_PRELOAD=0" in sb3_safe.__doc__
    quickstart = (ROOT / "docs" / "guide" / "quickstart.rst").read_text()
    assert "Subprocess envs and the forkserver preload" in quickstart and "SB3_SAFE_FORKSERVER_PRELOAD=0" in quickstart


def test_subprocess_workers_know_the_ids():
    """The reason for the preload: SubprocVecEnv's forkserver workers make the sb3-safe ids without a prefix."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    env = make_vec_env("SafeToySpeed-v0", n_envs=2, vec_env_cls=SubprocVecEnv, vec_env_kwargs={"start_method": "forkserver"})
    try:
        env.reset()
        assert env.get_attr("spec")[0].id == "SafeToySpeed-v0"
    finally:
        env.close()
