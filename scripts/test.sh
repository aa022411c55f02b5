#!/usr/bin/env bash
# The project's tests: formatting, lints, the Rust workspace (which renders with the real
# Mitsuba 3, set up on first use), and the Python package's tests. The README's second command.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy -D warnings"
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo test"
cargo test --workspace

echo "== python tests"
venv=target/python-test-venv
if [ ! -f "$venv/.ready" ] || ! cmp -s python/requirements-test.txt "$venv/.ready"; then
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --disable-pip-version-check -q -r python/requirements-test.txt
  cp python/requirements-test.txt "$venv/.ready"
fi
cargo build --release --bin quintet
QUINTET_BIN="$PWD/target/release/quintet" PYTHONPATH="$PWD/python" "$venv/bin/python" -m pytest -q python
