#!/usr/bin/env bash
# Headless screenshot of a Rerun recording's default view:  tools/screenshot.sh RUN.rrd OUT.png [WxH]
# Installs xvfb + mesa (vulkan/GL software drivers) with apt-get when missing, starts Xvfb on a free
# display, runs `rerun RUN.rrd --screenshot-to OUT.png`, and stops the Xvfb it started.
set -euo pipefail
if [ $# -lt 2 ]; then echo "usage: $0 RUN.rrd OUT.png [WIDTHxHEIGHT]" >&2; exit 2; fi
RRD=$1; OUT=$2; SIZE=${3:-1600x900}
[ -f "$RRD" ] || { echo "$0: no such recording: $RRD" >&2; exit 2; }
HERE=$(cd "$(dirname "$0")/.." && pwd)
RERUN=${RERUN:-$HERE/.venv/bin/rerun}
[ -x "$RERUN" ] || RERUN=$(command -v rerun) || { echo "$0: rerun not found (.venv/bin/rerun or PATH)" >&2; exit 2; }

have_lvp() { ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; }
if ! command -v Xvfb >/dev/null 2>&1 || ! have_lvp; then
  echo "$0: installing xvfb mesa-vulkan-drivers libgl1-mesa-dri" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq >&2
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq xvfb mesa-vulkan-drivers libgl1-mesa-dri >&2
fi

DISP=99
while [ -e "/tmp/.X${DISP}-lock" ] || [ -e "/tmp/.X11-unix/X${DISP}" ]; do DISP=$((DISP + 1)); done
Xvfb ":$DISP" -screen 0 "${SIZE}x24" -nolisten tcp >/dev/null 2>&1 &
XPID=$!
trap 'kill "$XPID" 2>/dev/null || true; wait "$XPID" 2>/dev/null || true' EXIT
for _ in $(seq 50); do [ -e "/tmp/.X11-unix/X${DISP}" ] && break; sleep 0.1; done

mkdir -p "$(dirname "$OUT")"
rm -f "$OUT"
DISPLAY=":$DISP" timeout 180 "$RERUN" "$RRD" --screenshot-to "$OUT" --window-size "$SIZE" --renderer vulkan >&2 || true
[ -s "$OUT" ] || { echo "$0: no screenshot written to $OUT" >&2; exit 1; }
echo "$OUT"
