"""Issue 14's wheel-torque ports: ForestryChassis in drive.mode = torque with the PI speed
controllers of tools/python/wheel_torque_drive.py in the master reproduces the ideal speed
control's P1 peak joint pitch within 0.5°."""

import sys

import numpy as np
import pytest

from conftest import REPOSITORY, fmu_dir

sys.path.insert(0, str(REPOSITORY / "tools" / "python"))

import wheel_torque_drive  # noqa: E402


@pytest.fixture(scope="module")
def runs():
    if not (fmu_dir() / "ForestryChassis.fmu").is_file():
        pytest.fail("ForestryChassis.fmu does not exist: run `cargo run --release -p tools -- build`")
    return wheel_torque_drive.run(torque_drive=False), wheel_torque_drive.run(torque_drive=True)


def test_speed_controlled_torques_reproduce_the_ideal_p1_peak(runs):
    ideal, driven = runs
    ideal_peak = wheel_torque_drive.peak_joint_pitch_deg(ideal)
    driven_peak = wheel_torque_drive.peak_joint_pitch_deg(driven)
    assert driven_peak == pytest.approx(ideal_peak, abs=0.5)
    # Both really climbed the obstacle (§11 P1: about 13°).
    assert ideal_peak > 12.0


def test_the_torques_did_the_driving(runs):
    _, driven = runs
    torques = driven["driveTorque"]
    # Pulling up the ramp takes tens of newton metres per wheel, not a token torque.
    assert np.max(np.abs(torques)) > 50.0
    # And the controllers hold the speed on the flat before the obstacle (t < 3.5 s).
    flat = driven["time"] < 3.5
    assert np.all(np.abs(driven["speed"][flat] - wheel_torque_drive.SPEED) < 0.01)
