#!/usr/bin/env bash
# The arlux command line as a user meets it: exit codes, hints, --json, damaged sessions.
# usage: test_cli.sh PATH/TO/arlux
set -u
arlux=$1
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-cli-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0 skipped=0

ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }

# expect CODE CMD...: runs CMD, checks its exit code; output in $work/out, $work/err
expect() {
  local want=$1; shift
  "$@" >"$work/out" 2>"$work/err"
  local got=$?
  if [ "$got" -eq "$want" ]; then ok; else bad "'$*' exited $got, not $want: $(head -c 300 "$work/err")"; fi
}
has() { if grep -q -- "$2" "$work/$1"; then ok; else bad "$1 of the last command lacks '$2': $(head -c 300 "$work/$1")"; fi; }
one_line() { if [ "$(wc -l <"$work/err")" -eq 1 ]; then ok; else bad "usage error is not one line: $(cat "$work/err")"; fi; }

expect 0 "$arlux" --version;               has out "arlux [0-9]"
expect 0 "$arlux" help;                    has out "synth"; has out "check"
expect 0 "$arlux" help info;               has out "usage: arlux info"
expect 0 "$arlux" info --help;             has out "--json"
# a subcommand's help is its own, not the whole page
expect 0 "$arlux" calib convert --help;    has out "usage: arlux calib convert"; has out "every value"
if grep -q "calib intrinsics" "$work/out"; then bad "calib convert --help printed the whole calib page"; else ok; fi
expect 0 "$arlux" calib material --help;   has out "usage: arlux calib material"
expect 0 "$arlux" bench report --help;     has out "arlux bench report"
expect 2 "$arlux";                         one_line; has err "try 'arlux help'"
expect 2 "$arlux" frobnicate;              one_line; has err "unknown command 'frobnicate'"
expect 2 "$arlux" --bogus;                 one_line
expect 2 "$arlux" info;                    one_line; has err "try 'arlux info --help'"
expect 2 "$arlux" info --nope x;           one_line; has err "unknown option '--nope'"
expect 2 "$arlux" synth;                   one_line; has err "--out"
expect 2 "$arlux" synth --out "$work/s" --frames abc; one_line; has err "--frames"
expect 2 "$arlux" synth --out "$work/s" --preset moon; one_line; has err "moon"
expect 2 "$arlux" synth --out "$work/s" --preset orbit --distance 1; one_line; has err "its own path"
expect 2 "$arlux" synth --out;             one_line
expect 1 "$arlux" info "$work/missing";    has err "$work/missing"
expect 1 "$arlux" check "$work/missing";   one_line; has err "no such session"
# a missing session, a file, a folder without a manifest: each said as it is (not as a scene file, a
# response or an unreadable manifest)
printf 'x\n' > "$work/afile"; mkdir -p "$work/afolder"
expect 1 "$arlux" info "$work/afile";      one_line; has err "a file, not a session"
expect 1 "$arlux" info "$work/afolder";    one_line; has err "a folder without a session.json"
expect 1 "$arlux" replay "$work/missing";  one_line; has err "no such session"
expect 1 "$arlux" hdr "$work/missing";     one_line; has err "no such session"
expect 1 "$arlux" calib material "$work/missing" --out "$work/m.yaml"; one_line; has err "no such session"
expect 1 "$arlux" track "$work/missing";   one_line; has err "no such session or image"
expect 1 "$arlux" track "$work/afolder";   one_line; has err "a folder without a session.json"
# a stream that is not there; a calibration for another size than the frames (said, not used)
bundled=$(dirname "$0")/../recordings/room-orbit
expect 1 "$arlux" track "$bundled" --stream nosuch; one_line; has err "no stream 'nosuch' (it has scene, probe)"
expect 1 "$arlux" track "$bundled" --stream probe --calib "$bundled/calib/scene.yaml"; one_line; has err "is 512x512, and the calibration"
expect 1 "$arlux" track "$bundled/scene/000001.jpg" --board "$bundled/board.yaml" --calib "$bundled/calib/probe.yaml"
one_line; has err "640x480 pixels, and the calibration"
cp -r "$bundled" "$work/wrongcal" && cp "$bundled/calib/probe.yaml" "$work/wrongcal/calib/scene.yaml"
expect 1 "$arlux" replay "$work/wrongcal" --scene "$bundled/scene.yaml" --frames 0:0 --out "$work/wro"; one_line
has err "the scene stream is 640x480, and its calibration calib/scene.yaml is for 512x512"
expect 1 "$arlux" calib probe --out "$work/p.yaml" "$work/missing"; one_line; has err "no such session"
# maps of NaN and Inf: all of them refused by name, some said and left out
py=/usr/bin/python3; [ -x "$py" ] || py=python3
"$py" "$(dirname "$0")/exr_write.py" "$work/nan.exr" 64 32 nan && "$py" "$(dirname "$0")/exr_write.py" "$work/some.exr" 64 32 some
expect 1 "$arlux" sh "$work/nan.exr";      one_line; has err "every one of its 2048 texels is NaN or Inf"
expect 1 "$arlux" lights "$work/nan.exr";  one_line; has err "every one of its 2048 texels is NaN or Inf"
expect 0 "$arlux" sh "$work/some.exr";     has err "64 of 2048 texels"; has out "64 texels skipped"
"$py" "$(dirname "$0")/exr_write.py" "$work/black.exr" 64 32 black
expect 0 "$arlux" lights "$work/black.exr"; has out "0 lights"; has err "black: no texel holds any light"
awk '/^L00/ {exit !($2 > 3.5 && $2 < 3.6)}' "$work/out" && ok || bad "a map of 1 with one Inf row: L00 is not about 2 sqrt(pi)"
# a missing map named once, with why; a FIFO refused at once, never waited on
expect 1 "$arlux" sh "$work/missing.exr";  one_line; has err "missing.exr: cannot be read as an HDR image: no such file"
mkfifo "$work/fifo.exr"
expect 1 timeout 20 "$arlux" lights "$work/fifo.exr"; one_line; has err "not a regular file"
expect 1 timeout 20 "$arlux" replay "$work/missing" --env "$work/fifo.exr"; one_line
expect 1 "$arlux" record --scene /dev/video-none --out "$work/rec1"; has err "/dev/video-none: no such camera"
[ ! -e "$work/rec1" ] && ok || bad "a session was begun without a camera"

