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
# --calib-dir: its files checked before any frame, then carried into the session
mkdir "$work/cd" && printf 'tagCols: 6\ntagRows: [5]\n' >"$work/cd/board.yaml"
LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" record --scene 0 --out "$work/cdrec" --frames 2 --calib-dir "$work/cd" 2>"$work/err"
[ $? -eq 1 ] && grep -q "cd/board.yaml: not a usable board file" "$work/err" && [ ! -e "$work/cdrec" ] ||
  { echo "FAIL: a broken board in --calib-dir was not refused before recording: $(cat "$work/err")"; fail=1; }
cp "$work/src/board.yaml" "$work/src/calib/scene.yaml" "$work/cd/"
LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" -q record --scene 0 --out "$work/cdrec" --frames 2 --calib-dir "$work/cd" &&
  cmp -s "$work/src/board.yaml" "$work/cdrec/board.yaml" && cmp -s "$work/src/calib/scene.yaml" "$work/cdrec/calib/scene.yaml" &&
  grep -q '"calibration":	"calib/scene.yaml"' "$work/cdrec/session.json" ||
  { echo "FAIL: --calib-dir's board and calibration not carried into the session"; fail=1; }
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
# The same live, in a window (under a virtual X server): frames shown with the coverage grid, the
# last one saved as a 640x480 PNG; without a display it is refused clearly.
if command -v xvfb-run >/dev/null && xvfb-run -a true 2>/dev/null; then
  xvfb-run -a env ARLUX_FAKE_V4L2_DIR="$work/cal" LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" calib intrinsics --device 0 \
    --board "$work/cal/board.yaml" --views 10 --window --screenshot "$work/shot.png" --out "$work/win.yaml" 2>"$work/win.err" \
    || { echo "FAIL: calib intrinsics --window exited $?: $(tail -3 "$work/win.err")"; fail=1; }
  grep -q "window: [0-9]* frames shown" "$work/win.err" && [ "$(od -An -tx1 -j16 -N8 "$work/shot.png" | tr -d ' ')" = "00000280000001e0" ] \
    || { echo "FAIL: no 640x480 screenshot of the window: $(tail -2 "$work/win.err")"; fail=1; }
fi
env -u DISPLAY ARLUX_FAKE_V4L2_DIR="$work/cal" LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" calib intrinsics --device 0 \
  --board "$work/cal/board.yaml" --window --out "$work/win2.yaml" 2>"$work/nowin.err"
[ $? -eq 1 ] && grep -q "no display" "$work/nowin.err" || { echo "FAIL: --window without a display not refused clearly"; fail=1; }
# A camera held still: one view, then the camera runs dry; named, nothing written.
"$arlux" -q synth --out "$work/still" --frames 6 --preset static
ARLUX_FAKE_V4L2_DIR="$work/still" LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" calib intrinsics --device 0 \
  --board "$work/still/board.yaml" --out "$work/still.yaml" 2>"$work/still.err"
[ $? -eq 1 ] && grep -q "no frame in time" "$work/still.err" && grep -q "1 usable views" "$work/still.err" && [ ! -e "$work/still.yaml" ] \
  || { echo "FAIL: a still camera was not refused clearly: $(cat "$work/still.err")"; fail=1; }
