#!/usr/bin/env bash
# The live view's cost on the control loop (docs/live-view.md): `follower run --dry-run
# --loop --web` on the bundled recording for SECONDS each, with 0, 1 and 3 viewers of
# /stream.mjpg (curl, reading as fast as it can), ROUNDS times in turn so that the machine's
# noise falls on every case alike; prints each run's latency summary (the daemon's last
# stderr line) as one JSON line with the number of viewers, then per number of viewers the
# median over the rounds of each run's median and p99 and the range of the p99s (the
# figures of docs/live-view.md's "Cost").
#
#   tests/web/cost.sh [FOLLOWER_BINARY] [SECONDS] [ROUNDS]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="${1:-$root/target/release/follower}"
seconds="${2:-20}"
rounds="${3:-2}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for round in $(seq "$rounds"); do
  for viewers in 0 1 3; do
    port=$(( 20000 + RANDOM % 20000 ))
    "$bin" run --dry-run --loop --web "127.0.0.1:$port" --motor-log /dev/null 2> "$work/err" &
    daemon=$!
    for _ in $(seq 100); do curl -fs -o /dev/null "http://127.0.0.1:$port/" && break; sleep 0.1; done
    for _ in $(seq "$viewers"); do
      curl -s -o /dev/null --max-time "$seconds" "http://127.0.0.1:$port/stream.mjpg" &
    done
    sleep "$seconds"
    kill -TERM "$daemon"; wait "$daemon" || true
    wait
    printf '{"round":%s,"viewers":%s,"summary":%s}\n' "$round" "$viewers" "$(tail -1 "$work/err")" \
      | tee -a "$work/runs.jsonl"
  done
done
python3 - "$work/runs.jsonl" <<'PY'
import json, statistics, sys
runs = {}
for line in open(sys.argv[1]):
    d = json.loads(line)
    runs.setdefault(d["viewers"], []).append(d["summary"])
for viewers, r in sorted(runs.items()):
    p99 = [s["latency_p99_us"] / 1e3 for s in r]
    med = statistics.median(s["latency_median_us"] / 1e3 for s in r)
    print(f"viewers {viewers}: {len(r)} runs, median {med:.2f} ms, p99 {statistics.median(p99):.2f} ms"
          f" ({min(p99):.2f}-{max(p99):.2f})")
PY
