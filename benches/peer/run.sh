#!/usr/bin/env bash
# Peer comparison with pyFBS (not part of CI). Installs pyFBS and numpy into a virtualenv under
# target/, exports rcsa's arrays, and runs the LM-FBS recipe on them.
set -euo pipefail
cd "$(dirname "$0")/../.."
python3 -m venv target/peer-venv
target/peer-venv/bin/pip install --quiet pyFBS numpy
cargo run --release --example peer_export -- target/peer
target/peer-venv/bin/python benches/peer/compare.py target/peer
