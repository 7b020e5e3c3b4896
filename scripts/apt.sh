# Sourced by scripts/test.sh and scripts/toolchains.sh: `apt_install PACKAGE...` installs Debian
# packages as root or with sudo, running `apt-get update` once per shell before the first install.
APT_UPDATED=0
apt_install() {
    local as_root=()
    if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null || { echo "need root (or sudo) to install: $*" >&2; return 1; }
        as_root=(sudo)
    fi
    if [ "$APT_UPDATED" -eq 0 ]; then
        "${as_root[@]}" apt-get update -qq || return
        APT_UPDATED=1
    fi
    DEBIAN_FRONTEND=noninteractive "${as_root[@]}" apt-get install -y -qq --no-install-recommends "$@"
}
