#!/usr/bin/env python3
"""Design studies over the FMUs on Dask: parameter grids, seeded samples and global sensitivity
analysis, from one laptop's cores to a cluster (issue 17; docs/studies.md).

    study.py run STUDY_FILE --out DIR [--scheduler ADDRESS] [--workers N] [--resume] [--batch N]
    study.py plot DIR                       # heatmaps (PNG), best/worst runs, Sobol/Morris indices
    study.py bench [--runs N] [--workers 1 2]   # runs/s of P3-length runs, scaling, time split

`run` expands the study file (study_spec.py) into runs, sends them in batches to Dask workers
(an embedded LocalCluster with one single-threaded worker process per core, or the scheduler at
ADDRESS), and writes every batch of finished runs as it arrives into a Parquet dataset in DIR
(`pyarrow.dataset.dataset(DIR)` reads it): one row per run, keyed by `run_id` (a hash of the
run's inputs), one column per varied or linked variable named as the variable, `status`
("ok", "warning", "discard", "error", "fatal"), `message`, one column per metric
(study_metrics.py), `wall_time` and `worker`. Each run_id is written once, however often Dask
computes its task (a task of a lost worker is recomputed elsewhere). DIR also holds `_study.toml`
(the study file as given) and `_study.json` (FMU GUIDs, metric units, absent metrics), which the
dataset reader skips; `--resume` runs only what DIR lacks and refuses other FMU GUIDs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
import math
import os
import shutil
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import closed_loop  # noqa: E402
import study_metrics  # noqa: E402
import study_spec  # noqa: E402
import study_worker  # noqa: E402
from study_spec import StudyError  # noqa: E402

META = "_study.json"
PLOTS = "_plots"
WORKER_MODULES = ("closed_loop.py", "fmu_callbacks.py", "study_metrics.py", "study_worker.py")
FORMAT_VERSION = 1


# ------------------------------------------------------------------ single run (the reference)
def single_run(study: study_spec.Study, run: study_spec.Run) -> dict:
    """The metrics of one run through the project's own fmpy masters: fmpy's simulate_fmu for
    the chassis alone, closed_loop.run_closed_loop (grid steps) for the closed loop; the same
    metric code as the study's workers (the equality test compares the two)."""
    from fmpy import simulate_fmu

    outputs = study.outputs
    chassis_path = study.interfaces["chassis"].path
    if run.coupling == "closed-loop":
        result = closed_loop.run_closed_loop(
            run.chassis, run.controller, stop_time=run.stop_time, step=run.step, grid_steps=True,
            recorded=outputs, paths=(chassis_path, study.interfaces["controller"].path))
        values = {name: result[name] for name in outputs}
        values["time"] = result["time"]
    else:
        result = simulate_fmu(str(chassis_path), start_time=0.0, stop_time=run.stop_time,
                              output_interval=run.step, start_values=dict(run.chassis),
                              output=outputs)
        values = {name: np.asarray(result[name], dtype=float) for name in outputs}
        values["time"] = np.asarray(result["time"], dtype=float)
    return study_metrics.compute(study.metrics, study_metrics.Trajectory(values, run.geometry))


# ------------------------------------------------------------------ results
def _column_type(values: list) -> pa.DataType:
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()


def result_schema(study: study_spec.Study, runs: list, timed: bool) -> pa.Schema:
    inputs = {}
    for run in runs:
        for name, value in run.columns.items():
            inputs.setdefault(name, []).append(value)
    fields = [pa.field("run_id", pa.string()), pa.field("sample_index", pa.int64())]
    fields += [pa.field(name, _column_type(values)) for name, values in inputs.items()]
    fields += [pa.field("status", pa.string()), pa.field("message", pa.string())]
    for name in study.metrics:
        kind = study_metrics.METRICS[name].kind
        fields.append(pa.field(name, pa.bool_() if kind == "bool" else pa.float64()))
    fields += [pa.field("wall_time", pa.float64()), pa.field("worker", pa.string())]
    if timed:
        fields += [pa.field("fmu_time", pa.float64()), pa.field("cpu_time", pa.float64())]
    metadata = {"study.guids": json.dumps(study.guids()), "study.name": study.name}
    return pa.schema(fields, metadata=metadata)


