"""Design studies on Dask (tools/python/study.py, issue 17): small studies on a LocalCluster and
on a scheduler with two workers started here on 127.0.0.1, one of them killed midway; every row
arrives exactly once, a row's metrics equal a single run's bit for bit, failures are recorded,
--resume and the GUID check, the sampling designs and the plots."""

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds
import pytest

from conftest import REPOSITORY, fmu_dir

sys.path.insert(0, str(REPOSITORY / "tools" / "python"))

import study  # noqa: E402
import study_spec  # noqa: E402

# Short runs (1.5 s, 200 steps) over an obstacle placed to be met at once, both couplings.
SMALL = """
name = "small"
stop_time = 1.5
step = 0.0075
metrics = ["joint.peakPitch", "rearFrame.peakPitch", "rearFrame.peakRoll", "wheels.offTime",
           "crossed", "comfort.seat.awz"]
[fmus]
chassis = "{fmus}/ForestryChassis.fmu"
controller = "{fmus}/LevelingController.fmu"
[fixed]
"legs.clock" = "distance"
[linked]
"obstacle.x" = "0.3 * drive.speed + 0.0478"
[configurations.locked]
values = {{ "legs.mode" = "locked" }}
[configurations.schedule]
values = {{ "legs.mode" = "scheduleWheel" }}
[configurations.closedLoop]
coupling = "closed-loop"
values = {{ "legs.mode" = "external", "controller:preview.enabled" = true }}
[grid]
"drive.speed" = [0.42, 1.0, {bad_speed}]
"obstacle.height" = [0.05, 0.12]
"""
# 6.0 m/s is above drive.speed's maximum (5 m/s): the FMU refuses it, the row records why.
BAD_SPEED = 6.0


def write_small(directory: Path, bad_speed=BAD_SPEED) -> Path:
    path = directory / "small.toml"
    path.write_text(SMALL.format(fmus=fmu_dir(), bad_speed=bad_speed))
    return path


def rows_of(out: Path) -> list:
    return ds.dataset(str(out), format="parquet").to_table().to_pylist()


@pytest.fixture(scope="module")
def fmus_built():
    for name in ("ForestryChassis", "LevelingController"):
        if not (fmu_dir() / f"{name}.fmu").is_file():
            pytest.fail(f"{fmu_dir()}/{name}.fmu does not exist: run `cargo run --release -p tools -- build`")


@pytest.fixture(scope="module")
def client(fmus_built):
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    connection = Client(cluster)
    yield connection
    connection.close()
    cluster.close()


@pytest.fixture(scope="module")
def small_results(client, tmp_path_factory):
    work = tmp_path_factory.mktemp("small")
    path = write_small(work)
    out = work / "results"
    summary = study.run_study(path, out, client=client, batch=4, progress=False)
    return path, out, summary


def test_local_cluster_writes_every_run_once_with_failures_recorded(small_results):
    path, out, summary = small_results
    runs = study_spec.load(path).runs()
    assert summary["runs"] == len(runs) == 3 * 2 * 3
    rows = rows_of(out)
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in runs)
    for row in rows:
        if row["drive.speed"] == BAD_SPEED:
            assert row["status"] == "error", row
            assert "drive.speed" in row["message"] and "fmi2Error" in row["message"], row["message"]
            assert row["joint.peakPitch"] is None
        else:
            assert row["status"] == "ok", row
            assert np.isfinite(row["joint.peakPitch"]) and row["joint.peakPitch"] > 0.0
            assert row["wall_time"] > 0.0
    # The inputs are columns named as the variables, enumerations by item name; linked values too.
    assert {r["configuration"] for r in rows} == {"locked", "schedule", "closedLoop"}
    assert all(r["obstacle.x"] == 0.3 * r["drive.speed"] + 0.0478 for r in rows)
    # The comfort metric comes from the chassis' ISO 2631 outputs (issue 13); a metric whose
    # outputs a chassis lacks is absent, not faked (test_metrics_of_a_hand_made_trajectory).
    for row in rows:
        if row["status"] == "ok":
            assert np.isfinite(row["comfort.seat.awz"]) and row["comfort.seat.awz"] > 0.0, row
    meta = json.loads((out / "_study.json").read_text())
    assert "comfort.seat.awz" not in meta["absent_metrics"]
    assert meta["guids"]["chassis"] == study_spec.Interface.read(fmu_dir() / "ForestryChassis.fmu").guid
    assert (out / "_study.toml").read_bytes() == path.read_bytes()
    assert json.loads(ds.dataset(str(out)).schema.metadata[b"study.guids"]) == meta["guids"]


