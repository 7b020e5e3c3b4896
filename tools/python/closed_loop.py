"""Closed-loop co-simulation of ForestryChassis and LevelingController with fmpy's low-level API.

Master algorithm (fixed communication step h, default 7.5 ms; Gauss–Seidel, chassis -> controller):

    t0: both FMUs instantiated, parameters and start values set (chassis legs.mode = 1),
        initialized. Nothing is exchanged yet: the chassis starts with its leg velocities at
        their start value 0, and the controller has no sample.
    for k = 0, 1, ...:
        1. chassis.doStep(t_k, h)          leg velocities held from the last exchange
        2. controller.doStep(t_k, h)       commits the sample of t_k (if there is one)
        3. chassis -> controller           controller inputs <- chassis outputs at t_k+1
        4. controller -> chassis           chassis inputs <- controller outputs, which the
                                           controller computes from the inputs just set

The FMUs are wired by name: every controller input is named after the chassis output it reads
(the attitudes, cylinder lengths, distance, speed and the 32 terrain-scanner heights),
every controller output `leg[i].*Cylinder.velocity` after the chassis input it drives. The
controller's outputs depend directly on its inputs (it evaluates each sample as it arrives and
commits it at its next doStep), so passing the chassis outputs first (3) and the controller's
second (4) closes the loop at every communication point without a step of delay: the chassis
moves over [t_k+1, t_k+2] with commands computed from its own state at t_k+1. This is also
exactly the order of fmpy's FMU container (container.py): both give the same numbers to the bit.

With `order="jacobi"` (`--jacobi`) the master is parallel instead, as FMU Manipulation Toolbox's
default container and many masters are: both FMUs step on the last exchange, then all outputs
are read and all inputs set at once:

    for k = 0, 1, ...:
        1. chassis.doStep(t_k, h), controller.doStep(t_k, h)
        2. read chassis outputs at t_k+1 and controller outputs (computed from the sample of t_k)
        3. controller inputs <- chassis outputs, chassis inputs <- controller outputs

so the chassis moves over [t_k+1, t_k+2] with commands computed from its state at t_k: one step
older than the cylinder lengths they are applied from. The controller's stroke limiting is
conservative enough for both orders (docs/controller.md); `stroke_pushes` counts the steps that
drive a cylinder at a stroke end further out.

Usage:
    python tools/python/closed_loop.py --speed 0.42            # P1, no terrain preview
    python tools/python/closed_loop.py --speed 2.0 --preview   # V1, preview from the scanner
    python tools/python/closed_loop.py --speed 2.0 --preview --source obstacle   # obstacle known
    python tools/python/closed_loop.py --jacobi                # P1 under a Jacobi master
"""

from __future__ import annotations

import argparse
import os
import shutil
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

REPOSITORY = Path(__file__).resolve().parents[2]
STEP = 0.0075
STOP = 15.0
# Recorded chassis outputs.
RECORDED = [
    "joint.pitch",
    "joint.roll",
    "rearFrame.pitch",
    "rearFrame.roll",
    "rearFrame.z",
    "frontFrame.z",
    "distance",
    "leg[1].liftCylinder.length",
    "leg[1].dropCylinder.length",
    "leg[3].liftCylinder.length",
    "leg[3].dropCylinder.length",
]
LEGS = range(1, 5)
CYLINDERS = ("lift", "drop")
# Every cylinder, leg by leg: the chassis' length outputs and the controller's velocity outputs.
LENGTHS = [f"leg[{i}].{c}Cylinder.length" for i in LEGS for c in CYLINDERS]
VELOCITIES = [f"leg[{i}].{c}Cylinder.velocity" for i in LEGS for c in CYLINDERS]
# The stroke ends (MODEL.md §2.3): fixed in the chassis, stated to the controller by its
# parameters of these names; read from the controller instance of each run.
STROKE_ENDS = [f"{c}Cylinder.{end}Length" for c in CYLINDERS for end in ("min", "max")]
ORDERS = ("gauss-seidel", "jacobi")


