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
# QUINTET_EXTRA_METRICS_TEST: tests/extra_metrics.rs scores LPIPS and VMAF in the metrics venv,
# setting it up on first use (about 1 GB, a few minutes, once per machine); the Python metrics
# tests below then run in it instead of skipping.
QUINTET_EXTRA_METRICS_TEST=1 cargo test --workspace

echo "== python tests"
# The test venv (python/requirements-test.txt: the loader's requirements, a pinned PyTorch,
# pytest, the build backend; then python/requirements-test-extra.txt on top) lives under quintet's cache like the renderer venvs, named by a
# digest of the requirements and the interpreter, so a fresh clone (CI) reuses it and a change
# of requirements builds a new one. PyTorch makes it large (docs/training.md): the first build
# downloads about 3.2 GB (pip keeps the wheels in its own cache, so a rebuild does not).
cache="${QUINTET_HOME:-${XDG_CACHE_HOME:-$HOME/.cache}/quintet}"
digest=$( (cat python/requirements-test.txt python/requirements-loader.txt python/requirements-torch.txt; python3 -VV) \
  | sha256sum | cut -c1-12)
venv="$cache/test-venv-$digest"
mkdir -p "$cache"
(
  flock 9
  if [ ! -f "$venv/.ready" ]; then
    for old in "$cache"/test-venv-*; do
      [ "$old" = "$venv" ] || [ ! -d "$old" ] || rm -rf "$old"
    done
    rm -rf "$venv"
    echo "building the test venv $venv (first time: PyTorch, a few minutes)"
    start=$(date +%s)
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --disable-pip-version-check -q -r python/requirements-test.txt
    touch "$venv/.ready"
    echo "test venv ready in $(( $(date +%s) - start )) s, $(du -sh "$venv" | cut -f1)"
  fi
  extra=$(sha256sum python/requirements-test-extra.txt | cut -c1-12)
  if [ ! -f "$venv/.extra-$extra" ]; then
    "$venv/bin/python" -m pip install --disable-pip-version-check -q -r python/requirements-test-extra.txt
    rm -f "$venv"/.extra-* && touch "$venv/.extra-$extra"
  fi
) 9>"$cache/test-venv.lock"
# The package as a user installs it (pip install ./python[torch]); the tests import that copy,
# never the source tree. They run from a copy of python/quintet/tests outside python/ (pytest
# would otherwise import their parent package, the source quintet/, by its path) with -P, which
# keeps the working directory off sys.path; test_package.py checks where quintet came from.
(
  flock 9
  "$venv/bin/python" -m pip uninstall --disable-pip-version-check -q -y quintet 2>/dev/null || true
  "$venv/bin/python" -m pip install --disable-pip-version-check -q --no-build-isolation "./python[torch]"
) 9>"$cache/test-venv.lock"
rm -rf target/python-tests && mkdir -p target/python-tests && cp python/quintet/tests/*.py target/python-tests/
cargo build --release --bin quintet
# QUINTET_EXAMPLES: test_examples.py runs the training examples of examples/ for a few steps.
QUINTET_BIN="$PWD/target/release/quintet" QUINTET_EXAMPLES="$PWD/examples" QUINTET_TEST_INSTALLED=1 \
  "$venv/bin/python" -P -m pytest -v \
  --rootdir="$PWD" --import-mode=importlib -p no:cacheprovider -rs target/python-tests python/quintet_metrics/tests
