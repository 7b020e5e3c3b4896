"""ClosedLoopChassis.ssp (`tools ssp`, tools/src/ssp.rs) read by two third-party SSP readers:

* fmpy 0.3.32's `fmpy.ssp`: `read_ssd` validates SystemStructure.ssd against the SSP 1.0 XML
  schemas it ships and parses the system; `simulate_ssp` runs it (fixed step, every FMU stepped
  with the inputs of the previous communication point). It applies none of the SSD's parameter
  bindings (neither `legs.mode = external` on the chassis nor the system's start values): the
  caller passes them as `parameter_set` and `input`.
* FMU Manipulation Toolbox 2.0 (`fmucontainer -container ClosedLoopChassis.ssp`, "ALPHA" SSP
  import): builds one FMU container from the SSP; it exposes the system's connectors (the driving
  inputs, `legs.mode` as a parameter) but applies no `ssv` parameter binding either, so the
  container's `legs.mode` starts at the chassis default and must be set to 1 by hand.

Both must see a system they can drive: every input of both FMUs is connected, the chassis'
drive.speed and steering.angle from inputs of the system (issue 19)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Component, Parameter, ParameterSet, get_connections, read_ssd

from conftest import REPOSITORY, fmu_dir

sys.path.insert(0, str(REPOSITORY / "tools" / "python"))
import closed_loop  # noqa: E402

SPEED = 0.42  # the chassis' start value of drive.speed, the system's start value (P runs)
# The chassis' port inputs of issue 14 (crane wrench, wheel torques), free in the closed loop.
PORT_INPUTS = ([f"crane.{kind}.{axis}" for kind in ("force", "torque") for axis in "xyz"]
               + [f"wheel[{i}].driveTorque" for i in range(1, 7)]
               + [f"leg[{i}].{cylinder}Cylinder.appliedForce" for i in range(1, 5)
                  for cylinder in ("lift", "drop")])
FREE_INPUTS = ["drive.speed", "steering.angle", *PORT_INPUTS]


@pytest.fixture(scope="module")
def ssp(tmp_path_factory) -> Path:
    """ClosedLoopChassis.ssp written afresh by `tools ssp` from the FMUs under test."""
    for name in ("ForestryChassis", "LevelingController"):
        if not (fmu_dir() / f"{name}.fmu").is_file():
            pytest.fail(f"{fmu_dir() / name}.fmu does not exist: run `cargo run --release -p tools -- build`")
    command = [os.environ.get("CARGO", "cargo"), "run", "--release", "--quiet", "-p", "tools", "--", "ssp"]
    done = subprocess.run(command, cwd=REPOSITORY, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(command)} failed:\n{done.stderr}"
    written = Path(done.stdout.strip().split(": ", 1)[0])
    copy = tmp_path_factory.mktemp("ssp") / written.name
    shutil.copyfile(written, copy)
    return copy


@pytest.fixture(scope="module")
def locked_peak() -> float:
    return closed_loop.peak_joint_pitch(closed_loop.run_locked(SPEED))


@pytest.fixture(scope="module")
def master() -> dict:
    """The Python Gauss–Seidel master of the same closed loop (P1, no preview)."""
    return closed_loop.run_closed_loop(*closed_loop.scenario(SPEED, False))


def peak(pitch) -> float:
    return float(np.degrees(np.max(np.abs(pitch - pitch[0]))))


def bound_values(element) -> dict:
    return {p.name: p.value for binding in element.parameterBindings
            for parameter_set in binding.parameterValues for p in parameter_set.parameters}


def test_fmpy_validates_the_ssd_and_reads_a_system_it_can_drive(ssp):
    ssd = read_ssd(str(ssp), validate=True)  # raises on any SSP 1.0 schema violation
    system = ssd.system
    assert [(c.name, c.kind) for c in system.connectors] == [
        *[(name, "input") for name in FREE_INPUTS], ("legs.mode", "parameter"),
        ("scanner.range", "parameter")]
    assert bound_values(system) == {"drive.speed": "0.42", "steering.angle": "0.0",
                                    **{name: "0.0" for name in PORT_INPUTS}, "legs.mode": "external",
                                    "scanner.range": "3.0"}
    components = {e.name: e for e in system.elements if isinstance(e, Component)}
    assert sorted(components) == ["chassis", "controller"]
    assert bound_values(components["chassis"]) == {"legs.mode": "external"}
    # fmpy's own resolution of the connections: end connector -> start connector.
    driven_by = {(end.parent.name, end.name): (start.parent.name, start.name)
                 for start, end in get_connections(system)}
    unpacked = fmpy.extract(str(ssp))
    try:
        for component in components.values():
            description = fmpy.read_model_description(os.path.join(unpacked, component.source))
            for variable in description.modelVariables:
                if variable.causality == "input":
                    assert (component.name, variable.name) in driven_by, \
                        f"{component.name}.{variable.name} is not driven"
    finally:
        shutil.rmtree(unpacked, ignore_errors=True)
    for name in FREE_INPUTS:
        assert driven_by[("chassis", name)] == (system.name, name)
    # One scanner.range of the system reaches both (as fmpy parsed the connections; its
    # get_connections follows inputs only): the controller files the scans where the chassis'
    # scanner takes them.
    range_ends = sorted(c.endElement for c in system.connections
                        if c.startElement is None and c.startConnector == "scanner.range"
                        and c.endConnector == "scanner.range")
    assert range_ends == ["chassis", "controller"]


def fmpy_ssp_run(ssp, legs_mode=None):
    parameter_set = None
    if legs_mode is not None:
        parameter_set = ParameterSet(name="set by hand")
        mode = Parameter(name="chassis.legs.mode")
        mode.value = legs_mode  # fmpy sets an enumeration with fmi2SetInteger(int(value))
        parameter_set.parameters.append(mode)
    return simulate_ssp(str(ssp), stop_time=closed_loop.STOP, step_size=closed_loop.STEP,
                        parameter_set=parameter_set, input={"drive.speed": lambda t: SPEED})


def test_fmpy_simulates_the_ssp_once_legs_mode_is_set_by_hand(ssp, locked_peak, master):
    result = fmpy_ssp_run(ssp, legs_mode=1)
    assert np.all(result["drive.speed"] == SPEED)
    closed = peak(result["chassis.joint.pitch"])
    # The issue-7 goal of the closed loop (P1 without preview: at least -70 % against locked legs)
    # holds under fmpy's coupling too (inputs one communication step older than the master's).
    assert closed <= 0.3 * locked_peak, (closed, locked_peak)
    np.testing.assert_allclose(result["chassis.distance"][-1], master["distance"][-1], rtol=0.01)
    # Without the hand-set legs.mode fmpy leaves the chassis at its default (the paper's schedule,
    # P3): the SSD's binding legs.mode = external is not applied, the controller is ignored.
    ignored = peak(fmpy_ssp_run(ssp)["chassis.joint.pitch"])
    assert ignored > 2.0 * closed, (ignored, closed)


def test_fmu_manipulation_toolbox_builds_a_container_with_the_driving_inputs(ssp, tmp_path, locked_peak):
    fmucontainer = Path(sys.executable).parent / "fmucontainer"
    if not fmucontainer.is_file():
        pytest.fail(f"{fmucontainer} does not exist: install tests/python/requirements.txt")
    work = tmp_path / "container"
    work.mkdir()
    shutil.copyfile(ssp, work / ssp.name)
    done = subprocess.run([str(fmucontainer), "-container", f"{ssp.name}:{closed_loop.STEP}",
                           "-fmu-directory", str(work)], cwd=work, capture_output=True, text=True)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log
    assert "Input 'Port" not in log, log  # "Input 'Port ForestryChassis.fmu/drive.speed' is not connected"
    container = work / ssp.with_suffix(".fmu").name
    description = fmpy.read_model_description(str(container))
    exposed = {v.name: (v.causality, v.start) for v in description.modelVariables
               if v.causality in ("input", "parameter")}
    # The system's scanner.range (both FMUs'), at the FMUs' start value: no binding applied.
    range_causality, range_start = exposed.pop("scanner.range")
    assert range_causality == "parameter" and float(range_start) == 3.0
    assert exposed == {"drive.speed": ("input", "0.42"), "steering.angle": ("input", "0"),
                       **{name: ("input", "0") for name in PORT_INPUTS},
                       "legs.mode": ("parameter", "3")}  # 3: the chassis default, not the SSD's binding
    result = fmpy.simulate_fmu(str(container), stop_time=closed_loop.STOP, step_size=closed_loop.STEP,
                               output_interval=closed_loop.STEP, start_values={"legs.mode": 1},
                               output=["forestrychassis.joint.pitch"])
    assert peak(result["forestrychassis.joint.pitch"]) <= 0.3 * locked_peak