def fmu_dir() -> Path:
    """target/fmu (honours $FMU_DIR and $CARGO_TARGET_DIR like the tests)."""
    if os.environ.get("FMU_DIR"):
        return Path(os.environ["FMU_DIR"])
    target = os.environ.get("CARGO_TARGET_DIR")
    base = Path(target) if target else REPOSITORY / "target"
    if not base.is_absolute():
        base = REPOSITORY / base
    return base / "fmu"


def obstacle_x(speed: float) -> float:
    """MODEL.md §6.3 placement: the front wheel first touches the obstacle at 3.8 s."""
    return speed * 3.8 + 0.0478


# LevelingController's preview.source: the chassis' terrain scanner (default; its 32 heights are
# wired by name like every other input) or the obstacle's parameters known exactly.
SOURCES = {"scanner": 0, "obstacle": 1}


def scenario(speed: float, preview: bool, source: str = "scanner") -> tuple[dict, dict]:
    """Start values of chassis and controller for one closed-loop scenario (`source`: where the
    terrain preview's ground comes from, "scanner" or "obstacle")."""
    x = obstacle_x(speed)
    chassis = {"legs.mode": 1, "drive.speed": speed, "obstacle.x": x}
    controller = {"preview.enabled": preview, "preview.source": SOURCES[source], "obstacle.x": x}
    return chassis, controller


class Slave:
    """One FMU instance with name-based access to its variables."""

    def __init__(self, path: Path, instance_name: str, callbacks=None):
        """`callbacks`: fmpy's fmi2CallbackFunctions (default: fmpy's, which print the log)."""
        self.description = read_model_description(str(path))
        self.unzipped = extract(str(path))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.fmu = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=self.unzipped,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.fmu.instantiate(callbacks=callbacks)

    def set(self, values: dict) -> None:
        for name, value in values.items():
            variable = self.variables[name]
            vr = [variable.valueReference]
            if variable.type == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif variable.type in ("Integer", "Enumeration"):
                self.fmu.setInteger(vr, [int(value)])
            elif variable.type == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                raise ValueError(f"{name}: type {variable.type} is not supported")

    def references(self, names: list) -> list:
        return [self.variables[n].valueReference for n in names]

    def close(self) -> None:
        """Terminate, free and delete the extracted FMU. After a call that failed, the instance
        is in the Error state, where fmi2Terminate is illegal (FMI 2.0 state table): its refusal
        is ignored (raised from a `finally`, it would hide the exception that got there), and
        the instance is freed all the same."""
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.unzipped, ignore_errors=True)


def nearest_whole_steps(stop_time: float, step: float) -> tuple:
    """The number of communication steps of length `step` that come closest to `stop_time` (at
    least one; study_spec.whole_steps rounds up instead, the grid every study master shares),
    and the experiment's stop time to declare for them: their end, a relative 1e-12
    later, so that an end rounded past `stop_time` (1.004 s in 7.5 ms steps is 134 steps to
    1.005 s) is not a step beyond the declared stopTime, which the FMU refuses."""
    steps = max(1, int(round(stop_time / step)))
    return steps, steps * step * (1.0 + 1e-12)


def initialize(slaves: tuple, stop_time: float) -> None:
    """Set up, set the start values of and initialize each (slave, values) pair."""
    for slave, values in slaves:
        slave.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        slave.set(values)
        slave.fmu.enterInitializationMode()
        slave.fmu.exitInitializationMode()


def stroke_ends(controller: Slave) -> dict:
    """(min, max) length per cylinder kind, as the controller instance states them."""
    ends = controller.fmu.getReal(controller.references(STROKE_ENDS))
    return {c: (ends[2 * i], ends[2 * i + 1]) for i, c in enumerate(CYLINDERS)}


