"""The worker side of a design study (tools/python/study.py): runs a batch of runs through the
FMUs' C API and returns one row per run.

What makes it fast (docs/studies.md, "Throughput"):

* each worker process (and thread) loads each FMU once, keyed by its GUID and the file's
  SHA-256 (a rebuild with the same interface keeps the GUID), and reuses the
  instance: `fmi2Reset` between runs, a fresh instance only after a failed run;
* the FMU files travel with the tasks (scattered once by the client), so workers need no
  shared file system and no copy of the repository;
* the loop calls the FMU's C functions directly (fmpy's FMU2Slave loads the library and
  instantiates; the loop takes its `fmi2DoStep`, `fmi2GetReal`, `fmi2SetReal` entry points with
  plain-address prototypes), and reads only the outputs the metrics need, with one `fmi2GetReal`
  per step into a preallocated row of a numpy array.

The communication points are t_k = k·h with steps t_k+1 − t_k, as fmpy's simulate_fmu and the
closed-loop master (closed_loop.run_closed_loop with grid_steps) step, and the closed loop is
exchanged in closed_loop.py's Gauss–Seidel order (chassis step, controller step, chassis outputs
to the controller, controller outputs to the chassis), so a row's metrics equal a single run's
bit for bit (study.single_run; tests/python/test_study.py).
"""

from __future__ import annotations

import collections
import ctypes
import os
import socket
import tempfile
import threading
import time
from ctypes import c_double, c_int, c_size_t, c_void_p
from pathlib import Path

import numpy as np

import closed_loop
import fmu_callbacks
import study_metrics

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FMI2_WARNING = 1
FMI2_TRUE = 1

# Prototypes with plain addresses: no ctypes conversion of arrays per call.
_DO_STEP = ctypes.CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)
_ARRAY_CALL = ctypes.CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_COMPONENT_CALL = ctypes.CFUNCTYPE(c_int, c_void_p)
_SETUP = ctypes.CFUNCTYPE(c_int, c_void_p, c_int, c_double, c_double, c_int, c_double)

_INSTANCES: dict = {}  # (thread, role, identity) -> Instance
_FILES: dict = {}  # identity -> path of the FMU file on this worker


class RunFailed(Exception):
    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status = status


def _entry(dll, name: str, prototype):
    return prototype(ctypes.cast(getattr(dll, name), c_void_p).value)


