#!/usr/bin/env bash
# Set up travdata on a fresh Debian machine: system libraries, a Python 3.12 virtual environment, the package.
# Idempotent: re-running only installs what is missing. Usage: bash scripts/setup.sh
set -euo pipefail
cd "$(dirname "$0")/.."

# FFmpeg for torchcodec (LeRobot's video decoder); Mesa's OSMesa/EGL for headless MuJoCo rendering.
SYSTEM_PACKAGES=(ffmpeg libosmesa6 libegl1 libgl1)
missing=()
for pkg in "${SYSTEM_PACKAGES[@]}"; do
    dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
if ((${#missing[@]})); then
    echo "setup: installing ${missing[*]}"
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# LeRobot needs Python >= 3.12. On pyenv machines python3.12 is selected with PYENV_VERSION.
if [ ! -x .venv/bin/python ]; then
    PYTHON="${PYTHON:-}"
    if [ -z "$PYTHON" ]; then
        if command -v pyenv >/dev/null 2>&1; then
            py312="$(pyenv versions --bare 2>/dev/null | grep '^3\.12' | tail -1 || true)"
            if [ -n "$py312" ]; then export PYENV_VERSION="$py312"; fi
        fi
        PYTHON=python3.12
    fi
    if ! "$PYTHON" --version >/dev/null 2>&1; then
        echo "setup: $PYTHON not found; install Python 3.12 or set PYTHON=/path/to/python3.12" >&2
        exit 1
    fi
    echo "setup: creating .venv with $("$PYTHON" --version)"
    "$PYTHON" -m venv .venv
    .venv/bin/python -m pip install -q --upgrade pip
fi

# Dependencies at the versions in scripts/constraints.txt (what the tests and the README's numbers ran with);
# TRAVDATA_UNPINNED=1 lets pip pick the newest versions pyproject.toml allows instead.
constraints=(-c scripts/constraints.txt)
[ "${TRAVDATA_UNPINNED:-0}" = 1 ] && constraints=()
stamp=.venv/.travdata-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ scripts/constraints.txt -nt "$stamp" ]; then
    echo "setup: installing travdata and its dependencies into .venv (first time: several minutes, torch is large)"
    .venv/bin/python -m pip install -q "${constraints[@]}" -e ".[dev,ray]"
    touch "$stamp"
fi
echo "setup: ready (.venv/bin/travdata --help)"
