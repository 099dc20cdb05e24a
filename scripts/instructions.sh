#!/usr/bin/env bash
# Instructions per frame per detector stage, counted by valgrind's callgrind (repeatable on a
# loaded machine, unlike wall time): docs/detector.md, "Instruction counts".
#
#   scripts/instructions.sh [--bin target/release/follower] [PATH...] [-- BENCH_ARGS...]
#
# Runs `follower bench --iterations 1 PATH... BENCH_ARGS...` under callgrind (the warm-up pass
# and one timed pass: every frame is detected twice) and prints, per stage, the inclusive
# instruction count of its entry function divided by the detector calls, in thousands of
# instructions per frame, then the same as one JSON object on the last line. Decoding the
# frames is outside every stage. PATH defaults to samples/ (the repository's frames); the
# figures in docs/detector.md name the set they were taken on. Needs valgrind (Debian's
# `valgrind` package) and a release build (`cargo build --release -p follower`). With
# KEEP_CALLGRIND=FILE the raw callgrind output is kept there (for callgrind_annotate).
set -euo pipefail
bin=target/release/follower
paths=()
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    *) paths+=("$1"); shift ;;
  esac
done
[ ${#paths[@]} -gt 0 ] || paths=(samples)
[ -x "$bin" ] || { echo "no follower binary at $bin (cargo build --release -p follower)" >&2; exit 2; }
command -v valgrind >/dev/null || { echo "valgrind not found (apt-get install valgrind)" >&2; exit 2; }
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
valgrind --tool=callgrind --callgrind-out-file="$dir/cg.out" \
  "$bin" bench --iterations 1 "${paths[@]}" ${extra[@]+"${extra[@]}"} >"$dir/bench.json" 2>"$dir/vg.log" \
  || { cat "$dir/vg.log" >&2; exit 1; }
callgrind_annotate --inclusive=yes --threshold=100 "$dir/cg.out" >"$dir/annotate.txt" 2>/dev/null
[ -z "${KEEP_CALLGRIND:-}" ] || cp "$dir/cg.out" "$KEEP_CALLGRIND"
python3 - "$dir/bench.json" "$dir/annotate.txt" <<'PY'
import json, re, sys
bench = json.load(open(sys.argv[1]))
calls = 2 * bench["frames"]  # the warm-up pass and one timed pass
# Each stage's entry function (kept out of line with #[inline(never)] so that callgrind sees
# it); recognition is what `Detector::detect` spends outside the full-frame stages.
stages = [
    ("threshold", "follower_detector::threshold::Thresholder::binarize"),
    ("opening", "follower_detector::morphology::open3x3_with"),
    ("labelling", "follower_detector::label::Labeler::label"),
    ("filters", "follower_detector::filter::CandidateFilter::select"),
    ("hough", "follower_detector::hough::HoughFinder::find"),
    ("detect", "follower_detector::Detector::detect"),
]
line_re = re.compile(r"^\s*([\d,]+)\s+\([^)]*\)\s+(?:\*\s+)?(\S.*?)\s*(?:\[[^\]]*\])?$")
found = {}
for line in open(sys.argv[2]):
    m = line_re.match(line)
    if not m:
        continue
    count, name = int(m.group(1).replace(",", "")), m.group(2)
    name = name.split(":", 1)[1] if ":" in name.split("::")[0] else name
    for stage, fn in stages:
        # Inclusive totals: keep the largest entry per function (recursion/cycles aside).
        if re.fullmatch(re.escape(fn) + r"(::h[0-9a-f]{16})?", name):
            found[stage] = max(found.get(stage, 0), count)
per = {s: found.get(s, 0) / calls for s, _ in stages}
per["recognition"] = per["detect"] - sum(per[s] for s in ("threshold", "opening", "labelling", "filters", "hough"))
order = ["threshold", "opening", "labelling", "filters", "hough", "recognition", "detect"]
print(f"{bench['frames']} frames, {calls} detector calls ({bench['mode']})")
print(f"{'stage':<12} {'kinstr/frame':>13} {'share':>6}")
for s in order:
    if s == "hough" and per[s] == 0:
        continue
    share = 100 * per[s] / per["detect"] if per["detect"] else 0
    print(f"{s:<12} {per[s] / 1e3:>13.1f} {share:>5.1f}%")
print(json.dumps({"frames": bench["frames"], "calls": calls, "mode": bench["mode"],
                  "kinstr_per_frame": {s: round(per[s] / 1e3, 1) for s in order}}))
PY
