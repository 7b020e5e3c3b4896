#!/usr/bin/env bash
# The robustness checks of issue 5 that need more than `cargo test` (docs/robustness.md):
#   1. valgrind memcheck over an instantiate/initialize/step/serialize/free loop through the
#      C ABI (tests/tests/robust_memcheck.rs): 0 bytes definitely or indirectly lost, no invalid
#      reads or writes. valgrind is installed with apt if missing; if that fails, so does this.
#   2. a short coverage-guided fuzz run of every target in fuzz/ (libFuzzer with AddressSanitizer,
#      built as cargo-fuzz builds it): any crash, leak, timeout or oracle violation fails.
# Called at the end of scripts/test.sh. Environment:
#   FUZZ_SECONDS     seconds per fuzz target (default 10: a smoke run; long runs in docs/robustness.md)
#   FUZZ_CODEGEN_UNITS  codegen units of the instrumented build (default 16: builds faster, runs
#                    somewhat slower; 1 is cargo-fuzz's own default, better for long runs)
#   MEMCHECK_CYCLES  loop cycles per FMU under valgrind (default 50)
#   FUZZ_TARGET_DIR  where the instrumented build goes (default: a cache outside the clone, so
#                    that repeated runs on one machine rebuild only what changed)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
FUZZ_SECONDS="${FUZZ_SECONDS:-10}"
FUZZ_CODEGEN_UNITS="${FUZZ_CODEGEN_UNITS:-16}"
MEMCHECK_CYCLES="${MEMCHECK_CYCLES:-50}"
FUZZ_TARGET_DIR="${FUZZ_TARGET_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/fcl-fmu/fuzz-target}"
say() { echo "robustness: $*"; }
fail() { echo "robustness: FAIL: $*" >&2; exit 1; }
started=$(date +%s)

# ----- what the checks load ----------------------------------------------------------------------
if [ ! -f "$CARGO_TARGET_DIR/fmu/LuffingWheelLeg/modelDescription.xml" ]; then
    cargo run --release -p tools -- build
fi
cargo build --release -p probe-fmu

# ----- 1. valgrind memcheck ---------------------------------------------------------------------
if ! command -v valgrind >/dev/null 2>&1; then
    say "valgrind is missing: installing it with apt"
    # shellcheck source=scripts/apt.sh
    source "$ROOT/scripts/apt.sh"
    apt_install valgrind || true
fi
command -v valgrind >/dev/null 2>&1 || fail "valgrind is not installed and apt could not install it"

# Release, like scripts/test.sh: the dependencies are built already.
memcheck=$(cargo test --release -p fmu-tests --test robust_memcheck --no-run --message-format=json 2>/dev/null \
    | sed -n 's/.*"executable":"\([^"]*robust_memcheck[^"]*\)".*/\1/p' | tail -n 1)
[ -x "$memcheck" ] || fail "cannot find the robust_memcheck test binary"
say "valgrind memcheck: $MEMCHECK_CYCLES cycles per FMU ($memcheck)"
vglog="$CARGO_TARGET_DIR/robustness-valgrind.log"
if ! RUST_BACKTRACE=0 MEMCHECK_CYCLES="$MEMCHECK_CYCLES" valgrind \
        --leak-check=full --show-leak-kinds=definite,indirect \
        --errors-for-leak-kinds=definite,indirect --error-exitcode=42 \
        "$memcheck" --test-threads=1 >"$vglog" 2>&1; then
    grep -E "Invalid|uninitialised|definitely|indirectly|ERROR SUMMARY|panicked" "$vglog" | head -n 40 >&2 || true
    fail "valgrind found errors or leaks (full log: $vglog)"
fi
grep -E "definitely lost|indirectly lost|ERROR SUMMARY|All heap blocks were freed" "$vglog" | sed 's/^==[0-9]*== */  /'

# ----- 2. fuzz smoke run ------------------------------------------------------------------------
# The instrumented build is the one `cargo fuzz build --codegen-units N` makes (libFuzzer's
# coverage passes, AddressSanitizer, `--cfg fuzzing`, debug assertions), invoked with cargo
# directly so that a fresh machine need not compile cargo-fuzz first; the binaries land where
# cargo-fuzz puts them, so `cargo fuzz run` reuses them. The flags are nightly-only; the stable
# toolchain accepts them with RUSTC_BOOTSTRAP=1. --target keeps them off the build scripts.
host=$(rustc -vV | sed -n 's/^host: //p')
fuzz_flags="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4"
fuzz_flags+=" -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table"
fuzz_flags+=" -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing"
fuzz_flags+=" -Cllvm-args=-simplifycfg-branch-fold-threshold=0 -Zsanitizer=address"
fuzz_flags+=" -Cllvm-args=-sanitizer-coverage-stack-depth -Cdebug-assertions -Ccodegen-units=$FUZZ_CODEGEN_UNITS"
say "building the fuzz targets (AddressSanitizer) into $FUZZ_TARGET_DIR"
RUSTC_BOOTSTRAP=1 RUSTFLAGS="$fuzz_flags" cargo build --manifest-path "$ROOT/fuzz/Cargo.toml" \
    --release --config 'profile.release.debug="line-tables-only"' --target "$host" --bins \
    --target-dir "$FUZZ_TARGET_DIR"
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_odr_violation=0"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for source in "$ROOT"/fuzz/fuzz_targets/*.rs; do
    target=$(basename "$source" .rs)
    binary="$FUZZ_TARGET_DIR/$host/release/$target"
    [ -x "$binary" ] || fail "no fuzz binary $binary"
    mkdir -p "$work/$target" "$work/artifacts"
    # The corpus of the long runs (docs/robustness.md), so that a short run starts deep.
    seeds="$ROOT/fuzz/corpus/$target.tar.gz"
    [ -f "$seeds" ] && tar -xzf "$seeds" -C "$work/$target"
    say "fuzzing $target for ${FUZZ_SECONDS}s from $(ls "$work/$target" | wc -l) seed inputs"
    if ! "$binary" "$work/$target" -max_total_time="$FUZZ_SECONDS" -max_len=2048 \
            -timeout=20 -rss_limit_mb=3072 -print_final_stats=1 \
            -artifact_prefix="$work/artifacts/$target-" >"$work/$target.log" 2>&1; then
        tail -n 60 "$work/$target.log" >&2
        mkdir -p "$CARGO_TARGET_DIR/fuzz-artifacts"
        cp "$work"/artifacts/* "$CARGO_TARGET_DIR/fuzz-artifacts/" 2>/dev/null || true
        fail "fuzz target $target failed; the input is in $CARGO_TARGET_DIR/fuzz-artifacts/ (replay: $binary <file>, ROBUST_TRACE=1 to trace)"
    fi
    grep -E "^stat::number_of_executed_units|^Done" "$work/$target.log" | sed 's/^/  /'
done
say "passed in $(( $(date +%s) - started )) s"
