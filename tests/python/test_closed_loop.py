"""The closed loop ForestryChassis + LevelingController (issue 7), both coupling ways:
tools/python/closed_loop.py (fmpy low-level Gauss–Seidel master) and tools/python/container.py
(fmpy's FMU container, ClosedLoopChassis.fmu). They must give the same numbers, fmpy must accept
the FMUs, and the closed loop must meet the issue's goals against the locked legs (MODEL.md §7.6):
P1 (0.42 m/s) without preview at least -70 % peak joint pitch, V1 (2 m/s) with preview -40 %."""

import os
import subprocess
import sys

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from conftest import REPOSITORY, fmu_dir
from reference_peaks import TOLERANCE_DEG, peak_deg

sys.path.insert(0, str(REPOSITORY / "tools" / "python"))

import closed_loop  # noqa: E402
import container  # noqa: E402

# Chassis outputs that both the master records and the container exposes.
COMPARED = ["joint.pitch", "joint.roll", "rearFrame.pitch", "rearFrame.roll", "rearFrame.z",
            "frontFrame.z", "distance"]


def fmu_path(name):
    path = fmu_dir() / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} does not exist: run `cargo run --release -p tools -- build` first")
    return path


@pytest.fixture(scope="module")
def closed_loop_chassis(tmp_path_factory):
    """ClosedLoopChassis.fmu built afresh from the FMUs under test (not a stale copy)."""
    fmu_path("ForestryChassis")
    fmu_path("LevelingController")
    output = tmp_path_factory.mktemp("container") / "ClosedLoopChassis.fmu"
    return str(container.build(fmu_dir(), output))


@pytest.fixture(scope="module")
def locked():
    """Peak joint pitch (deg) with the legs locked, per speed: the reference of the goals."""
    return {speed: closed_loop.peak_joint_pitch(closed_loop.run_locked(speed))
            for speed in (0.42, 2.0)}


def master(speed, preview):
    chassis_values, controller_values = closed_loop.scenario(speed, preview)
    return closed_loop.run_closed_loop(chassis_values, controller_values)


def test_fmpy_validates_the_controller_and_the_container(closed_loop_chassis):
    for path in (str(fmu_path("LevelingController")), closed_loop_chassis):
        problems = validate_fmu(path)
        assert problems == [], f"{path}:\n" + "\n".join(problems)


def test_container_value_references_start_at_one(closed_loop_chassis):
    """The container reserves value reference 0 (container.py's second workaround)."""
    description = fmpy.read_model_description(closed_loop_chassis)
    references = sorted(v.valueReference for v in description.modelVariables)
    assert references == list(range(1, len(references) + 1))


@pytest.mark.parametrize("speed, preview", [(0.42, False), (2.0, True)])
def test_container_and_python_master_agree_to_the_bit(closed_loop_chassis, speed, preview):
    reference = master(speed, preview)
    result = fmpy.simulate_fmu(
        closed_loop_chassis,
        stop_time=closed_loop.STOP,
        step_size=closed_loop.STEP,
        output_interval=closed_loop.STEP,
        start_values={"obstacle.x": closed_loop.obstacle_x(speed), "drive.speed": speed,
                      "preview.enabled": preview},
        output=COMPARED,
    )
    assert len(result) == len(reference["time"])
    # Bit for bit: the same FMUs, the same communication points, the same exchange order.
    np.testing.assert_array_equal(result["time"], reference["time"])
    for name in COMPARED:
        np.testing.assert_array_equal(result[name], reference[name], err_msg=name)
    # The loop is closed in both: the legs moved and the joint pitch is not the locked one.
    stroke = reference["leg[1].liftCylinder.length"]
    assert np.ptp(stroke) > 1e-3


