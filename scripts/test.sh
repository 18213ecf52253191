#!/usr/bin/env bash
# The project's test command: formatting, build, clippy (warnings are errors), all tests.
# Long trainings and benchmarks are not run here; their smoke versions are ordinary tests.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
cargo fmt --all -- --check
cargo build --workspace --all-targets --locked
cargo clippy --workspace --all-targets --locked -- -D warnings
cargo test --workspace --locked
# The Python client (standard library only) against the server just built: spec, server and
# client must agree.
ROBOT_SERVER=target/debug/robot-server python3 -m unittest discover -s clients/python/tests -t clients/python
# Fault and load tests, short: floods, a stalled and a killed controller, SIGTERM, a 15 s soak.
python3 scripts/reliability.py --smoke
# The optional MuJoCo engine: fetch its library (PyPI wheel), then lint and test it too.
eval "$(scripts/setup-mujoco.sh)"
cargo clippy -p sim-backend -p robot-server -p controller --features mujoco --all-targets --locked -- -D warnings
cargo test -p sim-backend --features mujoco --locked
