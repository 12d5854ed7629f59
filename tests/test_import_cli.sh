#!/usr/bin/env bash
# arlux import: a video (H.264 in MP4, made here by FFmpeg's libraries through `arlux replay --video`)
# and photos (JPEG kept byte for byte, PNG as it is, a folder in natural order) become sessions that
# check, info and track take; each refusal names the input and exits 1. A probe bracket from
# photos (--probe IMAGE:SECONDS, the bundled session's own bracket) lights an imported frame with the
# same SH as the recorded session gives that frame, and the composites agree within JPEG-free noise.
# usage: test_import_cli.sh PATH/TO/arlux BUNDLED_SESSION
set -u
arlux=$1 session=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-import-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0

ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
expect() {
  local want=$1; shift
  "$@" >"$work/out" 2>"$work/err"
  local got=$?
  if [ "$got" -eq "$want" ]; then ok; else bad "'$*' exited $got, not $want: $(head -c 400 "$work/err")"; fi
}
has() { if grep -q -- "$2" "$work/$1"; then ok; else bad "$1 of the last command lacks '$2': $(head -c 400 "$work/$1")"; fi; }
one_line() { if [ "$(wc -l <"$work/err")" -eq 1 ]; then ok; else bad "the failure is not one line: $(cat "$work/err")"; fi; }
calib=$session/calib/scene.yaml board=$session/board.yaml

# >>a video: the bundled session's first 12 frames as H.264 in MP4
"$arlux" -q replay "$session" --frames 30:41 --video "$work/in.mp4" --scene "$session/scene.yaml" 2>/dev/null
[ -s "$work/in.mp4" ] && ok || bad "no video to import was made"
expect 0 "$arlux" import "$work/in.mp4" --out "$work/v" --calib "$calib" --board "$board" --json
has out '"frames":	12'; has out '"pixel_format":	"PNG"'; has out '"width_px":	640'
expect 0 "$arlux" check "$work/v";       has out "no problems"
expect 0 "$arlux" info "$work/v";        has out "12 readable"; has out "import:"; has out "h264"
grep -q '"calibration":	"calib/scene.yaml"' "$work/v/session.json" && ok || bad "the manifest does not name the calibration"
expect 0 "$arlux" track --json "$work/v"
[ "$(grep -c '"state":	"tracking"' "$work/out")" -eq 12 ] && ok || bad "the imported video is not tracked in every frame"
# presentation times kept: the replay's frames were 1/30 s apart
awk -F, 'NR == 3 {d = $1 - 1000000000; exit !(d > 33000000 && d < 33700000)}' "$work/v/scene/frames.csv" && ok ||
  bad "the second frame's time is not 1/30 s after the first: $(sed -n 3p "$work/v/scene/frames.csv")"
# the exposure is unknown: 0, never a made-up number
awk -F, 'NR > 1 && ($5 != 0 || $6 != 0) {exit 1}' "$work/v/scene/frames.csv" && ok || bad "an exposure was made up"

# >>photos: JPEG bytes kept, a folder taken in natural order (frame2 before frame10)
mkdir "$work/jpegs"
for k in 0 1 2 3 4 5 6 7 8 9 10 11; do cp "$session/scene/$(printf %06d $k).jpg" "$work/jpegs/frame$((k + 1)).jpg"; done
expect 0 "$arlux" import "$work/jpegs" --out "$work/j" --calib "$calib" --board "$board" --fps 10
has out "12 frames of 640x480 (MJPG)"
same=0
for k in 0 1 2 3 4 5 6 7 8 9 10 11; do cmp -s "$session/scene/$(printf %06d $k).jpg" "$work/j/scene/$(printf %06d $k).jpg" && same=$((same + 1)); done
[ "$same" -eq 12 ] && ok || bad "only $same of 12 JPEG frames kept byte for byte in natural order"
awk -F, 'NR == 3 {exit !($1 == 1100000000)}' "$work/j/scene/frames.csv" && ok || bad "--fps 10 did not space the photos 0.1 s"
expect 0 "$arlux" check "$work/j"; has out "no problems"
# the same photos named on the command line, without a calibration
expect 0 "$arlux" import "$work/jpegs/frame3.jpg" "$work/jpegs/frame1.jpg" --out "$work/j2"
has out "2 frames"; has out "no calibration"
cmp -s "$work/jpegs/frame3.jpg" "$work/j2/scene/000000.jpg" && ok || bad "photos named in order were not kept in that order"

