#!/usr/bin/env bash
# Per-frame detector time over a set of frames, as `follower detect` measures it for every
# frame (the `latency_us` of its JSON lines: detection and pose), over several passes:
# median, p99, p99.9 and max, and the slowest frames. The worst-case figures of
# docs/detector.md ("Worst case") come from it.
#
#   scripts/frame-times.sh [--bin target/release/follower] [--passes 3] PATH...
#
# Each pass is one `follower detect` run over all the frames (one detector, buffers reused).
# Quantiles by nearest rank over every frame of every pass.
set -euo pipefail
bin=target/release/follower
passes=3
paths=()
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --passes) passes="$2"; shift 2 ;;
    *) paths+=("$1"); shift ;;
  esac
done
[ ${#paths[@]} -gt 0 ] || { echo "usage: $0 [--bin BIN] [--passes N] PATH..." >&2; exit 2; }
[ -x "$bin" ] || { echo "no follower binary at $bin (cargo build --release -p follower)" >&2; exit 2; }
out="$(mktemp)"
trap 'rm -f "$out"' EXIT
for _ in $(seq "$passes"); do
  "$bin" detect "${paths[@]}" >>"$out" 2>/dev/null || true
done
python3 - "$out" "$passes" <<'PY'
import json, math, sys
times, per_frame = [], {}
for line in open(sys.argv[1]):
    d = json.loads(line)
    t = d.get("latency_us")
    if t is None:
        continue
    times.append(t)
    per_frame[d["frame"]] = max(per_frame.get(d["frame"], 0.0), t)
times.sort()
def q(p):
    return times[min(len(times) - 1, max(0, math.ceil(p * len(times)) - 1))]
n = len(times)
print(json.dumps({"frames": len(per_frame), "passes": int(sys.argv[2]), "samples": n,
                  "median_us": q(0.5), "p99_us": q(0.99), "p999_us": q(0.999), "max_us": times[-1]}))
worst = sorted(per_frame.items(), key=lambda kv: -kv[1])[:5]
print("slowest:", ", ".join(f"{f} {t:.0f} us" for f, t in worst), file=sys.stderr)
PY
