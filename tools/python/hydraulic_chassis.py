"""ForestryChassis with force-driven legs (legs.mode = 5, issue 14) on eight valve-controlled
hydraulic cylinders, levelled by LevelingController through the valves: P1 (100 mm obstacle,
0.42 m/s) with the closed-loop levelling of closed_loop.py, but the cylinders are now a
hydraulic model in the master instead of ideal velocity sources.

Causality of the coupling (no variable is computed on two sides):

    ForestryChassis.fmu (legs.mode = 5)                 hydraulics (this script's ODE)
      inputs  leg[i].*Cylinder.appliedForce  <--------  F = pA·AA - pB·AB - b·L'
      outputs leg[i].*Cylinder.length        -------->  chamber volumes, displaced flow A·L'
              leg[i].*Cylinder.lengthRate    -------->  seal friction b·L' (the flow conjugate
                                                        to F: the power is F·L')
              attitudes, lengths, scanner    -------->  LevelingController.fmu (inputs by name)
    LevelingController.fmu
      outputs leg[i].*Cylinder.velocity      -------->  valve electronics: spool u_i from the
                                                        commanded velocity (flow matching)

Each of the eight cylinders is the model of hydraulic_leg.py (a critically centred 4/3
proportional valve with orifice flow, two compressible chambers with dead volumes, piston
leakage, seal friction), vectorised over the cylinders with numpy (`CylinderBank`; the test
checks it against hydraulic_leg.Cylinder to rounding). The controller commands velocities (it
was designed for ideal velocity sources, legs.mode = 1); the valve electronics turn a
commanded velocity v into the spool opening that gives it in steady state under the cylinder's
present load F (`spool_for_velocity`: both metering edges open by u, flow Kv·u·√Δp through
each, F balanced by the chamber pressures), clipped to [-1, 1]. A zero command closes the
valve: the oil columns lock the leg (up to the leakage).

The communication step it needs, and why. The chassis holds each applied force constant over
a communication step, and the hydraulics see the leg's motion only at the step's end. The leg
rides the oil spring of its cylinders, k = β·(AA²/VA + AB²/VB) ≈ 6 MN/m here, and its
lightest mode, the rotary structure (m ≈ 1.4 kg in cylinder-length coordinates, the force
legs' section of docs/chassis-model.md), oscillates on it at ω = √(k/m) ≈ 2070 rad/s (330 Hz).

  * Held forces (`coupling="held"`): the force F(t_k) held over [t_k, t_k+1] lags the motion
    by h/2 on average, and on a spring a lag τ is a negative damping k·τ. The exchange is
    stable only while the seal friction b outweighs it, b > k·h/2: h < 2·b/k = 0.167 ms
    (`critical_steps`). Measured over P1: 0.15 ms runs, 0.1875 ms rings up on the obstacle
    until a force leaves the chassis' input range (±10⁵ N).
  * Extrapolated forces (`coupling="extrapolated"`, the default): the master applies the
    force's mid-step value predicted from its own rate, F(t_k) + (h/2)·Ḟ(t_k) (Ḟ from the
    chamber pressures' rates at the measured L'), which removes the lag to first order. The
    exchange then behaves like the leapfrog scheme on the oil spring, whose limit is ω·h < 2:
    h < 2/ω = 0.97 ms. Measured: 0.75 ms runs, 0.94 ms diverges at once; at 0.5 ms (STEP)
    the P1 peak is within 0.005° of the held coupling's at 0.125 ms.

So the chassis and the hydraulics are exchanged at a fine communication step, while the
controller keeps its own sample period (7.5 ms, CONTROL_PERIOD) and its commands are held over
it. Neither limit is the chamber pressures' own: given the motion, the pressure equations are
integrated inside each step by an exponential Euler step with the displaced volume exact
(`CylinderBank.advance`), stable at any step. The stiff part is the mechanical–hydraulic loop,
which crosses the FMU boundary: a master that can only hold inputs constant (the chassis
cannot interpolate them) can predict the force, not integrate the loop implicitly.

Master algorithm (Gauss–Seidel as closed_loop.py; T = CONTROL_PERIOD, h = STEP, T = N·h):

    t0: both FMUs initialized (chassis legs.mode = 5, static start at the neutral pose); the
        chassis reports the holding forces leg[i].*Cylinder.force; the chamber pressures are set
        to give them (rod sides at a third of the supply) and they are the first applied forces.
        The controller has no sample yet: the valve commands are 0 (closed) over [0, T].
    for j = 0, 1, ...  (controller samples at t_j = j·T):
        1. u = spool_for_velocity(v_j, F(t_j))           valve electronics, held over T
        for k = 0 … N-1  (t = t_j + k·h):
            2. chassis.doStep(t, h)                      forces held over the step
            3. chassis -> hydraulics: L(t+h), L'(t+h)
            4. hydraulics over [t, t+h]: L linear from L(t) to L(t+h), u held
            5. hydraulics -> chassis: F = pA·AA - pB·AB - b·L'(t+h), extrapolated by (h/2)·Ḟ
        6. controller.doStep(t_j, T)                     commits the sample of t_j
        7. chassis -> controller at t_j+1; controller -> valves: v_j+1

Usage:  python tools/python/hydraulic_chassis.py [--stop 15] [--step 5e-4] [--held] [--plot p1.png]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

import closed_loop
import fmu_callbacks
import hydraulic_leg

SPEED = 0.42  # m/s, P1
STOP = 15.0
STEP = 5e-4  # s, the chassis–hydraulics exchange, extrapolated: half of 2/ω (module docstring)
HELD_STEP = 1.25e-4  # s, the same with held forces: 3/4 of 2·b/k
# The light mode of a force-driven leg in cylinder-length coordinates (docs/chassis-model.md).
LIGHT_MODE_MASS = 1.4  # kg
COUPLINGS = ("extrapolated", "held")
CONTROL_PERIOD = 0.0075  # s, the controller's sample period (its design step)
LEGS = closed_loop.LEGS
CYLINDERS = closed_loop.CYLINDERS
# Column order of every per-cylinder array: leg by leg, lift then drop (closed_loop.LENGTHS).
LENGTHS = closed_loop.LENGTHS
RATES = [f"leg[{i}].{c}Cylinder.lengthRate" for i in LEGS for c in CYLINDERS]
APPLIED = [f"leg[{i}].{c}Cylinder.appliedForce" for i in LEGS for c in CYLINDERS]
HOLDING = [f"leg[{i}].{c}Cylinder.force" for i in LEGS for c in CYLINDERS]
VELOCITIES = closed_loop.VELOCITIES
RECORDED = ["joint.pitch", "joint.roll", "rearFrame.pitch", "rearFrame.roll", "distance"]
FORCE_MODE = 5  # the LegMode item `force`

# The cylinders of hydraulic_leg.py with a leakage that lets a closed valve hold a leg for the
# run and a valve sized for the controller's commands (0.21 m/s extending, 0.27 m/s retracting
# at full opening under the neutral 4.8 kN). Across the piston of a loaded cylinder behind a
# closed valve, oil flows from the cap to the rod side until both reach F/(AA - AB) ≈ 153 bar,
# the load then carried on the rod's area: 2e-12 m³/(s·Pa) sinks the leg 6.6 mm within 2 s
# (11 mm/s at first); 2e-14 (5 cm³/min at the 39 bar across it, a worn seal's order) 0.4 mm by
# the obstacle at 3.5 s.
HYDRAULICS = dataclasses.replace(hydraulic_leg.Hydraulics(), leakage=2e-14,
                                 valve_coefficient=6e-8)


def orifice(coefficient: float, drop: np.ndarray, laminar: float) -> np.ndarray:
    """hydraulic_leg.orifice element-wise: turbulent above `laminar`, linear below."""
    size = np.abs(drop)
    return np.where(size >= laminar, coefficient * np.copysign(np.sqrt(size), drop),
                    (coefficient / np.sqrt(laminar)) * drop)


class CylinderBank:
    """The chamber pressures of n cylinders (hydraulic_leg.Cylinder, one per column) and their
    valves. `pressures` is (2, n): cap sides, rod sides; the other arguments are arrays over
    the cylinders. Rows of two are (cap, rod) throughout, so that each operation is one numpy
    call for all sixteen chambers (the loop runs 10⁴ times per simulated second)."""

    def __init__(self, hydraulics: hydraulic_leg.Hydraulics, min_length, max_length, length,
                 holding_force):
        h = self.h = hydraulics
        self.min_length = np.asarray(min_length, dtype=float)
        stroke = np.asarray(max_length, dtype=float) - self.min_length
        self.length = np.array(length, dtype=float)
        holding = np.asarray(holding_force, dtype=float)
        # As hydraulic_leg.Cylinder: rod side at a third of the supply, the cap side carries
        # the holding force.
        rod = np.full_like(holding, h.supply_pressure / 3.0)
        self.pressures = np.array([(holding + rod * h.rod_area) / h.cap_area, rod])
        # V = base + area·x (x = L − minLength): V_A = V0 + AA·x, V_B = V0 + AB·(stroke − x).
        self._area = np.array([[h.cap_area], [-h.rod_area]])
        self._base = np.array([np.full_like(stroke, h.dead_volume),
                               h.dead_volume + h.rod_area * stroke])
        # Metering-edge pressure drops: c + s·p opening (ps − pA, pB − pt), c' − s·p closing
        # (pA − pt, ps − pB); the flow into each chamber is ±u·orifice(drop).
        self._drop_sign = np.array([[-1.0], [1.0]])
        self._opening_drop = np.array([[h.supply_pressure], [-h.tank_pressure]])
        self._closing_drop = np.array([[-h.tank_pressure], [h.supply_pressure]])
        self._flow_sign = np.array([[1.0], [-1.0]])

    @property
    def cap_pressure(self) -> np.ndarray:
        return self.pressures[0]

    @property
    def rod_pressure(self) -> np.ndarray:
        return self.pressures[1]

    def volumes(self, length) -> np.ndarray:
        """Chamber volumes (2, n; m³). Not clipped to the stroke as hydraulic_leg.Cylinder's:
        in the chassis a cylinder runs a fraction of a millimetre onto its end-stop spring, and
        the oil sees that motion too."""
        return self._base + self._area * (np.asarray(length) - self.min_length)

    def flows(self, pressures, spool, slopes: bool = False):
        """The oil flows into the chambers through the valve, less the leakage (2, n; m³/s):
        hydraulic_leg.Cylinder's right-hand side without the displacement A·L'. With `slopes`
        also each flow's derivative by its own chamber's pressure (m³/(s·Pa), ≤ 0)."""
        h = self.h
        opening = spool >= 0.0
        drop_slope = np.where(opening, self._drop_sign, -self._drop_sign)
        drops = np.where(opening, self._opening_drop, self._closing_drop) + drop_slope * pressures
        leak = h.leakage * (pressures[0] - pressures[1])
        signed_spool = self._flow_sign * spool
        flows = signed_spool * orifice(h.valve_coefficient, drops, h.laminar_pressure) \
            - self._flow_sign * leak
        if not slopes:
            return flows
        size = np.abs(drops)
        orifice_slope = h.valve_coefficient / np.sqrt(np.maximum(size, h.laminar_pressure))
        orifice_slope = np.where(size >= h.laminar_pressure, 0.5 * orifice_slope, orifice_slope)
        return flows, signed_spool * orifice_slope * drop_slope - h.leakage

    def rates(self, pressures, length, rate, spool) -> np.ndarray:
        """(pA', pB') of hydraulic_leg.Cylinder at these pressures, length, rate and spool."""
        displaced = self._area * np.asarray(rate)
        return self.h.bulk_modulus / self.volumes(length) * (self.flows(pressures, spool)
                                                             - displaced)

    def advance(self, new_length, step: float, spool) -> None:
        """Step 4 of the master over one communication step, L linear in time over it: the
        exponential Euler step p(t+h) = p + h·φ(h·λ)·r (φ(z) = (eᶻ − 1)/z), exact for
        p' = r + λ·(p − p(t)), with r the mean rate at the step's start pressures and λ the
        valve's and the leakage's pressure feedback β·(∂Q/∂p)/V. In r the displacement is
        integrated exactly (V' = A·L' constant over the step: ∫(−β·V'/V)dt = −β·ln(V(t+h)/V(t)),
        and ∫dt/V = h·ln(1 + e)/(V(t)·e), e = ΔV/V(t), by its series to e², as |e| < 10⁻³).
        An open valve near its laminar range drives a chamber with a time constant of 0.5 ms,
        as short as one communication step: the exponential step stays exact there where
        explicit Euler would not, with one flow evaluation instead of RK4's four."""
        new_length = np.asarray(new_length, dtype=float)
        beta = self.h.bulk_modulus
        before, after = self.volumes(self.length), self.volumes(new_length)
        growth = after / before - 1.0
        mean_inverse = (1.0 - growth * (0.5 - growth / 3.0)) / before
        flows, slopes = self.flows(self.pressures, spool, slopes=True)
        mean_rate = beta * (flows * mean_inverse - np.log1p(growth) / step)
        # λ·h ≤ 0 (a valve and a leak only relax a chamber); never exactly 0 for φ's division.
        z = np.minimum(beta * slopes * mean_inverse * step, -1e-300)
        self.pressures = self.pressures + step * (np.expm1(z) / z) * mean_rate
        self.length = new_length

    def force(self, rate) -> np.ndarray:
        """Step 5: the push of each rod on its leg."""
        h = self.h
        return (self.pressures[0] * h.cap_area - self.pressures[1] * h.rod_area
                - h.viscous_friction * np.asarray(rate))

    def oil_stiffness(self) -> np.ndarray:
        """k = β·(AA²/VA + AB²/VB) at the present lengths (N/m): the spring of the locked oil."""
        h = self.h
        volumes = self.volumes(self.length)
        return h.bulk_modulus * (h.cap_area**2 / volumes[0] + h.rod_area**2 / volumes[1])


def critical_steps(bank: CylinderBank) -> dict:
    """The longest stable communication step per coupling (module docstring), on the stiffest
    oil spring of the bank: held forces 2·b/k (the lag's negative damping against the seal
    friction), extrapolated forces 2/ω (leapfrog on the light mode)."""
    stiffness = float(np.max(bank.oil_stiffness()))
    return {"held": 2.0 * bank.h.viscous_friction / stiffness,
            "extrapolated": 2.0 / np.sqrt(stiffness / LIGHT_MODE_MASS)}


def spool_for_velocity(hydraulics: hydraulic_leg.Hydraulics, velocity, load) -> np.ndarray:
    """The spool opening that moves a cylinder at `velocity` (m/s, + extends) in steady state
    under the rod force `load` (N, push > 0): with both metering edges open by u and
    w = v/(Kv·u), extending needs ps - pA = (AA·w)², pB - pt = (AB·w)², retracting
    pA - pt = (AA·w)², ps - pB = (AB·w)², and pA·AA - pB·AB = F gives w². Clipped to [-1, 1];
    a velocity the supply cannot give under this load opens fully. The master passes the applied
    force as F, which leaves out the seal friction b·v the pressures also carry in steady state
    (≤ 140 N at the valve's full speeds against ≥ 8 kN of the supply's margin: about 1 % of the
    opening, which the controller's loop corrects)."""
    h = hydraulics
    velocity = np.asarray(velocity, dtype=float)
    cubes = h.cap_area**3 + h.rod_area**3
    extending = h.supply_pressure * h.cap_area - h.tank_pressure * h.rod_area - load
    retracting = load - h.tank_pressure * h.cap_area + h.supply_pressure * h.rod_area
    available = np.where(velocity >= 0.0, extending, retracting)
    # w² = available/cubes; u = v/(Kv·w). No pressure left to drive: fully open.
    w = np.sqrt(np.maximum(available, 0.0) / cubes)
    spool = np.where(w > 0.0, velocity / (h.valve_coefficient * np.maximum(w, 1e-300)),
                     np.sign(velocity))
    return np.clip(spool, -1.0, 1.0)


STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
END_STOP_NOTICE = "reached a stroke stop"


class FmuLog:
    """fmpy callbacks that keep every message of an FMU as (status, text) in `messages` and print
    those that do not contain `hidden` (None: print all). The example hides the end-stop
    notices: the lift cylinders stand at their stroke end at the neutral pose, so the oil's give
    runs them onto their stop springs by fractions of a millimetre, 154 notices in P1, which
    main() counts in one line instead of printing each."""

    def __init__(self, hidden: str | None = None):
        self.messages = []
        self.hidden = hidden
        self._callbacks = fmu_callbacks.Callbacks(self._log)
        self.callbacks = self._callbacks.functions

    def _log(self, status: int, text: str):
        self.messages.append((status, text))
        if self.hidden is None or self.hidden not in text:
            print(f"[{STATUS_NAMES[min(status, 5)]}] {text}")

    def count(self, part: str) -> int:
        return sum(part in text for _, text in self.messages)


class Port:
    """Fixed value references of one FMU read or written as one array, without fmpy's
    per-call conversions (the exchange runs 10⁴ times per simulated second); the status is
    checked by fmpy's function wrappers as in its own getReal/setReal."""

    def __init__(self, slave: closed_loop.Slave, names: list):
        self.fmu = slave.fmu
        self.count = len(names)
        self.references = (fmi2ValueReference * self.count)(*slave.references(names))
        self.buffer = (fmi2Real * self.count)()
        self.view = np.ctypeslib.as_array(self.buffer)

    def get(self) -> np.ndarray:
        self.fmu.fmi2GetReal(self.fmu.component, self.references, self.count, self.buffer)
        return self.view.copy()

    def set(self, values) -> None:
        self.view[:] = values
        self.fmu.fmi2SetReal(self.fmu.component, self.references, self.count, self.buffer)


def run(stop_time: float = STOP, step: float = STEP, speed: float = SPEED,
        hydraulics: hydraulic_leg.Hydraulics = HYDRAULICS, preview: bool = False,
        directory: Path | None = None, coupling: str = "extrapolated",
        log: FmuLog | None = None) -> dict:
    """The master algorithm of the module docstring. Returns, per controller sample (the
    communication points t_j = j·CONTROL_PERIOD): "time", the RECORDED chassis outputs,
    "lengths", "commands" (velocities held from t_j), "spools", "forces", "capPressure",
    "rodPressure" (columns LENGTHS), and "strokes", "criticalSteps", "holding". `log`: the
    chassis' message callbacks (default: fmpy's, which print every message)."""
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling {coupling!r} is none of {COUPLINGS}")
    extrapolate = coupling == "extrapolated"
    substeps = int(round(CONTROL_PERIOD / step))
    if abs(substeps * step - CONTROL_PERIOD) > 1e-12 * CONTROL_PERIOD:
        raise ValueError(f"step {step} s does not divide the control period {CONTROL_PERIOD} s")
    samples, stop_time = closed_loop.nearest_whole_steps(stop_time, CONTROL_PERIOD)
    directory = directory or closed_loop.fmu_dir()
    chassis_values, controller_values = closed_loop.scenario(speed, preview)
    chassis_values["legs.mode"] = FORCE_MODE
    chassis = closed_loop.Slave(directory / "ForestryChassis.fmu", "chassis",
                                callbacks=log.callbacks if log else None)
    controller = closed_loop.Slave(directory / "LevelingController.fmu", "controller")
    try:
        to_controller, _ = closed_loop.wiring(chassis, controller)
        measured_vr = chassis.references(to_controller)
        measured_in_vr = controller.references(to_controller)
        command_vr = controller.references(VELOCITIES)
        recorded_vr = chassis.references(RECORDED)
        closed_loop.initialize(((chassis, chassis_values), (controller, controller_values)),
                               stop_time)
        strokes = closed_loop.stroke_ends(controller)
        low = np.array([strokes[c][0] for _ in LEGS for c in CYLINDERS])
        high = np.array([strokes[c][1] for _ in LEGS for c in CYLINDERS])
        measured = Port(chassis, LENGTHS + RATES)
        applied = Port(chassis, APPLIED)
        count = len(LENGTHS)
        holding = Port(chassis, HOLDING).get()
        lengths = measured.get()[:count]
        bank = CylinderBank(hydraulics, low, high, lengths, holding)
        forces = holding.copy()
        applied.set(forces)
        commands = np.zeros(len(LENGTHS))
        records = {name: [] for name in ("lengths", "commands", "spools", "forces",
                                         "capPressure", "rodPressure", "recorded")}

        def record(spools):
            records["recorded"].append(chassis.fmu.getReal(recorded_vr))
            for name, value in (("lengths", bank.length), ("commands", commands),
                                ("spools", spools), ("forces", forces),
                                ("capPressure", bank.cap_pressure),
                                ("rodPressure", bank.rod_pressure)):
                records[name].append(np.array(value, dtype=float))

        spools = np.zeros(len(LENGTHS))
        record(spools)
        for j in range(samples):
            t_j = j * CONTROL_PERIOD
            spools = spool_for_velocity(hydraulics, commands, forces)  # 1
            for k in range(substeps):
                t = (j * substeps + k) * step
                chassis.fmu.fmi2DoStep(chassis.fmu.component, t, step, fmi2True)  # 2
                values = measured.get()  # 3
                bank.advance(values[:count], step, spools)  # 4
                forces = bank.force(values[count:])  # 5
                if extrapolate:
                    rates = bank.rates(bank.pressures, values[:count], values[count:], spools)
                    forces = forces + 0.5 * step * (rates[0] * hydraulics.cap_area
                                                    - rates[1] * hydraulics.rod_area)
                applied.set(forces)
            controller.fmu.doStep(currentCommunicationPoint=t_j,
                                  communicationStepSize=CONTROL_PERIOD)  # 6
            controller.fmu.setReal(measured_in_vr, chassis.fmu.getReal(measured_vr))  # 7
            commands = np.array(controller.fmu.getReal(command_vr))
            record(spools)
    finally:
        chassis.close()
        controller.close()
    data = np.array(records.pop("recorded"))
    result = {name: data[:, i] for i, name in enumerate(RECORDED)}
    result.update({name: np.array(rows) for name, rows in records.items()})
    result["time"] = np.arange(len(data)) * CONTROL_PERIOD
    result["strokes"] = strokes
    result["holding"] = holding
    result["criticalSteps"] = critical_steps(CylinderBank(hydraulics, low, high, lengths, holding))
    return result


def plot(result: dict, locked: dict, ideal: dict | None, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (pitch, stroke, pressure) = plt.subplots(3, 1, sharex=True, figsize=(7, 8))
    for name, run_result, style in (("locked legs", locked, ":"), ("ideal cylinders", ideal, "--"),
                                    ("hydraulic cylinders", result, "-")):
        if run_result is not None:
            pitch.plot(run_result["time"], np.degrees(run_result["joint.pitch"]), style, label=name)
    pitch.set_ylabel("joint pitch (deg)")
    pitch.legend(fontsize="small")
    for column, name in enumerate(LENGTHS):
        if column in (0, 1, 4, 5):  # legs 1 and 3
            stroke.plot(result["time"], 1e3 * result["lengths"][:, column], label=name)
            pressure.plot(result["time"], 1e-5 * result["capPressure"][:, column], label=name)
    stroke.set_ylabel("length (mm)")
    pressure.set_ylabel("cap pressure (bar)")
    pressure.set_xlabel("time (s)")
    stroke.legend(fontsize="x-small")
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stop", type=float, default=STOP)
    parser.add_argument("--step", type=float, help="chassis–hydraulics step (s; default "
                        f"{STEP} extrapolated, {HELD_STEP} held)")
    parser.add_argument("--held", action="store_true",
                        help="hold the hydraulic forces over each step instead of extrapolating")
    parser.add_argument("--plot", type=Path, help="write a figure of pitch, strokes, pressures")
    args = parser.parse_args()
    coupling = "held" if args.held else "extrapolated"
    step = args.step or (HELD_STEP if args.held else STEP)
    log = FmuLog(hidden=END_STOP_NOTICE)
    # Whole controller periods, so that the three runs end together and within their stop time.
    stop = CONTROL_PERIOD * max(1, round(args.stop / CONTROL_PERIOD))
    result = run(stop_time=stop, step=step, coupling=coupling, log=log)
    locked = closed_loop.run_locked(SPEED, stop_time=stop)
    chassis_values, controller_values = closed_loop.scenario(SPEED, False)
    ideal = closed_loop.run_closed_loop(chassis_values, controller_values, stop_time=stop)
    peak = closed_loop.peak_joint_pitch(result)
    reference, ideal_peak = closed_loop.peak_joint_pitch(locked), closed_loop.peak_joint_pitch(ideal)
    # Before the obstacle (--stop below 3.8 s) the locked legs' peak is ~0: no relative change.
    change = f"{100 * (peak / reference - 1):+.1f} %" if reference > 0.1 else "no obstacle yet"
    print(f"P1, hydraulic cylinders, {coupling} forces at h = {1e3 * step:g} ms (stable below "
          f"{1e3 * result['criticalSteps'][coupling]:.3f} ms): peak joint pitch {peak:.3f} deg, locked legs "
          f"{reference:.3f} deg ({change}), ideal cylinders "
          f"{ideal_peak:.3f} deg; cap pressures {1e-5 * result['capPressure'].min():.0f}–"
          f"{1e-5 * result['capPressure'].max():.0f} bar; {log.count(END_STOP_NOTICE)} end-stop "
          "notices (fmi2OK, not printed: the lift cylinders stand at their stroke end)")
    if args.plot:
        plot(result, locked, ideal, args.plot)


if __name__ == "__main__":
    main()
