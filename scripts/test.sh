#!/usr/bin/env bash
# Runs every test and check of hooke: the Rust tests of every crate of the workspace (unit,
# integration, benches in test mode, doc tests; the binding crate hooke-py included), the
# Python tests (pytest with doctests, and the stubs checked against the module by
# mypy.stubtest), then the habits: `cargo fmt --check` and clippy with warnings as errors
# (which also enforces `missing_docs` and `allow_attributes_without_reason`).
# Needs only a Rust toolchain (with rustfmt and clippy) and Python 3.9+; makes (or reuses)
# the virtual environment .venv (or $HOOKE_VENV). The Python test tools are pinned by
# scripts/test-constraints.txt. Rust is built once, in the release profile, and the Python
# extension and clippy reuse what they can of that build.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=${HOOKE_VENV:-.venv}
if [[ ! -x "$venv/bin/python" ]]; then
  echo "== creating the virtual environment $venv"
  python3 -m venv "$venv"
fi
py="$(cd "$venv/bin" && pwd)/python"
echo "== installing the test tools into $venv (pinned: scripts/test-constraints.txt)"
"$py" -m pip install --quiet --disable-pip-version-check -c scripts/test-constraints.txt \
  "maturin>=1.9,<2" "pytest>=7" "mypy>=1.10" "numpy>=1.21" "scipy>=1.8" "matplotlib>=3.5" \
  "mcap>=1.1" "mcap-protobuf-support>=0.5" "foxglove-schemas-protobuf>=0.3" "dask[distributed]>=2024.1" "pandas" "meshio>=5.3" \
  "viser>=1.1.1,<1.2" "playwright>=1.40"
# tests/test_browser.py drives the system's Chromium (.ci/run installs Debian's package); it
# skips, saying so, where there is none

# pyo3's build script configures itself for this interpreter, the one maturin builds for,
# so that cargo and maturin agree and do not rebuild pyo3 for each other.
export PYO3_PYTHON="$py"
# hooke-py's Rust tests are executables, not extension modules (the crate does not turn on
# pyo3's extension-module feature), so they link libpython as
# soon as a test calls into Python; that library need not be on the loader's path (pyenv,
# a venv of a non-system Python).
libdir=$("$py" -c 'import sysconfig; print(sysconfig.get_config_var("LIBDIR") or "")')
export LD_LIBRARY_PATH="$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

echo "== Rust tests (release, every crate)"
cargo test --release --workspace --all-targets
cargo test --release --workspace --doc

echo "== building the Python extension (release, reusing the Rust build)"
"$venv/bin/maturin" develop --release --quiet

echo "== Python tests"
"$py" -m pytest
"$py" -m mypy.stubtest hooke._native

echo "== Rust formatting and lints"
cargo fmt --all --check
cargo clippy --release --workspace --all-targets -- -D warnings
echo "== all tests passed"
