#!/usr/bin/env bash
# Runs a command under a virtual X server (xvfb-run) when one can start here, else without a display
# (the window checks then skip, and say so). usage: with_display.sh COMMAND [ARGS...]
if command -v xvfb-run >/dev/null && xvfb-run -a true 2>/dev/null; then
  exec xvfb-run -a "$@"
fi
echo "with_display.sh: no virtual X server could start here: running without a display" >&2
exec env -u DISPLAY "$@"
