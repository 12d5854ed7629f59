#!/usr/bin/env bash
# `arlux bench report --quick`: every benchmark in its quick mode, each with all its rows (none silently
# dropped) and every number finite; the report's tables parse and hold those rows, its plots exist as
# PNG images; and what the benchmarks must show: the paper's Table 1 target (AO under 5 % at 25
# Hammersley samples), PCSS nearer the physical soft shadow than a hard shadow, every replay case at a
# positive rate, the material GA nearer the truth than the paper's.
# usage: test_bench_quick.sh PATH/TO/arlux DATA_DIR      (exit 77: skipped, no data or no GL)
set -u
arlux=$(realpath "$1") data=$2
[ -d "$data/meshes_stanford" ] || { [ "${CI:-}" = true ] && { echo "FAIL: CI=true and $data is absent"; exit 1; }; echo "SKIPPED: $data is absent"; exit 77; }
work=$(mktemp -d "${TMPDIR:-/tmp}/arlux-bench-XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
py=/usr/bin/python3
[ -x "$py" ] || py=python3

if ! timeout 800 "$arlux" bench report --quick --out "$work/r" --data "$data" 2>"$work/report.err"; then
  if grep -q "OpenGL\|EGL" "$work"/r/*.log 2>/dev/null && [ "${CI:-}" != true ]; then echo "SKIPPED: no GL"; exit 77; fi
  bad "bench report --quick failed: $(tail -c 600 "$work/report.err")"
fi
# rows and tables: the quick modes' row counts, the report's tables row for row, the plots as PNG
"$py" - "$work/r" <<'PY' && ok || bad "the report's checks (above)"
import json, math, os, re, sys
d = sys.argv[1]
want = {"sh": 55, "lights": 11, "track": 16, "hdr": 16, "calib": 6, "ao": 17, "shadows": 5, "render": 2,
        "replay": 5, "material": 12, "cycles": 11}
bad = 0
def fail(msg):
    global bad
    bad += 1
    print("FAIL:", msg)
def finite(v):
    if isinstance(v, float): return math.isfinite(v)
    if isinstance(v, dict): return all(finite(x) for x in v.values())
    if isinstance(v, list): return all(finite(x) for x in v)
    return True
# the README's JSON rule: a unit suffix on every key, or a unitless kind (a count, a fraction, a ratio,
# a name); numbers to at most 10 significant digits
UNITS = ("_px", "_m", "_mm", "_deg", "_sr", "_s", "_ms", "_us", "_ns", "_per_s")
UNITLESS = {"error", "max_error", "peer_error", "energy_error", "error_deringed", "max_error_deringed",
            "error_lights_sh", "max_error_lights_sh", "error_diffuse", "error_diffuse_p90", "error_specular",
            "error_specular_p90", "error_exponent", "error_exponent_p90", "object_p90", "object_bias",
            "shadow_ratio_mae", "shadow_ratio_bias", "reference_darkening", "reference_noise", "noise", "recall", "threshold",
            "samples", "reference_samples", "vertices", "triangles", "views", "order", "exposures", "stops",
            "population", "budget", "evaluations", "trials", "frames", "fps", "tags", "posed", "found", "lights",
            "decimate", "directions", "steps", "msaa", "exponent", "clipped", "materials", "maps", "rows", "speedup",
            "simd_gain", "time_vs_default", "face", "gb_per_s", "motion_blur"}
def keys_with_numbers(v, out):
    if isinstance(v, dict):
        for k, x in v.items():
            if isinstance(x, (int, float)) and not isinstance(x, bool): out.add(k)
            keys_with_numbers(x, out)
    elif isinstance(v, list):
        for x in v: keys_with_numbers(x, out)
    return out
md = open(os.path.join(d, "report.md")).read()
table_rows = {}
for block in re.split(r"\n### ", md)[1:]:
    title = block.split("\n", 1)[0]
    lines = [line for line in block.split("\n") if line.startswith("|")]
    if len(lines) < 2 or not lines[1].startswith("|---"): fail(f"report.md: table '{title}' has no header")
    table_rows[title] = len(lines) - 2
for name, n in want.items():
    try:
        doc = json.load(open(os.path.join(d, name + ".json")), parse_constant=lambda c: float(c))
    except Exception as e:
        fail(f"{name}.json: {e}"); continue
    rows = doc.get("rows", [])
    if len(rows) != n: fail(f"bench {name}: {len(rows)} rows, not {n}")
    if not finite(rows): fail(f"bench {name}: a number that is not finite")
    for k in sorted(keys_with_numbers(rows, set())):
        if not k.endswith(UNITS) and k not in UNITLESS and "_" + k not in UNITS: fail(f"bench {name}: key '{k}' has no unit suffix")
    text = open(os.path.join(d, name + ".json")).read()
    long = [t for t in re.findall(r"\d+\.\d+", text) if len(t.replace(".", "").lstrip("0")) > 10]
    if long: fail(f"bench {name}: numbers printed with more than 10 significant digits: {long[:3]}")
    in_md = sum(v for k, v in table_rows.items() if k == name or k.startswith(name + " — "))
    if in_md != len(rows): fail(f"report.md holds {in_md} rows of {name}, its JSON {len(rows)}")
for png in re.findall(r"\]\((plots/[^)]+\.png)\)", md):
    with open(os.path.join(d, png), "rb") as f:
        if f.read(8) != b"\x89PNG\r\n\x1a\n": fail(f"{png} is not a PNG")
if len(re.findall(r"\]\((plots/[^)]+\.png)\)", md)) < 10: fail("fewer than 10 plots in report.md")
html = open(os.path.join(d, "report.html")).read()
if html.count("<img ") != len(re.findall(r"\]\((plots/[^)]+\.png)\)", md)): fail("report.html and report.md differ in plots")
sys.exit(1 if bad else 0)
PY
r="$work/r"
# Table 1: Hammersley at 25 samples, the deviation from the converged bake under 5 %
err=$(tr -d '\n\t ' <"$r/ao.json" | grep -o '{[^{}]*"sampling":"hammersley","samples":25,"error":[0-9.e-]*' | sed 's/.*"error"://')
[ -n "$err" ] && awk -v e="$err" 'BEGIN { exit !(e < 0.05) }' && ok || bad "AO at 25 Hammersley samples: error '$err', not under 0.05"
# PCSS against the physical soft shadow beats the hard shadow
hard=$(tr -d '\n\t ' <"$r/shadows.json" | grep -o '"filter":"hard","error":[0-9.e-]*' | sed 's/.*"error"://')
pcss=$(tr -d '\n\t ' <"$r/shadows.json" | grep -o '"filter":"pcss","error":[0-9.e-]*' | sed 's/.*"error"://')
awk -v h="$hard" -v p="$pcss" 'BEGIN { exit !(p < h) }' && ok || bad "PCSS error $pcss is not below hard's $hard"
# the replay: five cases, none at 0 fps
grep -q '"fps":[[:space:]]*0[,}]' "$r/replay.json" && bad "bench replay: a case at 0 fps" || ok
# the material: ours nearer the truth than the paper's GA, noise-free
ours=$(tr -d '\n\t ' <"$r/material.json" | grep -o '"table":"paper","method":"ours",[^{}]*"noise":0,[^{}]*"error":[0-9.e-]*' | sed 's/.*"error"://')
paper=$(tr -d '\n\t ' <"$r/material.json" | grep -o '"table":"paper","method":"paper-ga",[^{}]*"noise":0,[^{}]*"error":[0-9.e-]*' | sed 's/.*"error"://')
[ -n "$ours" ] && [ -n "$paper" ] && awk -v o="$ours" -v p="$paper" 'BEGIN { exit !(o < 0.05 && o < p) }' && ok || bad "material: ours $ours, the paper's GA $paper"
# without --data, from another working directory: the data is found beside the source tree
(cd / && timeout 300 "$arlux" bench ao --quick --json) >"$work/ao_cwd.json" 2>"$work/ao_cwd.err"
[ "$(grep -c '"ms":' "$work/ao_cwd.json")" -eq 17 ] && ok || bad "bench ao from / without --data: $(head -c 300 "$work/ao_cwd.err")"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ] && [ "$passed" -gt 0 ]
