#!/usr/bin/env bash
# The one test command (README, CI): sets up what a fresh machine lacks, then runs every
# check. Rust must be installed; Python packages come from pip into ./.venv.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "Python venv (.venv) and tools"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements-dev.txt

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (all targets, warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo test"
cargo test --workspace

step "cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

step "build the extension into .venv (maturin develop)"
VIRTUAL_ENV="$PWD/.venv" PATH="$PWD/.venv/bin:$PATH" \
  .venv/bin/maturin develop --quiet -m crates/basepose-py/Cargo.toml

step "stubs checked against the built module (mypy.stubtest)"
.venv/bin/python -m mypy.stubtest basepose._basepose --allowlist crates/basepose-py/stubtest-allowlist.txt

step "pytest"
.venv/bin/python -m pytest -q crates/basepose-py/tests