class Instance:
    """One FMU instance, instantiated once, reset between runs."""

    def __init__(self, path: Path, role: str):
        self.messages = collections.deque(maxlen=6)

        def log(status: int, text: str):
            if status >= FMI2_WARNING:
                self.messages.append(f"[{STATUS_NAMES[min(status, 5)]}] {text}")

        # Routed by fmu_callbacks: two instances per worker (chassis and controller) each keep
        # their own messages (fmpy's proxy alone would send both to the newer one).
        self._callbacks = fmu_callbacks.Callbacks(log)
        self.callbacks = self._callbacks.functions
        self.slave = closed_loop.Slave(path, role, callbacks=self.callbacks)
        self.role = role
        self.component = self.slave.fmu.component
        dll = self.slave.fmu.dll
        self.do_step = _entry(dll, "fmi2DoStep", _DO_STEP)
        self.get_real = _entry(dll, "fmi2GetReal", _ARRAY_CALL)
        self.set_real = _entry(dll, "fmi2SetReal", _ARRAY_CALL)
        self.set_integer = _entry(dll, "fmi2SetInteger", _ARRAY_CALL)
        self.set_boolean = _entry(dll, "fmi2SetBoolean", _ARRAY_CALL)
        self.reset = _entry(dll, "fmi2Reset", _COMPONENT_CALL)
        self.enter_initialization = _entry(dll, "fmi2EnterInitializationMode", _COMPONENT_CALL)
        self.exit_initialization = _entry(dll, "fmi2ExitInitializationMode", _COMPONENT_CALL)
        self.setup_experiment = _entry(dll, "fmi2SetupExperiment", _SETUP)
        self.used = False

    def check(self, status: int, call: str) -> bool:
        """True for a warning (the run goes on, flagged); raises for Discard and worse."""
        if status == 0:
            return False
        if status == FMI2_WARNING:
            return True
        detail = " | ".join(self.messages) or "(no message logged)"
        raise RunFailed(STATUS_NAMES[min(status, 5)].lower(),
                        f"{self.role}: {call} returned fmi2{STATUS_NAMES[min(status, 5)]}: {detail}")

    def references(self, names: list):
        array = (ctypes.c_uint * len(names))(*self.slave.references(names))
        return array, ctypes.addressof(array)

    def prepare(self, values: dict, stop_time: float) -> bool:
        """fmi2Reset (from the second run on), setup, start values, initialization: the calls
        and order of fmpy's simulate_fmu (no tolerance, the stop time defined)."""
        warned = False
        self.messages.clear()
        if self.used:
            warned |= self.check(self.reset(self.component), "fmi2Reset")
        self.used = True
        warned |= self.check(self.setup_experiment(self.component, 0, 0.0, 0.0, 1, stop_time),
                             "fmi2SetupExperiment")
        for name, value in values.items():
            variable = self.slave.variables[name]
            reference = ctypes.c_uint(variable.valueReference)
            if variable.type == "Real":
                data, setter = c_double(value), self.set_real
            elif variable.type == "Boolean":
                data, setter = c_int(1 if value else 0), self.set_boolean
            else:
                data, setter = c_int(value), self.set_integer
            warned |= self.check(setter(self.component, ctypes.addressof(reference), 1,
                                        ctypes.addressof(data)), f"setting {name} = {value!r}")
        warned |= self.check(self.enter_initialization(self.component), "fmi2EnterInitializationMode")
        warned |= self.check(self.exit_initialization(self.component), "fmi2ExitInitializationMode")
        return warned

    def close(self) -> None:
        try:
            self.slave.close()
        except Exception:  # a failed instance may refuse fmi2Terminate; it is dropped anyway
            pass


def _fmu_file(identity: str, blob: bytes) -> Path:
    """The FMU file on this worker, written once per identity (GUID and content hash: a rebuilt
    FMU whose interface, and so GUID, is unchanged is another file)."""
    path = _FILES.get(identity)
    if path is None or not path.is_file():
        folder = Path(tempfile.gettempdir()) / f"fcl-study-{os.getuid()}"
        folder.mkdir(exist_ok=True)
        path = folder / f"{identity}.fmu"
        if not path.is_file():
            partial = path.with_suffix(f".{os.getpid()}.part")
            partial.write_bytes(blob)
            partial.replace(path)
        _FILES[identity] = path
    return path


def instance(role: str, identity: str, blob: bytes) -> Instance:
    key = (threading.get_ident(), role, identity)
    found = _INSTANCES.get(key)
    if found is None:
        found = _INSTANCES[key] = Instance(_fmu_file(identity, blob), role)
    return found


def _drop(role: str, identity: str) -> None:
    found = _INSTANCES.pop((threading.get_ident(), role, identity), None)
    if found is not None:
        found.close()


