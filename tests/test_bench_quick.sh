#!/usr/bin/env bash
# The rendering, material and replay benchmarks in their quick mode: every row there, every number finite, and the
# paper's Table 1 target held (AO under 5 % at 25 Hammersley samples).
# usage: test_bench_quick.sh PATH/TO/arlux DATA_DIR      (exit 77: skipped, no data or no GL)
set -u
arlux=$(realpath "$1") data=$2
[ -d "$data/meshes_stanford" ] || { [ "${CI:-}" = true ] && { echo "FAIL: CI=true and $data is absent"; exit 1; }; echo "SKIPPED: $data is absent"; exit 77; }
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-bench-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
# rows NAME WANT: the bench ran, printed WANT rows, none with a NaN or an Inf
rows() {
  local name=$1 want=$2
  if ! timeout 300 "$arlux" bench "$name" --quick --json --data "$data" >"$work/$name.json" 2>"$work/$name.err"; then
    if grep -q "OpenGL\|EGL" "$work/$name.err" && [ "${CI:-}" != true ]; then echo "SKIPPED: bench $name: no GL"; exit 77; fi
    bad "bench $name failed: $(head -c 300 "$work/$name.err")"; return
  fi
  local n; n=$(grep -c '"ms":' "$work/$name.json")
  [ "$n" -eq "$want" ] && ok || bad "bench $name: $n rows, not $want"
  grep -qi 'nan\|inf' "$work/$name.json" && bad "bench $name: a non-finite number" || ok
}
rows ao 15
rows shadows 5
rows render 2
rows material 12   # the paper's table (3 methods x 2 noise levels) and the peers' (6)
# the replay of the bundled session: its five cases, each at a positive, finite rate
if timeout 300 "$arlux" bench replay --quick --json >"$work/replay.json" 2>"$work/replay.err"; then
  [ "$(grep -c '"fps":' "$work/replay.json")" -eq 5 ] && ok || bad "bench replay: $(grep -c '"fps":' "$work/replay.json") rows, not 5"
  grep -qi 'nan\|inf' "$work/replay.json" && bad "bench replay: a non-finite number" || ok
  grep -q '"fps":[[:space:]]*0[,}]' "$work/replay.json" && bad "bench replay: a case at 0 fps" || ok
else
  bad "bench replay failed: $(head -c 300 "$work/replay.err")"
fi
# without --data, from another working directory: the data is found beside the source tree
(cd / && timeout 300 "$arlux" bench ao --quick --json) >"$work/ao_cwd.json" 2>"$work/ao_cwd.err"
[ "$(grep -c '"ms":' "$work/ao_cwd.json")" -eq 15 ] && ok || bad "bench ao from / without --data: $(head -c 300 "$work/ao_cwd.err")"
# Table 1: Hammersley at 25 samples, the deviation from the converged bake under 5 %
err=$(tr -d '\n\t ' <"$work/ao.json" | grep -o '{[^{}]*"sampling":"hammersley","samples":25,"error":[0-9.e-]*' | sed 's/.*"error"://')
[ -n "$err" ] && awk -v e="$err" 'BEGIN { exit !(e < 0.05) }' && ok || bad "AO at 25 Hammersley samples: error '$err', not under 0.05"
# PCSS against the physical soft shadow beats the hard shadow
hard=$(tr -d '\n\t ' <"$work/shadows.json" | grep -o '"filter":"hard","error":[0-9.e-]*' | sed 's/.*"error"://')
pcss=$(tr -d '\n\t ' <"$work/shadows.json" | grep -o '"filter":"pcss","error":[0-9.e-]*' | sed 's/.*"error"://')
awk -v h="$hard" -v p="$pcss" 'BEGIN { exit !(p < h) }' && ok || bad "PCSS error $pcss is not below hard's $hard"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ] && [ "$passed" -gt 0 ]
