#!/usr/bin/env bash
# Builds the Python package from this checkout with pip (through maturin, the
# native backends as the crate's default builds them), installs it with its
# test extras into .venv, and runs its tests. The tests run `avplug` (the
# release build in target/, or $AVPLUG_BIN). Extra arguments go to pytest.
# AVPLUG_PYTHON_BUILD_ARGS passes cargo arguments to the build, e.g.
# "--no-default-features" for the pure-Rust backends.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
build_args=()
if [ -n "${AVPLUG_PYTHON_BUILD_ARGS:-}" ]; then
  build_args=(--config-settings "build-args=${AVPLUG_PYTHON_BUILD_ARGS}")
fi
.venv/bin/python -m pip install -q "${build_args[@]}" "./python[test]"
.venv/bin/python -m pytest python/tests -q "$@"
