#!/usr/bin/env bash
# arlux replay as a user meets it: usage errors refused with exit 2, a missing scene or calibration
# named with exit 1, and the bundled session's frames replayed into every output (frames, EXR, video,
# trace, contact sheet) with a summary of the stages.
# usage: test_replay_cli.sh PATH/TO/arlux SESSION        (exit 77: skipped, no headless GL here)
set -u
arlux=$1 session=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-replay-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
expect() {
  local want=$1; shift
  timeout 240 "$@" >"$work/out" 2>"$work/err"
  local got=$?
  if [ "$got" -eq "$want" ]; then ok; else bad "'$*' exited $got, not $want: $(head -c 400 "$work/err")"; fi
  if grep -q "Sanitizer\|runtime error" "$work/err"; then bad "'$*': sanitizer report"; fi
}
has() { if grep -q -- "$2" "$work/$1"; then ok; else bad "$1 of the last command lacks '$2': $(head -c 400 "$work/$1")"; fi; }

# usage errors: exit 2, before anything is read
expect 2 "$arlux" replay
expect 2 "$arlux" replay "$session" --video out.avi; has err "must end in .mp4"
expect 2 "$arlux" replay "$session" --frames 9:3; has err "A:B"
# frame numbers are decimal digits: not a word, NaN, infinity, hex or a sign (each ran from frame 0)
for f in abc:5 nan:5 inf:5 0x10:20 -1:5 3:x 1.5:4; do expect 2 "$arlux" replay "$session" --frames "$f"; has err "A:B"; done
expect 2 "$arlux" replay "$session" --format tiff; has err "png or exr"
# outputs named for what they are, in folders that exist: refused before the work
expect 2 "$arlux" replay "$session" --contact-sheet "$work/x.jpg"; has err "name it \*.png"
expect 2 "$arlux" replay "$session" --contact-sheet "$work/nodir/x.png"; has err "does not exist"
expect 2 "$arlux" replay "$session" --video "$work/nodir/x.mp4"; has err "does not exist"
# frames past the end are not a success of nothing
expect 1 "$arlux" replay "$session" --frames 500:600; has err "has 120 frames (0..119)"
expect 2 "$arlux" replay "$session" --sh-order 9
expect 2 "$arlux" replay "$session" --shadows soft
expect 2 "$arlux" replay "$session" --bogus; has err "unknown option"
expect 0 "$arlux" replay --help; has out "influence region"

# what is missing is named: exit 1
expect 1 "$arlux" replay "$session" --scene "$work/none.yaml"; has err "none.yaml"
printf '#timestamp,sequence,...\n1000,0,1,0,0,0,1,0,0,0,1,0,0,0.5\n1033,1,1,0,0\n' >"$work/poses.csv"
expect 1 "$arlux" replay "$session" --poses "$work/poses.csv"; has err "poses.csv:3: not 14 comma-separated numbers"
# a poses file that cannot be one tracker's output: each refused by its line, before any frame
row() { printf '%s,%s,1,0,0,0,1,0,0,0,1,0,0,%s\n' "$1" "$2" "$3"; }
bad_poses() { # LINES_FUNCTION WHY
  { echo '#timestamp,sequence,...'; $1; } >"$work/poses.csv"
  expect 1 "$arlux" replay "$session" --poses "$work/poses.csv" --frames 0:0; has err "$2"
}
duplicate_time() { row 1000 0 0.5; row 1000 1 0.5; }; bad_poses duplicate_time "poses.csv:3: the timestamp repeats"
swapped_rows() { row 2000 1 0.5; row 1000 0 0.5; };   bad_poses swapped_rows "poses.csv:3: before the row above it"
half_sequence() { row 1000 1.5 0.5; };                bad_poses half_sequence "poses.csv:2: the sequence is not a whole number"
trailing_text() { row 1000 0 0.57xyz; };              bad_poses trailing_text "poses.csv:2: something after the 14th number"
not_rotation() { printf '1000,0,2,0,0,0,1,0,0,0,1,0,0,0.5\n'; }; bad_poses not_rotation "poses.csv:2: the pose is not a rigid one"
cp -r "$session" "$work/nopose"
cp -r "$(dirname "$session")/meshes" "$work/meshes"   # the scene file's ../meshes/vase.obj
rm "$work/nopose/calib/probe_pose.yaml"
expect 1 "$arlux" replay "$work/nopose"; has err "calib probe"
printf 'objects:\n  - {mesh: ../meshes/vase.obj}\nphantoms:\n  - {min: [0, 0, 0], max: [0.1, 0.1, -1]}\n' >"$work/nopose/scene.yaml"
expect 1 "$arlux" replay "$work/nopose"; has err "phantoms\[0\]"
printf 'objects:\n  - {mesh: ../meshes/vase.obj}\nroom: {ceiling_z: 2.4, min: [0, 0, 0], max: [1, 1, 1]}\n' >"$work/nopose/scene.yaml"
expect 1 "$arlux" replay "$work/nopose"; has err "room"; has err "either ceiling_z or min and max"

