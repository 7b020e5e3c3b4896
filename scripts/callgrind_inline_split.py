#!/usr/bin/env python3
"""Split a function's callgrind cost by the frames inlined into it (docs/performance.md,
"Session 10: one evaluation").

callgrind_annotate names only the innermost inlined source line of each instruction, so code
inlined from nalgebra or core shows up as `core::ops::arith`. This script takes the
per-instruction costs of a profile recorded with `--dump-instr=yes` (self costs and the
inclusive costs of the calls made at each address), asks `addr2line -i` for each address's
chain of inlined frames and sums the costs by the `depth` frames directly inside the profiled
function.

    valgrind --tool=callgrind --dump-instr=yes --callgrind-out-file=p3.cg \
        target/sym/release/examples/chassis_p3 P3
    python3 scripts/callgrind_inline_split.py p3.cg target/sym/release/examples/chassis_p3 \
        'dynamics.*Chassis.*::evaluate$' [--depth 1] [--lines] [--top 60]

The binary needs line tables (`CARGO_PROFILE_RELEASE_DEBUG=line-tables-only`).
"""

import argparse
import collections
import re
import subprocess


def parse_costs(profile, pattern, object_part):
    """Cost per instruction address of the functions whose names match `pattern`."""
    names = {}

    def name(kind, text):
        # Callgrind compresses names: "(id) name" the first time, "(id)" afterwards.
        match = re.match(r"\((\d+)\)(?: (.*))?", text)
        if not match:
            return text
        key = (kind, match.group(1))
        if match.group(2):
            names[key] = match.group(2)
        return names.get(key, "?")

    costs = collections.Counter()
    function = obj = ""
    address = 0
    with open(profile, encoding="utf-8") as lines:
        for line in lines:
            line = line.rstrip("\n")
            if line.startswith("ob="):
                obj = name("ob", line[3:])
            elif line.startswith("cob="):
                name("ob", line[4:])
            elif line.startswith("fn="):
                function = name("fn", line[3:])
            elif line.startswith("cfn="):
                name("fn", line[4:])
            elif line.startswith(("fl=", "fi=", "fe=")):
                name("fl", line[3:])
            elif line.startswith(("cfi=", "cfl=")):
                name("fl", line[4:])
            elif line and (line[0].isdigit() or line[0] in "+-*"):
                # "address line cost" (positions: instr line); the line after "calls=" carries
                # the call's inclusive cost at the call site's address.
                fields = line.split()
                token = fields[0]
                if token == "*":
                    pass
                elif token[0] in "+-":
                    offset = token[1:]
                    step = int(offset, 16) if offset.startswith("0x") else int(offset)
                    address += step if token[0] == "+" else -step
                else:
                    address = int(token, 16) if token.startswith("0x") else int(token)
                if len(fields) >= 3 and re.search(pattern, function) and object_part in obj:
                    costs[address] += int(fields[2])
    return costs


def inline_chains(binary, addresses):
    """Each address's inlined frames (function, location), innermost first."""
    output = subprocess.run(
        ["addr2line", "-a", "-i", "-f", "-C", "-e", binary] + [hex(a) for a in addresses],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    chains = {}
    current = None
    index = 0
    while index < len(output):
        line = output[index]
        if line.startswith("0x"):
            current = int(line, 16)
            chains[current] = []
            index += 1
            continue
        location = output[index + 1] if index + 1 < len(output) else ""
        chains[current].append((line, location))
        index += 2
    return chains


def short(function, location, with_line):
    """`name@file` (or `name@file:line`) of a frame, without generic arguments and paths."""
    plain = function
    for _ in range(3):
        plain = re.sub(r"<[^<>]*>", "", plain)
    place = location.rsplit("/", 1)[-1].split(" ")[0]
    if not with_line:
        place = place.split(":")[0]
    return plain.split("::")[-1] + "@" + place


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("profile")
    parser.add_argument("binary")
    parser.add_argument("pattern", help="regular expression for the profiled function's name")
    parser.add_argument("--depth", type=int, default=1)
    parser.add_argument("--lines", action="store_true", help="keep the source lines")
    parser.add_argument("--top", type=int, default=60)
    arguments = parser.parse_args()
    object_part = arguments.binary.rsplit("/", 1)[-1]
    costs = parse_costs(arguments.profile, arguments.pattern, object_part)
    chains = inline_chains(arguments.binary, sorted(costs))
    parts = collections.Counter()
    for address, cost in costs.items():
        outermost_first = chains.get(address, [])[::-1]
        frames = outermost_first[1 : 1 + arguments.depth]
        key = [short(f, loc, arguments.lines) for f, loc in frames]
        if not key and outermost_first:
            key = ["(own) @" + outermost_first[0][1].rsplit("/", 1)[-1].split(" ")[0]]
        parts[" > ".join(key)] += cost
    total = sum(parts.values())
    print("total", total)
    for key, cost in parts.most_common(arguments.top):
        print(f"{cost:>12,} {100 * cost / total:5.1f}%  {key}")


if __name__ == "__main__":
    main()
