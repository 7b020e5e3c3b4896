#!/usr/bin/env bash
# Runs the packaged FMUs through three third-party FMI tools (issue 15), as a manual check that
# is not part of CI (docs/testing.md, "External checkers"):
#
#   fmusim (Modelica Reference FMUs)   Model Exchange with CVODE, and Co-Simulation
#   FMU Compliance Checker             `-k me` and `-k cs`
#   OMSimulator                        Model Exchange with its own CVODE, and Co-Simulation
#
# for every FMU in target/fmu (Model Exchange where the modelDescription.xml has a
# <ModelExchange> element). A run passes when the tool exits 0 and reports no warning and no
# error (the Compliance Checker's summary: 0 FMU warnings/errors, 0 checker warnings, 0 errors;
# fmusim and OMSimulator: no line of their log marked warning or error), and ForestryChassis'
# Model Exchange runs under CVODE give its Co-Simulation peak joint pitch within 0.05°.
#
# The tools are not built here: build them yourself from their public sources (the versions
# this project ran are in docs/testing.md) and name the executables:
#
#   FMUSIM=/path/fmusim FMUCHK=/path/fmuCheck.linux64 OMSIMULATOR=/path/OMSimulator \
#       bash scripts/external-checkers.sh [FMU_DIR] [OUT_DIR]
#
# A tool whose variable is unset (and which is not on PATH) is skipped with a note; the script
# exits 1 if any run failed, 2 if no tool was found.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
FMU_DIR="${1:-$ROOT/target/fmu}"
OUT_DIR="${2:-$ROOT/target/external-checkers}"
mkdir -p "$OUT_DIR"
# Absolute paths: OMSimulator runs in its own temporary directory (below), where a relative
# FMU path names nothing (it failed "to extract modelDescription.xml" from target/fmu/X.fmu).
FMU_DIR="$(cd "$FMU_DIR" && pwd)" || { echo "external-checkers: no FMU directory ${1:-$ROOT/target/fmu}" >&2; exit 2; }
OUT_DIR="$(cd "$OUT_DIR" && pwd)"

tool() { # tool VARIABLE_VALUE NAME_ON_PATH
    if [ -n "$1" ]; then echo "$1"; else command -v "$2" 2>/dev/null || true; fi
}
FMUSIM="$(tool "${FMUSIM:-}" fmusim)"
FMUCHK="$(tool "${FMUCHK:-}" fmuCheck.linux64)"
OMSIMULATOR="$(tool "${OMSIMULATOR:-}" OMSimulator)"
if [ -z "$FMUSIM$FMUCHK$OMSIMULATOR" ]; then
    echo "external-checkers: no tool found (set FMUSIM, FMUCHK, OMSIMULATOR)" >&2
    exit 2
fi

failures=0
summary=()

# record NAME STATUS SECONDS DETAIL
record() {
    summary+=("$(printf '%-44s %-4s %6ss  %s' "$1" "$2" "$3" "$4")")
    [ "$2" = ok ] || failures=$((failures + 1))
}

# The DefaultExperiment's stopTime of an unpacked FMU.
stop_time() {
    sed -n 's/.*<DefaultExperiment[^>]*stopTime="\([^"]*\)".*/\1/p' "$1/modelDescription.xml" | head -1
}

# The DefaultExperiment's stepSize of an unpacked FMU.
step_size() {
    sed -n 's/.*<DefaultExperiment[^>]*stepSize="\([^"]*\)".*/\1/p' "$1/modelDescription.xml" | head -1
}

# Lines of a log that a tool marks as a warning or an error: fmusim prints every FMI call with
# " -> <status>" (--log-fmi-calls) and every FMU message with "[<status>]" (--logging-on),
# OMSimulator prefixes its lines with "warning:", "error:" or "fatal:" (FMU messages included).
# The FMU's notices ([OK], info:) do not count, whatever their text says.
problems() {
    grep -E -- '-> (Warning|Discard|Error|Fatal|Pending)|^\[(Warning|Discard|Error|Fatal|WARNING|ERROR)\]|^(warning|error|fatal):' "$1" || true
}

