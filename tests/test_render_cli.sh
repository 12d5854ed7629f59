#!/usr/bin/env bash
# arlux render as a user meets it: scene files refused by file, line and key; a still rendered.
# usage: test_render_cli.sh PATH/TO/arlux        (exit 77: skipped, no headless GL here)
set -u
arlux=$1
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-render-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
expect() {
  local want=$1; shift
  timeout 120 "$@" >"$work/out" 2>"$work/err"
  local got=$?
  if [ "$got" -eq "$want" ]; then ok; else bad "'$*' exited $got, not $want: $(head -c 300 "$work/err")"; fi
  if grep -q "Sanitizer\|runtime error" "$work/err"; then bad "'$*': sanitizer report"; fi
}
has() { if grep -q -- "$2" "$work/$1"; then ok; else bad "$1 of the last command lacks '$2': $(head -c 300 "$work/$1")"; fi; }

"$arlux" -q synth --out "$work/s" --frames 1 --preset room --seed 3 || bad "synth"
cam="$work/s/calib/scene.yaml"
# a 6 cm cube as OBJ (no normals: generated)
cat >"$work/cube.obj" <<'OBJ'
v 0 0 0
v 0.06 0 0
v 0.06 0.06 0
v 0 0.06 0
v 0 0 0.06
v 0.06 0 0.06
v 0.06 0.06 0.06
v 0 0.06 0.06
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
OBJ
# a sky map: a 64x32 flat Radiance file: sky 0.5 above the horizon, a sun texel of 40, black below
{
  printf '#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X 64\n'
  for ((y = 0; y < 32; y++)); do
    for ((x = 0; x < 64; x++)); do
      if ((y >= 16)); then printf '\0\0\0\0'
      elif ((y == 6 && x == 10)); then printf '\240\240\240\206'   # 0.625 x 2^6 = 40
      else printf '\200\200\200\200'; fi                          # 0.5 x 2^0
    done
  done
} >"$work/sky.hdr"
scene() { printf '%s\n' "$@" >"$work/scene.yaml"; }
render() { expect "$1" "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose look-at:0.35,-0.3,0.3:0.03,0.03,0.03 \
  --env "$work/sky.hdr" --out "$work/out_dir" --ao-samples 16; }

scene "objects:" "  - mesh: cube.obj" "    material: {diffuse: [0.6, 0.6, 0.6]}"
render 0
if grep -q "no headless OpenGL" "$work/err"; then
  [ "${CI:-}" = true ] && { echo "FAIL: CI=true and no headless GL"; exit 1; }
  echo "SKIPPED: no headless OpenGL 4.3 context on this machine"; exit 77
fi
for f in with.exr without.exr mask.exr preview.png; do [ -s "$work/out_dir/$f" ] && ok || bad "$f not written"; done
expect 0 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose look-at:0.35,-0.3,0.3:0.03,0.03,0.03 \
  --env "$work/sky.hdr" --out "$work/out_dir" --ao-samples 16 --json --background "$work/s/scene/000000.jpg"
has out '"ms_draw"'; has out '"lights"'
[ -n "$(ls "${XDG_CACHE_HOME:-$HOME/.cache}"/arlux/cube.obj-*.ao 2>/dev/null)" ] && ok || bad "no AO cache written in the user's cache"
[ ! -e "$work/cube.obj.ao" ] && ok || bad "the AO cache was written beside the mesh, into an input's folder"
expect 0 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose look-at:0.35,-0.3,0.3:0.03,0.03,0.03 \
  --env "$work/sky.hdr" --out "$work/out_dir" --ao-samples 16 --json
has out '"ao_cache_hits":	1'
# one light threshold for every command: render draws the lights `arlux lights` finds (at most 4)
data=$(cd "$(dirname "$0")/../.." && pwd)/shared/data/hdr_envmaps_blender_cc0
if [ -f "$data/courtyard.exr" ]; then
  py=/usr/bin/python3; [ -x "$py" ] || py=python3
  expect 0 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose look-at:0.35,-0.3,0.3:0.03,0.03,0.03 \
    --env "$data/courtyard.exr" --out "$work/out_cy" --ao-samples 16 --json
  drawn=$("$py" -c "import json,sys; print(len(json.load(open(sys.argv[1]))['lights']))" "$work/out")
  expect 0 "$arlux" lights "$data/courtyard.exr" --json
  found=$("$py" -c "import json,sys; print(min(4, len(json.load(open(sys.argv[1]))['lights'])))" "$work/out")
  [ "$drawn" -ge 1 ] && [ "$drawn" = "$found" ] && ok || bad "render draws $drawn lights of courtyard.exr, lights finds $found"
elif [ "${CI:-}" = true ]; then bad "$data/courtyard.exr missing under CI"
fi
# the paper's SH x AO instead of the transfer: another image (the flag reaches the renderer)
expect 0 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose look-at:0.35,-0.3,0.3:0.03,0.03,0.03 \
  --env "$work/sky.hdr" --out "$work/out_ao" --ao-samples 16 --diffuse ao
cmp -s "$work/out_dir/with.exr" "$work/out_ao/with.exr" && bad "--diffuse ao drew the same image as the transfer" || ok
expect 2 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose look-at:0.35,-0.3,0.3:0.03,0.03,0.03 \
  --env "$work/sky.hdr" --out "$work/out_ao" --diffuse sh; has err "transfer or ao"

# refusals: file, line, key
scene "objects:" "  - mesh: cube.obj" "    colour: red";                    render 1; has err "scene.yaml:3: key 'objects\[0\].colour': unknown key"
scene "objects:" "  - mesh: nothere.obj";                                  render 1; has err "objects\[0\].mesh': names no readable"
scene "objects:" "  - mesh: cube.obj" "    material: {diffuse: [0.8, 0.8, 0.8], specular: 0.5}"; render 1; has err "exceeds 1"
scene "objects:" "  - mesh: cube.obj" "    material: {exponent: -1}";       render 1; has err "material.exponent"
scene "objects:" "  - mesh: cube.obj" "    transform: {matrix: [1,0,0,0, 0,2,0,0, 0,0,1,0, 0,0,0,1]}"; render 1; has err "not a rotation times a uniform scale"
scene "objects:" "  - mesh: cube.obj" "    transform: {scale: abc}";        render 1; has err "transform.scale"
scene "objects: []";                                                       render 1; has err "at least one virtual object"
scene "table: {extent: [1, 0, 0, 1]}" "objects:" "  - mesh: cube.obj";      render 1; has err "table.extent"
scene "objects:" "  - mesh: cube.obj" "effects: {shadows: soft}";          render 1; has err "effects.shadows"
scene "objects:" "  - mesh: cube.obj" "    spin: {deg_per_s: 0}";         render 1; has err "spin.deg_per_s': must not be 0"
scene "objects:" "  - mesh: cube.obj" "    spin: {deg_per_s: 30, axis: [0, 0, 0]}"; render 1; has err "spin.axis': must be a direction"
expect 2 "$arlux" render --scene "$work/scene.yaml";                         has err "are needed"
scene "objects:" "  - mesh: cube.obj"
expect 1 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose "1 2 3" --env "$work/sky.hdr" --out "$work/o2"; has err "not a rigid"
expect 1 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose "$work/missing.txt" --env "$work/sky.hdr" --out "$work/o2"; has err "no such file"
# environment maps by their shape: a 64x48 photo is no lat-long map; a square is an angular map or a
# mirror ball, and only the user can say which
flat() { { printf '#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n' "$2" "$1"; for ((i = 0; i < $1 * $2; i++)); do printf '\200\200\200\200'; done; } >"$3"; }
flat 64 48 "$work/photo.hdr"; flat 48 48 "$work/square.hdr"
pose=look-at:0.35,-0.3,0.3:0.03,0.03,0.03
expect 1 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose $pose --env "$work/photo.hdr" --out "$work/o3"
has err "photo.hdr"; has err "64x48 image is not an environment map"
expect 1 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose $pose --env "$work/square.hdr" --out "$work/o3"
has err "angular map or a mirror ball: say which"
expect 0 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose $pose --env "$work/square.hdr" --env-format mirror-ball \
  --env-rotate 30 --env-scale 2 --out "$work/o3" --ao-samples 4
expect 2 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose $pose --env "$work/square.hdr" --env-format cube --out "$work/o3"
has err "--env-format"
expect 1 "$arlux" render --scene "$work/scene.yaml" --calib "$cam" --pose "2,0,0,0, 0,1,0,0, 0,0,1,0.5" --env "$work/sky.hdr" --out "$work/o2"; has err "orthonormal"
printf 'v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\n' >"$work/flat.obj"
scene "objects:" "  - mesh: flat.obj"; render 1; has err "no usable"

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ] && [ "$passed" -gt 0 ]
