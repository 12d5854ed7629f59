#!/usr/bin/env python3
"""The accuracy-versus-time report of `arlux bench report`: reads DIR/NAME.json (one per benchmark, as
`arlux bench NAME --json` prints it), writes DIR/report.md (every table), DIR/plots/*.png (error
against time per table, the default marked, peers beside ours) and DIR/report.html (the plots and
the tables). Plots are drawn by matplotlib (Debian's python3-matplotlib).

usage: report.py DIR NAME...
Exit 1 when a benchmark's file is missing, is not its JSON or has no rows."""
import html
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# How each table is drawn: the key whose values make separate lines (series; a tuple: several keys), the
# knob along each line (its values written beside the points), the settings arlux uses by default (the
# points marked), and whether the points of a series are joined. Tables not named here: a series key
# and a knob are guessed (the first text and the first number that are not results).
SPECS = {
    ("sh", "order-resolution"): dict(series="order", knob="resolution_px", default={"order": 2, "resolution_px": 512}),
    ("sh", "probe-512-order-2"): dict(knob="cell_px", default={"cell_px": 8}),
    ("lights", None): dict(series="source", knob="threshold", default={"threshold": 20}),
    ("track", "decimation"): dict(series="width_px", knob="decimate", default={"decimate": 2, "width_px": 640}),
    ("track", "window"): dict(series="width_px", knob="decimate", default={"decimate": 2, "width_px": 640}),
    ("track", "jitter"): dict(knob="distance_m"),
    ("hdr", None): dict(knob="exposures", line=False),
    ("hdr", "exposures-spacing"): dict(series="stops", knob="exposures", default={"exposures": 3, "stops": 2}),
    ("calib", "response"): dict(knob="samples", default={"samples": 150}),
    ("calib", "response-robertson"): dict(knob="steps", default={"steps": 30}),
    ("calib", "intrinsics"): dict(knob="views"),
    ("ao", None): dict(series=("mesh", "sampling"), knob="samples", default={"sampling": "hammersley", "samples": 64}),
    ("ao", "dynamic"): dict(series="mesh", knob="directions", default={"directions": 128}),
    ("shadows", None): dict(knob="filter", default={"filter": "pcf3"}, line=False),
    ("material", "paper"): dict(series="method", knob="noise", default={"method": "ours"}),
    ("material", "peers"): dict(knob="method", default={"method": "ours"}, line=False),
    ("material", "population"): dict(knob="population", default={"population": 100}),
    ("material", "samples"): dict(knob="samples", default={"samples": 1000}),
    ("material", "budget"): dict(series="method", knob="budget", default={"method": "ours", "budget": 20000}),
    ("cycles", None): dict(knob="variant", line=False, default={"variant": "default (as arlux render)"}),
}
# Keys that are results, not knobs: never the label of a series.
RESULTS = {"error", "ms", "peer_error", "peer_ms", "speedup", "simd_gain", "gb_per_s", "portable_ms", "fps",
           "time_vs_default", "reference_ms", "reference_darkening", "max_error", "energy_error", "found",
           "evaluations", "error_deringed", "max_error_deringed", "error_lights_sh", "max_error_lights_sh",
           "sh_ms", "lights_ms", "frames", "triangles", "vertices", "clipped", "map_px", "error_deg", "error_mm",
           "rotation_error_deg", "jitter_raw_mm", "jitter_raw_deg", "jitter_filtered_mm", "jitter_filtered_deg",
           "corner_error_px", "height_px"}


def load(path):
    with open(path) as f:
        doc = json.load(f)
    if not isinstance(doc, dict) or not isinstance(doc.get("rows"), list):
        raise ValueError("not a benchmark's JSON (no rows)")
    if not doc["rows"]:
        raise ValueError("no rows")
    return doc


def tables_of(rows):
    """Rows grouped by their "table" key (None where there is none), in the order first seen."""
    groups = {}
    for r in rows:
        groups.setdefault(r.get("table"), []).append(r)
    return groups


def columns_of(rows):
    cols = []
    for r in rows:
        for k in r:
            if k != "table" and k not in cols:
                cols.append(k)
    return cols


def cell(v):
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.4g}"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return "" if v is None else str(v)


def markdown_table(rows):
    cols = columns_of(rows)
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        out.append("| " + " | ".join(cell(r.get(c)) for c in cols) + " |")
    return "\n".join(out)


def guess(rows):
    """A series key and a knob for a table SPECS does not name."""
    series = knob = None
    for k in columns_of(rows):
        if k in RESULTS:
            continue
        vals = [r.get(k) for r in rows if k in r]
        if knob is None and vals and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals) and len(set(vals)) > 1:
            knob = k
        elif series is None and vals and all(isinstance(v, str) for v in vals) and 1 < len(set(vals)) < len(rows):
            series = k
    return dict(series=series, knob=knob)


def series_name(r, key):
    if key is None:
        return ""
    keys = key if isinstance(key, tuple) else (key,)
    return " / ".join(f"{k} {cell(r.get(k))}" if isinstance(r.get(k), (int, float)) else cell(r.get(k)) for k in keys)


