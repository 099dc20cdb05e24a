#!/usr/bin/env bash
# Instructions per frame of the detector's ARM builds, per stage, counted under QEMU user-mode
# emulation (docs/detector.md, "Pi projection"): the ARM counterpart of instructions.sh.
#
#   scripts/pi-instructions.sh --target armv7|aarch64 [--bin PATH] [PATH...] [-- BENCH_ARGS...]
#
# Runs `follower bench --iterations 1` and `--iterations 3` on PATH (default samples/) under
# qemu-arm -cpu cortex-a7 (armv7) or qemu-aarch64 -cpu cortex-a53 (aarch64) with the counting
# plugin scripts/qemu-insn.c (built here with the host's gcc), and divides the difference by
# the two extra detector calls per frame, so decoding the frames and start-up drop out. The
# plugin's per-block counts are mapped to the binary's functions (its symbol table; qemu-user
# loads a PIE at its start_code, read from qemu's -d page log) and summed by the detector
# module the function belongs to: this is a self count per module (what inlined code costs
# counts where it was inlined), unlike instructions.sh's inclusive counts per stage entry; C
# library calls (memset, memcpy, libm) are a row of their own. Needs qemu-user, the target's
# libc (libc6-dev-armhf-cross / libc6-dev-arm64-cross) and a release build for the target:
#   cargo build --release -p follower --target armv7-unknown-linux-gnueabihf
set -euo pipefail
target=""
bin=""
paths=()
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --target) target="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    *) paths+=("$1"); shift ;;
  esac
done
case "$target" in
  armv7) triple=armv7-unknown-linux-gnueabihf; qemu=(qemu-arm -cpu cortex-a7 -L /usr/arm-linux-gnueabihf) ;;
  aarch64) triple=aarch64-unknown-linux-gnu; qemu=(qemu-aarch64 -cpu cortex-a53 -L /usr/aarch64-linux-gnu) ;;
  *) echo "--target armv7 or --target aarch64" >&2; exit 2 ;;
esac
[ -n "$bin" ] || bin="target/$triple/release/follower"
[ ${#paths[@]} -gt 0 ] || paths=(samples)
[ -x "$bin" ] || { echo "no follower binary at $bin (cargo build --release -p follower --target $triple)" >&2; exit 2; }
command -v "${qemu[0]}" >/dev/null || { echo "${qemu[0]} not found (apt-get install qemu-user)" >&2; exit 2; }
here="$(cd "$(dirname "$0")" && pwd)"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
gcc -shared -fPIC -O2 -o "$dir/qemu-insn.so" "$here/qemu-insn.c"
for it in 1 3; do
  "${qemu[@]}" -d page -D "$dir/page-$it.log" -plugin "$dir/qemu-insn.so,blocks=$dir/blocks-$it.txt" \
    "$bin" bench --iterations "$it" "${paths[@]}" ${extra[@]+"${extra[@]}"} >"$dir/bench-$it.json" 2>"$dir/err-$it.log" \
    || { cat "$dir/err-$it.log" >&2; exit 1; }
done
nm -C -n -S --defined-only "$bin" >"$dir/syms.txt"
python3 - "$dir" "$target" <<'PY'
import bisect, json, re, sys
d, target = sys.argv[1], sys.argv[2]
frames = json.load(open(f"{d}/bench-1.json"))["frames"]
# Functions: start, end, name (text symbols with a size).
syms = []
for line in open(f"{d}/syms.txt"):
    parts = line.rstrip("\n").split(" ", 3)
    if len(parts) == 4 and parts[2] in "tTwW":
        start, size = int(parts[0], 16), int(parts[1], 16)
        if size:
            syms.append((start, start + size, parts[3]))
syms.sort()
starts = [s[0] for s in syms]
def base(it):
    for line in open(f"{d}/page-{it}.log"):
        m = re.match(r"start_code\s+0x([0-9a-f]+)", line)
        if m:
            return int(m.group(1), 16)
    sys.exit("no start_code in qemu's page log")
# Module groups, first match wins; generic std code instantiated for a detector type counts
# where its type lives (e.g. a sort of the filter's candidates).
groups = [
    ("threshold", r"follower_detector::threshold::"),
    ("opening", r"follower_detector::morphology::"),
    ("labelling", r"follower_detector::label::"),
    ("filters", r"follower_detector::filter::"),
    ("recognition", r"follower_detector::(recognize|geometry|grid|detection|Detector)"),
    ("detector, other", r"follower_detector::"),
]
def group(name):
    for g, pat in groups:
        if re.search(pat, name):
            return g
    return None
def counts(it):
    b = base(it)
    per_group, libc, total = {}, 0, 0
    for line in open(f"{d}/blocks-{it}.txt"):
        a, n, e = line.split()
        cost = int(n) * int(e)
        total += cost
        addr = int(a, 16) - b
        i = bisect.bisect_right(starts, addr) - 1
        if i >= 0 and syms[i][0] <= addr < syms[i][1]:
            g = group(syms[i][2]) or "other (in the binary)"
        else:
            g = "C library (memset, memcpy, libm...)"
        per_group[g] = per_group.get(g, 0) + cost
    return per_group, total
g1, t1 = counts(1)
g3, t3 = counts(3)
calls = 2 * frames
rows = {k: (g3.get(k, 0) - g1.get(k, 0)) / calls / 1000 for k in set(g1) | set(g3)}
order = [g for g, _ in groups] + ["C library (memset, memcpy, libm...)", "other (in the binary)"]
total = (t3 - t1) / calls / 1000
print(f"{target}: {frames} frames, kinstr/frame (self counts by module)")
for k in order:
    if k in rows:
        print(f"{k:38s} {rows[k]:10.1f} {100 * rows[k] / total:5.1f}%")
print(f"{'detect':38s} {total:10.1f}")
print(json.dumps({"target": target, "frames": frames, "kinstr_per_frame": {**{k: round(v, 1) for k, v in rows.items()}, "detect": round(total, 1)}}))
PY