def test_the_rust_reproduce_runner_gives_the_same_closed_loop(tmp_path):
    """`tools simulate --scenario V1cp` (the closed-loop run of `tools reproduce`, which loads
    LevelingController.fmu through its C API next to the chassis) against the Python master on
    the same communication grid (t_k = k·h, steps t_k+1 − t_k): identical to the bit. (On the
    container's constant steps the two differ by ~1e-9 rad, from steps an ulp apart.)"""
    out = tmp_path / "V1cp.csv"
    command = [
        os.environ.get("CARGO", "cargo"), "run", "--release", "--quiet", "-p", "tools", "--",
        "simulate", "--scenario", "V1cp", "--stop", str(closed_loop.STOP), "--step", str(closed_loop.STEP),
        "--fmu", str(fmu_dir() / "ForestryChassis"), "--outputs", ",".join(COMPARED), "--out", str(out),
    ]
    done = subprocess.run(command, cwd=REPOSITORY, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(command)} failed:\n{done.stderr}"
    lines = out.read_text().splitlines()
    names = lines[0].split(",")
    rust = dict(zip(names, np.array([[float(f) for f in line.split(",")] for line in lines[1:]]).T))
    chassis_values, controller_values = closed_loop.scenario(2.0, True)
    python = closed_loop.run_closed_loop(chassis_values, controller_values, grid_steps=True)
    assert len(rust["time"]) == len(python["time"])
    for name in COMPARED:
        np.testing.assert_array_equal(rust[name], python[name], err_msg=name)


def test_container_commands_reach_the_chassis(closed_loop_chassis):
    """The controller outputs the container exposes are finite and not all zero over a crossing
    with the container's start values only."""
    names = [f"leg[{i}].{c}Cylinder.velocity" for i in range(1, 5) for c in ("lift", "drop")]
    result = fmpy.simulate_fmu(closed_loop_chassis, stop_time=7.5, step_size=closed_loop.STEP,
                               output_interval=closed_loop.STEP, output=names)
    commands = np.column_stack([result[n] for n in names])
    assert np.all(np.isfinite(commands))
    assert np.max(np.abs(commands)) > 1e-3


def reduction(closed, locked_peak):
    return 100.0 * (1.0 - closed_loop.peak_joint_pitch(closed) / locked_peak)


def test_p1_without_preview_cuts_peak_joint_pitch_by_70_percent(locked):
    # The goal's reference is right: MODEL.md §11 P1 (tests/data/reference_peaks.json).
    assert locked[0.42] == pytest.approx(peak_deg("P1"), abs=TOLERANCE_DEG)
    assert reduction(master(0.42, False), locked[0.42]) >= 70.0


def test_v1_with_preview_cuts_peak_joint_pitch_by_40_percent(locked):
    # The -40 % goal rests on the locked V1 baseline: MODEL.md §11 V1 (reference_peaks.json).
    assert locked[2.0] == pytest.approx(peak_deg("V1"), abs=TOLERANCE_DEG)
    assert reduction(master(2.0, True), locked[2.0]) >= 40.0


def test_preview_helps_at_both_speeds(locked):
    """Knowing the obstacle is worth something: with preview the peak is lower than without."""
    for speed in (0.42, 2.0):
        assert reduction(master(speed, True), locked[speed]) > reduction(master(speed, False),
                                                                          locked[speed]) + 5.0


@pytest.mark.parametrize("order", closed_loop.ORDERS)
def test_p1_never_pushes_a_stroke_end_and_cuts_75_percent_under_both_master_orders(locked, order):
    """Issue 12, point 4: under a Gauss–Seidel and a Jacobi (parallel) master, at a constant
    7.5 ms, no communication step starts with a cylinder at a stroke end (within 1 µm) and a
    command that drives it further out at more than 1 mm/s, and the peak joint pitch of P1 is
    cut by at least 75 % against the locked legs."""
    chassis_values, controller_values = closed_loop.scenario(0.42, False)
    result = closed_loop.run_closed_loop(chassis_values, controller_values, order=order)
    assert closed_loop.stroke_pushes(result) == 0
    assert reduction(result, locked[0.42]) >= 75.0
    # The criterion can fire: the legs reach their stroke ends, and with the stroke ends moved
    # 1 mm inward (the rods then sit 1 mm outside them) the same run counts pushes.
    lengths = result["lengths"]
    strokes = result["strokes"]
    assert strokes == {"lift": (0.15, 0.25), "drop": (0.32, 0.48)}  # MODEL.md §2.3
    tops = [strokes[c][1] for _ in closed_loop.LEGS for c in closed_loop.CYLINDERS]
    assert np.any(lengths >= np.array(tops) - closed_loop.AT_STOP)
    shifted = dict(result, lengths=lengths + 1e-3)
    assert closed_loop.stroke_pushes(shifted) > 0


