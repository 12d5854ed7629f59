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
[ $fail -eq 0 ] && echo "8 passed, 0 failed" || echo "some failed"
exit $fail
