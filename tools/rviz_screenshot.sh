#!/usr/bin/env bash
# Start the simulated stack with rviz on a virtual screen and save what a user would see.
# Usage (inside the built workspace, see `make screenshot`):
#   bash tools/rviz_screenshot.sh [output.png] [seconds to wait] [extra roslaunch args...]
set -euo pipefail
out=${1:-results/rviz.png}
wait_s=${2:-12}
shift $(( $# > 2 ? 2 : $# )) || true
[ $# -gt 0 ] || set -- scenario:=traverse_fast   # the robot on the line, arrows at its wheels
mkdir -p "$(dirname "$out")"
port=$(( 12000 + RANDOM % 2000 ))
display=:$(( 90 + RANDOM % 9 ))
export ROS_MASTER_URI=http://localhost:$port
export DISPLAY=$display LIBGL_ALWAYS_SOFTWARE=1
Xvfb "$display" -screen 0 1280x800x24 -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
cleanup() { kill "$launch" 2>/dev/null || true; wait "$launch" 2>/dev/null || true; kill "$xvfb" 2>/dev/null || true; }
trap cleanup EXIT
sleep 1
roslaunch -p "$port" assembly_line_nav demo_rviz.launch "$@" >/tmp/rviz_screenshot_launch.log 2>&1 &
launch=$!
sleep "$wait_s"
import -window root "$out"
echo "screenshot: $out"