def stage_bars(bench, rows, path):
    """Rows without an error but with per-stage times (the replay's cases): stacked bars of ms per stage."""
    stages = [k for k in columns_of(rows) if k.endswith("_p50_ms")]
    if not stages:
        return False
    label = next((k for k in columns_of(rows) if all(isinstance(r.get(k), str) for r in rows)), None)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=100)
    bottom = [0.0] * len(rows)
    for st in stages:
        vals = [float(r.get(st) or 0) for r in rows]
        ax.bar(range(len(rows)), vals, bottom=bottom, label=st.replace("_p50_ms", ""))
        bottom = [b + v for b, v in zip(bottom, vals)]
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels([cell(r.get(label)) if label else str(i) for i, r in enumerate(rows)], rotation=20, fontsize=7,
                       ha="right")
    ax.set_ylabel("ms per frame (median of each stage)")
    ax.set_title(f"{bench}: time per stage")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def error_key(rows):
    """The table's error: "error" (a fraction) or the first "error_<unit>" key (error_deg, error_mm)."""
    for k in columns_of(rows):
        if k == "error" or (k.startswith("error_") and all(isinstance(r.get(k), (int, float)) for r in rows if k in r)):
            return k
    return "error"


def plot(bench, table, rows, path):
    """error against ms, a line per series, the default marked; peers (peer_error/peer_ms) as their own
    series. False when the table has nothing to plot."""
    ek = error_key(rows)
    pts = [r for r in rows if isinstance(r.get(ek), (int, float)) and isinstance(r.get("ms"), (int, float))]
    if len(pts) < 2:
        return stage_bars(bench, rows, path) if not pts else False
    spec = SPECS.get((bench, table)) or guess(pts)
    knob, default, line = spec.get("knob"), spec.get("default"), spec.get("line", True)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=100)
    groups = {}
    for r in pts:
        groups.setdefault(series_name(r, spec.get("series")), []).append(r)
    for name, g in groups.items():
        if line and knob and all(isinstance(r.get(knob), (int, float)) for r in g):
            g = sorted(g, key=lambda r: r[knob])
        ax.plot([r["ms"] for r in g], [r[ek] for r in g], "o-" if line else "o", label=name or bench, markersize=4)
        for r in g:
            if knob and knob in r:
                ax.annotate(cell(r[knob]), (r["ms"], r[ek]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    peers = [r for r in pts if isinstance(r.get("peer_" + ek), (int, float)) and isinstance(r.get("peer_ms"), (int, float))]
    if peers:
        ax.plot([r["peer_ms"] for r in peers], [r["peer_" + ek] for r in peers], "s--", label=str(peers[0].get("peer", "peer")),
                markersize=5)
    marked = [r for r in pts if default and all(r.get(k) == v for k, v in default.items())]
    if marked:
        what = ", ".join(f"{k} {cell(v)}" for k, v in default.items())
        ax.plot([r["ms"] for r in marked], [r[ek] for r in marked], "*", color="red", markersize=14,
                label=f"default ({what})", zorder=5)
    xs = [r["ms"] for r in pts] + [r["peer_ms"] for r in peers]
    ys = [r[ek] for r in pts] + [r["peer_" + ek] for r in peers]
    if min(xs) > 0 and max(xs) / min(xs) > 20:
        ax.set_xscale("log")
    if min(ys) > 0 and max(ys) / min(ys) > 20:
        ax.set_yscale("log")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel(ek if ek != "error" else "error (fraction)")
    ax.set_title(f"{bench}" + (f" — {table}" if table else ""))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    out, names = argv[1], argv[2:]
    os.makedirs(os.path.join(out, "plots"), exist_ok=True)
    md, body, machine, bad = ["# arlux: accuracy against time", ""], [], "", 0
    for name in names:
        path = os.path.join(out, name + ".json")
        try:
            doc = load(path)
        except (OSError, ValueError) as e:
            print(f"report: {path}: {e}", file=sys.stderr)
            bad += 1
            continue
        machine = machine or doc.get("machine", "")
        md += [f"## {name}", ""]
        body.append(f"<h2>{html.escape(name)}</h2>")
        for table, rows in tables_of(doc["rows"]).items():
            title = f"{name} — {table}" if table else name
            png = f"plots/{name}-{table or 'all'}.png".replace(" ", "_")
            has_plot = plot(name, table, rows, os.path.join(out, png))
            md += [f"### {title}", ""] + ([f"![{title}]({png})", ""] if has_plot else []) + [markdown_table(rows), ""]
            body.append(f"<h3>{html.escape(title)}</h3>")
            if has_plot:
                body.append(f'<img src="{png}" alt="{html.escape(title)}">')
            cols = columns_of(rows)
            body.append("<table><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr>" + "".join(
                "<tr>" + "".join(f"<td>{html.escape(cell(r.get(c)))}</td>" for c in cols) + "</tr>" for r in rows) + "</table>")
    md.insert(2, f"Measured on {machine}. Each plot: error against time for one table, the default marked with a red star, "
                 "peers (where a peer does the same job) as dashed squares.\n")
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    with open(os.path.join(out, "report.html"), "w") as f:
        f.write("<!DOCTYPE html><html><head><meta charset='utf-8'><title>arlux: accuracy against time</title>"
                "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;"
                "font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:640px}</style></head><body>"
                f"<h1>arlux: accuracy against time</h1><p>Measured on {html.escape(machine)}.</p>" + "\n".join(body) +
                "</body></html>\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
