"""Run sb3-safe commands in a subprocess (rl-zoo3 patches gymnasium on import, so never in the test process)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def run_python(code: str, cwd: Path, timeout: float = 300, python: str = sys.executable) -> subprocess.CompletedProcess:
    """Run ``python -c code`` in ``cwd`` with one torch thread; stderr is merged into stdout (in order)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    return subprocess.run(
        [python, "-c", code], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout
    )


def cli(*commands: list[str], cwd: Path, timeout: float = 300) -> list[tuple[int, str]]:
    """Run several ``sb3-safe`` commands one after the other in one subprocess (rl-zoo3 is imported once).

    :return: ``(exit code, output)`` per command; output holds both stdout and stderr. A command that raises
        gets code -1 and its traceback as output; the next commands still run.
    """
    code = (
        "import sys, traceback, torch; torch.set_num_threads(1)\n"
        "from sb3_safe.cli import main\n"
        f"for index, argv in enumerate({[list(c) for c in commands]!r}):\n"
        "    print(f'@@begin {index}', flush=True); print(f'@@begin {index}', file=sys.stderr, flush=True)\n"
        "    try:\n"
        "        code = main(argv)\n"
        "    except BaseException as error:\n"
        "        traceback.print_exc()\n"
        "        code = -1 if not isinstance(error, SystemExit) else (error.code if isinstance(error.code, int) else 1)\n"
        "    sys.stdout.flush(); sys.stderr.flush()\n"
        "    print(f'@@end {index} {code}', flush=True)\n"
    )
    result = run_python(code, cwd, timeout=timeout)
    outputs = []
    for index in range(len(commands)):
        match = re.search(rf"@@begin {index}\n(.*?)@@end {index} (-?\d+)\n", result.stdout, re.S)
        if match is None:
            raise AssertionError(f"command {commands[index]} did not finish:\n{result.stdout[-5000:]}")
        outputs.append((int(match.group(2)), match.group(1).replace(f"@@begin {index}\n", "")))
    return outputs