# A small session, then its summary and check, as text and as JSON.
expect 0 "$arlux" -q synth --out "$work/s" --frames 4 --preset room --seed 2
expect 0 "$arlux" info "$work/s";          has out "stream scene"; has out "4 readable"
expect 0 "$arlux" info --json "$work/s";   has out '"streams"'; has out '"frames":	4'
expect 0 "$arlux" check "$work/s";         has out "no problems"
expect 0 "$arlux" check --json "$work/s";  has out '"ok":	true'
expect 1 "$arlux" synth --out "$work/s";   has err "already holds a session"
# a session too short for the probe's first bracket is said to be one replay cannot light
expect 0 "$arlux" synth --out "$work/short" --frames 12 --preset room --scene-size 160x120; has err "completed no exposure bracket in 12 frames"

# Damage it: check names each problem and fails; info still counts the readable frames.
rm "$work/s/probe/000001.jpg"
printf 'garbage' >> "$work/s/scene/frames.csv"
rm "$work/s/CLOSED"
expect 1 "$arlux" check "$work/s";         has out "000001.jpg' is missing"; has out "cut"; has out "CLOSED"; has out "3 problems"
expect 1 "$arlux" check --json "$work/s";  has out '"ok":	false'
expect 0 "$arlux" info --json "$work/s";   has out '"frames":	3'

# Lighting from an HDR file written here: a uniform map with one bright texel block.
expect 0 "$arlux" -q synth --out "$work/u" --frames 1 --preset uniform
expect 2 "$arlux" sh;                      one_line; has err "no environment"
expect 2 "$arlux" sh --order 9 x.exr;      one_line; has err "--order"
expect 1 "$arlux" sh "$work/none.exr";     has err "none.exr"
expect 1 "$arlux" lights "$work/u/session.json"; has err "session.json"

# Tracking a session's scene stream with its own board and calibration.
expect 2 "$arlux" track;                   one_line; has err "no images"
expect 2 "$arlux" track --decimate 0 x.png; one_line; has err "--decimate"
expect 2 "$arlux" track --preview "$work/nodir/x.png" x.png; one_line; has err "does not exist"
expect 2 "$arlux" track x.png;             one_line; has err "--board and --calib"
expect 0 "$arlux" track --json "$work/s";  has out '"state":	"tracking"'; has out '"rms_px"'
expect 1 "$arlux" track --board "$work/s/board.yaml" --calib "$work/s/calib/scene.yaml" "$work/none.png"; has err "none.png"