def test_rows_equal_single_runs_bit_for_bit(small_results):
    """Workers reuse their instances (fmi2Reset) over batches of 4; each row still equals a
    fresh single run through fmpy's simulate_fmu or closed_loop.py's master, to the bit."""
    path, out, _ = small_results
    loaded = study_spec.load(path)
    by_id = {r.run_id: r for r in loaded.runs()}
    rows = [r for r in rows_of(out) if r["status"] == "ok"]
    assert len(rows) == 12
    checked = set()
    for row in rows:
        reference = study.single_run(loaded, by_id[row["run_id"]])
        for metric in loaded.metrics:
            assert row[metric] == reference[metric], (metric, row, reference)
        checked.add(row["configuration"])
    assert checked == {"locked", "schedule", "closedLoop"}


def test_resume_skips_present_runs_and_refuses_other_guids(small_results, client, tmp_path):
    path, out, _ = small_results
    with pytest.raises(study_spec.StudyError, match="--resume"):
        study.run_study(path, out, client=client, progress=False)
    again = study.run_study(path, out, client=client, resume=True, progress=False)
    assert again["written"] == 0 and again["skipped"] == again["runs"]
    # A partial directory is completed: drop one part file, resume writes its rows only.
    copy = tmp_path / "copy"
    copy.mkdir()
    parts = sorted(out.glob("*.parquet"))
    for item in out.iterdir():
        if item != parts[0]:
            (copy / item.name).write_bytes(item.read_bytes())
    missing = len(rows_of(out)) - len(rows_of(copy))
    completed = study.run_study(path, copy, client=client, resume=True, progress=False)
    assert completed["written"] == missing > 0
    assert sorted(r["run_id"] for r in rows_of(copy)) == sorted(r["run_id"] for r in rows_of(out))
    meta = json.loads((copy / "_study.json").read_text())
    meta["guids"]["chassis"] = "{00000000-0000-0000-0000-000000000000}"
    (copy / "_study.json").write_text(json.dumps(meta))
    with pytest.raises(study_spec.StudyError, match="other GUIDs"):
        study.run_study(path, copy, client=client, resume=True, progress=False)


def test_plot_draws_heatmaps_and_the_best_and_worst_table(small_results):
    _, out, _ = small_results
    written = study.plot(out)
    heatmap = out / "_plots" / "heatmap_joint.peakPitch.png"
    assert heatmap in written and heatmap.stat().st_size > 10_000
    table = (out / "_plots" / "best_worst.md").read_text()
    assert len(rows_of(out)) == 18  # the plots do not disturb the dataset reader
    assert "joint.peakPitch (deg)" in table and "| best |" in table and "| worst |" in table
    assert "## failed runs" in table and "fmi2Error" in table


