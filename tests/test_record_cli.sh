#!/usr/bin/env bash
# arlux record through the fake V4L2 cameras (preloaded only into the recording command), then
# arlux check and info on what it wrote. usage: test_record_cli.sh PATH/TO/arlux
set -u
arlux=$1
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-rec-XXXXXX")
trap 'rm -rf "$work"' EXIT
fail=0
"$arlux" -q synth --out "$work/src" --frames 8 --preset room
export ARLUX_FAKE_V4L2_DIR="$work/src"
LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" -q record --scene 0 --probe 1 --probe-size 512x512 --out "$work/rec" --frames 8 \
  || { echo "FAIL: record exited $?"; fail=1; }
"$arlux" check "$work/rec" >/dev/null || { echo "FAIL: check found problems"; "$arlux" check "$work/rec"; fail=1; }
"$arlux" info --json "$work/rec" | grep -q '"frames":	8' || { echo "FAIL: info does not count 8 frames"; fail=1; }
cmp -s "$work/src/scene/000005.jpg" "$work/rec/scene/000005.jpg" || { echo "FAIL: frame bytes differ"; fail=1; }
LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" record --scene 0 --probe 0 --out "$work/x" 2>/dev/null; [ $? -eq 2 ] || { echo "FAIL: same device twice is not a usage error"; fail=1; }
ARLUX_FAKE_V4L2_META=1 LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" record --scene 0 --out "$work/m" 2>"$work/err"
[ $? -eq 1 ] && grep -q "not a video capture node" "$work/err" || { echo "FAIL: a metadata node was not refused clearly"; fail=1; }
LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" devices --json 0 1 > "$work/dev.json" || { echo "FAIL: devices"; fail=1; }
grep -q '"fourcc":	"MJPG"' "$work/dev.json" && grep -q '"Exposure Time, Absolute"' "$work/dev.json" && grep -q '"fps":	\[30, 15\]' "$work/dev.json" \
  || { echo "FAIL: devices lacks formats, rates or controls"; cat "$work/dev.json"; fail=1; }
ARLUX_FAKE_V4L2_META=1 LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" devices 0 | grep -q "not a video capture node" || { echo "FAIL: metadata node not shown as such"; fail=1; }
"$arlux" devices >/dev/null || { echo "FAIL: devices without cameras"; fail=1; }
# Intrinsics live from a camera: views taken by themselves while they add coverage or a new pose.
"$arlux" -q synth --out "$work/cal" --frames 40 --preset calibration
ARLUX_FAKE_V4L2_DIR="$work/cal" LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" calib intrinsics --device 0 \
  --board "$work/cal/board.yaml" --views 30 --json --out "$work/dev.yaml" >"$work/dev.out" 2>"$work/dev.err" \
  || { echo "FAIL: calib intrinsics --device exited $?: $(tail -3 "$work/dev.err")"; fail=1; }
grep -q "stopped after .* (enough views), 30 views" "$work/dev.err" || { echo "FAIL: no 30 views taken"; fail=1; }
fx=$(tr -d '[],' <"$work/dev.out" | awk '/fx_fy_cx_cy/ { print $2 }')
awk -v g="$fx" 'BEGIN { exit !(g / 610 - 1 < 0.003 && g / 610 - 1 > -0.003) }' || { echo "FAIL: fx $fx is not within 0.3 % of 610"; fail=1; }
# A camera held still: one view, then the camera runs dry; named, nothing written.
"$arlux" -q synth --out "$work/still" --frames 6 --preset static
ARLUX_FAKE_V4L2_DIR="$work/still" LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" calib intrinsics --device 0 \
  --board "$work/still/board.yaml" --out "$work/still.yaml" 2>"$work/still.err"
[ $? -eq 1 ] && grep -q "no frame in time" "$work/still.err" && grep -q "1 usable views" "$work/still.err" && [ ! -e "$work/still.yaml" ] \
  || { echo "FAIL: a still camera was not refused clearly: $(cat "$work/still.err")"; fail=1; }
[ $fail -eq 0 ] && echo "10 passed, 0 failed" || echo "some failed"
exit $fail
