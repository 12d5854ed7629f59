#!/usr/bin/env bash
# arlux calib material as a user meets it: usage errors (exit 2); on a synthetic session whose camera
# sweeps the room lamp's highlight over the table, the table's material recovered within 5 % for
# rho_d and rho_s and 10 % for n of the synthesiser's truth/world.json; under an even light (no
# highlight can show), rho_s and n declared not determined and the diffuse-only fit written; the file
# read back by a scene file's table.material_file. Footage: the frames of a session lit by a map no
# other test fits a material under, imported as a user's photos (no exposure, no probe), fitted with
# that map as --env and the exposure from the paper: rho_d within 5 % of the truth; without --env it
# is refused with the cure named.
# usage: test_calib_material_cli.sh PATH/TO/arlux        (exit 77: skipped, no headless GL here)
set -u
arlux=$1
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-material-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
expect() {
  local want=$1; shift
  timeout 400 "$@" >"$work/out" 2>"$work/err"
  local got=$?
  if [ "$got" -eq "$want" ]; then ok; else bad "'$*' exited $got, not $want: $(head -c 600 "$work/err")"; fi
  if grep -q "Sanitizer\|runtime error" "$work/err"; then bad "'$*': sanitizer report"; fi
}
has() { if grep -q -- "$2" "$work/$1"; then ok; else bad "$1 of the last command lacks '$2': $(head -c 400 "$work/$1")"; fi; }
# The n-th number of the first line of FILE that matches KEY.
num() { grep -m1 -- "$2" "$1" | sed 's/^[^:]*://' | tr -c '0-9.e+-' ' ' | awk -v k="$3" '{print $k}'; }
# within A B TOLERANCE: |A - B| <= TOLERANCE * |B|
within() { awk -v a="$1" -v b="$2" -v t="$3" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t * (b < 0 ? -b : b)) }'; }

# usage errors: exit 2, before anything is read
expect 2 "$arlux" calib material; has err "SESSION"
expect 2 "$arlux" calib material "$work"; has err "--out"
expect 2 "$arlux" calib material "$work" --out "$work/m.yaml" --stride 0; has err "stride"
expect 2 "$arlux" calib material "$work" --out "$work/m.yaml" --bogus; has err "unknown option"
expect 1 "$arlux" calib material "$work/none" --out "$work/m.yaml"
[ -e "$work/m.yaml" ] && bad "a failed run wrote its --out file" || ok

# The highlight swept over the table (PNG frames: the probe's lamp undamaged by JPEG, so that what is
# measured is the estimate, not the capture)
expect 0 "$arlux" synth --out "$work/highlight" --preset highlight --frames 40 --lossless --scene-size 320x240
if ! "$arlux" calib material "$work/highlight" --out "$work/gl.yaml" --frames 0:0 -q >/dev/null 2>"$work/gl"; then
  if grep -q "no headless OpenGL" "$work/gl"; then
    [ "${CI:-}" = true ] && { echo "FAIL: no headless GL under CI"; exit 1; }
    echo "SKIP: no headless GL: $(cat "$work/gl")"; exit 77
  fi
fi
expect 0 "$arlux" calib material "$work/highlight" --out "$work/highlight.yaml" --stride 4 --json --preview "$work/fit.png"
py=/usr/bin/python3; [ -x "$py" ] || py=python3
"$py" -c "import sys, matplotlib.image as m; a = m.imread(sys.argv[1]); sys.exit(a.shape[:2] != (512, 512))" "$work/fit.png" && ok || bad "the fit's picture is not a 512 x 512 PNG"
has err "hold a highlight"
grep -q '"specular_identifiable":[[:space:]]*true' "$work/out" && ok || bad "the JSON does not say rho_s and n are determined"
truth="$work/highlight/truth/world.json"
t_rd=$(grep -A3 '"tabletop"' "$truth" | tr -d '\n' | sed 's/.*"rho_d":[^[]*\[\([^]]*\)\].*/\1/' | tr ',' ' ')
t_rs=$(tr -d '\n\t ' <"$truth" | sed 's/.*"rho_s":\([0-9.e+-]*\).*/\1/')
t_n=$(tr -d '\n\t ' <"$truth" | sed 's/.*"tabletop":{[^}]*"n":\([0-9.e+-]*\).*/\1/')
m="$work/highlight.yaml"
for k in 1 2 3; do
  got=$(num "$m" "  diffuse:" "$k") want=$(echo "$t_rd" | awk -v k="$k" '{print $k}')
  within "$got" "$want" 0.05 && ok || bad "rho_d[$k] $got is not within 5 % of the truth $want"