# Fusing a synthetic probe's bracket (lossless, no noise): its first bracket, 500, 2000, 8000 us, is frames
# 13, 17 and 21 (events.csv: 'id 0: 13@500 17@2000 21@8000'; the bracketer waits for the camera to settle).
expect 0 "$arlux" -q synth --out "$work/b" --frames 22 --preset room --lossless --noiseless
has b/events.csv "id 0: 13@500 17@2000 21@8000"
expect 2 "$arlux" fuse --out "$work/x.exr";                   one_line
expect 2 "$arlux" fuse --out "$work/x.exr" "$work/b/probe/000013.png"; one_line; has err "IMAGE:SECONDS"
expect 0 "$arlux" fuse --json --out "$work/b.exr" --response "$work/b/truth/response_probe.csv" \
  "$work/b/probe/000013.png:0.0005" "$work/b/probe/000017.png:0.002" "$work/b/probe/000021.png:0.008"
has out '"images":	3'
expect 0 "$arlux" sh --json "$work/b.exr" --calib "$work/b/calib/probe.yaml"; has out '"coefficients"'
expect 1 "$arlux" fuse --out "$work/y.exr" "$work/b/probe/000013.png:0.001" "$work/b/probe/000017.png:0.001"; has err "same exposure"
# A still camera's times: fractions as EXIF writes them, and long tripod exposures (Debevec's Memorial
# Church series runs to 32 s); an hour at most. The same bracket under other names, stated 1/2048 to 64 s.
cp "$work/b/probe/000013.png" "$work/b/still2.png"; cp "$work/b/probe/000017.png" "$work/b/still3.png"; cp "$work/b/probe/000021.png" "$work/b/still4.png"
expect 0 "$arlux" fuse --json --out "$work/f.exr" --response "$work/b/truth/response_probe.csv" \
  "$work/b/still2.png:1/2048" "$work/b/still3.png:16" "$work/b/still4.png:64"
has out '"images":	3'; has out '"ghost":	0'
expect 2 "$arlux" fuse --out "$work/f.exr" "$work/b/still2.png:7200" "$work/b/still3.png:1"; one_line; has err "at most 3600"
expect 2 "$arlux" fuse --out "$work/f.exr" "$work/b/still2.png:1/0" "$work/b/still3.png:1"; one_line; has err "fraction"
expect 2 "$arlux" fuse --out "$work/f.exr" "$work/b/still2.png:1/2/3" "$work/b/still3.png:1"; one_line
# swapped exposure times: the longer exposure is the darker one
expect 1 "$arlux" fuse --out "$work/f.exr" "$work/b/still2.png:0.008" "$work/b/still3.png:0.002" "$work/b/still4.png:0.0005"
one_line; has err "swapped or wrong"; has err "still2.png (0.008 s) is not brighter than"
expect 1 "$arlux" calib response --out "$work/r.csv" "$work/b/still2.png:1/125" "$work/b/still4.png:1/2000"
one_line; has err "swapped or wrong"

# Calibration files: the synthetic session's OpenCV file to ROS and Kalibr and back.
expect 0 "$arlux" calib convert --to ros "$work/s/calib/scene.yaml" "$work/ros.yaml"; has err "ros"
expect 1 "$arlux" calib convert --to kalibr "$work/ros.yaml" "$work/k.yaml"; has err "would be lost"
expect 0 "$arlux" calib convert --to opencv "$work/ros.yaml" "$work/back.yaml"
expect 0 "$arlux" calib convert --to ros "$work/back.yaml" "$work/ros2.yaml"   # the round trip keeps every value
cmp -s "$work/ros.yaml" "$work/ros2.yaml" && ok || bad "OpenCV -> ROS -> OpenCV -> ROS changed the file: $(diff "$work/ros.yaml" "$work/ros2.yaml" | head -5)"
expect 2 "$arlux" calib convert --to matlab "$work/ros.yaml" "$work/x.yaml"; one_line
expect 2 "$arlux" calib frobnicate;        one_line

# A response curve from the probe bracket, then fused through it.
expect 2 "$arlux" calib response --out "$work/r.csv" "$work/b/probe/000013.png:0.0005"; one_line; has err "two"
expect 2 "$arlux" calib response --samples 5 --out "$work/r.csv" "$work/b/probe/000013.png:0.0005" "$work/b/probe/000017.png:0.002"; one_line
expect 1 "$arlux" calib response --out "$work/r.csv" "$work/none.png:0.1" "$work/b/probe/000017.png:0.002"; has err "none.png"
expect 1 "$arlux" calib response --out "$work/r.csv" "$work/s"; has err "held long enough"   # a new exposure every frame
# The noiseless room is piecewise flat: its samples take too few levels for a curve, and it says so.
expect 1 "$arlux" calib response --out "$work/r.csv" \
  "$work/b/probe/000013.png:0.0005" "$work/b/probe/000017.png:0.002" "$work/b/probe/000021.png:0.008"
