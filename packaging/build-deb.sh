#!/usr/bin/env bash
# Builds the follower Debian packages with cargo-deb, one per Raspberry Pi target:
#
#   packaging/build-deb.sh                                  # armv7 (armhf) and aarch64 (arm64)
#   packaging/build-deb.sh armv7-unknown-linux-gnueabihf    # just one
#
# Needs: cargo-deb (`cargo install cargo-deb --locked`), the cross toolchains of
# .cargo/config.toml (or a `cross build --release -p follower --no-default-features` done
# first and NO_BUILD=1), and
# systemd/follower.service (the daemon's unit; the package refuses to build without it).
# DEB_PROFILE=dev packages the dev-profile binaries instead (CI). Prints each package's path and `dpkg -c` listing. Packages land in
# ${CARGO_TARGET_DIR:-target}/<target>/debian/.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(armv7-unknown-linux-gnueabihf aarch64-unknown-linux-gnu)

unit=systemd/follower.service
if [ ! -f "$unit" ]; then
    echo "error: $unit is missing: the package installs the daemon's systemd unit, which comes" >&2
    echo "       with the daemon (follower run). Add the unit, then build the package." >&2
    exit 1
fi
if ! cargo deb --version >/dev/null 2>&1; then
    echo "error: cargo-deb is not installed: cargo install cargo-deb --locked" >&2
    exit 1
fi

for target in "${targets[@]}"; do
    case "$target" in
        armv7-unknown-linux-gnueabihf | aarch64-unknown-linux-gnu) ;;
        *) echo "error: unsupported target $target" >&2; exit 2 ;;
    esac
    # The robot build: the research tools (sim, render, compare, train, calibrate's plots) stay
    # out of the package (docs/deployment.md).
    args=(-p follower --target "$target" --no-default-features)
    [ "${NO_BUILD:-0}" = 1 ] && args+=(--no-build)
    # DEB_PROFILE=dev packages the dev-profile binary (CI's packaging check); default release.
    [ "${DEB_PROFILE:-release}" != release ] && args+=(--profile "$DEB_PROFILE")
    # The release profile keeps line tables (debug = 1) for backtraces on a development
    # machine; the package's binary is stripped (--strip; cargo-deb finds the target's
    # /usr/bin/<triple>-strip from binutils, which the gcc cross packages bring).
    args+=(--strip)
    out=$(cargo deb "${args[@]}" | tail -n 1)
    echo "$out"
    dpkg-deb --info "$out" | sed -n '/Package:/,$p'
    dpkg -c "$out"
done
