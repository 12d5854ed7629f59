#!/usr/bin/env bash
# arlux developer entry point. Two commands do all the set-up on a fresh Debian 12 machine:
#   ./dev.sh demo   install what is missing, build, check and track the bundled recording, and render a
#                   virtual object into one of its frames (build/demo/preview.png)
#   ./dev.sh test   install what is missing, build release and ASan+UBSan, run the whole suite in both
# Other commands: ./dev.sh build [release|debug|asan], ./dev.sh install, ./dev.sh help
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
    say "rendering the session's scene file (a virtual vase) into frame 45, lit by the room after the lamp went on"
    "$arlux" render --scene "$DEMO_SESSION/scene.yaml" --calib "$DEMO_SESSION/calib/scene.yaml" \
      --pose "board:$DEMO_SESSION/board.yaml" --background "$DEMO_SESSION/scene/000045.jpg" \
      --env "$DEMO_SESSION/truth/environment_1.exr" --out build/demo
    say "look at build/demo/preview.png (linear passes: build/demo/with.exr, without.exr, mask.exr)"
    ;;
  test)
    install_packages; build release; build asan
    status=0
    run_tests release || status=1
    run_tests asan || status=1
    exit $status
    ;;
  help|-h|--help) sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//' ;;
  *) say "unknown command '$cmd' (try: ./dev.sh demo, ./dev.sh test)"; exit 2 ;;
esac