# the bundled session, frames 50..53, into every output
if ! "$arlux" replay "$session" --frames 50:50 -q >/dev/null 2>"$work/gl"; then
  if grep -q "no headless OpenGL" "$work/gl"; then
    [ "${CI:-}" = true ] && { echo "FAIL: no headless GL under CI"; exit 1; }
    echo "SKIP: no headless GL: $(cat "$work/gl")"; exit 77
  fi
fi
expect 0 "$arlux" replay "$session" --frames 50:53 --out "$work/frames" --video "$work/ar.mp4" --trace "$work/trace.jsonl" \
  --contact-sheet "$work/sheet.png"
has err "4 frames"
has err "render"
has err "p95 ms"
[ "$(ls "$work/frames" | grep -c '^frame_00005[0-3]\.png$')" -eq 4 ] && ok || bad "frames 50..53 not written: $(ls "$work/frames")"
[ -s "$work/ar.mp4" ] && ok || bad "no video"
[ -s "$work/sheet.png" ] && ok || bad "no contact sheet"
[ "$(wc -l <"$work/trace.jsonl")" -eq 4 ] && ok || bad "the trace has $(wc -l <"$work/trace.jsonl") lines, not 4"
for key in '"index":50' '"T_cam_board":\[' '"sh":\[\[' '"lights":\[' '"reasons":\[' '"ms":{' '"tracking":{"state":"tracking"'; do
  grep -q "$key" "$work/trace.jsonl" && ok || bad "the trace lacks $key"
done
# a room model: the lights get positions where their rays from the probe meet the ceiling
sed 's/^table:/room: {ceiling_z: 2.4}\ntable:/' "$session/scene.yaml" >"$work/room.yaml"
sed -i "s|\.\./meshes/|$(cd "$(dirname "$session")" && pwd)/meshes/|" "$work/room.yaml"
expect 0 "$arlux" replay "$session" --scene "$work/room.yaml" --frames 60:60 --trace "$work/room.jsonl"
expect 0 "$arlux" replay "$session" --frames 60:60 --out "$work/frames0"
# a second replay into the same folder leaves its own frames only (none of the earlier run's beside them)
expect 0 "$arlux" replay "$session" --frames 61:61 --out "$work/frames0"
[ "$(ls "$work/frames0")" = "frame_000061.png" ] && ok || bad "stale frames kept: $(ls "$work/frames0" | tr '\n' ' ')"
expect 0 "$arlux" replay "$session" --frames 60:60 --out "$work/frames0"
grep -q '"position_m":\[[-0-9.e]*,[-0-9.e]*,2.4\]' "$work/room.jsonl" && ok || bad "no light placed on the ceiling: $(grep -o '"position_m":[^]]*' "$work/room.jsonl" | head -2)"
expect 0 "$arlux" replay "$session" --frames 51:51 --out "$work/exr" --format exr --json
has out '"frames":[[:space:]]*1,'
has out '"stages_ms"'
[ -s "$work/exr/frame_000051.exr" ] && ok || bad "no EXR frame"

# --table-material: the calibrated table instead of the scene file's; a brighter table gives another
# composite (the differential's shadow and the lighting's fill follow the albedo); a bad file: exit 1
printf 'material:\n  diffuse: [0.8, 0.8, 0.8]\n  specular: 0.05\n  exponent: 20\n' >"$work/table.yaml"
expect 0 "$arlux" replay "$session" --frames 60:60 --out "$work/mat" --table-material "$work/table.yaml"
cmp -s "$work/mat/frame_000060.png" "$work/frames0/frame_000060.png" 2>/dev/null && bad "--table-material changed nothing" || ok
printf 'material:\n  diffuse: [2, 0.8, 0.8]\n' >"$work/bad_table.yaml"
expect 1 "$arlux" replay "$session" --frames 60:60 --table-material "$work/bad_table.yaml"; has err "table-material"

# the paper's check on the index's exposure: quiet on the bundled session (the lamp's half second of
# stale light is no disagreement), said once when the stated albedo is far from the paper's
expect 0 "$arlux" replay "$session" --frames 20:119
if grep -q "differ by" "$work/err"; then bad "the paper's check spoke on the bundled session: $(grep 'differ by' "$work/err")"; else ok; fi
expect 0 "$arlux" replay "$session" --frames 20:119 --paper-albedo 0.5; has err "differ by +"
[ "$(grep -c "differ by" "$work/err")" -eq 1 ] && ok || bad "the paper's check was not said once"

# a session whose probe never completed a bracket: a replay that lit nothing is no success
"$arlux" -q synth --out "$work/unlit" --frames 6 --preset room --scene-size 160x120 2>/dev/null
expect 1 "$arlux" replay "$work/unlit" --scene "$work/room.yaml"; has err "no frame could be lit"; has err "give --env MAP"

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