def _cell(schema_type: pa.DataType, value):
    if value is None:
        return None
    if pa.types.is_string(schema_type):
        return str(value)
    if pa.types.is_floating(schema_type):
        return float(value)
    return value


class Writer:
    """Writes rows into DIR as they arrive, each run_id once."""

    def __init__(self, out: Path, schema: pa.Schema, runs: dict, written: set):
        self.out, self.schema, self.runs, self.written = out, schema, runs, written
        self.files = 0
        self.session = uuid.uuid4().hex[:8]

    def write(self, rows: list) -> list:
        fresh = []
        for row in rows:
            if row["run_id"] in self.written or row["run_id"] not in self.runs:
                continue  # a repeat (a recomputed task) or not ours
            self.written.add(row["run_id"])
            run = self.runs[row["run_id"]]
            fresh.append({**run.columns, **row, "sample_index": run.sample_index})
        if fresh:
            columns = {f.name: [_cell(f.type, r.get(f.name)) for r in fresh] for f in self.schema}
            table = pa.table(columns, schema=self.schema)
            path = self.out / f"part-{self.session}-{self.files:05d}.parquet"
            partial = self.out / f".{path.name}.partial"  # hidden from the dataset reader
            pq.write_table(table, partial)
            partial.replace(path)  # a crash leaves no half-written part
            self.files += 1
        return fresh


def read_results(out: Path):
    """The results as a pyarrow Table (every part file of DIR)."""
    return ds.dataset(str(out), format="parquet").to_table()


def _existing(out: Path) -> set:
    if not any(out.glob("*.parquet")):
        return set()
    return set(read_results(out).column("run_id").to_pylist())


def prepare_directory(study: study_spec.Study, study_path: Path, out: Path, resume: bool) -> set:
    """Checks DIR against the study; stores the study file and its metadata; returns the run_ids
    already present."""
    out.mkdir(parents=True, exist_ok=True)
    meta_path = out / META
    stored_study = out / f"_study{study_path.suffix}"
    if meta_path.is_file():
        meta = json.loads(meta_path.read_text())
        done = _existing(out)
        if not resume and done:
            raise StudyError(f"{out} already holds {len(done)} results: give --resume to complete "
                             f"them, or another --out")
        if meta["guids"] != study.guids():
            raise StudyError(f"{out} holds results of FMUs with other GUIDs ({meta['guids']}, now "
                             f"{study.guids()}): the FMUs changed; use another --out")
        hashes = {role: hashlib.sha256(i.path.read_bytes()).hexdigest() for role, i in study.interfaces.items()}
        if done and meta.get("fmu_sha256", hashes) != hashes:
            # Same GUIDs (same interface), other binaries: a rebuild, perhaps with other physics.
            print(f"warning: the FMU files differ from those of the results in {out} (same GUIDs, "
                  f"other SHA-256): if the physics changed, old and new rows do not compare",
                  file=sys.stderr)
        if done and stored_study.is_file() and stored_study.read_bytes() != study_path.read_bytes():
            raise StudyError(f"{out} holds results of another version of {study_path.name} "
                             f"({stored_study}); use another --out")
    else:
        done = set()
        if any(out.glob("*.parquet")):
            raise StudyError(f"{out} holds Parquet files but no {META}: not a study directory")
    shutil.copyfile(study_path, stored_study)
    interfaces = study.interfaces
    columns = {}
    for name in study.varied_names() + list(study.linked):
        role, variable = (("controller", name[len(study_spec.CONTROLLER_PREFIX):])
                          if name.startswith(study_spec.CONTROLLER_PREFIX) else ("chassis", name))
        if role in interfaces and variable in interfaces[role].units:
            unit, display, factor, offset = interfaces[role].units[variable]
            columns[name] = {"unit": unit, "display_unit": display, "factor": factor, "offset": offset}
    meta = {
        "format": FORMAT_VERSION,
        "name": study.name,
        "study_file": stored_study.name,
        "guids": study.guids(),
        "fmus": {role: i.path.name for role, i in interfaces.items()},
        "fmu_sha256": {role: hashlib.sha256(i.path.read_bytes()).hexdigest()
                       for role, i in interfaces.items()},
        "metrics": {n: {"unit": study_metrics.METRICS[n].unit,
                        "description": study_metrics.METRICS[n].description} for n in study.metrics},
        "absent_metrics": study.absent_metrics,
        "varied": study.varied_names(),
        "linked": list(study.linked),
        "columns": columns,
        "sensitivity": study.sensitivity,
        "plot": study.data.get("plot", {}),
        "levels": {name: levels for name, levels in study.grid.items()},
    }
    meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    return done


