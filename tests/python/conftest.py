"""Shared fixtures of the fmpy tests: where the built FMUs and the test vectors are."""

import json
import os
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[2]


def fmu_dir() -> Path:
    """target/fmu, or $FMU_DIR (scripts/test.sh sets it to cargo's target directory)."""
    if os.environ.get("FMU_DIR"):
        return Path(os.environ["FMU_DIR"])
    target = os.environ.get("CARGO_TARGET_DIR")
    base = Path(target) if target else REPOSITORY / "target"
    if not base.is_absolute():
        base = REPOSITORY / base
    return base / "fmu"


# The repository's one copy of MODEL.md §10's oracles (spec/README.md).
TEST_VECTORS = REPOSITORY / "spec" / "test_vectors.json"


def all_fmus() -> list:
    return sorted(fmu_dir().glob("*.fmu"))


@pytest.fixture(scope="session")
def luffing_wheel_leg() -> str:
    path = fmu_dir() / "LuffingWheelLeg.fmu"
    if not path.is_file():
        pytest.fail(f"{path} does not exist: run `cargo run --release -p tools -- build` first")
    return str(path)


@pytest.fixture(scope="session")
def test_vectors() -> list:
    if not TEST_VECTORS.is_file():
        pytest.fail(f"{TEST_VECTORS} does not exist (it is part of the repository: spec/)")
    return json.loads(TEST_VECTORS.read_text())
