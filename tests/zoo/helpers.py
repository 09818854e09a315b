"""Run sb3-safe commands in a subprocess (rl-zoo3 patches gymnasium on import, so never in the test process)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def run_python(code: str, cwd: Path, timeout: float = 300, python: str = sys.executable) -> subprocess.CompletedProcess:
    """Run ``python -c code`` in ``cwd`` with one torch thread; return the completed process (text output)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    return subprocess.run([python, "-c", code], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def cli(*commands: list[str], cwd: Path, timeout: float = 150) -> subprocess.CompletedProcess:
    """Run several ``sb3-safe`` commands in one subprocess (one rl-zoo3 import); stop at the first non-zero exit."""
    code = (
        "import sys, torch; torch.set_num_threads(1)\n"
        "from sb3_safe.cli import main\n"
        f"for argv in {[list(c) for c in commands]!r}:\n"
        "    code = main(argv)\n"
        "    print(f'@@exit {code}', flush=True)\n"
        "    if code:\n"
        "        sys.exit(code)\n"
    )
    return run_python(code, cwd, timeout=timeout)