has err "distinct levels"
# With a real HDR map (shared data), a session held at each exposure: recovered, then fused through.
shared=${ARLUX_SHARED_DATA:-$(dirname "$0")/../../shared/data}
if [ -f "$shared/hdr_envmaps_blender_cc0/city.exr" ]; then
  expect 0 "$arlux" -q synth --out "$work/held" --frames 36 --probe-hold 12 --scene-size 160x120 \
    --env "$shared/hdr_envmaps_blender_cc0/city.exr"
  expect 0 "$arlux" calib response --out "$work/r.csv" "$work/held"; has err "the mean of 5 frames"
  expect 0 "$arlux" fuse --json --out "$work/r.exr" --response "$work/r.csv" \
    "$work/b/probe/000013.png:0.0005" "$work/b/probe/000017.png:0.002" "$work/b/probe/000021.png:0.008"
  has out '"images":	3'
  expect 0 "$arlux" calib response --method robertson --steps 10 --out "$work/rr.csv" "$work/held"
  has err "Robertson: 10 steps"; has rr.csv "Robertson"
  # a sun 8 degrees up meets a 2.5 m ceiling 17.6 m away: said to be unreliable; one 48 degrees up is not
  expect 0 "$arlux" lights --ceiling 2.5 "$shared/hdr_envmaps_blender_cc0/sunrise.exr"; has out "position is unreliable"; has out "board frame"
  expect 0 "$arlux" lights --ceiling 2.5 "$shared/hdr_envmaps_blender_cc0/city.exr"
  if grep -q "unreliable" "$work/out"; then bad "city's sun at 48 degrees called unreliable"; else ok; fi
elif [ "${CI:-}" = true ]; then
  bad "CI=true: $shared/hdr_envmaps_blender_cc0/city.exr is absent"
else
  skipped=$((skipped + 1)); echo "SKIPPED: the real-map block ($shared is absent)"
fi
expect 2 "$arlux" calib response --method fourier --out "$work/r.csv" "$work/held"; one_line; has err "robertson"

# Intrinsics from a synthetic session of calibration views; the synthesiser's scene camera is
# fx 610, fy 612.5, cx 321.3, cy 238.7 (its calib/scene.yaml): each within 0.3 %.
expect 0 "$arlux" -q synth --out "$work/c" --frames 40 --preset calibration
expect 2 "$arlux" calib intrinsics "$work/c";  one_line; has err "--out"
expect 2 "$arlux" calib intrinsics --model polar --out "$work/c.yaml" "$work/c"; one_line; has err "--model"
expect 1 "$arlux" calib intrinsics --out "$work/c.yaml" --board "$work/c/board.yaml" "$work/b/probe/000013.png" \
  "$work/b/probe/000017.png"; has err "skipped"; has err "at least 4"
expect 0 "$arlux" -q calib intrinsics --json --out "$work/c.yaml" "$work/c"
has out '"coverage"'
within() { # within GOT WANT: |GOT/WANT - 1| < 0.003
  if awk -v g="$1" -v w="$2" 'BEGIN { d = g / w - 1; exit !(d < 0.003 && d > -0.003) }'; then ok; else bad "$1 is not within 0.3 % of $2"; fi
}
read -r fx fy cx cy < <(tr -d '[],' <"$work/out" | awk '/fx_fy_cx_cy/ { print $2, $3, $4, $5 }')
within "$fx" 610; within "$fy" 612.5; within "$cx" 321.3; within "$cy" 238.7
expect 0 "$arlux" calib convert --to ros "$work/c.yaml" "$work/c_ros.yaml"   # what it wrote is a usable file
# A fisheye, 80 views (fx 260, fy 260.5, cx 321.3, cy 238.7): the first solve leaves out the views
# OpenCV's blind start cannot take (each named); then every tag is found again in a view rectified
# through it and the solve repeated from it with every view: all four within 0.3 %.
expect 0 "$arlux" -q synth --out "$work/cf" --frames 80 --preset calibration --scene-fisheye
expect 0 "$arlux" calib intrinsics --model fisheye --json --out "$work/cf.yaml" "$work/cf"
has err "found again in views rectified through the first solve"
read -r fx fy cx cy < <(tr -d '[],' <"$work/out" | awk '/fx_fy_cx_cy/ { print $2, $3, $4, $5 }')
within "$fx" 260; within "$fy" 260.5; within "$cx" 321.3; within "$cy" 238.7
expect 2 "$arlux" calib intrinsics --chessboard 9by6 --square 0.025 --out "$work/cb.yaml" "$work/c"; one_line; has err "COLSxROWS"
expect 2 "$arlux" calib intrinsics --chessboard 9x6 --out "$work/cb.yaml" "$work/c"; one_line; has err "go together"
expect 1 "$arlux" calib intrinsics --chessboard 9x6 --square 0.025 --every 10 --out "$work/cb.yaml" "$work/c"
has err "no 9x6 chessboard found"; has err "0 usable views"
expect 0 "$arlux" -q synth --out "$work/still" --frames 4 --preset static   # a camera held still
expect 1 "$arlux" calib intrinsics --out "$work/still.yaml" "$work/still"; has err "the same view as view 0"; has err "1 usable views"
expect 1 "$arlux" calib intrinsics --max-rms 0.01 --out "$work/strict.yaml" "$work/c"; has err "not written"
[ ! -e "$work/strict.yaml" ] && ok || bad "a calibration over --max-rms was written"

