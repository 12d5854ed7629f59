#!/usr/bin/env bash
# arlux developer entry point. Two commands do all the set-up on a fresh Debian 12 machine:
#   ./dev.sh demo   install what is missing, build, check and track the bundled recording, and replay it
#                   with a virtual object into an AR video (build/demo/ar.mp4, contact_sheet.png)
#   ./dev.sh test   install what is missing, build release and ASan+UBSan, run the whole suite in both
#                   and fuzz every parser for ARLUX_FUZZ_SECONDS (15) s each; CI=true: a test that would
#                   skip (no ../shared/data, no display, no GL) fails instead
# Other commands:
#   ./dev.sh build [release|debug|asan|fuzz]  configure (CMake preset) and build into build/PRESET
#   ./dev.sh fuzz [SECONDS]   the libFuzzer targets for SECONDS (300) each; ARLUX_FUZZERS="mesh scene"
#                             picks targets, ARLUX_FUZZ_SEED fixes the run; new findings: build/fuzz/findings
#   ./dev.sh install          the Debian packages of packages.txt that are missing (apt-get, sudo if needed)
#   ./dev.sh help             this text
# ARLUX_SHARED_DATA: the real third-party data (default ../shared/data) the tests and fuzzers read.
set -euo pipefail
cd "$(dirname "$0")"
JOBS=$(nproc 2>/dev/null || echo 2)
DEMO_SESSION=recordings/room-orbit

say() { printf 'dev.sh: %s\n' "$*" >&2; }