# Bracketing through the fake camera with its exposure landing 0 to 6 frames late (each frame served
# is one recorded at the exposure then in effect): every frame a `bracket` event names was taken at
# the exposure the event gives (found through its CRC in the source and the source's truth).
check_brackets() { # SRC REC: prints the counts; fails on a frame of another exposure
  awk -F, -v src="$1" -v rec="$2" '
    FILENAME == src "/probe/frames.csv" && !/^#/ { line_of_crc[$12] = n_src++ }
    FILENAME == src "/truth/probe_frames.csv" && !/^#/ { truth[n_truth++] = $3 }
    FILENAME == rec "/probe/frames.csv" && !/^#/ { crc_of_seq[$3] = $12 }
    FILENAME == rec "/events.csv" && $3 == "bracket" {
      brackets++
      n = split($4, parts, " ")
      for (i = 3; i <= n; i++) {
        split(parts[i], f, "@")
        if (!(crc_of_seq[f[1]] in line_of_crc)) { unknown++; continue }
        frames++
        if (truth[line_of_crc[crc_of_seq[f[1]]]] != f[2]) mixed++
      }
    }
    END { printf "%d brackets, %d frames, %d of another exposure, %d unknown", brackets, frames, mixed, unknown
          exit !(brackets > 0 && mixed == 0 && unknown == 0) }
  ' "$1/probe/frames.csv" "$1/truth/probe_frames.csv" "$2/probe/frames.csv" "$2/events.csv"
}
"$arlux" -q synth --out "$work/bsrc" --frames 60 --preset orbit --probe-latency 0 --scene-size 160x120
for latency in 0 1 2 3 4 5 6; do
  rm -rf "$work/brec"
  ARLUX_FAKE_V4L2_DIR="$work/bsrc" ARLUX_FAKE_V4L2_LATENCY=$latency LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" -q record \
    --scene 0 --probe 1 --size 160x120 --probe-size 512x512 --bracket --out "$work/brec" --frames 60 \
    || { echo "FAIL: record --bracket at latency $latency exited $?"; fail=1; }
  out=$(check_brackets "$work/bsrc" "$work/brec") || { echo "FAIL: latency $latency: $out"; fail=1; }
  echo "latency $latency: $out"
done
# Every complete bracket fused as it completes (an hdr event each), then replayed by arlux hdr: the
# fused radiance agrees with each exposure's X(z)/t (consistency within 2 %; a wrong exposure time
# would read 4 or 0.25), a static scene is not called moving, one EXR per bracket.
rm -rf "$work/hrec"
ARLUX_FAKE_V4L2_DIR="$work/bsrc" ARLUX_FAKE_V4L2_LATENCY=2 LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" -q record \
  --scene 0 --probe 1 --size 160x120 --probe-size 512x512 --bracket --response "$work/bsrc/truth/response_probe.csv" \
  --out "$work/hrec" --frames 60 || { echo "FAIL: record --bracket --response exited $?"; fail=1; }
n_brackets=$(grep -c ',bracket,' "$work/hrec/events.csv"); n_hdr=$(grep -c ',hdr,id ' "$work/hrec/events.csv")
[ "$n_brackets" -ge 3 ] && [ "$n_hdr" -eq "$n_brackets" ] || { echo "FAIL: $n_hdr hdr events for $n_brackets brackets"; fail=1; }
consistent() { # FILE: every bracket line's consistencies within 2 %, under 1 % moving
  awk '/^bracket / { n++; split($0, a, "consistency "); split(a[2], c, "[/;]"); for (i = 1; i <= 3; i++) if (c[i] < 0.98 || c[i] > 1.02) bad++
                      split($0, m, "moving "); if (m[2] + 0 >= 1) bad++ }
       END { exit !(n > 0 && bad == 0) }' "$1"
}
"$arlux" hdr --response "$work/bsrc/truth/response_probe.csv" --out "$work/hdr" "$work/hrec" >"$work/hdr.out" 2>"$work/hdr.err" \
  || { echo "FAIL: arlux hdr exited $?: $(cat "$work/hdr.err")"; fail=1; }
consistent "$work/hdr.out" || { echo "FAIL: fused brackets are not consistent: $(cat "$work/hdr.out")"; fail=1; }
grep -q "^$n_brackets brackets fused (0 skipped)" "$work/hdr.out" && [ "$(ls "$work/hdr" | grep -c '^hdr_.*\.exr$')" -eq "$n_brackets" ] \
  || { echo "FAIL: not one EXR per bracket: $(tail -1 "$work/hdr.out")"; fail=1; }
"$arlux" hdr --lighting --calib "$work/bsrc/calib/probe.yaml" --response "$work/bsrc/truth/response_probe.csv" "$work/hrec" \
  | grep -q "^bracket .*; L00 [0-9.]* [0-9.]* [0-9.]*, [0-9]* light" || { echo "FAIL: the lighting was not fed"; fail=1; }