def simulate(task: dict, chassis: Instance, controller: Instance | None, outputs: list,
             timed: bool = False) -> tuple[np.ndarray, bool, float]:
    """Steps one run; returns (the outputs at every communication point, one row each; whether
    a call warned; the seconds spent inside the FMUs' step/get/set calls when `timed`)."""
    step, stop = task["step"], task["stop_time"]
    steps = int(round(stop / step))
    warned = chassis.prepare(task["chassis"], stop)
    get_real, set_real, do_step = chassis.get_real, chassis.set_real, chassis.do_step
    component = chassis.component
    clock = time.perf_counter
    inside = 0.0
    if controller is not None:
        warned |= controller.prepare(task["controller"], stop)
        to_controller, to_chassis = closed_loop.wiring(chassis.slave, controller.slave)
        # The ctypes arrays live as long as these locals: over the whole loop.
        measured, measured_address = chassis.references(to_controller)
        measured_in, measured_in_address = controller.references(to_controller)
        command, command_address = controller.references(to_chassis)
        command_in, command_in_address = chassis.references(to_chassis)
        held = np.zeros(len(to_chassis))
        sample = np.zeros(len(to_controller))
        held_address, sample_address = held.ctypes.data, sample.ctypes.data
        measured_count, command_count = len(to_controller), len(to_chassis)
    references, references_address = chassis.references(outputs)
    count = len(outputs)
    rows = np.empty((steps + 1, count))
    base, stride = rows.ctypes.data, count * rows.itemsize
    warned |= chassis.check(get_real(component, references_address, count, base), "fmi2GetReal")
    for k in range(steps):
        t = k * step
        h = (k + 1) * step - t
        row = base + (k + 1) * stride
        began = clock() if timed else 0.0
        if controller is None:
            status = do_step(component, t, h, FMI2_TRUE)
            if status:
                warned |= chassis.check(status, f"fmi2DoStep at t = {t:.4f} s")
            status = get_real(component, references_address, count, row)
        else:
            status = do_step(component, t, h, FMI2_TRUE)
            if status:
                warned |= chassis.check(status, f"fmi2DoStep at t = {t:.4f} s")
            status = controller.do_step(controller.component, t, h, FMI2_TRUE)
            if status:
                warned |= controller.check(status, f"fmi2DoStep at t = {t:.4f} s")
            # closed_loop.py's exchange; the metrics' outputs are read after it, as the master
            # records them (some, like the tyre forces, feel the new cylinder velocities at once).
            status = max(  # the worst status of the exchange (fmi2OK = 0 < Warning < Discard ...)
                get_real(component, measured_address, measured_count, sample_address),
                controller.set_real(controller.component, measured_in_address, measured_count,
                                    sample_address),
                controller.get_real(controller.component, command_address, command_count,
                                    held_address),
                set_real(component, command_in_address, command_count, held_address),
                get_real(component, references_address, count, row))
        if status:
            warned |= chassis.check(status, f"reading or exchanging values at t = {t + h:.4f} s")
        if timed:
            inside += clock() - began
    return rows, warned, inside


def run_batch(tasks: list, fmus: dict, metrics: list, outputs: list, timed: bool = False) -> list:
    """The rows of a batch of runs. `fmus`: role -> (identity, the FMU file's bytes); the
    identity (study.fmu_identity: GUID and SHA-256 of the file) keys the file and instances."""
    where = f"{socket.gethostname()}:{os.getpid()}"
    rows = []
    for task in tasks:
        began, cpu_began = time.perf_counter(), time.thread_time()
        row = {"run_id": task["run_id"], "status": "ok", "message": "", "worker": where}
        try:
            chassis = instance("chassis", *fmus["chassis"])
            controller = (instance("controller", *fmus["controller"])
                          if task["coupling"] == "closed-loop" else None)
            values, warned, inside = simulate(task, chassis, controller, outputs, timed)
            if warned:
                row["status"] = "warning"
                row["message"] = " | ".join(chassis.messages) or "fmi2Warning"
            trajectory = study_metrics.Trajectory(
                {**{name: values[:, i] for i, name in enumerate(outputs)},
                 "time": np.arange(values.shape[0]) * task["step"]}, task["geometry"])
            row.update(study_metrics.compute(metrics, trajectory))
            if timed:
                row["fmu_time"] = inside
                # CPU seconds of this thread: what the run costs whatever share of the cores
                # the machine's other load leaves it.
                row["cpu_time"] = time.thread_time() - cpu_began
        except RunFailed as failure:
            row["status"], row["message"] = failure.status, str(failure)
            _drop("chassis", fmus["chassis"][0])
            if "controller" in fmus:
                _drop("controller", fmus["controller"][0])
        except Exception as error:  # noqa: BLE001 - any other failure is recorded with its row
            row["status"], row["message"] = "error", f"{type(error).__name__}: {error}"
            _drop("chassis", fmus["chassis"][0])
            if "controller" in fmus:
                _drop("controller", fmus["controller"][0])
        row["wall_time"] = time.perf_counter() - began
        rows.append(row)
    return rows
