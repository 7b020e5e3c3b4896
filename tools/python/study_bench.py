"""`study.py bench`: runs/s of P3-length runs with 1 and 2 local workers, the scaling, and the
split of a run's time between the FMU's calls and the overhead around them (docs/studies.md,
"Throughput"). A benchmark, not a test: it asserts nothing."""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from study import read_results, run_study


BENCH_STUDY = """\
# P3-length runs (MODEL.md §7.6 P3: 0.42 m/s, 100 mm, schedule as wheel speed, 15 s, 7.5 ms),
# made distinct by steering.maxRate, which does not act while steering.angle = 0.
name = "bench-p3"
stop_time = 15.0
step = 0.0075
[fixed]
"legs.mode" = "scheduleWheel"
"legs.clock" = "distance"
[grid]
"steering.maxRate" = {{ from = 0.5, to = 1.5, num = {runs} }}
"""


def _measure(client, study_path: Path, out: Path, count: int, runs: int, batch, timed: bool) -> dict:
    client_cpu = time.process_time()  # the client and, in a LocalCluster, the scheduler
    summary = run_study(study_path, out, client=client, progress=False, batch=batch, timed=timed)
    client_cpu = time.process_time() - client_cpu
    table = read_results(out)
    wall = np.array(table.column("wall_time").to_pylist())
    entry = {"seconds": summary["seconds"], "runs_per_s": runs / summary["seconds"],
             "mean_run_s": float(wall.mean()), "failed": summary["failed"],
             "load_average": os.getloadavg()[0],
             # the time per run not spent in a worker's run: scheduling, transfer, Parquet, client
             "distribution_overhead_s": summary["seconds"] * count / runs - float(wall.mean())}
    if timed:
        fmu = np.array(table.column("fmu_time").to_pylist())
        entry["mean_fmu_s"] = float(fmu.mean())
        entry["mean_loop_overhead_s"] = float((wall - fmu).mean())
        cpu = np.array(table.column("cpu_time").to_pylist())
        entry["mean_cpu_s"] = float(cpu.mean())
        entry["client_cpu_s"] = client_cpu
        # What the same work gives on `count` otherwise idle cores: all CPU seconds (the runs'
        # and the client's and scheduler's) spread over the cores, never faster than the
        # slowest worker's share. An estimate from measured CPU time, not a measured rate.
        cores = min(count, os.cpu_count() or count)
        entry["idle_estimate_runs_per_s"] = runs / max((cpu.sum() + client_cpu) / cores,
                                                        cpu.sum() / count)
    shutil.rmtree(out, ignore_errors=True)
    return entry


def bench(runs: int, worker_counts: list, batch: int | None, rounds: int = 3) -> dict:
    """Interleaved rounds (1 worker, 2 workers, 1, 2, ...) on LocalClusters started once, so
    that a change of the machine's load hits both alike; each round a plain pass (runs/s) and a
    timed pass (the split)."""
    from dask.distributed import Client, LocalCluster

    work = Path(tempfile.mkdtemp(prefix="study-bench-"))
    report = {"load_average_before": os.getloadavg(), "runs": runs, "rounds": []}
    clusters = {}
    try:
        study_path = work / "bench.toml"
        study_path.write_text(BENCH_STUDY.format(runs=runs))
        warm_study = work / "warm.toml"
        for count in worker_counts:
            cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
            client = Client(cluster)
            clusters[count] = (cluster, client)
            # Warm-up: the FMUs reach every worker and are loaded once before timing.
            warm_study.write_text(BENCH_STUDY.format(runs=2 * count).replace("0.5", "0.25"))
            run_study(warm_study, work / f"warm-{count}", client=client, progress=False, batch=1)
        for index in range(rounds):
            entry = {}
            for count in worker_counts:
                client = clusters[count][1]
                entry[count] = {
                    "plain": _measure(client, study_path, work / f"out-{index}-{count}", count,
                                      runs, batch, False),
                    "timed": _measure(client, study_path, work / f"timed-{index}-{count}", count,
                                      runs, batch, True),
                }
            report["rounds"].append(entry)
    finally:
        for cluster, client in clusters.values():
            client.close()
            cluster.close()
        shutil.rmtree(work, ignore_errors=True)
    report["load_average_after"] = os.getloadavg()
    return report


def print_bench(report: dict) -> None:
    print(f"{report['runs']} P3-length runs (15 s, 2000 steps of 7.5 ms, chassis alone) per "
          f"measurement; load average before {report['load_average_before'][0]:.2f}, after "
          f"{report['load_average_after'][0]:.2f} (the machine's cores are shared)")
    for index, entry in enumerate(report["rounds"]):
        base = None
        for count, measured in entry.items():
            plain, timed = measured["plain"], measured["timed"]
            base = base or plain["runs_per_s"]
            print(f"round {index + 1}, {count} worker(s): {plain['runs_per_s']:.1f} runs/s "
                  f"({plain['seconds']:.2f} s, load {plain['load_average']:.1f}), scaling "
                  f"{plain['runs_per_s'] / base:.2f}x; per run in a worker {1000 * plain['mean_run_s']:.2f} ms; "
                  f"timed pass: FMU calls {1000 * timed['mean_fmu_s']:.2f} ms, loop, reset and "
                  f"metrics {1000 * timed['mean_loop_overhead_s']:.2f} ms, CPU "
                  f"{1000 * timed['mean_cpu_s']:.2f} ms per run, client+scheduler CPU "
                  f"{1000 * timed['client_cpu_s'] / report['runs']:.2f} ms per run, idle-core "
                  f"estimate {timed['idle_estimate_runs_per_s']:.1f} runs/s; distribution (Dask, "
                  f"Parquet, client) {1000 * plain['distribution_overhead_s']:.2f} ms per run and worker")
