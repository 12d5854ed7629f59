#!/usr/bin/env bash
# Bad input as users and fuzzers produce it (issue 11, FAULTS.md "Files" and "Command line"): every
# case is refused with a message naming the file and key, in bounded time, without a crash or a
# sanitizer report. usage: test_bad_inputs.sh PATH/TO/arlux
set -u
arlux=$1
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-bad-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }

# refused KEY CMD...: CMD exits 1 within 20 s (not a crash, not a hang), names KEY on stderr, and
# no sanitizer speaks (ASan's own exit code is 1 too, so the code alone proves nothing).
refused() {
  local key=$1; shift
  timeout 20 "$@" >"$work/out" 2>"$work/err"
  local got=$?
  if [ "$got" -ne 1 ]; then bad "'$*' exited $got, not 1: $(head -c 300 "$work/err")"; return; fi
  if grep -q "Sanitizer\|runtime error" "$work/err"; then bad "'$*': sanitizer report: $(head -c 400 "$work/err")"; return; fi
  if grep -q -- "$key" "$work/err" "$work/out"; then ok; else bad "'$*' does not name '$key': $(head -c 300 "$work/err")"; fi
}

"$arlux" -q synth --out "$work/s" --frames 3 --preset room --seed 2 || bad "synth failed"
cam="$work/s/calib/scene.yaml"

# >>board files: numbers checked against their real range before any arithmetic
board() { printf 'target_type: aprilgrid\ntagCols: %s\ntagRows: %s\ntagSize: 0.03\ntagSpacing: 0.3\nfirstId: %s\n' "$1" "$2" "$3" >"$work/b.yaml"; }
board 65536 65536 0;      refused "tagCols" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"
refused "tagCols" "$arlux" track --board "$work/b.yaml" --calib "$cam" "$work/s"
board 6 6 2147483647;     refused "firstId" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"
board 6 6 560;            refused "587 codes" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"
printf 'tags:\n  - {id: 600, size: 0.05, center: [0, 0]}\n' >"$work/b.yaml"
refused "id 600" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"
# a mapping where a word belongs (it was read as a string: a heap overflow), a typo'd key (it was
# defaulted), a key given twice (the first won)
good_board() { printf 'target_type: %s\ntagCols: 6\ntagRows: 5\ntagSize: 0.03\ntagSpacing: 0.3\n%b' "$1" "$2" >"$work/b.yaml"; }
good_board '{a: b}' '';                   refused "must be a word" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"
good_board aprilgrid 'tagFamily: {a: b}\n'; refused "must be a word" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"
good_board aprilgrid 'tagFamly: tag25h9\n'; refused "tagFamly' is not a board key" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"
good_board aprilgrid 'tagSize: 0.05\n';     refused "tagSize' is given twice" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"
printf 'tags:\n  - {id: 1, size: 0.05, center: [0, 0], angle: 9}\n' >"$work/b.yaml"
refused "angle" "$arlux" board --board "$work/b.yaml" --out "$work/b.png"

# >>nesting and special files: bounded before a parser sees them
head -c 100000 /dev/zero | tr '\0' '[' >"$work/deep.yaml"
refused "calibration file" "$arlux" calib convert --to ros "$work/deep.yaml" "$work/x.yaml"
refused "nested" "$arlux" board --board "$work/deep.yaml" --out "$work/b.png"
{ echo '%YAML:1.0'; head -c 100000 /dev/zero | tr '\0' '['; } >"$work/deep_cv.yaml"
refused "nested" "$arlux" calib convert --to ros "$work/deep_cv.yaml" "$work/x.yaml"
refused "regular file" "$arlux" board --board /dev/zero --out "$work/b.png"
mkfifo "$work/fifo.yaml"
refused "regular file" "$arlux" board --board "$work/fifo.yaml" --out "$work/b.png"
refused "regular file" "$arlux" calib convert --to ros "$work/fifo.yaml" "$work/x.yaml"

# >>sessions: sizes checked against the files, indexes and events only from regular files
cp -r "$work/s" "$work/big"
sed -i '2s/,[0-9]*,\([0-9a-f]\{8\}\)$/,99999999999014,\1/' "$work/big/scene/frames.csv"
refused "fewer bytes" "$arlux" check "$work/big"
cp -r "$work/s" "$work/zero"
rm "$work/zero/events.csv"; ln -s /dev/zero "$work/zero/events.csv"
refused "events.csv" "$arlux" check "$work/zero"
cp -r "$work/s" "$work/fifo"
rm "$work/fifo/scene/frames.csv"; mkfifo "$work/fifo/scene/frames.csv"
refused "frames.csv" "$arlux" check "$work/fifo"
rm "$work/zero/scene/frames.csv"; ln -s /dev/zero "$work/zero/scene/frames.csv"
refused "frames.csv" "$arlux" info "$work/zero"