def test_designs_are_seeded_and_sized(fmus_built, tmp_path):
    lhs = tmp_path / "lhs.toml"
    lhs.write_text(f"""
stop_time = 1.0
[fmus]
chassis = "{fmu_dir()}/ForestryChassis.fmu"
[grid]
"legs.mode" = ["locked", "terrainFollowing"]
[sample]
method = "lhs"
size = 5
seed = 7
[sample.variables]
"tyre.friction" = {{ min = 0.25, max = 0.35 }}
"obstacle.shape" = {{ items = ["trapezoid", "box"] }}
""")
    first, second = study_spec.load(lhs).runs(), study_spec.load(lhs).runs()
    assert [r.run_id for r in first] == [r.run_id for r in second]
    assert len(first) == 10 and len({r.run_id for r in first}) == 10
    frictions = sorted(r.chassis["tyre.friction"] for r in first[:5])
    # Latin hypercube: one value in each fifth of the range.
    assert [int((f - 0.25) / 0.02) for f in frictions] == [0, 1, 2, 3, 4]
    assert {r.chassis["legs.mode"] for r in first} == {0, 4}  # items by name
    assert {r.chassis["obstacle.shape"] for r in first} <= {0, 1}
    sobol = tmp_path / "sobol.toml"
    sobol.write_text(f"""
stop_time = 1.0
[fmus]
chassis = "{fmu_dir()}/ForestryChassis.fmu"
[sensitivity]
method = "sobol"
size = 8
[sensitivity.variables]
"tyre.friction" = {{ min = 0.25, max = 0.35 }}
"rearFrame.mass" = {{ min = 600.0, max = 720.0 }}
"frontFrame.mass" = {{ min = 400.0, max = 500.0 }}
""")
    runs = study_spec.load(sobol).runs()
    assert len(runs) == 8 * (3 + 2)  # Saltelli without second order: N·(D + 2)
    morris = tmp_path / "morris.yaml"  # YAML study files take the same keys
    morris.write_text(f"""
stop_time: 1.0
fmus: {{chassis: "{fmu_dir()}/ForestryChassis.fmu"}}
sensitivity:
  method: morris
  size: 4
  levels: 4
  variables:
    tyre.friction: {{min: 0.25, max: 0.35}}
    rearFrame.mass: {{min: 600.0, max: 720.0}}
""")
    assert len(study_spec.load(morris).runs()) == 4 * (2 + 1)  # r trajectories of D + 1 points
    bad = tmp_path / "bad.toml"
    bad.write_text(f'[fmus]\nchassis = "{fmu_dir()}/ForestryChassis.fmu"\n[grid]\n"legs.mode" = ["sideways"]\n')
    with pytest.raises(study_spec.StudyError, match="not one of"):
        study_spec.load(bad).runs()
    typo = tmp_path / "typo.toml"
    typo.write_text(f'[fmus]\nchassis = "{fmu_dir()}/ForestryChassis.fmu"\n[grdi]\n"drive.speed" = [1.0]\n')
    with pytest.raises(study_spec.StudyError, match="unknown key.*grdi"):
        study_spec.load(typo)


def test_sobol_indices_are_analysed_and_plotted(client, tmp_path):
    path = tmp_path / "sobol.toml"
    path.write_text(f"""
name = "sobol-small"
stop_time = 2.25
metrics = ["joint.peakPitch", "rearFrame.peakPitch"]
[fmus]
chassis = "{fmu_dir()}/ForestryChassis.fmu"
[fixed]
"legs.mode" = "locked"
"obstacle.x" = 0.3
[sensitivity]
method = "sobol"
size = 8
seed = 3
[sensitivity.variables]
"obstacle.height" = {{ min = 0.05, max = 0.15 }}
"tyre.friction" = {{ min = 0.28, max = 0.32 }}
""")
    out = tmp_path / "results"
    study.run_study(path, out, client=client, progress=False)
    written = study.plot(out)
    assert out / "_plots" / "sensitivity.png" in written
    table = (out / "_plots" / "sensitivity.md").read_text()
    assert "| obstacle.height |" in table and "S1 (± conf.)" in table
    # The obstacle height drives the joint pitch far more than a ±7 % friction change.
    line = {row.split("|")[1].strip(): row for row in table.splitlines() if row.startswith("| ")}
    total = lambda name: float(line[name].split("|")[3].split("±")[0])  # noqa: E731
    assert total("obstacle.height") > total("tyre.friction")


def _start(command: list, log: Path, cwd: Path) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.Popen(command, cwd=cwd, stdout=open(log, "wb"), stderr=subprocess.STDOUT,
                            env=env, start_new_session=True)