# >>PNG photos, and the refusals
"$arlux" -q synth --out "$work/syn" --frames 2 --preset static --lossless --scene-size 320x240 2>/dev/null
expect 0 "$arlux" import "$work/syn/scene/000000.png" "$work/syn/scene/000001.png" --out "$work/p"; has out "(PNG)"
cmp -s "$work/syn/scene/000001.png" "$work/p/scene/000001.png" && ok || bad "a PNG photo was not kept as it is"
printf 'not a video\n' > "$work/notes.txt"
expect 1 "$arlux" import "$work/notes.txt" --out "$work/x1";  one_line; has err "notes.txt"; has err "not a video"
[ ! -e "$work/x1/session.json" ] && ok || bad "a session was begun for a refused input"
mkdir "$work/empty"
expect 1 "$arlux" import "$work/empty" --out "$work/x2";      one_line; has err "no JPEG or PNG image"
expect 1 "$arlux" import "$work/jpegs/frame1.jpg" "$work/syn/scene/000000.png" --out "$work/x3"; one_line; has err "one kind"
cp "$work/syn/scene/000000.png" "$work/small.png"; "$arlux" -q synth --out "$work/syn2" --frames 1 --preset static --lossless --scene-size 160x120 2>/dev/null
expect 1 "$arlux" import "$work/small.png" "$work/syn2/scene/000000.png" --out "$work/x4"; one_line; has err "different sizes"
expect 1 "$arlux" import "$work/syn/scene/000000.png" --calib "$calib" --out "$work/x5"; one_line; has err "a calibration for 640x480 images; the frames are 320x240"
expect 1 "$arlux" import "$work/missing.mp4" --out "$work/x6";  one_line; has err "missing.mp4"
expect 1 "$arlux" import "$work/jpegs" --out "$work/j";         one_line; has err "$work/j"
head -c 5000 "$work/jpegs/frame1.jpg" > "$work/cut.jpg"
expect 1 "$arlux" import "$work/cut.jpg" --out "$work/x7";      one_line; has err "cut.jpg"; has err "damaged JPEG"
expect 2 "$arlux" import --out "$work/x8";                      one_line; has err "no SOURCE"
expect 2 "$arlux" import "$work/in.mp4";                        one_line; has err "--out"
expect 2 "$arlux" import "$work/jpegs" --out "$work/x9" --fps 0; one_line; has err "--fps"
expect 0 "$arlux" import --help;                                has out "usage: arlux import"

# >>a probe bracket from photos: the bundled session's bracket lighting its frame 50, imported with
# that frame; the same SH (the same photos, exposures and response) and the same composite
py=/usr/bin/python3; [ -x "$py" ] || py=python3
expect 0 "$arlux" replay "$session" --frames 50:50 --trace "$work/recorded.jsonl" --out "$work/recorded"
id=$("$py" -c "import json, sys; print(int(json.loads(open(sys.argv[1]).readline())['lighting']['bracket_id']))" "$work/recorded.jsonl")
probe_args=()
for shot in $(grep ",probe,bracket,id $id:" "$session/events.csv" | sed "s/.*id $id: //"); do
  file=$(awk -F, -v s="${shot%@*}" 'NR > 1 && $3 == s {print $2}' "$session/probe/frames.csv")
  probe_args+=(--probe "$session/probe/$file:${shot#*@}/1000000")