class Progress:
    """One line on stderr: runs done, failed, remaining, rate."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled = total, enabled
        self.done = self.failed = 0
        self.began = time.perf_counter()
        self.last = 0.0

    def add(self, rows: list) -> None:
        self.done += len(rows)
        self.failed += sum(1 for r in rows if r["status"] not in ("ok", "warning"))
        now = time.perf_counter()
        if self.enabled and (now - self.last > 0.5 or self.done == self.total):
            self.last = now
            rate = self.done / max(now - self.began, 1e-9)
            print(f"\r{self.done}/{self.total} runs done, {self.failed} failed, "
                  f"{self.total - self.done} remaining, {rate:.1f} runs/s   ",
                  end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr)


def _client(scheduler: str | None, workers: int | None):
    from dask.distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler)
        for module in WORKER_MODULES:  # the workers need neither the repository nor a shared FS
            client.upload_file(str(HERE / module))
        return client, None
    # dashboard_address ":0": the scheduler's HTTP server (which runs even without the
    # dashboard) on a free port, not on 8787, which another cluster on the machine may hold.
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                           processes=True, dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster


def ensure_fmus(study_path: Path) -> None:
    """A study that names no FMU files uses target/fmu/; on a fresh clone they are built first
    (`cargo run --release -p tools -- build --platforms linux64`: the platform the local workers
    load; `tools build` without the option builds win64 and aarch64-linux too)."""
    import subprocess

    if "fmus" in study_spec.load_file(study_path):
        return
    directory = closed_loop.fmu_dir()
    if all((directory / f).is_file() for f in study_spec.FMU_FILES.values()):
        return
    print(f"{directory} lacks the FMUs: building them (cargo run --release -p tools -- build "
          f"--platforms linux64)", file=sys.stderr)
    done = subprocess.run([os.environ.get("CARGO", "cargo"), "run", "--release", "-p", "tools", "--",
                           "build", "--platforms", "linux64"], cwd=closed_loop.REPOSITORY)
    if done.returncode != 0:
        raise StudyError("building the FMUs failed (its output is above)")


def fmu_identity(guid: str, data: bytes) -> str:
    """What a worker keys an FMU by: the GUID names the interface only, so an FMU rebuilt with
    other physics and the same variables keeps it; the content hash tells the two apart."""
    return f"{guid.strip('{}')}-{hashlib.sha256(data).hexdigest()[:16]}"


def default_batch(runs: int, workers: int) -> int:
    """About 8 tasks per worker, at most 64 runs per task: the scheduler's few milliseconds per
    task stay small against the runs' time, and a lost worker loses little."""
    return max(1, min(64, math.ceil(runs / (8 * max(workers, 1)))))