# >>camera files: each bad value refused by the key's name
camfile() { sed "$1" "$cam" >"$work/c.yaml"; }
camfile 's/   cols: 3/   cols: 2147483647/';     refused "camera_matrix" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile 's/image_width: 640/image_width: abc/';    refused "image_width" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile 's/image_width: 640/image_width: [1, 2]/'; refused "image_width" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile 's/image_width: 640/image_width: 99999999999/'; refused "image_width" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile 's/plumb_bob/wobbly/';                     refused "distortion_model" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile '0,/   dt: d/s//   dt: u/';                refused "dt" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile 's/ 610\.,/ 1e308,/';                      refused "focal length" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile 's/ 610\., 0\., / 610., 5., /';              refused "skew" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile 's/ 0\., 0\., 1\. \]/ 0., 0.5, 1. ]/';        refused "not a camera matrix" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
camfile 's/^image_width: 640/image_width: 640\nimage_width: 1920/'; refused "image_width' is given twice" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
sed '/^max_theta/d' "$work/s/calib/probe.yaml" >"$work/c.yaml"; printf 'max_theta: .nan\n' >>"$work/c.yaml"
refused "max_theta" "$arlux" calib convert --to ros "$work/c.yaml" "$work/x.yaml"
"$arlux" -q calib convert --to ros "$cam" "$work/ros.yaml" || bad "the good camera file does not convert"
sed '0,/  rows: 3/s//  rows: 4/' "$work/ros.yaml" >"$work/r.yaml"
refused "says rows 4" "$arlux" calib convert --to opencv "$work/r.yaml" "$work/x.yaml"
sed 's/image_width: 640/image_width: 99999999999/' "$work/ros.yaml" >"$work/r.yaml"
refused "image_width" "$arlux" calib convert --to opencv "$work/r.yaml" "$work/x.yaml"
sed 's/plumb_bob/wobbly/' "$work/ros.yaml" >"$work/r.yaml"
refused "distortion_model" "$arlux" calib convert --to opencv "$work/r.yaml" "$work/x.yaml"

# >>images: a damaged JPEG is an error naming the file and why, never "0 tags"
jpg="$work/s/scene/000000.jpg"
head -c $(($(stat -c %s "$jpg") * 25 / 1000)) "$jpg" >"$work/cut.jpg"
refused "damaged JPEG" "$arlux" track --board "$work/s/board.yaml" --calib "$cam" "$work/cut.jpg"
refused "cut.jpg" "$arlux" track --board "$work/s/board.yaml" --calib "$cam" "$work/cut.jpg"
"$arlux" -q calib convert --to kalibr "$work/s/calib/probe.yaml" "$work/kalibr.yaml" || bad "kalibr convert"
timeout 60 "$arlux" track --board "$work/s/board.yaml" --calib "$work/kalibr.yaml" "$work/s/probe/000000.jpg" >/dev/null 2>"$work/err" \
  && ok || bad "track does not read a Kalibr camchain as --calib: $(head -c 300 "$work/err")"

# >>fuse: seconds that cannot be an exposure, an output the extension would misname
png="$work/s/scene/000000.jpg"
# (500 s is a tripod's long exposure, accepted; 5000 s, past an hour, is not one)
timeout 20 "$arlux" fuse --out "$work/x.exr" "$png:5000" "$png:0.002" 2>"$work/err"; [ $? -eq 2 ] && grep -q "at most 3600" "$work/err" && ok || bad "IMAGE:5000 taken as seconds: $(cat "$work/err")"
timeout 20 "$arlux" fuse --out "$work/x.exr" "$png:500" "$png:0.002" 2>"$work/err"; [ $? -eq 1 ] && grep -q "swapped or wrong" "$work/err" && ok || bad "one image stated at 500 s and 0.002 s fused: $(cat "$work/err")"
timeout 20 "$arlux" fuse --out "$work/x.png" "$png:0.001" "$png:0.002" 2>"$work/err"; [ $? -eq 2 ] && grep -q "name the file \*.exr" "$work/err" && ok || bad "--out x.png accepted: $(cat "$work/err")"
refused "damaged JPEG" "$arlux" fuse --out "$work/x.exr" "$png:0.001" "$work/cut.jpg:0.002"

# >>check: values the reader takes but a recording must not have
field() { # DIR LINE COLUMN VALUE: sets one field of the scene index
  awk -F, -v OFS=, -v l="$2" -v c="$3" -v v="$4" 'NR == l { $c = v } { print }' "$1/scene/frames.csv" >"$1/f.tmp" && mv "$1/f.tmp" "$1/scene/frames.csv"
}
for case in "gain:7:nan" "exposure:6:-1" "bracket:8:-5"; do
  name=${case%%:*} rest=${case#*:}; col=${rest%%:*} val=${rest#*:}
  rm -rf "$work/c"; cp -r "$work/s" "$work/c"; field "$work/c" 2 "$col" "$val"
  refused "$( [ $name = gain ] && echo "'gain'" || ([ $name = exposure ] && echo "exposure" || echo "bracket_id"))" "$arlux" check "$work/c"
done
rm -rf "$work/c"; cp -r "$work/s" "$work/c"; sed -i 's/"fps":\t30/"fps":\t0/' "$work/c/session.json"; refused "no frame rate" "$arlux" check "$work/c"
rm -rf "$work/c"; cp -r "$work/s" "$work/c"; sed -i '/"device":/d' "$work/c/session.json"; refused "has no 'device'" "$arlux" check "$work/c"
rm -rf "$work/c"; cp -r "$work/s" "$work/c"; : >"$work/c/board.yaml"; refused "which is empty" "$arlux" check "$work/c"
rm -rf "$work/c"; cp -r "$work/s" "$work/c"; rm "$work/c/calib/scene.yaml"; mkdir "$work/c/calib/scene.yaml"; refused "not a regular file" "$arlux" check "$work/c"

# >>what the fuzzers found (fuzz/findings): each refused in bounded time, no sanitizer report
for f in "$(dirname "$0")"/../fuzz/findings/camera/*; do refused "YAML" "$arlux" calib convert --to ros "$f" "$work/x.yaml"; done

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ] && [ "$passed" -gt 0 ]