def wiring(chassis: Slave, controller: Slave) -> tuple[list, list]:
    """(names chassis -> controller, names controller -> chassis), connected by equal names."""
    to_controller, to_chassis = [], []
    for v in controller.description.modelVariables:
        partner = chassis.variables.get(v.name)
        if v.causality == "input":
            if partner is None or partner.causality != "output":
                raise ValueError(f"controller input {v.name} has no chassis output")
            to_controller.append(v.name)
        elif v.causality == "output" and partner is not None and partner.causality == "input":
            to_chassis.append(v.name)
    return to_controller, to_chassis


def run_closed_loop(
    chassis_values: dict,
    controller_values: dict,
    stop_time: float = STOP,
    step: float = STEP,
    directory: Path | None = None,
    grid_steps: bool = False,
    order: str = "gauss-seidel",
    recorded: list | None = None,
    paths: tuple | None = None,
) -> dict:
    """The closed loop of the module docstring (`order` "gauss-seidel" or "jacobi"); returns the
    recorded chassis outputs at every communication point (numpy arrays, key "time" included),
    "lengths" (every cylinder length, columns LENGTHS) and "commands" (row k: the cylinder
    velocities the chassis holds over the step from t_k, columns VELOCITIES).

    Every step is `step` long (as in fmpy's container). With `grid_steps`, step k is instead
    (k+1)·step − k·step, which differs by an ulp now and then: the grid of fmpy's simulate_fmu
    and of the Rust runner of `tools reproduce`, which then agree with this loop to the bit.

    `recorded`: the chassis outputs to record (default RECORDED); `paths`: the chassis and
    controller FMU files (default ForestryChassis.fmu and LevelingController.fmu in
    `directory`)."""
    if order not in ORDERS:
        raise ValueError(f"order {order!r} is none of {ORDERS}")
    directory = directory or fmu_dir()
    recorded = list(RECORDED if recorded is None else recorded)
    chassis_path, controller_path = paths or (directory / "ForestryChassis.fmu",
                                              directory / "LevelingController.fmu")
    chassis = Slave(chassis_path, "chassis")
    controller = Slave(controller_path, "controller")
    try:
        to_controller, to_chassis = wiring(chassis, controller)
        measured_vr = chassis.references(to_controller)
        measured_in_vr = controller.references(to_controller)
        command_vr = controller.references(to_chassis)
        command_in_vr = chassis.references(to_chassis)
        recorded_vr = chassis.references(recorded)
        lengths_vr = chassis.references(LENGTHS)
        held_vr = chassis.references(VELOCITIES)
        steps, stop_time = nearest_whole_steps(stop_time, step)
        initialize(((chassis, chassis_values), (controller, controller_values)), stop_time)
        strokes = stroke_ends(controller)
        rows = [chassis.fmu.getReal(recorded_vr)]
        lengths = [chassis.fmu.getReal(lengths_vr)]
        commands = [chassis.fmu.getReal(held_vr)]
        for k in range(steps):
            t = k * step
            h = (k + 1) * step - t if grid_steps else step
            chassis.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            controller.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            if order == "jacobi":
                measured = chassis.fmu.getReal(measured_vr)
                command = controller.fmu.getReal(command_vr)
                controller.fmu.setReal(measured_in_vr, measured)
                chassis.fmu.setReal(command_in_vr, command)
            else:
                controller.fmu.setReal(measured_in_vr, chassis.fmu.getReal(measured_vr))
                chassis.fmu.setReal(command_in_vr, controller.fmu.getReal(command_vr))
            rows.append(chassis.fmu.getReal(recorded_vr))
            lengths.append(chassis.fmu.getReal(lengths_vr))
            commands.append(chassis.fmu.getReal(held_vr))
    finally:
        chassis.close()
        controller.close()
    data = np.array(rows)
    result = {name: data[:, i] for i, name in enumerate(recorded)}
    result["time"] = np.arange(len(rows)) * step
    result["lengths"] = np.array(lengths)
    result["commands"] = np.array(commands)
    result["strokes"] = strokes
    return result


