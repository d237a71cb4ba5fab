#!/usr/bin/env bash
# Installs cosserat-fem into ./.venv (and, on Debian/Ubuntu as root, the EGL libraries that
# off-screen rendering needs). Idempotent: a second run only checks.
#   bash scripts/install.sh        # the package
#   bash scripts/install.sh test   # the package, the test tools and the study (Dask) extra
set -euo pipefail
cd "$(dirname "$0")/.."

if ! ldconfig -p 2>/dev/null | grep -q "libEGL.so.1" || ! ls /usr/lib/*/dri/swrast_dri.so >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = "0" ]; then
    echo "installing the EGL/Mesa libraries for off-screen rendering (apt-get)"
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null
  else
    echo "note: libEGL/Mesa not found; pictures need libegl1 libegl-mesa0 libgl1-mesa-dri" >&2
  fi
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
extra=""
[ "${1:-}" = "test" ] && extra="[test,study]"  # the tests cover the sweeps (tests/test_study.py)
.venv/bin/python -m pip install -q --disable-pip-version-check -e ".${extra}" 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -c "import cosserat_fem" 
