#!/usr/bin/env bash
# The README's camera section ("From the cameras to the AR window"), its lines as printed there, run
# one by one through the fake V4L2 cameras (SCENE = /dev/video0, PROBE = /dev/video1), in a virtual X
# server for the windows. Before each camera step the fake films what a user would hold in front of
# that camera, made by the synthesiser with the board the user printed (calib/board.yaml): the board
# moved about before the scene camera, the probe waved over the board, the probe on its stand seeing
# the board; the AR window on the bundled recording. Checked: every line exits 0; the calibrations
# within 1 % of the filmed cameras' truth; the pose session carries the board and the calibrations;
# the probe's pose within 1 cm of its truth; the window shows frames and stops cleanly (exit 0) on Ctrl-C.
# usage: test_readme_cameras.sh PATH/TO/arlux README.md BUNDLED_SESSION  (ARLUX_FAKE_PRELOAD: the fake)
set -u
arlux=$1 readme=$2 bundled=$3
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-readme-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
py=/usr/bin/python3; [ -x "$py" ] || py=python3

if ! command -v xvfb-run >/dev/null || ! xvfb-run -a true 2>/dev/null; then
  [ "${CI:-}" = true ] && { echo "FAIL: under CI=true the README's camera path must run (no xvfb-run)"; exit 1; }
  echo "SKIP: no virtual X server (xvfb-run) for the README's windows"; exit 77
fi

# The section's code block, comments and blank lines off, SCENE and PROBE the fake's nodes.
awk '/^## From the cameras to the AR window/ {s = 1} s && /^```/ {n++; if (n == 2) exit; next} s && n == 1' "$readme" |
  sed 's/[[:space:]]*#.*$//; /^[[:space:]]*$/d; s/SCENE/0/g; s/PROBE/1/g' >"$work/steps"
[ "$(wc -l <"$work/steps")" -ge 8 ] && ok || bad "the README's camera section has $(wc -l <"$work/steps") lines, not 8 or more"

# What each camera films (a synthetic session served by the fake), by the step's command.
film() {
  case "$1" in
    *"--device 0"*) [ -d "$work/room/boardmoved" ] || "$arlux" -q synth --out "$work/room/boardmoved" --preset calibration \
                      --frames 30 --board calib/board.yaml
                    echo "ARLUX_FAKE_V4L2_DIR=$work/room/boardmoved" ;;
    *"--device 1"*) [ -d "$work/room/probewaved" ] || "$arlux" -q synth --out "$work/room/probewaved" --preset calibration \
                      --frames 30 --scene-is-probe-camera --board calib/board.yaml
                    echo "ARLUX_FAKE_V4L2_DIR=$work/room/probewaved ARLUX_FAKE_V4L2_STREAM1=scene ARLUX_FAKE_V4L2_SIZE1=512x512" ;;
    *"arlux record"*) [ -d "$work/room/stand" ] || "$arlux" -q synth --out "$work/room/stand" --preset probe --frames 30 \
                      --board calib/board.yaml
                    echo "ARLUX_FAKE_V4L2_DIR=$work/room/stand ARLUX_FAKE_V4L2_SIZE1=512x512 ARLUX_FAKE_V4L2_LATENCY=2 ARLUX_FAKE_V4L2_FPS=30" ;;
    *) echo "ARLUX_FAKE_V4L2_DIR=$bundled ARLUX_FAKE_V4L2_SIZE1=512x512 ARLUX_FAKE_V4L2_LATENCY=2 ARLUX_FAKE_V4L2_FPS=30 ARLUX_FAKE_V4L2_LOOP=1" ;;
  esac
}

mkdir -p "$work/user/meshes" && cd "$work/user" || exit 1
cp "$bundled/../meshes/vase.obj" meshes/
printf 'objects:\n  - mesh: meshes/vase.obj\n    transform: {translate: [0.31, 0.035, 0]}\n' >scene.yaml # the user's scene file
step=0
while IFS= read -r line; do
  step=$((step + 1))
  cmd=${line//arlux /\"\$arlux\" }
  fake=$(film "$line")
  # the AR window runs until the user stops it: Ctrl-C after 10 s
  stop=(); case "$line" in *"arlux run"*) stop=(timeout --preserve-status -s INT 10) ;; esac
  timeout 300 xvfb-run -a env $fake LD_PRELOAD="$ARLUX_FAKE_PRELOAD" "${stop[@]}" bash -c "arlux=\"$arlux\"; $cmd" \
    >"$work/out.$step" 2>"$work/err.$step" </dev/null
  rc=$?
  [ $rc -eq 0 ] && ok || bad "README line $step '$line' exited $rc: $(tail -c 700 "$work/err.$step")"
  grep -q "Sanitizer\|runtime error" "$work/err.$step" && bad "README line $step: sanitizer report"
done <"$work/steps"

# What the lines made, against the truth of what the cameras filmed
grep -q "/dev/video0" "$work/out.1" && grep -q "/dev/video1" "$work/out.1" && ok || bad "devices did not list both cameras: $(cat "$work/out.1")"
[ -s board.pdf ] && [ -s calib/board.yaml ] && ok || bad "board.pdf or calib/board.yaml not written"
"$py" - calib/scene.yaml "$work/room/boardmoved/truth/scene_camera.yaml" calib/probe.yaml \
  "$work/room/probewaved/truth/scene_camera.yaml" <<'PY' && ok || bad "a calibration is not within 1 % of the filmed camera"
import re, sys
def k(path):
    text = open(path).read()
    m = re.search(r"camera_matrix:.*?data:\s*\[([^\]]*)\]", text, re.S)
    v = [float(x) for x in m.group(1).replace("\n", " ").split(",")]
    return v[0], v[4], v[2], v[5]
for got, want in ((sys.argv[1], sys.argv[2]), (sys.argv[3], sys.argv[4])):
    g, w = k(got), k(want)
    print(f"{got}: fx fy cx cy {g} against the truth {w}")
    if any(abs(a - b) > 0.01 * abs(b) for a, b in zip(g, w)): sys.exit(1)
PY
for f in board.yaml calib/scene.yaml calib/probe.yaml; do
  [ -s "pose-session/$f" ] && ok || bad "record did not carry $f into the session"
done
grep -q '"board":[[:space:]]*"board.yaml"' pose-session/session.json && ok || bad "the pose session's manifest names no board"
"$py" - calib/probe_pose.yaml "$work/room/stand/truth/world.json" <<'PY' && ok || bad "the probe's pose is not within 1 cm of its truth"
import json, re, sys
text = open(sys.argv[1]).read()
t = [float(x) for x in re.search(r"t_board_probe:.*?data:\s*\[([^\]]*)\]", text, re.S).group(1).replace("\n", " ").split(",")]
want = json.load(open(sys.argv[2]))["probe"]["t_board_probe"]
gap = sum((a - b) ** 2 for a, b in zip(t, want)) ** 0.5
print(f"probe position {t} against the truth {want}: {gap * 1000:.1f} mm")
sys.exit(gap > 0.01)
PY
run_step=$(grep -n "arlux run" "$work/steps" | cut -d: -f1)
grep -qE "[1-9][0-9]* frames" "$work/err.$run_step" && ok || bad "the AR window showed no frame: $(tail -c 400 "$work/err.$run_step")"

echo "test_readme_cameras: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