@pytest.mark.parametrize("order", closed_loop.ORDERS)
def test_the_scanner_preview_cuts_at_least_as_much_as_the_obstacle_parameters(locked, order):
    """Issue 18: the terrain preview from the chassis' scanner (the 32 scanner.*.height[k]
    outputs wired by name into the controller) cuts the peak joint pitch against locked legs at
    least as much as the obstacle-parameter preview did (docs/controller.md: P1 -91.4 / -89.5 %,
    V1 -49.9 / -48.5 %, Gauss-Seidel / Jacobi), and pushes no stroke end."""
    goals = {"gauss-seidel": (91.0, 50.0), "jacobi": (89.0, 48.0)}[order]
    cuts = {}
    for speed, goal in zip((0.42, 2.0), goals):
        for source in closed_loop.SOURCES:
            chassis_values, controller_values = closed_loop.scenario(speed, True, source)
            result = closed_loop.run_closed_loop(chassis_values, controller_values, order=order)
            assert closed_loop.stroke_pushes(result) == 0, (speed, source)
            cuts[speed, source] = reduction(result, locked[speed])
        assert cuts[speed, "scanner"] >= goal, cuts
    print(order, cuts)


def test_the_scanner_heights_reach_the_controller():
    """The wiring is by name: every scanner output of the chassis is a controller input, and the
    preview follows the ground it reads (a scanner that reads 0 everywhere, scanner.range = 50 m
    while the controller expects 3 m, makes a different run)."""
    chassis = {v.name: v for v in fmpy.read_model_description(str(fmu_path("ForestryChassis"))).modelVariables}
    to_controller = [v.name for v in fmpy.read_model_description(str(fmu_path("LevelingController"))).modelVariables
                     if v.causality == "input" and chassis[v.name].causality == "output"]
    scanner = [f"scanner.{side}.height[{k}]" for side in ("left", "right") for k in range(1, 17)]
    assert set(scanner) <= set(to_controller)
    chassis_values, controller_values = closed_loop.scenario(0.42, True)
    matched = closed_loop.run_closed_loop(chassis_values, controller_values, stop_time=7.5)
    mismatched = closed_loop.run_closed_loop(dict(chassis_values, **{"scanner.range": 50.0}),
                                             controller_values, stop_time=7.5)
    assert np.max(np.abs(matched["joint.pitch"] - mismatched["joint.pitch"])) > 1e-3


def test_a_stop_time_off_the_step_grid_runs_the_nearest_whole_steps():
    """1.004 s in 7.5 ms steps is 134 steps to 1.005 s: past the stop time, so the experiment
    must declare their end as its stopTime (the FMU refuses a step beyond it); 1.001 s is 133
    steps to 0.9975 s."""
    chassis_values, controller_values = closed_loop.scenario(0.42, False)
    for stop, steps in ((1.004, 134), (1.001, 133)):
        locked = closed_loop.run_locked(0.42, stop_time=stop)
        closed = closed_loop.run_closed_loop(chassis_values, controller_values, stop_time=stop)
        for result in (locked, closed):
            assert len(result["time"]) == steps + 1
            assert result["time"][-1] == pytest.approx(steps * closed_loop.STEP)


def test_closing_after_a_failed_call_keeps_the_first_error():
    """A step past the declared stopTime fails; close() must free the instance without the
    illegal fmi2Terminate's second exception (which hid the first)."""
    chassis = closed_loop.Slave(fmu_path("ForestryChassis"), "failing")
    chassis.fmu.setupExperiment(startTime=0.0, stopTime=0.01)
    chassis.fmu.enterInitializationMode()
    chassis.fmu.exitInitializationMode()
    with pytest.raises(fmpy.fmi1.FMICallException, match="fmi2DoStep"):
        try:
            chassis.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
        finally:
            chassis.close()
