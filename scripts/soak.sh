#!/usr/bin/env bash
# soak.sh — the long-run benchmark (issue 8; not in CI): 10 minutes at 1 kHz realtime against
# the in-process mock, with missed cycles, latency percentiles, late samples, recorder drops and
# memory growth written to <out>/soak.json (see src/cli/soak.rs).
#
# Usage: scripts/soak.sh [--out DIR] [SOAK-ARGS...]   (e.g. --duration 60 for a quick look)
#
# Builds the release binary first (a build during the soak would be the load it measures), then
# prints the load average: a realtime figure means little on a busy machine, so the script warns
# when the 1-minute load is above 0.5 per core and goes on.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd -P)
cd "$root"
cargo build --release --quiet --bin pum-bridge
cores=$(nproc)
read -r load1 _ < /proc/loadavg
if awk -v l="$load1" -v c="$cores" 'BEGIN { exit !(l > 0.5 * c) }'; then
  echo "soak: warning: load average $load1 on $cores cores; the figures will show it" >&2
fi
exec target/release/pum-bridge soak "$@"
