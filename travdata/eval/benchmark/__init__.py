"""The paper's four simulation studies end to end: depth planner, offline data, learners, test scenes, report."""

from travdata.eval.benchmark.profile import PROFILES, BenchmarkProfile, get_profile
from travdata.eval.benchmark.runner import BenchmarkConfig, run_benchmark
from travdata.eval.benchmark.studies import STUDIES, Cell, study_cells

__all__ = [
    "PROFILES",
    "STUDIES",
    "BenchmarkConfig",
    "BenchmarkProfile",
    "Cell",
    "get_profile",
    "run_benchmark",
    "study_cells",
]
