#!/usr/bin/env bash
# Runs every test of hooke: Rust (unit, integration, benches in test mode, doc tests) and
# Python (pytest with doctests, and the stubs checked against the module by mypy.stubtest).
# Needs only a Rust toolchain and Python 3.9+; makes (or reuses) the virtual environment
# .venv (or $HOOKE_VENV). Rust is built once, in the release profile, and the Python
# extension reuses that build.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=${HOOKE_VENV:-.venv}
if [[ ! -x "$venv/bin/python" ]]; then
  echo "== creating the virtual environment $venv"
  python3 -m venv "$venv"
fi
py="$venv/bin/python"
echo "== installing the test tools into $venv"
"$py" -m pip install --quiet --disable-pip-version-check "maturin>=1.9,<2" "pytest>=7" "mypy>=1.10" "numpy>=1.21" "scipy>=1.8" "matplotlib>=3.5" \
  "mcap>=1.1" "mcap-protobuf-support>=0.5" "foxglove-schemas-protobuf>=0.3" "dask[distributed]>=2024.1" "pandas" "meshio>=5.3"

echo "== Rust tests (release)"
cargo test --release --all-targets
cargo test --release --doc

echo "== building the Python extension (release, reusing the Rust build)"
"$venv/bin/maturin" develop --release --quiet

echo "== Python tests"
"$py" -m pytest
"$py" -m mypy.stubtest hooke._native
echo "== all tests passed"
