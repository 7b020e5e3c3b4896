#!/usr/bin/env bash
# The project's one test command (README "Quick start"; .ci/run calls it):
#
#     bash scripts/test.sh
#
# Installs what it needs (Debian packages only if missing, a Python virtualenv in .venv, the
# build toolchains of scripts/toolchains.sh), then runs formatting, lints, the FMU build (linux64
# for glibc 2.17 and win64), the Rust unit and integration tests (the win64 DLLs under Wine
# among them) and the fmpy tests.
# Stops at the first failing step with a clear message; always ends with a summary.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT="$PWD"
VENV="$ROOT/.venv"
REQUIREMENTS="$ROOT/tests/python/requirements.txt"   # includes tools/python/requirements.txt
TOOLS_REQUIREMENTS="$ROOT/tools/python/requirements.txt"

STEPS=()        # "name|status|seconds"
PASSED=0        # test counts, summed over cargo test and pytest
FAILED=0
SKIPPED=0

summary() {
    echo
    echo "==================== summary ===================="
    for entry in "${STEPS[@]}"; do
        IFS='|' read -r name status seconds <<<"$entry"
        printf '  %-6s %-60s %5ss\n' "$status" "$name" "$seconds"
    done
    echo "================================================="
}

# run_step NAME COMMAND...: run a step; on failure print why, the summary, and exit.
# (`set -e` does not apply inside a command tested with `||`, so the step functions below
# check each of their commands themselves.)
run_step() {
    local name="$1"
    shift
    echo
    echo "==> $name"
    local start=$SECONDS
    local status=0
    "$@" || status=$?
    local took=$((SECONDS - start))
    if [ "$status" -ne 0 ]; then
        STEPS+=("$name|FAIL|$took")
        echo
        echo "FAILED: step '$name' exited with status $status (its output is above)." >&2
        summary
        echo "$PASSED passed, $((FAILED > 0 ? FAILED : 1)) failed"
        exit 1
    fi
    STEPS+=("$name|ok|$took")
}

# ---------------------------------------------------------------- set-up
# shellcheck source=scripts/apt.sh
source "$ROOT/scripts/apt.sh"

system_packages() {
    local missing=()
    command -v nm >/dev/null && command -v readelf >/dev/null || missing+=(binutils)
    command -v ldd >/dev/null || missing+=(libc-bin)
    command -v python3 >/dev/null || missing+=(python3)
    if ! python3 -m venv --help >/dev/null 2>&1; then missing+=(python3-venv); fi
    # xmllint: the model descriptions are validated against the vendored FMI 2.0 XSD (tests/data).
    command -v xmllint >/dev/null || missing+=(libxml2-utils)
    if [ "${#missing[@]}" -gt 0 ]; then
        echo "installing Debian packages: ${missing[*]}"
        apt_install "${missing[@]}" || return
    else
        echo "binutils, ldd, xmllint and python3 with venv are present"
    fi
}

python_environment() {
    if [ ! -x "$VENV/bin/python" ]; then
        python3 -m venv "$VENV" || return
    fi
    local wanted
    wanted="$(cat "$REQUIREMENTS" "$TOOLS_REQUIREMENTS" | sha256sum | cut -d' ' -f1)" || return
    if [ "$(cat "$VENV/.requirements.sha256" 2>/dev/null)" != "$wanted" ]; then
        "$VENV/bin/python" -m pip install --disable-pip-version-check -q --upgrade pip || return
        "$VENV/bin/python" -m pip install --disable-pip-version-check -q -r "$REQUIREMENTS" || return
        echo "$wanted" >"$VENV/.requirements.sha256"
    fi
    "$VENV/bin/python" -c 'import fmpy, pytest, numpy, matplotlib, distributed, pyarrow, SALib; from importlib.metadata import version; print("fmpy", fmpy.__version__, "pytest", pytest.__version__, "numpy", numpy.__version__, "dask.distributed", distributed.__version__, "pyarrow", pyarrow.__version__, "SALib", version("SALib"))'
}

