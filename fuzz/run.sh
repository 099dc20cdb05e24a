#!/usr/bin/env bash
# Runs follower's fuzz targets one after the other and prints a table per target:
# executions, seconds, and the crash artifact if libFuzzer wrote one (docs/testing.md).
#
#   bash fuzz/run.sh [--time SECONDS | --runs N] [--dev] [TARGET...]
#
# Default: every target for 5 seconds each, release build (`cargo fuzz`'s default: optimised,
# debug assertions and overflow checks on), no sanitizer (`-s none`: runs on the stable
# toolchain). `--dev` builds without optimisation (faster to build, slower to run: what
# .ci/run uses). Each target's corpus is fuzz/corpus/TARGET (new inputs, not committed),
# seeded from fuzz/seeds/TARGET; crashes go to fuzz/artifacts/TARGET/. Extra `cargo fuzz`
# build options (for example `--no-trace-compares --target-dir fuzz/target-nocmp`) come from
# FUZZ_BUILD_FLAGS; extra libFuzzer options from FUZZ_FLAGS. Exits 1 if any target crashed.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

# Target and the largest input it is given (-max_len): small inputs keep the runs fast.
targets=(
    detector_bytes:2048
    detector_rendered:128
    step_stream:4096
    config_file:4096
    convert_grey:4096
    convert_yuyv:4096
    convert_planar:4096
    convert_mjpeg:8192
    recording_dir:8192
    recording_raw:4096
    classifier_model:16384
)

limit=(-max_total_time=5)
build=()
chosen=()
while [ $# -gt 0 ]; do
    case "$1" in
        --time) limit=("-max_total_time=$2"); shift 2 ;;
        --runs) limit=("-runs=$2"); shift 2 ;;
        --dev) build+=(--dev); shift ;;
        -h|--help) sed -n '2,14p' "${BASH_SOURCE[0]}"; exit 0 ;;
        *) chosen+=("$1"); shift ;;
    esac
done
# shellcheck disable=SC2206 # word splitting of the extra flags is intended
build+=(${FUZZ_BUILD_FLAGS:-})
# shellcheck disable=SC2206
extra=(${FUZZ_FLAGS:-})

failed=0
printf '%-18s %14s %9s  %s\n' target executions seconds crash
for entry in "${targets[@]}"; do
    name="${entry%%:*}"
    max_len="${entry##*:}"
    if [ ${#chosen[@]} -gt 0 ] && ! printf '%s\n' "${chosen[@]}" | grep -qx "$name"; then
        continue
    fi
    corpus="fuzz/corpus/$name"
    artifacts="fuzz/artifacts/$name"
    mkdir -p "$corpus" "$artifacts"
    log="$(mktemp)"
    start=$SECONDS
    status=0
    cargo fuzz run -s none ${build[@]+"${build[@]}"} "$name" "$corpus" "fuzz/seeds/$name" -- \
        -max_len="$max_len" -timeout=25 -print_final_stats=1 \
        -artifact_prefix="$artifacts/" "${limit[@]}" ${extra[@]+"${extra[@]}"} \
        > "$log" 2>&1 || status=$?
    elapsed=$((SECONDS - start))
    runs="$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$log" | tail -n1)"
    crash="-"
    if [ "$status" -ne 0 ]; then
        crash="$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -n1)"
        crash="${crash:-exit $status}"
        failed=1
        tail -n 40 "$log" >&2
    fi
    printf '%-18s %14s %9s  %s\n' "$name" "${runs:-?}" "$elapsed" "$crash"
    rm -f "$log"
done
exit "$failed"
