#!/usr/bin/env python3
"""Draws the benchmark JSON of `tvray bench --json` as bar charts in the manner
of the thesis's figures: render ms per configuration, build ms per
configuration (stacked by build phase where "build_phases" is given) and
samples taken next to the ideal samples. Usage:

  plot_bench.py bench.json [more.json ...] --out DIR

Each bar is labelled structure/traversal/layout/search/depth (+dda where
kd MIXED leaves are walked by DDA; plus the image
size when a file holds several); configurations whose image is not bitwise
equal to the naive renderer's are hatched, outlined in red and marked "!=" in
their label. One PNG per input (the results' "input", else the file's) is
written to DIR, and the same numbers go to stdout as a text table.

Needs matplotlib (Agg backend, no display): `apt-get install python3-matplotlib`
or `pip install matplotlib`. Errors are one line naming the file.
"""
import argparse
import json
import os
import re
import sys

REQUIRED = ("structure", "traversal", "render_ms")
UNEQUAL = "#c0392b"


def fail(msg):
    sys.exit(f"plot_bench.py: {msg}")


def load(path):
    """The results of one file, each with its input and image size filled in."""
    try:
        with open(path) as f:
            doc = json.load(f)
    except OSError as e:
        fail(f"{path}: cannot read ({e.strerror})")
    except json.JSONDecodeError as e:
        fail(f"{path}: not JSON ({e.msg} at line {e.lineno})")
    if not isinstance(doc, dict) or not isinstance(doc.get("results"), list):
        fail(f"{path}: expected an object with a \"results\" list")
    out = []
    for i, r in enumerate(doc["results"]):
        if not isinstance(r, dict):
            fail(f"{path}: results[{i}] is not an object")
        missing = [k for k in REQUIRED if k not in r]
        if missing:
            fail(f"{path}: results[{i}] lacks {', '.join(missing)}")
        r = dict(r)
        r.setdefault("input", doc.get("input", os.path.basename(path)))
        if "image_size" not in r and "width" in r and "height" in r:
            r["image_size"] = f"{r['width']}x{r['height']}"
        out.append(r)
    return out


def number(r, key, default=0.0):
    v = r.get(key, default)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else default


def equal(r):
    """True, False, or None where the field is absent."""
    v = r.get("bitwise_equal_naive")
    return v if isinstance(v, bool) else None


def label(r, with_size):
    depth = r.get("max_depth")
    parts = [str(r.get("structure", "?")), str(r.get("traversal", "?")), str(r.get("node_layout", "none")),
             str(r.get("slab_search", "none")), f"d{depth}" if isinstance(depth, int) else "d-"]
    text = "/".join(parts)
    if r.get("mixed_leaves") == "dda":
        text += "+dda"
    if with_size and r.get("image_size"):
        text += f" @{r['image_size']}"
    if equal(r) is False:
        text += " !="
    return text


def groups(results):
    """Results per input, in the order inputs first appear."""
    by_input = {}
    for r in results:
        by_input.setdefault(str(r["input"]), []).append(r)
    return by_input


def print_table(by_input):
    head = ("input", "configuration", "build_ms", "render_ms", "speedup", "samples", "ideal", "ratio", "equal",
            "visited/ray", "bytes")
    rows = []
    for name, rs in by_input.items():
        sizes = {r.get("image_size") for r in rs}
        naive = {r.get("image_size"): number(r, "render_ms") for r in rs if r.get("structure") == "naive"}
        for r in rs:
            base = number(r, "naive_render_ms") or naive.get(r.get("image_size"), 0.0)
            render = number(r, "render_ms")
            ideal = number(r, "ideal_samples")
            samples = number(r, "samples")
            eq = equal(r)
            rows.append((os.path.basename(name), label(r, len(sizes) > 1), f"{number(r, 'build_ms'):.3f}",
                         f"{render:.3f}", f"{base / render:.2f}" if base > 0 and render > 0 else "-",
                         f"{samples:.0f}", f"{ideal:.0f}" if "ideal_samples" in r else "-",
                         f"{samples / ideal:.3f}" if ideal > 0 else "-", "-" if eq is None else "yes" if eq else "NO",
                         f"{number(r, 'nodes_visited_per_ray'):.2f}" if "nodes_visited_per_ray" in r else "-",
                         str(r.get("structure_bytes", "-"))))
    widths = [max(len(h), *(len(row[i]) for row in rows)) if rows else len(h) for i, h in enumerate(head)]
    left = {0, 1}
    for row in [head] + rows:
        print("  ".join(c.ljust(w) if i in left else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))


def bars(ax, labels, values, unequal, color, title, ylabel):
    xs = range(len(values))
    drawn = ax.bar(xs, values, color=color, edgecolor=[UNEQUAL if u else "black" for u in unequal],
                   linewidth=[1.6 if u else 0.5 for u in unequal])
    for b, u in zip(drawn, unequal):
        if u:
            b.set_hatch("//")
    headroom(ax, max(values))
    finish(ax, labels, unequal, title, ylabel)
    for b, v in zip(drawn, values):
        ax.annotate(f"{v:.3g}", (b.get_x() + b.get_width() / 2, b.get_height()), ha="center", va="bottom",
                    fontsize=7, xytext=(0, 1), textcoords="offset points")