# ---------------------------------------------------------------- tests
# Add the counts of every "test result:" line of a cargo test log.
count_cargo_tests() {
    local log="$1" line
    while read -r line; do
        [[ "$line" =~ ([0-9]+)\ passed\;\ ([0-9]+)\ failed\;\ ([0-9]+)\ ignored ]] || continue
        PASSED=$((PASSED + BASH_REMATCH[1]))
        FAILED=$((FAILED + BASH_REMATCH[2]))
        SKIPPED=$((SKIPPED + BASH_REMATCH[3]))
    done < <(grep '^test result:' "$log" || true)
}

cargo_tests() {
    local log="$TARGET_DIR/test-logs/cargo-test.log"
    mkdir -p "$(dirname "$log")" || return
    local status=0
    # --release: the same profile as `tools build`, so dependencies compile once, and the chassis
    # scenario tests (seconds of simulated driving) run at full speed.
    cargo test --workspace --release 2>&1 | tee "$log" || status=$?
    count_cargo_tests "$log"
    return "$status"
}

python_tests() {
    local log="$TARGET_DIR/test-logs/pytest.log"
    mkdir -p "$(dirname "$log")" || return
    local status=0
    FMU_DIR="$TARGET_DIR/fmu" "$VENV/bin/python" -m pytest tests/python -ra 2>&1 | tee "$log" || status=$?
    local line
    line="$(grep -E '^=+ .*(passed|failed|error|no tests ran).* =+$' "$log" | tail -1 || true)"
    [[ "$line" =~ ([0-9]+)\ passed ]] && PASSED=$((PASSED + BASH_REMATCH[1]))
    [[ "$line" =~ ([0-9]+)\ failed ]] && FAILED=$((FAILED + BASH_REMATCH[1]))
    [[ "$line" =~ ([0-9]+)\ error ]] && FAILED=$((FAILED + BASH_REMATCH[1]))
    [[ "$line" =~ ([0-9]+)\ skipped ]] && SKIPPED=$((SKIPPED + BASH_REMATCH[1]))
    if [ "$status" -eq 5 ]; then
        echo "pytest collected no tests: tests/python must not be empty" >&2
    fi
    return "$status"
}

target_directory() {
    cargo metadata --format-version 1 --no-deps |
        python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])'
}

run_step "Debian packages (binutils, python3-venv)" system_packages
run_step "Python virtualenv .venv (fmpy, pytest, numpy, matplotlib, dask, pyarrow, SALib)" python_environment
run_step "build toolchains: cargo-zigbuild, zig, Debian Rust + mingw-w64, Wine (scripts/toolchains.sh)" \
    bash scripts/toolchains.sh
TARGET_DIR="$(target_directory)" || { echo "FAILED: cargo metadata" >&2; exit 1; }
echo "cargo target directory: $TARGET_DIR"
# In CI (a fresh clone each run) the win64 and aarch64-linux builds, std included, goes to a cache outside the
# clone, so that it is compiled once per machine and rebuilt only where sources changed.
if [ -n "${CI:-}" ] && [ -z "${FMU_CROSS_TARGET_DIR:-}" ]; then
    export FMU_CROSS_TARGET_DIR="${XDG_CACHE_HOME:-$HOME/.cache}/fcl-fmu/cross-target"
    echo "win64 and aarch64-linux build directory (CI cache): $FMU_CROSS_TARGET_DIR"
fi
run_step "cargo fmt --all -- --check" cargo fmt --all -- --check
run_step "cargo clippy --workspace --all-targets -- -D warnings" \
    cargo clippy --workspace --all-targets -- -D warnings
run_step "cargo run --release -p tools -- build" cargo run --release -p tools -- build
run_step "cargo test --workspace --release" cargo_tests
run_step "cargo bench --workspace --no-run (the benchmarks build; docs/performance.md runs them)" \
    cargo bench --workspace --no-run
run_step "pytest tests/python" python_tests
run_step "robustness: valgrind memcheck, fuzz smoke run (scripts/robustness.sh)" \
    env CARGO_TARGET_DIR="$TARGET_DIR" bash scripts/robustness.sh

summary
echo "$PASSED passed, $FAILED failed, $SKIPPED skipped"
