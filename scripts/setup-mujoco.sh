#!/usr/bin/env bash
# Fetches MuJoCo 3.17.0's shared library for the optional `mujoco` engine of sim-backend, and
# prints the environment the build and the run need:
#
#   eval "$(scripts/setup-mujoco.sh)"
#   cargo build --release -p sim-backend --features mujoco
#
# The library ships inside the PyPI wheel `mujoco==3.17.0` (the version mujoco-rs 7.0.0 binds).
# The wheel is fetched with pip into target/mujoco/ (ignored by git), the library unpacked into
# target/mujoco/3.17.0/lib/ with the unversioned name the linker looks for. Idempotent: a second
# run only prints the exports. Everything but the export lines goes to stderr.
set -euo pipefail
cd "$(dirname "$0")/.."
version=3.17.0
root="$PWD/target/mujoco/$version"
lib="$root/lib"
if [ ! -f "$lib/libmujoco.so.$version" ]; then
  command -v python3 >/dev/null || { echo "setup-mujoco: python3 with pip is needed to fetch the MuJoCo wheel" >&2; exit 1; }
  wheels="$root/wheel"
  mkdir -p "$wheels" "$lib"
  echo "setup-mujoco: fetching mujoco==$version from PyPI" >&2
  python3 -m pip download --quiet --no-deps --only-binary=:all: --dest "$wheels" "mujoco==$version" >&2
  wheel=$(ls "$wheels"/mujoco-"$version"-*.whl | head -n 1)
  python3 - "$wheel" "$lib" "$version" <<'PY'
import sys, zipfile, pathlib
wheel, lib, version = sys.argv[1], pathlib.Path(sys.argv[2]), sys.argv[3]
with zipfile.ZipFile(wheel) as z:
    name = f"mujoco/libmujoco.so.{version}"
    (lib / f"libmujoco.so.{version}").write_bytes(z.read(name))
PY
  ln -sf "libmujoco.so.$version" "$lib/libmujoco.so"
  rm -rf "$wheels"
  echo "setup-mujoco: MuJoCo $version in $lib" >&2
fi
echo "export MUJOCO_DYNAMIC_LINK_DIR=\"$lib\""
echo "export LD_LIBRARY_PATH=\"$lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}\""