def headroom(ax, top):
    """Room above the tallest bar for the legend and the value labels."""
    if top > 0:
        ax.set_ylim(0, top * 1.3)


def finish(ax, labels, unequal, title, ylabel):
    ax.set_title(title, fontsize=10)
    ax.set_ylabel(ylabel)
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels(labels, rotation=45, ha="right", fontsize=7)
    for tick, u in zip(ax.get_xticklabels(), unequal):
        if u:
            tick.set_color(UNEQUAL)
    ax.grid(axis="y", alpha=0.3)
    ax.set_axisbelow(True)


def plot_input(plt, name, rs, path):
    sizes = {r.get("image_size") for r in rs}
    labels = [label(r, len(sizes) > 1) for r in rs]
    unequal = [equal(r) is False for r in rs]
    fig, axes = plt.subplots(3, 1, figsize=(max(7.0, 0.45 * len(rs) + 2.5), 13.5))

    bars(axes[0], labels, [number(r, "render_ms") for r in rs], unequal, "#4878a8", "Render time",
         "render ms (median)")

    # Build time, stacked by phase where phases are given; what the phases
    # leave of build_ms is drawn as "other".
    ax = axes[1]
    phases = []
    for r in rs:
        for p in (r.get("build_phases") or {}):
            if p not in phases:
                phases.append(p)
    if phases:
        cmap = plt.get_cmap("tab20")
        bottom = [0.0] * len(rs)
        for k, p in enumerate(phases + ["other"]):
            if p == "other":
                vals = [max(0.0, number(r, "build_ms") - b) for r, b in zip(rs, bottom)]
            else:
                vals = [number(r.get("build_phases") or {}, p) for r in rs]
            if not any(vals):
                continue
            ax.bar(range(len(rs)), vals, bottom=bottom, color="#d9d9d9" if p == "other" else cmap(k % 20),
                   edgecolor="black", linewidth=0.4, label=p)
            bottom = [b + v for b, v in zip(bottom, vals)]
        headroom(ax, max(bottom + [number(r, "build_ms") for r in rs]))
        ax.legend(fontsize=7, ncol=min(4, len(phases) + 1), loc="upper left")
        finish(ax, labels, unequal, "Build time per phase", "build ms")
        for i, r in enumerate(rs):
            ax.annotate(f"{number(r, 'build_ms'):.3g}", (i, max(bottom[i], number(r, "build_ms"))), ha="center",
                        va="bottom", fontsize=7, xytext=(0, 1), textcoords="offset points")
    else:
        bars(ax, labels, [number(r, "build_ms") for r in rs], unequal, "#6a9f58", "Build time", "build ms")

    # Samples taken next to the ideal (only the samples that can contribute).
    ax = axes[2]
    w = 0.4
    xs = list(range(len(rs)))
    taken = [number(r, "samples") for r in rs]
    ideal = [number(r, "ideal_samples") for r in rs]
    drawn = ax.bar([x - w / 2 for x in xs], taken, w, color="#d08c3c", edgecolor="black", linewidth=0.5,
                   label="samples taken")
    for b, u in zip(drawn, unequal):
        if u:
            b.set_hatch("//")
            b.set_edgecolor(UNEQUAL)
    ax.bar([x + w / 2 for x in xs], ideal, w, color="#9a9a9a", edgecolor="black", linewidth=0.5,
           label="ideal samples")
    headroom(ax, max(taken + ideal))
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    finish(ax, labels, unequal, "Samples taken vs ideal samples", "samples per frame")

    title = os.path.basename(name)
    if any(unequal):
        title += "   (hatched, red, \"!=\": not bitwise equal to naive)"
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def png_name(name, taken):
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", os.path.splitext(os.path.basename(name))[0]).strip("_") or "bench"
    out, k = stem, 2
    while out in taken:
        out, k = f"{stem}_{k}", k + 1
    taken.add(out)
    return out + ".png"


def main():
    ap = argparse.ArgumentParser(description="Bar charts of tvray benchmark JSON (render, build, samples).")
    ap.add_argument("json", nargs="+", help="benchmark JSON written by tvray bench --json")
    ap.add_argument("--out", required=True, help="folder for the PNGs (created if missing)")
    a = ap.parse_args()
    results = [r for path in a.json for r in load(path)]
    if not results:
        fail(f"{a.json[0]}: \"results\" is empty, nothing to plot")
    by_input = groups(results)
    print_table(by_input)

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        fail("matplotlib is missing: apt-get install -y python3-matplotlib (or pip install matplotlib)")
    try:
        os.makedirs(a.out, exist_ok=True)
    except OSError as e:
        fail(f"{a.out}: cannot create the folder ({e.strerror})")
    taken = set()
    for name, rs in by_input.items():
        path = os.path.join(a.out, png_name(name, taken))
        try:
            plot_input(plt, name, rs, path)
        except OSError as e:
            fail(f"{path}: cannot write ({e.strerror})")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
