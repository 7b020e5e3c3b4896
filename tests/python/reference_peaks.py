"""The MODEL.md §11 reference peaks of tests/data/reference_peaks.json, the one table that the
Rust unit tests, the C-ABI tests and these fmpy tests check (0.02° tolerance, see the file)."""

import json

from conftest import REPOSITORY

_TABLE = json.loads((REPOSITORY / "tests" / "data" / "reference_peaks.json").read_text())

TOLERANCE_DEG = _TABLE["tolerance_deg"]
RUNS = {run["run"]: run for run in _TABLE["runs"]}


def peak_deg(name):
    """MODEL.md §11's peak joint pitch (deg) of run `name` (P1, P3, P4, V1)."""
    return RUNS[name]["peak_joint_pitch_deg"]
