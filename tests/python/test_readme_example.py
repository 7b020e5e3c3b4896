"""The fmpy example of README.md runs and prints what the README says it prints."""

import contextlib
import io
import re

from conftest import REPOSITORY, fmu_dir


def readme_python_example() -> str:
    text = (REPOSITORY / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no python example"
    return blocks[0]


def readme_printed_lines() -> list:
    text = (REPOSITORY / "README.md").read_text()
    after = text.split("```python", 1)[1].split("```\n", 1)[1]
    printed = re.search(r"```\n(problems:.*?)```", after, flags=re.S)
    assert printed, "README.md shows no output of the example"
    return printed.group(1).strip().splitlines()


def test_the_readme_fmpy_example_prints_what_the_readme_shows(luffing_wheel_leg):
    code = readme_python_example().replace('"target/fmu/LuffingWheelLeg.fmu"', repr(luffing_wheel_leg))
    output = io.StringIO()
    with contextlib.redirect_stdout(output):
        exec(compile(code, "README.md example", "exec"), {"__name__": "readme_example"})
    printed = [line for line in output.getvalue().splitlines() if not line.startswith("Warning:")]
    assert printed == readme_printed_lines()


def _first_number(text: str) -> str:
    found = re.search(r"-?\d+(?:\.\d+)?", text)
    assert found, f"no number in {text!r}"
    return found.group(0)


def test_the_readme_chassis_examples_print_the_numbers_their_comments_show():
    """Every later python block of README.md (the ForestryChassis examples): each `print(...)`
    line ends in a comment whose first number is the value the README promises; running the block
    prints that number (at the printed precision)."""
    blocks = re.findall(r"```python\n(.*?)```", (REPOSITORY / "README.md").read_text(), flags=re.S)
    chassis_blocks = [block for block in blocks[1:] if "ForestryChassis.fmu" in block]
    assert len(chassis_blocks) >= 2, "README.md lost its chassis examples"
    chassis = fmu_dir() / "ForestryChassis.fmu"
    assert chassis.is_file(), f"{chassis} does not exist: run `cargo run --release -p tools -- build`"
    for block in chassis_blocks:
        promised = [_first_number(line.split("#", 1)[1]) for line in block.splitlines()
                    if line.lstrip().startswith("print(") and "#" in line]
        assert promised, f"a chassis example prints nothing it promises:\n{block}"
        code = block.replace('"target/fmu/ForestryChassis.fmu"', repr(str(chassis)))
        output = io.StringIO()
        with contextlib.redirect_stdout(output):
            exec(compile(code, "README.md chassis example", "exec"), {"__name__": "readme_example"})
        # fmpy prints the FMU's log messages (notices, "[OK] ...") to the same stdout.
        printed = [line for line in output.getvalue().splitlines()
                   if not line.startswith(("Warning:", "["))]
        assert [_first_number(line.split(":", 1)[1]) for line in printed] == promised, printed
