#!/usr/bin/env bash
# The soak (docs/faults.md, "The soak"): the release build of `follower`, then
# tests/soak/soak.py with the arguments given (default: an hour, a sample a minute).
#   tests/soak/run.sh                               # the hour
#   tests/soak/run.sh --duration 120 --every 10     # the two-minute version (.ci/run)
# FOLLOWER_BIN=path skips the build and soaks that binary.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
bin="${FOLLOWER_BIN:-}"
if [ -z "$bin" ]; then
    cargo build --release -p follower
    bin="target/release/follower"
fi
exec python3 tests/soak/soak.py --bin "$bin" "$@"