done
[ "${#probe_args[@]}" -ge 4 ] && ok || bad "no bracket of 2 or more exposures found for bracket $id in the bundled session"
truth=$session/truth
with_probe=(--calib "$calib" --board "$board" --response "$truth/response_scene.csv" --probe-calib "$session/calib/probe.yaml"
            --probe-pose "$session/calib/probe_pose.yaml" --probe-response "$truth/response_probe.csv")
expect 0 "$arlux" import "$session/scene/000050.jpg" --out "$work/pr" "${with_probe[@]}" "${probe_args[@]}"
has out "the probe's bracket of $((${#probe_args[@]} / 2)) exposures (512x512)"
expect 0 "$arlux" check "$work/pr"; has out "no problems"
for f in calib/probe.yaml calib/probe_pose.yaml calib/response_probe.csv calib/response_scene.csv; do
  [ -s "$work/pr/$f" ] && ok || bad "the imported session lacks $f"
done
expect 0 "$arlux" replay "$work/pr" --scene "$session/scene.yaml" --trace "$work/imported.jsonl" --out "$work/imported"
has err "1 probe brackets fused"
"$py" - "$work/recorded.jsonl" "$work/imported.jsonl" "$work/recorded/frame_000050.png" "$work/imported/frame_000000.png" <<'PY' && ok || bad "the imported probe does not light the frame as the recorded one"
import json, sys
import numpy as np
from PIL import Image
a, b = (json.loads(open(p).readline())["lighting"] for p in sys.argv[1:3])
x, y = np.array(a["sh"]), np.array(b["sh"])
sh_gap = np.abs(x - y).max() / np.abs(x).max()
p, q = (np.asarray(Image.open(f), float) for f in sys.argv[3:5])
psnr = 10 * np.log10(255 ** 2 / max(((p - q) ** 2).mean(), 1e-12))
print(f"imported probe: SH within {sh_gap:.2e} of the recorded, composite {psnr:.1f} dB")
sys.exit(not (sh_gap < 1e-6 and psnr > 50))
PY
p1=${probe_args[1]} p2=${probe_args[3]}
expect 2 "$arlux" import "$session/scene/000050.jpg" --out "$work/y1" --probe "$p1";                   one_line; has err "one --probe"
expect 2 "$arlux" import "$session/scene/000050.jpg" --out "$work/y2" --probe "$p1" --probe "$p2";     one_line; has err "--probe-calib"
expect 2 "$arlux" import "$session/scene/000050.jpg" --out "$work/y3" --probe-calib "$calib";         one_line; has err "go with --probe"
expect 2 "$arlux" import "$session/scene/000050.jpg" --out "$work/y4" --probe "${p1%:*}:fast" --probe "$p2" --probe-calib "$calib"
one_line; has err "IMAGE:SECONDS"
expect 1 "$arlux" import "$session/scene/000050.jpg" --out "$work/y5" --probe "$p1" --probe "$p1" --probe-calib "$calib"
one_line; has err "already has an exposure"
expect 1 "$arlux" import "$session/scene/000050.jpg" --out "$work/y6" --probe "$p1" --probe "$p2" --probe-calib "$calib"
one_line; has err "a calibration for 640x480 images; the probe's are 512x512"
expect 1 "$arlux" import "$session/scene/000050.jpg" --out "$work/y7" --probe "$p1" --probe "$work/syn/scene/000000.png:1/8" \
  --probe-calib "$session/calib/probe.yaml"; has err "JPEG and PNG mixed"
expect 1 "$arlux" import "$session/scene/000050.jpg" --out "$work/y8" --response "$work/notes.txt";   has err "--response"
expect 1 "$arlux" import "$session/scene/000050.jpg" --out "$work/y9" "${with_probe[@]}" "${probe_args[@]}" --probe-pose "$calib"
has err "--probe-pose"
[ ! -e "$work/y9/session.json" ] && ok || bad "a session was begun for a refused probe pose"

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