run_fmusim() { # run_fmusim ID INTERFACE
    local id=$1 interface=$2 log="$OUT_DIR/$1-fmusim-$2.log" extra=()
    [ "$interface" = me ] && extra=(--solver cvode)
    # No result of an earlier run may stand in for this one's (the peak check below reads it).
    rm -f "$OUT_DIR/$id-fmusim-$interface.csv"
    local start=$SECONDS
    "$FMUSIM" --interface-type "$interface" "${extra[@]}" --log-fmi-calls --logging-on \
        --output-file "$OUT_DIR/$id-fmusim-$interface.csv" "$FMU_DIR/$id.fmu" >"$log" 2>&1
    local rc=$? seconds=$((SECONDS - start))
    local bad
    bad=$(problems "$log" | head -5)
    if [ $rc -eq 0 ] && [ -z "$bad" ]; then
        record "fmusim $interface${extra:+ cvode} $id" ok $seconds "$(wc -l <"$OUT_DIR/$id-fmusim-$interface.csv") result rows"
    else
        record "fmusim $interface${extra:+ cvode} $id" FAIL $seconds "exit $rc; $(echo "$bad" | head -1) (see $log)"
    fi
}

run_fmuchk() { # run_fmuchk ID INTERFACE
    local id=$1 interface=$2 log="$OUT_DIR/$1-fmuchk-$2.log"
    local tmp step
    tmp=$(mktemp -d)
    # The checker's Model Exchange run is explicit Euler with stopTime/500 by default (30 ms for
    # the chassis' 15 s, beyond its tyres' stability limit: the frame flips over at the
    # touchdown); it runs with the DefaultExperiment's stepSize as the step instead.
    step=$(step_size "$FMU_DIR/$id")
    local start=$SECONDS
    "$FMUCHK" -k "$interface" -l 3 ${step:+-h "$step"} -t "$tmp" \
        -o "$OUT_DIR/$id-fmuchk-$interface.csv" "$FMU_DIR/$id.fmu" >"$log" 2>&1
    local rc=$? seconds=$((SECONDS - start))
    rm -rf "$tmp"
    local fmu_reported checker_warnings checker_errors
    fmu_reported=$(sed -n 's/^[[:space:]]*\([0-9]*\) warning(s) and error(s).*/\1/p' "$log" | tail -1)
    checker_warnings=$(sed -n 's/^[[:space:]]*\([0-9]*\) Warning(s).*/\1/p' "$log" | tail -1)
    checker_errors=$(sed -n 's/^[[:space:]]*\([0-9]*\) Error(s).*/\1/p' "$log" | tail -1)
    local detail="FMU reported ${fmu_reported:-?}, checker ${checker_warnings:-?} warnings, ${checker_errors:-?} errors"
    if [ $rc -eq 0 ] && [ "$fmu_reported" = 0 ] && [ "$checker_warnings" = 0 ] && [ "$checker_errors" = 0 ]; then
        record "fmuCheck -k $interface -h ${step:-auto} $id" ok $seconds "$detail"
    else
        record "fmuCheck -k $interface -h ${step:-auto} $id" FAIL $seconds "exit $rc; $detail (see $log)"
    fi
}

run_omsimulator() { # run_omsimulator ID MODE
    local id=$1 mode=$2 log="$OUT_DIR/$1-omsimulator-$2.log"
    local tmp stop
    tmp=$(mktemp -d)
    stop=$(stop_time "$FMU_DIR/$id")
    rm -f "$OUT_DIR/$id-omsimulator-$mode.csv"
    local start=$SECONDS
    (cd "$tmp" && "$OMSIMULATOR" --mode="$mode" --solver=cvode --stopTime="${stop:-1}" \
        --tempDir="$tmp" --resultFile="$OUT_DIR/$id-omsimulator-$mode.csv" \
        "$FMU_DIR/$id.fmu") >"$log" 2>&1
    local rc=$? seconds=$((SECONDS - start))
    rm -rf "$tmp"
    local bad
    bad=$(problems "$log" | head -5)
    if [ $rc -eq 0 ] && [ -z "$bad" ]; then
        record "OMSimulator $mode $id" ok $seconds "stopTime ${stop:-1} s"
    else
        record "OMSimulator $mode $id" FAIL $seconds "exit $rc; $(echo "$bad" | head -1) (see $log)"
    fi
}

