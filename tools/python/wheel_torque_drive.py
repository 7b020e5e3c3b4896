"""ForestryChassis with wheel-torque ports (drive.mode = torque, issue 14) driven by a speed
controller in the master: P1 (legs locked, 100 mm obstacle, 0.42 m/s) with six PI controllers
on the wheels' speeds instead of the FMU's ideal speed control.

Causality of the coupling (no variable is computed on both sides):

    ForestryChassis.fmu (drive.mode = torque)            speed controllers (this script)
      inputs  wheel[i].driveTorque  <-------------------  T_i = Kp·e_i + Ki·∫e_i dt,
                                                          e_i = v_ref - r·ω_i
      outputs wheel[i].angularVelocity (rad/s, the spin ->  the measured wheel speed ω_i
              relative to the carrier: a hub motor's
              speed, the rate conjugate to the torque)

The wheel's spin is a state of the chassis (wheel.spinInertia, 0.4 kg·m² by default), so the
coupling is power-consistent: the master's torque times the FMU's angular velocity is the power
the driveline delivers. `drive.speed` only sets the start (slip-free rolling at 0.42 m/s).

Gains: the wheel's own time constant under proportional control is J/(Kp·r) = 0.4/(200·0.1785)
= 11 ms, 1.5 communication steps; a discrete P loop on an integrator is stable while
Kp·r·h/J < 2 (Kp < 600 N·m·s/m at h = 7.5 ms), so Kp = 200 keeps a factor 3. The integral time
Kp/Ki = 0.1 s removes the offset the traction torque (≈ 50 N·m per wheel on the ramp) would
leave.

Master algorithm (fixed communication step h = 7.5 ms, the paper's output step):

    t0: the chassis is initialized (static equilibrium moving at drive.speed, wheels rolling
        slip-free); the controllers' integrals are 0.
    for k = 0, 1, ...:
        1. read wheel[i].angularVelocity at t_k, T_i = PI(e_i)          (sample at t_k)
        2. set wheel[i].driveTorque = T_i, chassis.doStep(t_k, h)       torques held over the step

Usage:  python tools/python/wheel_torque_drive.py
"""

from __future__ import annotations

import numpy as np

import closed_loop

STEP = 0.0075
STOP = 15.0
SPEED = 0.42  # m/s, P1
PROPORTIONAL = 200.0  # N·m per m/s
INTEGRAL = 2000.0  # N·m per m
WHEELS = range(1, 7)
RECORDED = ["joint.pitch", "speed", "frontFrame.z"]


def run(torque_drive: bool = True, stop: float = STOP) -> dict:
    """P1 with the wheel torques from PI speed controllers (or, with `torque_drive=False`, the
    FMU's ideal speed control); the recorded outputs and the torques per communication point."""
    chassis = closed_loop.Slave(closed_loop.fmu_dir() / "ForestryChassis.fmu", "chassis")
    try:
        fmu = chassis.fmu
        fmu.setupExperiment(startTime=0.0, stopTime=stop)
        start = {"legs.mode": 0, "drive.speed": SPEED, "obstacle.x": closed_loop.obstacle_x(SPEED)}
        if torque_drive:
            start["drive.mode"] = 2  # the DriveMode item `torque`
        chassis.set(start)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        recorded = chassis.references(RECORDED)
        spins = chassis.references([f"wheel[{i}].angularVelocity" for i in WHEELS])
        torques = chassis.references([f"wheel[{i}].driveTorque" for i in WHEELS])
        radius = fmu.getReal(chassis.references(["tyre.radius"]))[0]
        integrals = np.zeros(len(WHEELS))
        rows, torque_rows = [], []
        steps = int(round(stop / STEP))
        for k in range(steps + 1):
            time = k * STEP
            rows.append([time, *fmu.getReal(recorded)])
            if torque_drive:
                error = SPEED - radius * np.array(fmu.getReal(spins))
                integrals += error * STEP
                command = PROPORTIONAL * error + INTEGRAL * integrals
                fmu.setReal(torques, [float(t) for t in command])
                torque_rows.append(command)
            if k == steps:
                break
            fmu.doStep(currentCommunicationPoint=time, communicationStepSize=STEP)
    finally:
        chassis.close()
    table = np.array(rows)
    result = {"time": table[:, 0]}
    for column, name in enumerate(RECORDED, start=1):
        result[name] = table[:, column]
    result["driveTorque"] = np.array(torque_rows) if torque_rows else np.zeros((0, len(WHEELS)))
    return result


def peak_joint_pitch_deg(result: dict) -> float:
    pitch = np.degrees(result["joint.pitch"])
    return float(np.max(np.abs(pitch - pitch[0])))


def main() -> None:
    ideal = peak_joint_pitch_deg(run(torque_drive=False))
    driven = run(torque_drive=True)
    peak = peak_joint_pitch_deg(driven)
    print(f"P1 peak joint pitch: ideal speed control {ideal:.4f} deg, "
          f"PI speed controllers on the wheel torques {peak:.4f} deg "
          f"(difference {peak - ideal:+.4f} deg); speed {driven['speed'].min():.3f}.."
          f"{driven['speed'].max():.3f} m/s; largest torque {np.abs(driven['driveTorque']).max():.1f} N·m")


if __name__ == "__main__":
    main()