done
got=$(num "$m" "  specular:" 1); within "$got" "$t_rs" 0.05 && ok || bad "rho_s $got is not within 5 % of the truth $t_rs"
got=$(num "$m" "  exponent:" 1); within "$got" "$t_n" 0.10 && ok || bad "n $got is not within 10 % of the truth $t_n"
grep -q "^specular_identifiable: true" "$m" && ok || bad "the file does not say rho_s and n are determined"
expect 2 "$arlux" calib material "$work/highlight" --out "$work/m.yaml" --preview "$work/fit.jpg"

# A scene file takes the estimate for its table
cp "$m" "$work/highlight/table_material.yaml"
mkdir -p "$work/meshes"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0.05 0 0\n0 0.05 0.05\n3 0 1 2\n' >"$work/meshes/tri.ply"
printf 'objects:\n  - {mesh: ../meshes/tri.ply}\ntable:\n  material_file: table_material.yaml\n' >"$work/highlight/scene.yaml"
expect 0 "$arlux" replay "$work/highlight" --frames 30:30
printf 'objects:\n  - {mesh: ../meshes/tri.ply}\ntable:\n  material_file: table_material.yaml\n  material: {diffuse: [0.5, 0.5, 0.5]}\n' >"$work/highlight/scene.yaml"
expect 1 "$arlux" replay "$work/highlight" --frames 30:30; has err "not both"
printf 'material: {diffuse: [0.9, 0.5, 0.5], specular: 0.2}\n' >"$work/highlight/table_material.yaml"
printf 'objects:\n  - {mesh: ../meshes/tri.ply}\ntable:\n  material_file: table_material.yaml\n' >"$work/highlight/scene.yaml"
expect 1 "$arlux" replay "$work/highlight" --frames 30:30; has err "exceeds 1"

# An even light: the lobe adds a constant, which rho_d takes; rho_s and n are not determined
expect 0 "$arlux" synth --out "$work/uniform" --preset uniform --frames 30 --scene-size 320x240
expect 0 "$arlux" calib material "$work/uniform" --out "$work/uniform.yaml" --stride 4
has err "not determined"
grep -q "^specular_identifiable: false" "$work/uniform.yaml" && ok || bad "under an even light the file says rho_s and n are determined"
got=$(num "$work/uniform.yaml" "  specular:" 1); [ "$got" = "0.000000" ] && ok || bad "the file holds rho_s $got, not the diffuse-only fit"

# Footage: photos with no exposure and no probe, lit by --env MAP (the one the synthesiser lit with)
data=$(cd "$(dirname "$0")/../.." && pwd)/shared/data
map=$data/hdr_envmaps_blender_cc0/interior.exr
if [ -f "$map" ]; then
  expect 0 "$arlux" synth --out "$work/lit" --preset orbit --seed 7 --frames 40 --lossless --scene-size 320x240 --env "$map"
  expect 0 "$arlux" import "$work/lit/scene" --out "$work/footage" --calib "$work/lit/calib/scene.yaml" --board "$work/lit/board.yaml" \
    --response "$work/lit/truth/response_scene.csv" # as `arlux calib response` would have made it
  expect 1 "$arlux" calib material "$work/footage" --out "$work/f.yaml"; has err "no probe stream"; has err "--env MAP"
  expect 0 "$arlux" calib material "$work/footage" --out "$work/f.yaml" --stride 4 --env "$work/lit/truth/environment_0.exr"
  for k in 1 2 3; do
    got=$(num "$work/f.yaml" "  diffuse:" "$k") want=$(echo "$t_rd" | awk -v k="$k" '{print $k}')
    within "$got" "$want" 0.05 && ok || bad "footage: rho_d[$k] $got is not within 5 % of the truth $want"
  done
  expect 2 "$arlux" calib material "$work/footage" --out "$work/f.yaml" --env "$map" --paper-albedo 2; has err "paper-albedo"
  expect 1 "$arlux" calib material "$work/footage" --out "$work/f.yaml" --env "$work/nomap.exr"; has err "nomap.exr"
else
  [ "${CI:-}" = true ] && { echo "FAIL: $map missing under CI"; exit 1; }
  echo "SKIP: footage part: $map missing"
fi

echo "test_calib_material_cli: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
