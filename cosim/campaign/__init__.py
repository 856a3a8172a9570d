"""Reliability campaigns: many variants of one system, run in parallel, and what they say.

A campaign file (TOML) names the system, the seeds, the parameters to vary (levels: a full
factorial; distributions: sampled by ``grid``, ``random``, ``lhs`` or ``sobol`` from
``scipy.stats.qmc``) and optional fault files. Each case (parameter values, seed, fault file)
is one run of the system in a worker: a local process pool, or a Dask cluster (an existing
scheduler, or a LocalCluster). Results are written as cases finish: ``results.jsonl`` (one
line per case, flushed: a killed campaign keeps every finished case, and ``--resume`` skips
them) and ``results.parquet`` (rewritten from it, atomically). The report
(``report.md`` and figures) gives the success rate with its 95 % Wilson interval, per level
of each factor, the failures by phase and code, and with Sobol sampling the first-order and
total Sobol indices of success and of every metric.

File format::

    system = "scenarios/grasp.ssp"     # relative to the campaign file, else to the cwd
    stop_time = 300.0                   # optional; step = 0.1 too
    seeds = [1, 2, 3]                   # or a count: seeds = 20 (1..20)
    keep = "failed"                     # recordings kept: none | failed | all
    sandbox = ["thrusters"]             # components run sandboxed (cosim.sandbox), or "all"
    [parameters]
    "ocean.current_deep" = [0.0, 0.1, 0.2]
    "camera.c.g" = { distribution = "uniform", low = 0.05, high = 0.4 }
    [sampling]
    method = "sobol"                    # grid | random | lhs | sobol
    samples = 64                        # sobol: base samples N (N (d + 2) points)
    seed = 0
    [faults]
    files = ["scenarios/faults/dvl_dropout.json"]
"""

from .case import run_case
from .report import main_report, report
from .results import METRICS, read_results, write_parquet
from .runner import campaign, run
from .sampling import cases
from .statistics import sobol_from_design, wilson
from .study import Campaign, Factor, load_campaign

__all__ = [
    "METRICS",
    "Campaign",
    "Factor",
    "campaign",
    "cases",
    "load_campaign",
    "main_report",
    "read_results",
    "report",
    "run",
    "run_case",
    "sobol_from_design",
    "wilson",
    "write_parquet",
]