def run_study(study_path: Path, out: Path, scheduler: str | None = None, workers: int | None = None,
              resume: bool = False, batch: int | None = None, progress: bool = True,
              on_rows=None, timed: bool = False, client=None) -> dict:
    """Runs the study; returns {"runs", "written", "skipped", "failed", "seconds"}.
    `on_rows(rows)` is called after each written batch (the fault test kills a worker there);
    `client`: an existing dask Client (then `scheduler`/`workers` are not used)."""
    from dask.distributed import as_completed

    ensure_fmus(study_path)
    study = study_spec.load(study_path)
    for name, reason in study.absent_metrics.items():
        print(f"metric {name} is absent: {reason}", file=sys.stderr)
    expanded = study.runs()  # every run checked before DIR is touched
    done = prepare_directory(study, study_path, out, resume)
    runs = {}
    for run in expanded:
        runs.setdefault(run.run_id, run)  # equal inputs are one run
    if len(runs) < len(expanded):
        print(f"{len(expanded) - len(runs)} runs have the same inputs as another run of the study "
              f"and are run (and written) once, with the first one's columns", file=sys.stderr)
    todo = [r for r in runs.values() if r.run_id not in done]
    schema = result_schema(study, list(runs.values()), timed)
    writer = Writer(out, schema, runs, set(done))
    summary = {"runs": len(runs), "written": 0, "skipped": len(runs) - len(todo), "failed": 0}
    began = time.perf_counter()
    if not todo:
        summary["seconds"] = 0.0
        return summary
    own = client is None
    cluster = None
    if own:
        client, cluster = _client(scheduler, workers)
    try:
        worker_count = max(1, len(client.scheduler_info()["workers"]))
        size = int(batch or study.batch or default_batch(len(todo), worker_count))
        fmus = {}
        for role, interface in study.interfaces.items():
            data = interface.path.read_bytes()
            fmus[role] = (fmu_identity(interface.guid, data), client.scatter(data, broadcast=True))
        meter = Progress(len(todo), progress)
        batches = {}
        futures = []
        for start in range(0, len(todo), size):
            chunk = todo[start:start + size]
            future = client.submit(study_worker.run_batch, [r.to_task() for r in chunk], fmus,
                                   study.metrics, study.outputs, timed, pure=False,
                                   key=f"study-{chunk[0].run_id}-{uuid.uuid4().hex[:6]}")
            batches[future.key] = chunk
            futures.append(future)
        for future in as_completed(futures):
            try:
                rows = future.result()
            except Exception as error:  # noqa: BLE001 - the task itself failed (e.g. KilledWorker)
                rows = [{"run_id": r.run_id, "status": "error",
                         "message": f"task failed: {type(error).__name__}: {error}"}
                        for r in batches[future.key]]
            fresh = writer.write(rows)
            summary["written"] += len(fresh)
            summary["failed"] += sum(1 for r in fresh if r["status"] not in ("ok", "warning"))
            meter.add(fresh)
            if on_rows is not None:
                on_rows(fresh)
        meter.close()
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    summary["seconds"] = time.perf_counter() - began
    return summary


def plot(results: Path) -> list:
    """study_plots.plot: the figures and tables of DIR, into DIR/_plots."""
    import study_plots

    return study_plots.plot(results)


# ------------------------------------------------------------------ command line
def main(argv: list | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a study file")
    run.add_argument("study", type=Path)
    run.add_argument("--out", type=Path, required=True, help="results directory (Parquet dataset)")
    run.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://HOST:PORT)")
    run.add_argument("--workers", type=int, help="local worker processes [one per core]")
    run.add_argument("--resume", action="store_true", help="run only what DIR lacks")
    run.add_argument("--batch", type=int, help="runs per Dask task [about 8 tasks per worker]")
    run.add_argument("--no-progress", action="store_true")
    show = commands.add_parser("plot", help="heatmaps, best/worst table, sensitivity indices")
    show.add_argument("results", type=Path)
    measure = commands.add_parser("bench", help="runs/s of P3-length runs with 1 and 2 workers")
    measure.add_argument("--runs", type=int, default=400)
    measure.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    measure.add_argument("--batch", type=int)
    measure.add_argument("--rounds", type=int, default=3, help="interleaved rounds [3]")
    measure.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            summary = run_study(args.study, args.out, args.scheduler, args.workers, args.resume,
                                args.batch, progress=not args.no_progress and sys.stderr.isatty())
            print(f"{summary['written']} runs written, {summary['skipped']} already present, "
                  f"{summary['failed']} failed, of {summary['runs']}, in {summary['seconds']:.1f} s "
                  f"-> {args.out}")
        elif args.command == "plot":
            for path in plot(args.results):
                print(f"wrote {path}")
        else:
            import study_bench

            report = study_bench.bench(args.runs, args.workers, args.batch, args.rounds)
            study_bench.print_bench(report)
            if args.json:
                args.json.write_text(json.dumps(report, indent=2) + "\n")
    except (StudyError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
