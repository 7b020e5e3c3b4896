#!/usr/bin/env bash
# Installs, only where missing, what `cargo run --release -p tools -- build` needs for every
# platform, and what the platform tests need (README "Platforms", docs/testing.md "Platforms"):
#
#   linux64 (glibc 2.17)  cargo-zigbuild (crates.io, `cargo install --locked`) and zig (the PyPI
#                         package ziglang, in the project's virtualenv .venv)
#   win64                 Debian's Rust with std's sources (rustc-web cargo-web rust-web-src) and
#                         mingw-w64 (gcc-mingw-w64-x86-64); Wine (wine64) runs the Windows tests
#   aarch64-linux         the same Debian Rust, linked by cargo-zigbuild and zig (glibc 2.17);
#                         qemu-user (qemu-aarch64) with libc6-arm64-cross (/usr/aarch64-linux-gnu,
#                         the loader and glibc qemu runs the test master with) runs the Arm tests
#
#     bash scripts/toolchains.sh
#
# scripts/test.sh calls it after creating .venv. Versions are pinned so that every machine
# builds with the same linker and glibc stubs.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT="$PWD"
VENV="$ROOT/.venv"
CARGO_ZIGBUILD_VERSION=0.25.0
ZIGLANG_VERSION=0.17.1

say() { echo "toolchains: $*"; }

# shellcheck source=scripts/apt.sh
source "$ROOT/scripts/apt.sh"

# ----- linux64: cargo-zigbuild and zig ----------------------------------------------------------
if cargo zigbuild --help >/dev/null 2>&1; then
    say "cargo-zigbuild is present ($(cargo-zigbuild --version 2>/dev/null | head -n 1))"
else
    say "installing cargo-zigbuild $CARGO_ZIGBUILD_VERSION (cargo install --locked)"
    cargo install --locked --version "$CARGO_ZIGBUILD_VERSION" cargo-zigbuild
fi
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
if "$VENV/bin/python" -m ziglang version >/dev/null 2>&1; then
    say "zig $("$VENV/bin/python" -m ziglang version) is present in .venv"
else
    say "installing zig (PyPI ziglang $ZIGLANG_VERSION) into .venv"
    "$VENV/bin/python" -m pip install --disable-pip-version-check -q "ziglang==$ZIGLANG_VERSION"
fi

# ----- win64 and aarch64-linux: Debian's Rust with std's sources, mingw-w64, Wine, qemu-user --
missing=()
[ -x /usr/bin/rustc ] || missing+=(rustc-web)
[ -x /usr/bin/cargo ] || missing+=(cargo-web)
[ -f /usr/lib/rustlib/src/rust/library/Cargo.lock ] || missing+=(rust-web-src)
command -v x86_64-w64-mingw32-gcc >/dev/null || missing+=(gcc-mingw-w64-x86-64)
[ -x /usr/lib/wine/wine64 ] || command -v wine64 >/dev/null || missing+=(wine64)
# ----- aarch64-linux tests: qemu-user and an aarch64 glibc for it ------------------------------
command -v qemu-aarch64 >/dev/null || missing+=(qemu-user)
[ -e /usr/aarch64-linux-gnu/lib/ld-linux-aarch64.so.1 ] || missing+=(libc6-arm64-cross)
if [ "${#missing[@]}" -gt 0 ]; then
    say "installing Debian packages: ${missing[*]}"
    apt_install "${missing[@]}"
else
    say "the win64 and aarch64-linux toolchains (Debian rustc $(/usr/bin/rustc --version | cut -d' ' -f2), mingw-w64 gcc, Wine, qemu-aarch64) are present"
fi
