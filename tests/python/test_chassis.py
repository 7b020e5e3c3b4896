"""ForestryChassis under fmpy, as a user runs it: the default scenario (MODEL.md §7.6 P3) with
start values only, and the legs locked (P1), against the pitch-plane reference of MODEL.md §11."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import fmu_dir
from reference_peaks import TOLERANCE_DEG, peak_deg

STEP = 0.0075  # the paper's 2000 output steps in 15 s


def fmu_path(model_identifier):
    path = fmu_dir() / f"{model_identifier}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} does not exist: run `cargo run --release -p tools -- build` first")
    return str(path)


def peak_joint_pitch_deg(result):
    pitch = np.degrees(result["joint.pitch"])
    return float(np.max(np.abs(pitch - pitch[0])))


def test_default_scenario_with_start_values_only():
    result = simulate_fmu(fmu_path("ForestryChassis"), output_interval=STEP)
    assert len(result) == 2001
    assert result["time"][-1] == pytest.approx(15.0)
    # P3 of the §11 reference (tests/data/reference_peaks.json).
    assert peak_joint_pitch_deg(result) == pytest.approx(peak_deg("P3"), abs=TOLERANCE_DEG)
    assert np.max(np.abs(result["joint.roll"])) < np.radians(0.01)
    # Every output is finite and the vehicle crossed: the front frame ends past the obstacle.
    for name in result.dtype.names:
        assert np.all(np.isfinite(result[name].astype(float))), name
    assert result["frontFrame.x"][-1] > 1.6438 + 0.5


def test_locked_legs_reproduce_p1():
    result = simulate_fmu(
        fmu_path("ForestryChassis"),
        output_interval=STEP,
        start_values={"legs.mode": 0},
        output=["joint.pitch", "rearFrame.z", "frontFrame.z"],
    )
    assert peak_joint_pitch_deg(result) == pytest.approx(peak_deg("P1"), abs=TOLERANCE_DEG)
    # §11 P1: the front frame's barycentre rises by about 55 mm over the obstacle.
    rise = 1000.0 * (result["frontFrame.z"] - result["frontFrame.z"][0])
    assert np.max(rise) == pytest.approx(55.0, abs=10.0)
