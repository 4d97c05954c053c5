#!/usr/bin/env bash
# make demo: the daemon on the simulated wearer with the shipped model (models/default), a subscriber printing
# poses for a few seconds, then a clean stop. Usage: scripts/demo.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
exe="$build/daemon/ego4o"
[[ -x "$exe" ]] || { echo "demo: $exe not built (make build)" >&2; exit 1; }
[[ -f models/default/model.json ]] || { echo "demo: models/default is missing (make model)" >&2; exit 1; }

# Free loopback ports picked by the OS, so the demo never collides with a daemon already running.
read -r pub ctl < <(/usr/bin/python3 -c 'import socket
s=[socket.socket() for _ in range(2)]
[x.bind(("127.0.0.1",0)) for x in s]
print(*[x.getsockname()[1] for x in s])')

"$exe" serve --config configs/demo.yaml --for-s 12 \
  --pub "tcp://127.0.0.1:$pub" --control "tcp://127.0.0.1:$ctl" &
daemon=$!
trap 'kill -TERM $daemon 2>/dev/null || true' EXIT

echo "demo: daemon (pid $daemon) on tcp://127.0.0.1:$pub; the simulated wearer holds a T-pose to calibrate, then walks"
"$exe" tap --endpoint "tcp://127.0.0.1:$pub" --topic status --count 1 --timeout-s 10
"$exe" tap --endpoint "tcp://127.0.0.1:$pub" --topic pose --count 90 --timeout-s 15 | awk 'NR % 10 == 1'
"$exe" tap --endpoint "tcp://127.0.0.1:$pub" --topic status --count 1 --timeout-s 5
kill -TERM "$daemon" 2>/dev/null || true  # it may have stopped by itself (--for-s)
wait "$daemon"
trap - EXIT
echo "demo: daemon stopped cleanly"