for fmu in "$FMU_DIR"/*.fmu; do
    [ -e "$fmu" ] || { echo "external-checkers: no FMU in $FMU_DIR (cargo run --release -p tools -- build)" >&2; exit 2; }
    id=$(basename "$fmu" .fmu)
    interfaces=(cs)
    grep -q '<ModelExchange' "$FMU_DIR/$id/modelDescription.xml" && interfaces=(me cs)
    for interface in "${interfaces[@]}"; do
        [ -n "$FMUSIM" ] && run_fmusim "$id" "$interface"
        [ -n "$FMUCHK" ] && run_fmuchk "$id" "$interface"
        [ -n "$OMSIMULATOR" ] && run_omsimulator "$id" "$interface"
    done
done

# The results, not only the statuses: a Model Exchange run with CVODE must give the chassis'
# Co-Simulation peak joint pitch (P3, its DefaultExperiment) within 0.05° (issue 15), under the
# same tool. fmusim once reported every call OK while its CVODE, not restarted after the events,
# had stepped over the obstacle (0° instead of 7.148°). Not the Compliance Checker: its ME run
# is explicit Euler at 7.5 ms and it records every 30 ms (stopTime/500), too coarse for a peak.
peak_pitch() { # peak_pitch CSV -> max |joint.pitch(t) - joint.pitch(0)| in degrees
    awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) { name = $i; gsub(/[" ]/, "", name);
                           if (name ~ /(^|\.)joint\.pitch$/) column = i } next }
             column && $column != "" { v = $column + 0; if (!started) { first = v; started = 1 }
                                        d = v - first; if (d < 0) d = -d; if (d > peak) peak = d }
             END { if (!column || !started) exit 1; printf "%.4f", peak * 180 / 3.141592653589793 }' "$1"
}
if grep -q '<ModelExchange' "$FMU_DIR/ForestryChassis/modelDescription.xml" 2>/dev/null; then
    for tool in fmusim omsimulator; do
        # Only the tools run now: their results were written by this run (removed before it).
        [ "$tool" = fmusim ] && [ -z "$FMUSIM" ] && continue
        [ "$tool" = omsimulator ] && [ -z "$OMSIMULATOR" ] && continue
        me="$OUT_DIR/ForestryChassis-$tool-me.csv" cs="$OUT_DIR/ForestryChassis-$tool-cs.csv"
        if ! [ -s "$me" ] || ! [ -s "$cs" ]; then
            record "$tool ForestryChassis peak joint pitch" FAIL 0 "no result in $me or $cs"
            continue
        fi
        me_peak=$(peak_pitch "$me") && cs_peak=$(peak_pitch "$cs") || {
            record "$tool ForestryChassis peak joint pitch" FAIL 0 "no joint.pitch in $me or $cs"
            continue
        }
        if awk -v a="$me_peak" -v b="$cs_peak" 'BEGIN { d = a - b; exit !(d <= 0.05 && d >= -0.05) }'; then
            record "$tool ForestryChassis peak joint pitch" ok 0 "me ${me_peak}° vs cs ${cs_peak}°"
        else
            record "$tool ForestryChassis peak joint pitch" FAIL 0 "me ${me_peak}° vs cs ${cs_peak}° (bound 0.05°)"
        fi
    done
fi

echo "external checkers (logs and results in $OUT_DIR):"
[ -n "$FMUSIM" ] && echo "  fmusim:      $("$FMUSIM" --version 2>&1 | head -1)"
[ -n "$FMUCHK" ] && echo "  fmuCheck:    $("$FMUCHK" -v 2>&1 | head -1)"
[ -n "$OMSIMULATOR" ] && echo "  OMSimulator: $("$OMSIMULATOR" --version 2>&1 | head -1)"
printf '  %s\n' "${summary[@]}"
passed=$((${#summary[@]} - failures))
echo "$passed passed, $failures failed"
[ $failures -eq 0 ]
