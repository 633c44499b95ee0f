#!/usr/bin/env bash
# Installs rotorfdi for a vehicle's companion computer (or a desk), with the shipped data where
# the binary looks for it:
#   PREFIX/bin/rotorfdi
#   PREFIX/share/rotorfdi/weights/            the shipped model sets and thresholds
#   PREFIX/share/rotorfdi/sim/airframes/      the airframe files (--airframe default)
#   PREFIX/share/rotorfdi/sim/scenarios/      the flight types (sim, eval and demo defaults)
# Usage: scripts/install.sh [PREFIX]          (default /usr/local; the lean daemon build)
#        FULL=1 scripts/install.sh [PREFIX]   (every command: eval, sim, demo, figures)
set -euo pipefail
cd "$(dirname "$0")/.."
prefix=${1:-/usr/local}
if [ "${FULL:-0}" = 1 ]; then
    cargo install --path . --locked --root "$prefix"
else
    cargo install --path . --locked --root "$prefix" --profile daemon --no-default-features
fi
share="$prefix/share/rotorfdi"
install -d "$share/sim"
rm -rf "$share/weights" "$share/sim/airframes" "$share/sim/scenarios"
cp -R weights "$share/weights"
cp -R sim/airframes "$share/sim/airframes"
cp -R sim/scenarios "$share/sim/scenarios"
echo "installed $prefix/bin/rotorfdi with its data in $share"
