"""Ray backend of the sweep: one Ray task per run (``ray.remote(num_cpus=k)(run_one)``).

Ray is an optional extra (``pip install -e ".[ray]"`` in the clone) and is imported only here, when this backend runs.
Without ``address`` a local Ray instance is started (``num_cpus`` CPUs); ``address="auto"`` or
``"ray://host:10001"`` joins a cluster. Run folders are absolute paths, so on several nodes they must be on a
shared file system. Tasks are not retried: a run whose task fails or whose worker dies is reported as such.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from sb3_safe.sweep.runner import SweepInterrupted, failed_result, interrupted_result, not_started_result, read_result, run_one


def import_ray() -> Any:
    """``import ray`` with an error that says how to install it."""
    try:
        import ray
    except ImportError as error:
        raise ImportError(
            f"the ray backend needs Ray ({error}); install it with: pip install -e '.[ray]' in the sb3-safe clone"
        ) from None
    return ray


def run_ray(
    specs: Sequence[dict[str, Any]],
    address: str | None = None,
    num_cpus: int | None = None,
    cpus_per_run: float = 1.0,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``specs`` as Ray tasks; finished runs are skipped, failed ones reported.

    :param specs: run dicts (see :func:`sb3_safe.sweep.run_one`)
    :param address: cluster address (None: start a local instance)
    :param num_cpus: CPUs of a local instance (None: all); ignored when joining a cluster
    :param cpus_per_run: CPUs reserved by each run
    :param on_result: called with each run's row as soon as it is known
    """
    ray = import_ray()
    if not ray.is_initialized():
        init_kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address is not None:
            init_kwargs["address"] = address
        elif num_cpus is not None:
            init_kwargs["num_cpus"] = num_cpus
        ray.init(**init_kwargs)
    remote_run = ray.remote(num_cpus=cpus_per_run, max_retries=0)(run_one)
    results: dict[int, dict[str, Any]] = {}

    def report(index: int, row: dict[str, Any]) -> None:
        results[index] = row
        if on_result is not None:
            on_result(row)

    refs: dict[Any, int] = {}
    for index, spec in enumerate(specs):
        previous = read_result(spec["run_dir"])
        if previous is not None and not spec.get("force", False):
            report(index, {**previous, "skipped": True})
        else:
            refs[remote_run.remote(spec)] = index
    try:
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                index = refs.pop(ref)
                try:
                    report(index, ray.get(ref))
                except ray.exceptions.RayTaskError as error:
                    report(index, failed_result(specs[index], "failed", str(error)))
                except ray.exceptions.RayError as error:  # worker crashed, node lost, ...
                    report(index, failed_result(specs[index], "crashed", f"{type(error).__name__}: {error}"))
    except KeyboardInterrupt:
        for ref, index in refs.items():  # Ctrl-C: stop the tasks, mark their runs, keep the finished ones
            ray.cancel(ref, force=True)
            started = (Path(specs[index]["run_dir"]) / "started.json").exists()
            report(index, interrupted_result(specs[index]) if started else not_started_result(specs[index]))
        raise SweepInterrupted([results[i] for i in range(len(specs))]) from None
    return [results[i] for i in range(len(specs))]