def test_scheduler_and_two_workers_one_killed_midway(fmus_built, tmp_path):
    """A scheduler and two workers on 127.0.0.1 (workers without the repository on their path:
    the client uploads the worker modules and scatters the FMUs); the worker that delivered the
    first batch is killed (SIGKILL) while tasks are left; every run arrives exactly once."""
    from dask.distributed import Client

    dask = str(Path(sys.executable).parent / "dask")
    scheduler_file = tmp_path / "scheduler.json"
    processes = [_start([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                         "--scheduler-file", str(scheduler_file)], tmp_path / "scheduler.log", tmp_path)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert scheduler_file.is_file(), (tmp_path / "scheduler.log").read_text()
        workers = [_start([dask, "worker", "--scheduler-file", str(scheduler_file), "--host", "127.0.0.1",
                           "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                          tmp_path / f"worker{i}.log", tmp_path) for i in range(2)]
        processes += workers
        address = json.loads(scheduler_file.read_text())["address"]
        with Client(address) as probe:
            probe.wait_for_workers(2, timeout=60)
        path = write_small(tmp_path, bad_speed=1.6)
        out = tmp_path / "results"
        killed = {}

        def kill_first(rows):
            if killed or not rows:
                return
            pid = int(rows[0]["worker"].rsplit(":", 1)[1])
            victim = next(p for p in workers if p.pid == pid)
            victim.send_signal(signal.SIGKILL)
            killed["pid"] = pid

        summary = study.run_study(path, out, scheduler=address, batch=2, progress=False,
                                  on_rows=kill_first)
        assert killed, "no batch arrived"
        rows = rows_of(out)
        ids = [r["run_id"] for r in rows]
        assert len(ids) == len(set(ids)) == summary["runs"] == 18
        assert all(r["status"] == "ok" for r in rows), [r["message"] for r in rows if r["status"] != "ok"]
        pids = {int(r["worker"].rsplit(":", 1)[1]) for r in rows}
        assert killed["pid"] in pids and len(pids) == 2  # both delivered; the survivor finished
    finally:
        for process in processes:
            if process.poll() is None:
                process.terminate()
        for process in processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()


def test_metrics_of_a_hand_made_trajectory():
    """The metric definitions on numbers worked by hand, including the ones that read outputs
    of the terrain work (issue 13): present as soon as the chassis has those outputs."""
    import study_metrics

    time_points = np.array([0.0, 1.0, 2.0, 3.0])
    values = {
        "time": time_points,
        "joint.pitch": np.radians([1.0, -1.0, 2.0, 1.0]),  # |ψ − ψ(0)| peaks at 2°
        "rearFrame.pitch": np.radians([0.5, 0.0, 0.5, 3.5]),
        "rearFrame.roll": np.radians([0.0, -4.0, 0.0, 0.0]),
        "distance": np.array([0.0, 1.0, 2.0, 10.0]),
        "stability.lateralLoadTransfer": np.array([0.0, 0.3, -0.6, 0.1]),
        "comfort.seat.awz": np.array([0.0, 0.2, 0.4, 0.35]),
        "comfort.seat.av": np.array([0.0, 0.3, 0.5, 0.45]),
    }
    for wheel in study_metrics.WHEELS:
        values[f"wheel[{wheel}].normalForce"] = np.array([900.0, 0.0, 0.0, 900.0]) if wheel == 2 \
            else np.full(4, 900.0)
    geometry = {"obstacle.x": 1.0, "obstacle.height": 0.1, "obstacle.topLength": 0.15,
                "obstacle.rampAngle": np.radians(30.0), "obstacle.shape": 0, "tyre.radius": 0.1785}
    names = list(study_metrics.METRICS)
    outputs = set(study_metrics.outputs_for(names))
    present, absent = study_metrics.available(names, outputs)
    assert present == names and absent == {}
    result = study_metrics.compute(names, study_metrics.Trajectory(values, geometry))
    assert result["joint.peakPitch"] == pytest.approx(2.0)
    assert result["rearFrame.peakPitch"] == pytest.approx(3.0)
    assert result["rearFrame.peakRoll"] == pytest.approx(4.0)
    assert result["wheels.offTime"] == 2.0  # wheel 2 off over [0, 1] and [1, 2]
    # far contact: 1 + 2·0.1/tan 30° + 0.15 + r(1 − cos 30°)/sin 30° = 1.5442 m; 10 − 2.9 ≥ it
    assert study_metrics.obstacle_far_contact(geometry) == pytest.approx(1.5442, abs=1e-4)
    assert result["crossed"] is True
    assert result["stability.maxLateralLoadTransfer"] == 0.6
    assert result["comfort.seat.awz"] == 0.35 and result["comfort.seat.av"] == 0.45
    _, absent = study_metrics.available(names, outputs - {"comfort.seat.awz"})
    assert list(absent) == ["comfort.seat.awz"]
