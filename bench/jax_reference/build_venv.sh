#!/usr/bin/env bash
# Build the JAX reference's virtual environment outside the repository (default /work/.jaxref-venv).
#
#   bash bench/jax_reference/build_venv.sh [VENV_DIR] [PYTHON]
#
# Installs bench/jax_reference/requirements.txt (pinned CPU wheels from PyPI) with pip; it never touches
# travdata's own .venv. The reference's source is not installed: run_reference.py puts a checkout of
# github.com/ikostrikov/rlpd (see README.md for the pinned commit) on sys.path with --reference-src.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="${1:-/work/.jaxref-venv}"
python="${2:-python3}"
venv_abs="$(realpath -m "$venv")"
case "$venv_abs/" in
  "$repo"/*) echo "build_venv.sh: $venv_abs lies inside the repository $repo; choose a folder outside it" >&2; exit 2 ;;
esac
if [ ! -x "$venv_abs/bin/python" ]; then
  "$python" -m venv "$venv_abs"
fi
"$venv_abs/bin/python" -m pip install --quiet --upgrade pip
"$venv_abs/bin/python" -m pip install --quiet -r "$here/requirements.txt"
"$venv_abs/bin/python" -c "import jax, jaxlib, flax, optax; print('jax', jax.__version__, 'jaxlib', jaxlib.__version__, 'flax', flax.__version__, 'optax', optax.__version__)"