# A cylinder within this of a stroke end is on it (m); the controller lands 0.1 µm short.
AT_STOP = 1e-6
# Commanded further out than this at a stroke end counts as pushing the stop (m/s).
PUSH_SPEED = 1e-3


def stroke_pushes(result: dict) -> int:
    """Communication steps in which some cylinder is at a stroke end (within AT_STOP) at the
    step's start and the command held over the step drives it further out at more than
    PUSH_SPEED (issue 12, point 4)."""
    lengths, commands = result["lengths"][:-1], result["commands"][:-1]
    strokes = result["strokes"]
    low = np.array([strokes[c][0] for _ in LEGS for c in CYLINDERS])
    high = np.array([strokes[c][1] for _ in LEGS for c in CYLINDERS])
    pushing = ((lengths <= low + AT_STOP) & (commands < -PUSH_SPEED)) | (
        (lengths >= high - AT_STOP) & (commands > PUSH_SPEED))
    return int(np.count_nonzero(pushing.any(axis=1)))


def run_locked(speed: float, stop_time: float = STOP, step: float = STEP,
               directory: Path | None = None) -> dict:
    """The chassis alone with the legs locked (FC-3DOF), for the comparison."""
    directory = directory or fmu_dir()
    chassis = Slave(directory / "ForestryChassis.fmu", "locked")
    try:
        steps, stop_time = nearest_whole_steps(stop_time, step)
        chassis.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        chassis.set({"legs.mode": 0, "drive.speed": speed, "obstacle.x": obstacle_x(speed)})
        chassis.fmu.enterInitializationMode()
        chassis.fmu.exitInitializationMode()
        vr = chassis.references(RECORDED)
        rows = [chassis.fmu.getReal(vr)]
        for k in range(steps):
            chassis.fmu.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            rows.append(chassis.fmu.getReal(vr))
    finally:
        chassis.close()
    data = np.array(rows)
    result = {name: data[:, i] for i, name in enumerate(RECORDED)}
    result["time"] = np.arange(len(rows)) * step
    return result


def peak_joint_pitch(result: dict) -> float:
    """max over the communication points of |joint.pitch(t) - joint.pitch(0)|, in degrees."""
    pitch = np.asarray(result["joint.pitch"])
    return float(np.degrees(np.max(np.abs(pitch - pitch[0]))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--speed", type=float, default=0.42, help="drive speed (m/s)")
    parser.add_argument("--preview", action="store_true", help="terrain preview on")
    parser.add_argument("--source", choices=sorted(SOURCES), default="scanner",
                        help="the terrain preview's ground: the chassis' scanner or the obstacle's parameters")
    parser.add_argument("--stop", type=float, default=STOP)
    parser.add_argument("--jacobi", action="store_true",
                        help="parallel (Jacobi) master instead of Gauss–Seidel")
    parser.add_argument("--csv", type=Path, help="write the closed-loop outputs here")
    args = parser.parse_args()
    chassis_values, controller_values = scenario(args.speed, args.preview, args.source)
    order = "jacobi" if args.jacobi else "gauss-seidel"
    closed = run_closed_loop(chassis_values, controller_values, stop_time=args.stop, order=order)
    locked = run_locked(args.speed, stop_time=args.stop)
    peak, reference = peak_joint_pitch(closed), peak_joint_pitch(locked)
    print(f"v = {args.speed} m/s, preview {'on' if args.preview else 'off'}, {order}: peak joint "
          f"pitch {peak:.3f} deg, locked legs {reference:.3f} deg, change "
          f"{100 * (peak / reference - 1):+.1f} %, steps pushing a stroke end "
          f"{stroke_pushes(closed)}")
    if args.csv:
        names = ["time"] + RECORDED
        np.savetxt(args.csv, np.column_stack([closed[n] for n in names]), delimiter=",",
                   header=",".join(names), comments="")


if __name__ == "__main__":
    main()
