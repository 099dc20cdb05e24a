#!/usr/bin/env bash
# The live view's browser test (docs/live-view.md): starts `follower run --dry-run --loop
# --web` on the bundled recording with a token, runs live-view.mjs (headless chromium through
# playwright-core) against it, and stops the daemon. Installs chromium (apt) and the pinned
# playwright-core (npm ci) only when missing.
#
#   tests/web/run.sh [FOLLOWER_BINARY]     (default: target/release/follower)
#
# Writes the screenshot to docs/img/live-view.png (SCREENSHOT overrides).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${1:-$root/target/release/follower}"
[ -x "$bin" ] || { echo "no follower binary at $bin (cargo build --release -p follower)" >&2; exit 2; }

if ! command -v chromium >/dev/null; then
  echo "installing chromium"
  sudo_="" ; [ "$(id -u)" = 0 ] || sudo_="sudo"
  $sudo_ apt-get install -y --no-install-recommends chromium >/dev/null
fi
if ! command -v npm >/dev/null; then
  sudo_="" ; [ "$(id -u)" = 0 ] || sudo_="sudo"
  $sudo_ apt-get install -y --no-install-recommends npm >/dev/null
fi
if [ ! -d "$here/node_modules/playwright-core" ]; then
  (cd "$here" && npm ci --no-audit --no-fund --silent)
fi

work="$(mktemp -d)"
daemon=""
cleanup() {
  if [ -n "$daemon" ]; then kill "$daemon" 2>/dev/null || true; wait "$daemon" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

token="browser-test-$(od -An -N8 -tx1 /dev/urandom | tr -d ' \n')"
port=$(( 20000 + RANDOM % 20000 ))
printf '[web]\ntoken = "%s"\n' "$token" > "$work/follower.toml"
"$bin" detect "$root/samples/follow" > "$work/detect.jsonl"
"$bin" run --dry-run --loop --config "$work/follower.toml" --web "127.0.0.1:$port" \
  --motor-log "$work/motor.jsonl" 2> "$work/daemon.log" &
daemon=$!
for _ in $(seq 100); do
  curl -fs -o /dev/null "http://127.0.0.1:$port/" && break
  sleep 0.1
done

URL="http://127.0.0.1:$port" TOKEN="$token" MOTOR_LOG="$work/motor.jsonl" \
  DETECT="$work/detect.jsonl" TRUTH="$root/samples/follow/truth.jsonl" \
  SCREENSHOT="${SCREENSHOT:-$root/docs/img/live-view.png}" \
  node "$here/live-view.mjs"
