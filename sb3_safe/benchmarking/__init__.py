"""Learning benchmarks: packaged suites of (algorithm, settings) × tasks × seeds, run on the sweep runner, and
their results tables (per configuration, per run, comparisons; Markdown and CSV) and learning curves.
``sb3-safe benchmark SUITE`` is the command line."""

from sb3_safe.benchmarking.report import benchmark_table, collect_rows, comparison_table, runs_table, write_report
from sb3_safe.benchmarking.run import export_results, report, run_benchmark
from sb3_safe.benchmarking.suite import BenchmarkSuite, SuiteConfig, packaged_suites

__all__ = [
    "BenchmarkSuite",
    "SuiteConfig",
    "benchmark_table",
    "collect_rows",
    "comparison_table",
    "export_results",
    "packaged_suites",
    "report",
    "run_benchmark",
    "runs_table",
    "write_report",
]