# Packages named in packages.txt that dpkg does not report as installed.
missing_packages() {
  local pkg
  while read -r pkg; do
    pkg=${pkg%%#*}; pkg=${pkg//[[:space:]]/}
    [ -n "$pkg" ] || continue
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || printf '%s\n' "$pkg"
  done < packages.txt
}

install_packages() {
  local missing sudo=""
  missing=$(missing_packages)
  [ -n "$missing" ] || return 0
  [ "$(id -u)" -eq 0 ] || sudo=sudo
  say "installing: $(echo $missing)"
  $sudo apt-get update -qq
  # shellcheck disable=SC2086
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $missing
}

build() {
  local preset=$1
  if [ ! -f "build/$preset/CMakeCache.txt" ]; then
    cmake --preset "$preset" >/dev/null
  fi
  cmake --build --preset "$preset" -j "$JOBS" -- --no-print-directory -s
}

run_tests() {
  local preset=$1
  say "running the suite ($preset build)"
  ctest --preset "$preset" -j "$JOBS"
}

# >>fuzzing: one libFuzzer target per parser (fuzz/), seeded from the bundled session, the shared
# data, fuzz/seeds and every earlier finding (fuzz/findings); new findings land in build/fuzz/findings.
FUZZERS=${ARLUX_FUZZERS:-"manifest index events camera board exr radiance frame response scene mesh"}
SHARED_DATA=${ARLUX_SHARED_DATA:-../shared/data}

# The seed files of one target (those that exist).
fuzz_seeds() {
  local s=recordings/room-orbit
  case $1 in
    manifest) ls $s/session.json ;;
    index) ls $s/scene/frames.csv $s/probe/frames.csv ;;
    events) ls $s/events.csv ;;
    camera) ls $s/calib/*.yaml $s/truth/*_camera.yaml "$SHARED_DATA"/fisheye_calib_opencv_JY/left.xml ;;
    board) ls $s/board.yaml ;;
    exr) ls $s/truth/environment_*.exr "$SHARED_DATA"/hdr_envmaps_blender_cc0/studio.exr ;;
    radiance) ls "$SHARED_DATA"/hdr_envmaps_probulator/grace.hdr ;;
    frame) ls $s/scene/000000.jpg ;;
    response) ls $s/truth/response_*.csv ;;
    scene) ls $s/scene.yaml ;;
    mesh) ls recordings/meshes/vase.obj ;;
  esac 2>/dev/null || true   # a missing seed (no shared data) is not an error
  ls -d fuzz/seeds/"$1"/* 2>/dev/null || true
}

# Runs every target for $1 seconds; a crash, leak, hang or sanitizer report fails (and is kept).
run_fuzzers() {
  local secs=$1 status=0 f corpus log extra
  for f in $FUZZERS; do
    corpus=build/fuzz/corpus/$f log=build/fuzz/$f.log extra=
    # assimp (not ours) leaks inside itself on some malformed meshes that it then refuses; our side of
    # mesh loading is leak-checked by test_render under ASan
    [ "$f" = mesh ] && extra=-detect_leaks=0
    mkdir -p "$corpus" "fuzz/findings/$f" build/fuzz/findings
    fuzz_seeds "$f" | while read -r seed; do cp "$seed" "$corpus/seed-$(basename "$seed")"; done
    if build/fuzz/fuzz/fuzz_$f -max_total_time="$secs" -timeout=10 -seed="${ARLUX_FUZZ_SEED:-0}" -rss_limit_mb=2048 -max_len=262144 $extra \
        -artifact_prefix="build/fuzz/findings/$f-" "$corpus" "fuzz/findings/$f" >"$log" 2>&1; then
      say "fuzz $f: $(grep -o 'Done [0-9]* runs in [0-9]* second(s)' "$log" | tail -1), $(grep -o 'cov: [0-9]*' "$log" | tail -1) edges, no finding"
    else
      status=1
      say "fuzz $f: FINDING: $(grep -m1 -E 'ERROR|SUMMARY|timeout|crash' "$log"); input kept in build/fuzz/findings/ (log: $log)"
    fi
  done
  return $status
}

cmd=${1:-help}
case "$cmd" in
  install) install_packages ;;
  build) install_packages; build "${2:-release}" ;;
  demo)
    install_packages; build release
    arlux=build/release/app/arlux
    "$arlux" check "$DEMO_SESSION"
    "$arlux" info "$DEMO_SESSION"
    say "tracking the board in the scene stream (first and last frames)"
    "$arlux" track "$DEMO_SESSION" | sed -n '1,3p;$p'
    rm -rf build/demo && mkdir -p build/demo
    say "estimating the real table's material from the session (the synthesiser's truth, which the scene file"
    say "  states: rho_d 0.42 0.30 0.20, rho_s 0.06, n 30)"
    "$arlux" calib material "$DEMO_SESSION" --out build/demo/table_material.yaml
    say "replaying the session with its scene file (a virtual vase on the table beside the real box) and the"
    say "  estimated table material: the AR video"
    "$arlux" replay "$DEMO_SESSION" --table-material build/demo/table_material.yaml --out build/demo/frames \
      --video build/demo/ar.mp4 --trace build/demo/trace.jsonl --contact-sheet build/demo/contact_sheet.png
    say "look at build/demo/ar.mp4 (the video, 120 frames at 30 fps) and build/demo/contact_sheet.png (four frames:"
    say "  the camera's original left, the composite right): the vase stands on the table beside the board, lit by"
    say "  the room as the probe saw it (a lamp goes on at 1 s; its light reaches the vase with the next fused"
    say "  bracket), shadowing the table, and hidden behind the real box where the box is in front; the first"
    say "  21 frames pass through unchanged (no probe bracket fused yet). Per-frame decisions: build/demo/trace.jsonl"
    say "the same pipeline live, in a window, on cameras (or on this recording through the tests' fake cameras):"
    say "  README, 'From the cameras to the AR window'"
    ;;
  test)
    install_packages; build release; build asan; build fuzz
    status=0
    run_tests release || status=1
    run_tests asan || status=1
    say "fuzzing every parser for ${ARLUX_FUZZ_SECONDS:-15} s (./dev.sh fuzz for longer)"
    ARLUX_FUZZ_SEED=${ARLUX_FUZZ_SEED:-1} run_fuzzers "${ARLUX_FUZZ_SECONDS:-15}" || status=1  # one seed: repeatable
    exit $status
    ;;
  fuzz)
    install_packages; build fuzz
    run_fuzzers "${2:-300}"
    ;;
  help|-h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//' ;;
  *) say "unknown command '$cmd' (try: ./dev.sh demo, ./dev.sh test)"; exit 2 ;;
esac