# a frame of the second bracket lost from the index: that bracket skipped, named, the rest fused
lost=$(awk -F'[ @]' '$0 ~ /,bracket,id 1:/ { print $3; exit }' "$work/hrec/events.csv")
cp -r "$work/hrec" "$work/hlost"
awk -F, -v s="$lost" '$3 != s' "$work/hrec/probe/frames.csv" >"$work/hlost/probe/frames.csv"
"$arlux" hdr --response "$work/bsrc/truth/response_probe.csv" "$work/hlost" >"$work/lost.out" 2>"$work/lost.err"
grep -q "bracket 1 skipped: a frame of it is missing" "$work/lost.err" && grep -q "^$((n_brackets - 1)) brackets fused (1 skipped)" "$work/lost.out" \
  || { echo "FAIL: a bracket with a lost frame was not skipped: $(cat "$work/lost.err" "$work/lost.out")"; fail=1; }
# an exposure time a stop off in the events (2 ms read as 4 ms): the consistency check shows it
sed 's/@2000 /@4000 /' "$work/hrec/events.csv" >"$work/hlost/events.csv"
"$arlux" hdr --response "$work/bsrc/truth/response_probe.csv" "$work/hlost" >"$work/off.out" 2>"$work/off.err" \
  && grep -q '^bracket ' "$work/off.out" || { echo "FAIL: arlux hdr did not fuse the session with a wrong time: $(cat "$work/off.err")"; fail=1; }
consistent "$work/off.out" && { echo "FAIL: a wrong exposure time passed the consistency check"; fail=1; }
# exposures that cannot be one (1e308, NaN): the event is passed over by its line, the others fused
for bad_us in 1e308 nan; do
  sed "0,/@2000 /s//@$bad_us /" "$work/hrec/events.csv" >"$work/hlost/events.csv" # the first bracket's event
  bad_lines=$(grep -c "@$bad_us " "$work/hlost/events.csv")
  "$arlux" hdr --response "$work/bsrc/truth/response_probe.csv" "$work/hlost" >"$work/badus.out" 2>"$work/badus.err"
  rc=$?
  [ $rc -eq 0 ] && grep -q "events.csv:[0-9]*: a bracket event passed over" "$work/badus.err" &&
    [ "$(grep -c '^bracket ' "$work/badus.out")" -eq $(($(grep -c '^bracket ' "$work/off.out") - bad_lines)) ] ||
    { echo "FAIL: an exposure of $bad_us us: its event not passed over by its line, or the others not fused: $(cat "$work/badus.err")"; fail=1; }
done
"$arlux" hdr "$work/hrec" 2>"$work/nores.err"; [ $? -eq 1 ] && grep -q "no response for stream 'probe'" "$work/nores.err" \
  || { echo "FAIL: a session without a response was not refused clearly"; fail=1; }
"$arlux" hdr --response "$work/bsrc/truth/response_probe.csv" "$work/src" 2>"$work/nob.err"; [ $? -eq 1 ] && grep -q "no recorded brackets" "$work/nob.err" \
  || { echo "FAIL: a session without brackets was not refused clearly: $(cat "$work/nob.err")"; fail=1; }
# A driver that has YUYV only, with 64 bytes of padding after each row: the recorder takes what it
# set, keeps the driver's rows, brackets and fuses the probe through the same decode path.
rm -rf "$work/yuyv"
ARLUX_FAKE_V4L2_DIR="$work/bsrc" ARLUX_FAKE_V4L2_FORMAT=YUYV ARLUX_FAKE_V4L2_PAD=64 ARLUX_FAKE_V4L2_LATENCY=2 \
  LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" -q record --scene 0 --probe 1 --size 160x120 --probe-size 512x512 --bracket \
  --response "$work/bsrc/truth/response_probe.csv" --out "$work/yuyv" --frames 60 2>"$work/yuyv.err" \
  || { echo "FAIL: record from a YUYV driver exited $?: $(cat "$work/yuyv.err")"; fail=1; }
