#!/bin/sh
# The own check of docs/control.md: the robot of issue 16's independent world (0.16 m wheel
# base, 0.6 m/s at full duty, a 0.05 deadband, +-2 % wheel gains, wheel noise, 30 fps, a
# 0.2 m marker walked at 0.5 m/s) at 80 ms and 150 ms motor lag, through `follower sim` with
# the configuration a user writes (world.toml). Not used for tuning.
# Usage: tests/world/run.sh [path/to/follower]   (from the repository root)
set -eu
bin=${1:-target/release/follower}
dir=$(dirname "$0")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for lag in 0.08 0.15; do
    for f in "$dir"/*.toml.in; do
        name=$(basename "$f" .toml.in)
        sed "s/LAG/$lag/" "$f" > "$tmp/$name.toml"
        printf 'lag %s ' "$lag"
        "$bin" sim --config "$dir/world.toml" --scenario "$tmp/$name.toml" 2>/dev/null
    done
done