# The probe's pose and scale (accuracy is test_calib_probe's): its file, its refusals.
expect 0 "$arlux" -q synth --out "$work/p" --frames 10 --preset probe
expect 2 "$arlux" calib probe "$work/p";   one_line; has err "--out"
expect 2 "$arlux" calib probe --out "$work/p.yaml" --probe-response "$work/p/truth/response_probe.csv" "$work/p"
one_line; has err "go together"
expect 1 "$arlux" calib probe --out "$work/p.yaml" "$work/s"; has err "none of its frames"
[ ! -e "$work/p.yaml" ] && ok || bad "a probe file was written without a pose"
expect 1 "$arlux" calib probe --max-spread 0.00001 --out "$work/p.yaml" "$work/p"; has err "nothing written"
expect 0 "$arlux" calib probe --json --out "$work/p.yaml" --probe-response "$work/p/truth/response_probe.csv" \
  --scene-response "$work/p/truth/response_scene.csv" "$work/p"
has out '"radiometric_scale"'; has out '"t_board_probe"'
grep -q "R_board_probe: !!opencv-matrix" "$work/p.yaml" && ok || bad "the probe file is not OpenCV YAML"
expect 2 "$arlux" calib probe --level --out "$work/p.yaml" "$work/p"; one_line; has err "--tag-size"
expect 1 "$arlux" calib probe --level --tag 100 --tag-size 0.04 --out "$work/pl.yaml" "$work/p"; has err "tag 100"

expect 2 "$arlux" bench frobnicate;        one_line; has err "calib"
expect 0 "$arlux" synth --help
for p in orbit room closefar grazing static uniform topdown calibration probe probe-level --scene-size --distance --scene-fisheye; do has out "$p"; done
expect 0 "$arlux" calib --help; if grep -q "%%" "$work/out"; then bad "calib --help prints '%%'"; else ok; fi

# board: a Kalibr 6x6 grid of 88 mm tags: A4 refused naming the paper that fits; a fitted page written, said in one line
printf 'target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\nborderBits: 2\n' >"$work/kalibr.yaml"
expect 1 "$arlux" board --board "$work/kalibr.yaml" --out "$work/k.pdf"; has err "paper a0 (or fit)"
expect 0 "$arlux" board --board "$work/kalibr.yaml" --out "$work/k.pdf" --paper fit; has err "36 tags of 88.0 mm on a 706 x 684 mm page"
expect 2 "$arlux" board --board "$work/kalibr.yaml" --out "$work/k.pdf" --paper b5; one_line

# --json, as `arlux help` says, on every command that reports a result; board's and synth's parse
for c in info check synth sh lights track board fuse hdr record devices calib render replay run bench; do
  "$arlux" "$c" --help | grep -q -- "--json" && ok || bad "$c --help does not offer --json"
done
expect 0 "$arlux" board --board "$work/kalibr.yaml" --out "$work/k.svg" --paper fit --json
/usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['page_mm'] == [706, 683.7] and d['tags'] == 36" "$work/out" \
  && ok || bad "board --json: $(head -c 200 "$work/out")"
expect 0 "$arlux" synth --out "$work/sj" --frames 2 --json
/usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['streams']['scene']['frames'] == 2" "$work/out" \
  && ok || bad "synth --json: $(head -c 200 "$work/out")"

echo "$passed passed, $failed failed, $skipped blocks skipped"
[ "$failed" -eq 0 ] || exit 1
[ "$skipped" -eq 0 ] || exit 77