[ "$(stat -c %s "$work/yuyv/probe/000000.yuyv")" -eq $(((512 * 2 + 64) * 512)) ] && "$arlux" check "$work/yuyv" >/dev/null \
  && "$arlux" info "$work/yuyv" | grep -q "512x512 YUYV" || { echo "FAIL: the YUYV rows with padding were not kept"; fail=1; }
"$arlux" hdr --response "$work/bsrc/truth/response_probe.csv" "$work/yuyv" >"$work/yuyv.out" && consistent "$work/yuyv.out" \
  || { echo "FAIL: YUYV probe brackets not fused consistently: $(cat "$work/yuyv.out")"; fail=1; }
# Short buffers (half the rows, every 5th) from a GREY driver: each dropped as bad, said once.
ARLUX_FAKE_V4L2_DIR="$work/bsrc" ARLUX_FAKE_V4L2_FORMAT=GREY ARLUX_FAKE_V4L2_SHORT_EVERY=5 LD_PRELOAD="$ARLUX_FAKE_PRELOAD" \
  "$arlux" record --scene 0 --size 160x120 --out "$work/short" --frames 20 2>"$work/short.err"
[ "$(grep -c 'a short buffer' "$work/short.err")" -eq 1 ] && grep -q "20 scene and 0 probe frames .* [0-9]* dropped by the drivers, [1-9][0-9]* bad buffers" "$work/short.err" \
  && "$arlux" check "$work/short" >/dev/null || { echo "FAIL: short buffers were not dropped cleanly: $(cat "$work/short.err")"; fail=1; }
# A camera that stops sending (the source runs dry after 8 frames): after 2 s the stream is restarted
# once (a `restart` event), then, still silent, the session is closed with the reason.
LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" record --scene 0 --out "$work/stall" --frames 100 2>"$work/stall.err"
[ $? -eq 1 ] && grep -q ",scene,restart,no frame from /dev/video0 for" "$work/stall/events.csv" \
  && grep -q "stopped: no frame from /dev/video0 for [0-9]* ms after a restart" "$work/stall.err" \
  && grep -q "streaming restarted after no frame" "$work/stall.err" && "$arlux" check "$work/stall" >/dev/null \
  || { echo "FAIL: a stall was not restarted once, then stopped cleanly: $(cat "$work/stall.err")"; fail=1; }
# Two cameras of one model: pointed out by devices, and each stream's port noted by the recorder.
ARLUX_FAKE_V4L2_TWINS=1 LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" devices 0 1 | grep -q "the same model as /dev/video0" \
  && ARLUX_FAKE_V4L2_TWINS=1 LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" devices --json 0 1 | grep -q '"same_model_as":	"/dev/video0"' \
  && ! LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" devices 0 1 | grep -q "same model" || { echo "FAIL: twins not pointed out"; fail=1; }
ARLUX_FAKE_V4L2_TWINS=1 LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "$arlux" record --scene 0 --probe 1 --out "$work/twins" --frames 4 2>"$work/twins.err"
grep -q "probe,camera,/dev/video1, 'Fake UVC camera' at usb-fake-2 (the scene camera's model" "$work/twins/events.csv" \
  && grep -q "scene,camera,/dev/video0, 'Fake UVC camera' at usb-fake-1" "$work/twins/events.csv" && grep -q "same model" "$work/twins.err" \
  || { echo "FAIL: the twins' ports were not noted"; fail=1; }
# The bracket events make the recorded probe frames usable for the response: found by exposure.
"$arlux" calib response --out "$work/r.csv" "$work/brec" 2>"$work/resp.err"
[ "$(grep -c ' s: the mean of [0-9]* frames' "$work/resp.err")" -eq 3 ] \
  || { echo "FAIL: the bracketed session's known frames were not found: $(cat "$work/resp.err")"; fail=1; }
sed -i 's/@500 /@2000 /' "$work/brec/events.csv" # the check itself fails on a wrong exposure
check_brackets "$work/bsrc" "$work/brec" >/dev/null && { echo "FAIL: a falsified bracket passed the check"; fail=1; }
[ $fail -eq 0 ] && echo "every check passed" || echo "some checks failed (FAIL lines above)"
exit $fail
