#!/usr/bin/env python3
"""Draws the benchmark JSON of `tvray bench` in the manner of the thesis's
figures. Usage:

  plot_bench.py bench.json [more.json ...] --out DIR [--box-views VIEWS]

Structure benchmark (`tvray bench --json`, a document with "results"): bar
charts of render ms per configuration, build ms per configuration (stacked by
build phase where "build_phases" is given) and samples taken next to the ideal
samples. Each bar is labelled structure/traversal/layout/search/depth (+dda
where kd MIXED leaves are walked by DDA; plus the image size when a file holds
several); configurations whose image is not bitwise equal to the naive
renderer's are hatched, outlined in red and marked "!=" in their label. One
PNG per input (the results' "input", else the file's) is written to DIR, and
the same numbers go to stdout as a text table.

Series benchmark (`tvray bench SERIES --updates ... --json`, a document with
"series"): one series per (update policy, structure): the kd-tree under each
policy ("kd adapt", ...) and the baselines rebuilt per step (naive, macrocell
DDA, distance map). Per input, DIR gets NAME_series_update.png (update ms per
step, markers by the kd update action, fig 5.4), NAME_series_render.png
(render ms per step, a red x where the image is not bitwise equal to naive,
the series' total empty-leaf violations in its legend label, figs 5.6/5.8),
NAME_series_total.png (per step, update ms stacked under render ms for each
series, with upload + grid ms shared by all as a thin grey bar, and the means
over the steps at the right, fig 5.10) and NAME_series_samples.png (samples /
ideal samples per step, 1 is ideal). With --box-views VIEWS (the folder
`tvray bench SERIES --box-views VIEWS` filled; one series JSON only)
NAME_box_views.png tiles the box views: a row per series, a column per step
(at most 8, evenly spaced), red where not bitwise equal (figs 5.5/5.7). A
table per input goes to stdout: per series the means over the steps of
update, render and update + render ms, the empty-leaf violations, the steps
not bitwise equal, the mean samples / ideal and the kd update actions.

Playback benchmark (`tvray bench SERIES --time A:B --playback --json`, a
document with "mode": "playback", or a suite's JSON whose runs hold such
results): NAME_playback.png, one bar per measurement in ms a step: the plain
one-thread read, the fastest parallel read, one step's upload, and the
period of the series streamed (residency off) and resident, each labelled
with its steps/s or GB/s and the stage that bounds it; a dashed line at the
floor, the larger of the fastest read and the upload. The same numbers go to
stdout as a table.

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
    """(results, None): the results of a structure benchmark, each with its input and image size filled in; or
    ([], doc): a series benchmark (a top-level "series"), checked by load_series."""
    try:
        with open(path) as f:
            doc = json.load(f)
    except OSError as e:
        fail(f"{path}: cannot read ({e.strerror})")
    except json.JSONDecodeError as e:
        fail(f"{path}: not JSON ({e.msg} at line {e.lineno})")
    if isinstance(doc, dict) and "series" in doc:
        return [], load_series(path, doc)
    if isinstance(doc, dict) and (doc.get("mode") == "playback" or playback_runs(doc)):
        return [], {"playback": [doc] if doc.get("mode") == "playback" else playback_runs(doc), "path": path}
    if not isinstance(doc, dict) or not isinstance(doc.get("results"), list):
        fail(f"{path}: expected an object with a \"results\" list (structure bench) or a \"series\" list "
             "(series bench)")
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
    return out, None


def playback_runs(doc):
    """The playback results among a suite's runs ([] if none)."""
    runs = doc.get("runs") if isinstance(doc, dict) else None
    if not isinstance(runs, list):
        return []
    return [r["result"] for r in runs
            if isinstance(r, dict) and isinstance(r.get("result"), dict) and r["result"].get("mode") == "playback"]


PLAYBACK_ROWS = (("plain_read", "plain read (1 thread)"), ("parallel_read", "fastest parallel read"),
                 ("upload", "upload of one step"), ("streaming", "streamed (residency off)"),
                 ("resident", "resident"))


def playback_rows(path, doc):
    """(label, ms a step, note) per measurement of one playback document."""
    rows = []
    for key, name in PLAYBACK_ROWS:
        r = doc.get(key)
        if not isinstance(r, dict):
            fail(f"{path}: playback result lacks \"{key}\"")
        if "skipped" in r:
            rows.append((name, 0.0, "skipped"))
        elif key in ("streaming", "resident"):
            rows.append((name, number(r, "period_ms"), f"{number(r, 'steps_per_s'):.1f} steps/s, {r.get('bound', '?')}"))
        else:
            extra = f", {r['threads']} threads" if "threads" in r else ""
            rows.append((name, number(r, "ms"), f"{number(r, 'gb_s'):.2f} GB/s{extra}"))
    return rows


def print_playback(path, doc):
    print(f"playback of {doc.get('input', path)} ({doc.get('steps', '?')} steps, {doc.get('width')}x{doc.get('height')}) "
          f"on {doc.get('device', '?')}")
    for name, ms, note in playback_rows(path, doc):
        print(f"  {name:<28} {ms:10.2f} ms  {note}")
    print(f"  {'period / floor':<28} {number(doc.get('streaming', {}), 'period_to_floor'):10.2f}")


def plot_playback(plt, path, doc, out):
    rows = playback_rows(path, doc)
    fig, ax = plt.subplots(figsize=(8, 4))
    names = [r[0] for r in rows]
    values = [r[1] for r in rows]
    colors = ["#7f8c8d", "#2980b9", "#8e44ad", "#27ae60", "#16a085"]
    ax.barh(names[::-1], values[::-1], color=colors[::-1])
    for i, (name, ms, note) in enumerate(rows[::-1]):
        ax.text(ms, i, f" {ms:.1f} ms ({note})", va="center", fontsize=8)
    floor = number(doc, "floor_ms")
    if floor > 0:
        ax.axvline(floor, color="black", linestyle="--", linewidth=1)
        ax.text(floor, len(rows) - 0.5, " floor", fontsize=8, va="bottom")
    ax.set_xlabel("ms a step")
    ax.set_xlim(0, max(values + [floor]) * 1.6 or 1)
    ax.set_title(f"{os.path.basename(str(doc.get('input', path)))}: {doc.get('steps', '?')} steps at "
                 f"{doc.get('width')}x{doc.get('height')}, {doc.get('device', '?')}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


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


# Series benchmark (tvray bench SERIES --updates ... --json): rows of one
# (update, structure) pair per step.

SERIES_REQUIRED = ("update", "structure", "step", "update_ms", "render_ms")
# kd-tree policies get these colours in order (red stays for "not equal").
KD_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#393b79",
             "#637939")
BASELINE_STYLE = {"naive": ("#222222", "--"), "macrocell": ("#7f7f7f", "-."), "distmap": ("#a0762c", ":")}
ACTION_MARKER = {"build": "s", "adapt": "o", "local": "^", "safe": "D", "keep": "v"}
VIEW_COLUMNS = 8


def load_series(path, doc):
    """The series document with its rows checked and each (update, structure, step) once."""
    rows = doc.get("series")
    if not isinstance(rows, list):
        fail(f"{path}: \"series\" is not a list")
    if not rows:
        fail(f"{path}: \"series\" is empty, nothing to plot")
    seen = set()
    for i, r in enumerate(rows):
        if not isinstance(r, dict):
            fail(f"{path}: series[{i}] is not an object")
        missing = [k for k in SERIES_REQUIRED if k not in r]
        if missing:
            fail(f"{path}: series[{i}] lacks {', '.join(missing)}")
        if not isinstance(r["step"], int) or isinstance(r["step"], bool):
            fail(f"{path}: series[{i}] has a step that is not an integer")
        key = (str(r["update"]), str(r["structure"]), r["step"])
        if key in seen:
            fail(f"{path}: series[{i}] repeats step {key[2]} of {key[0]} {key[1]}")
        seen.add(key)
    doc = dict(doc)
    doc["path"] = path
    doc["name"] = str(doc.get("input", path))
    return doc


def is_kd(doc, structure):
    return structure == doc.get("kd") or structure.startswith("kdtree")


class Series:
    """One (update, structure) pair: its rows by step, its label and its line style."""

    def __init__(self, update, structure, kd):
        self.update, self.structure, self.kd = update, structure, kd
        self.rows = {}
        self.label = ""
        self.color, self.dash = "#000000", "-"

    def steps(self):
        return sorted(self.rows)

    def values(self, key, steps=None):
        return [number(self.rows[s], key) if s in self.rows else float("nan") for s in (steps or self.steps())]

    def violations(self):
        return sum(int(number(r, "empty_leaf_violations")) for r in self.rows.values())

    def unequal_steps(self):
        return [s for s in self.steps() if equal(self.rows[s]) is False]

    def ratios(self, steps=None):
        out = []
        for s in steps or self.steps():
            r = self.rows.get(s)
            ideal = number(r, "ideal_samples") if r else 0.0
            out.append(number(r, "samples") / ideal if ideal > 0 else float("nan"))
        return out

    def view_file(self, step):
        """The name tvray bench --box-views gives this series' view of `step`."""
        name = re.sub(r"[/:+]", "-", f"{self.update}_{self.structure}")
        return f"boxes_{name}_{step:04d}.png"


def series_of(doc):
    """The series of a document: the kd policies in order, then the baselines (naive first)."""
    by_key = {}
    for r in doc["series"]:
        key = (str(r["update"]), str(r["structure"]))
        if key not in by_key:
            by_key[key] = Series(key[0], key[1], is_kd(doc, key[1]))
        by_key[key].rows[r["step"]] = r
    out = sorted(by_key.values(), key=lambda s: (not s.kd, s.structure != "naive"))
    kd_structures = {s.structure for s in out if s.kd}
    k = 0
    for s in out:
        if s.kd:
            s.label = f"kd {s.update}" if len(kd_structures) == 1 else f"{s.structure} {s.update}"
            s.color = KD_COLORS[k % len(KD_COLORS)]
            k += 1
        else:
            s.label = s.structure if s.update == "rebuild" else f"{s.structure} {s.update}"
            s.color, s.dash = BASELINE_STYLE.get(s.structure.split("/")[0], ("#555555", "--"))
    return out


def all_steps(series):
    return sorted({st for s in series for st in s.steps()})


def mean(values):
    values = [v for v in values if v == v]
    return sum(values) / len(values) if values else float("nan")


def print_series_table(doc, series):
    print(f"series bench {doc['path']}: {doc['name']}, {len(all_steps(series))} steps, kd {doc.get('kd', '?')}, "
          f"{doc.get('width', '?')}x{doc.get('height', '?')}, {doc.get('device', '?')}")
    head = ("update", "structure", "steps", "update_ms", "render_ms", "upd+render", "violations", "unequal",
            "samples/ideal", "actions")
    rows = []
    for s in series:
        upd, ren = s.values("update_ms"), s.values("render_ms")
        actions = {}
        for st in s.steps():
            a = s.rows[st].get("update_action")
            if a is not None:
                actions[str(a)] = actions.get(str(a), 0) + 1
        ratio = mean(s.ratios())
        rows.append((s.update, s.structure, str(len(s.rows)), f"{mean(upd):.3f}", f"{mean(ren):.3f}",
                     f"{mean([u + r for u, r in zip(upd, ren)]):.3f}", str(s.violations()),
                     f"{len(s.unequal_steps())}/{len(s.rows)}", f"{ratio:.3f}" if ratio == ratio else "-",
                     " ".join(f"{a}:{n}" for a, n in actions.items()) or "-"))
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(head)]
    left = {0, 1, 9}
    for row in [head] + rows:
        print("  ".join(c.ljust(w) if i in left else c.rjust(w)
                        for i, (c, w) in enumerate(zip(row, widths))).rstrip())
    print("(means over the steps; violations: occupied cells inside EMPTY kd leaves, summed over the steps; "
          "unequal: steps whose image is not bitwise equal to naive)")


def series_title(doc, what):
    steps = doc.get("steps", "?")
    head = (f"{os.path.basename(doc['name'])}: {what}   ({doc.get('dims', '?')} {doc.get('type', '')}, {steps} "
            f"steps, {doc.get('width', '?')}x{doc.get('height', '?')}, {doc.get('cameras', '?')} camera(s), "
            f"cells {doc.get('cells', '?')})")
    return f"{head}\nkd = {doc.get('kd', '?')}   on {doc.get('device', '?')}"


def step_axis(ax, steps):
    from matplotlib.ticker import MaxNLocator

    ax.set_xlabel("step")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, nbins=min(len(steps), 20)))
    if steps:
        ax.set_xlim(steps[0] - 0.5, steps[-1] + 0.5)
    ax.grid(alpha=0.3)
    ax.set_axisbelow(True)


def wide_range(values, factor):
    positive = [v for v in values if v == v and v > 0]
    return bool(positive) and max(positive) > factor * min(positive)


def line_figure(plt, steps):
    return plt.subplots(figsize=(min(30.0, max(10.0, 0.35 * len(steps) + 6.0)), 5.6))


def save(fig, path, extra=()):
    fig.savefig(path, dpi=120, bbox_inches="tight", bbox_extra_artists=list(extra) or None)


def log_axis(ax, subs):
    """Log y with plain numbers (0.01, 0.1, 1, ... or 1, 2, 5, 10, ...) rather than powers of ten."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=subs))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def outside_legend(ax, handles=None, title=None, bottom=False):
    """A legend right of the axes, at its top (or its bottom)."""
    kw = {"handles": handles} if handles is not None else {}
    return ax.legend(fontsize=8, loc="lower left" if bottom else "upper left",
                     bbox_to_anchor=(1.01, 0 if bottom else 1), borderaxespad=0, title=title, title_fontsize=8, **kw)


def plot_series_update(plt, doc, series, path):
    """Fig 5.4: the update (build) ms of each structure per step; markers tell the kd update action."""
    from matplotlib.lines import Line2D

    steps = all_steps(series)
    drawn = [s for s in series if s.structure != "naive"]
    fig, ax = line_figure(plt, steps)
    values = [v for s in drawn for v in s.values("update_ms")]
    log = wide_range(values, 100)
    positive = [v for v in values if v == v and v > 0]
    floor = min(positive) / 3 if log else 0.0
    actions = []
    for s in drawn:
        st = s.steps()
        ys = [v if v > 0 or not log else floor for v in s.values("update_ms")]
        ax.plot(st, ys, color=s.color, linestyle=s.dash, linewidth=1.4, label=s.label)
        by_action = {}
        for x, y in zip(st, ys):
            a = s.rows[x].get("update_action")
            by_action.setdefault(a, []).append((x, y))
        for a, pts in by_action.items():
            if a is not None and a not in actions:
                actions.append(a)
            ax.plot([p[0] for p in pts], [p[1] for p in pts], linestyle="none",
                    marker=ACTION_MARKER.get(a, "*") if a is not None else ".", markersize=5 if a else 4,
                    color=s.color, markerfacecolor="white" if a == "keep" else s.color)
    if log:
        log_axis(ax, (1.0,))
        ax.axhline(floor, color="#999999", linewidth=0.6, linestyle=":")
        ax.annotate("0 ms", (1.0, floor), xycoords=("axes fraction", "data"), xytext=(-2, 2),
                    textcoords="offset points", ha="right", va="bottom", fontsize=7, color="#666666")
        ax.set_ylim(bottom=floor / 2)
    else:
        ax.set_ylim(bottom=0)
    step_axis(ax, steps)
    ax.set_ylabel("update ms" + (" (log; 0 drawn on the dotted line)" if log else ""))
    ax.set_title(series_title(doc, "update (build) time per step"), fontsize=9)
    legends = [outside_legend(ax, title="series")]
    if actions:
        ax.add_artist(legends[0])
        marks = [Line2D([], [], linestyle="none", marker=ACTION_MARKER.get(a, "*"), color="#444444",
                        markerfacecolor="white" if a == "keep" else "#444444", label=a) for a in actions]
        legends.append(outside_legend(ax, marks, "kd update action", bottom=True))
    save(fig, path, legends)
    plt.close(fig)


def mark_unequal(ax, s, steps, ys):
    bad = set(s.unequal_steps())
    pts = [(x, y) for x, y in zip(steps, ys) if x in bad and y == y]
    if pts:
        ax.plot([p[0] for p in pts], [p[1] for p in pts], linestyle="none", marker="x", markersize=9,
                markeredgewidth=2.2, color=UNEQUAL, zorder=5)
    return bool(pts)


def unequal_handle():
    from matplotlib.lines import Line2D

    return Line2D([], [], linestyle="none", marker="x", markersize=8, markeredgewidth=2.2, color=UNEQUAL,
                  label="image not bitwise\nequal to naive")


def plot_series_render(plt, doc, series, path):
    """Figs 5.6/5.8: render ms per step for each series, a red x where the image differs from naive's."""
    steps = all_steps(series)
    fig, ax = line_figure(plt, steps)
    any_bad = False
    for s in series:
        st, ys = s.steps(), s.values("render_ms")
        v = s.violations()
        text = s.label + (f"  ({v} violations)" if v > 0 else "")
        ax.plot(st, ys, color=s.color, linestyle=s.dash, linewidth=1.4, marker="o", markersize=3, label=text)
        any_bad = mark_unequal(ax, s, st, ys) or any_bad
    if wide_range([v for s in series for v in s.values("render_ms")], 30):
        log_axis(ax, (1.0, 2.0, 5.0))
    else:
        ax.set_ylim(bottom=0)
    step_axis(ax, steps)
    ax.set_ylabel(f"render ms (median of {doc.get('repeat', '?')}, mean over cameras)")
    ax.set_title(series_title(doc, "render time per step"), fontsize=9)
    handles, _ = ax.get_legend_handles_labels()
    outside_legend(ax, handles + ([unequal_handle()] if any_bad else []), "series")
    save(fig, path)
    plt.close(fig)


def plot_series_samples(plt, doc, series, path):
    """Samples taken over the ideal samples per step (1: only samples that can contribute)."""
    steps = all_steps(series)
    fig, ax = line_figure(plt, steps)
    any_bad = False
    for s in series:
        st, ys = s.steps(), s.ratios()
        ax.plot(st, ys, color=s.color, linestyle=s.dash, linewidth=1.4, marker="o", markersize=3, label=s.label)
        any_bad = mark_unequal(ax, s, st, ys) or any_bad
    ax.axhline(1.0, color="black", linewidth=0.8)
    ax.annotate("ideal", (0.0, 1.0), xycoords=("axes fraction", "data"), xytext=(3, 2), textcoords="offset points",
                fontsize=7)
    ratios = [v for s in series for v in s.ratios()]
    if wide_range(ratios + [1.0], 10):
        log_axis(ax, (1.0, 2.0, 5.0))
    else:
        top = max([v for v in ratios if v == v] + [1.0])
        ax.set_ylim(0, top * 1.1)
    step_axis(ax, steps)
    ax.set_ylabel("samples / ideal samples")
    ax.set_title(series_title(doc, "samples taken over the ideal samples per step"), fontsize=9)
    handles, _ = ax.get_legend_handles_labels()
    outside_legend(ax, handles + ([unequal_handle()] if any_bad else []), "series")
    save(fig, path)
    plt.close(fig)


def plot_series_total(plt, doc, series, path):
    """Fig 5.10: per step and series, update ms stacked under render ms; upload + grid ms (shared by every
    series) as a thin grey bar at the left of each step; the means over the steps at the right."""
    from matplotlib.patches import Patch

    steps = all_steps(series)
    slots = len(series) + 1
    w = 0.86 / slots
    groups = len(steps) + 1
    fig, ax = plt.subplots(figsize=(min(48.0, max(10.0, 0.09 * slots * groups + 4.5)), 6.0))
    centers = list(range(len(steps))) + [len(steps) + 0.4]

    def offset(j):
        return (j - (slots - 1) / 2) * w

    shared = {}
    for s in series:
        for st, r in s.rows.items():
            shared.setdefault(st, (number(r, "upload_ms"), number(r, "grid_ms")))
    upload = [shared.get(st, (0.0, 0.0))[0] for st in steps]
    grid = [shared.get(st, (0.0, 0.0))[1] for st in steps]
    upload.append(mean(upload))
    grid.append(mean(grid))
    xs = [c + offset(0) for c in centers]
    ax.bar(xs, upload, w * 0.6, color="#cfcfcf", edgecolor="#777777", linewidth=0.4)
    ax.bar(xs, grid, w * 0.6, bottom=upload, color="#a9a9a9", edgecolor="#777777", linewidth=0.4)

    top = max(u + g for u, g in zip(upload, grid))
    for j, s in enumerate(series, start=1):
        upd, ren = s.values("update_ms", steps), s.values("render_ms", steps)
        upd.append(mean(upd))
        ren.append(mean(ren))
        bad = [equal(s.rows[st]) is False if st in s.rows else False for st in steps] + [False]
        xs = [c + offset(j) for c in centers]
        ax.bar(xs, upd, w, color=s.color, edgecolor="black", linewidth=0.3, hatch="////", alpha=0.55)
        ax.bar(xs, ren, w, bottom=upd, color=s.color, edgecolor=[UNEQUAL if b else "black" for b in bad],
               linewidth=[1.4 if b else 0.3 for b in bad])
        total = upd[-1] + ren[-1]
        if total == total:
            ax.annotate(f"{total:.3g}", (xs[-1], total), ha="center", va="bottom", fontsize=6, rotation=90,
                        xytext=(0, 1), textcoords="offset points")
        top = max([top] + [u + r for u, r in zip(upd, ren) if u + r == u + r])
    ax.axvline(len(steps) - 0.5 + 0.2, color="#888888", linewidth=0.8, linestyle="--")
    ax.set_xticks(centers)
    ax.set_xticklabels([str(st) for st in steps] + ["mean"], fontsize=8)
    ax.set_xlim(-0.6, centers[-1] + 0.6)
    ax.set_ylim(0, top * 1.12 if top > 0 else 1)
    ax.set_xlabel("step")
    ax.set_ylabel("ms per step")
    ax.grid(axis="y", alpha=0.3)
    ax.set_axisbelow(True)
    ax.set_title(series_title(doc, "update + render time per step"), fontsize=9)
    handles = [Patch(facecolor=s.color, edgecolor="black", linewidth=0.3, label=s.label) for s in series]
    handles += [Patch(facecolor="white", edgecolor="black", hatch="////", label="update ms (lower, hatched)"),
                Patch(facecolor="#888888", edgecolor="black", label="render ms (upper, solid)"),
                Patch(facecolor="#cfcfcf", edgecolor="#777777", label="upload ms (shared, thin)"),
                Patch(facecolor="#a9a9a9", edgecolor="#777777", label="grid ms (shared, thin)")]
    if any(s.unequal_steps() for s in series):
        handles.append(Patch(facecolor="white", edgecolor=UNEQUAL, linewidth=1.4, label="not bitwise equal to naive"))
    outside_legend(ax, handles, "series")
    save(fig, path)
    plt.close(fig)


def view_steps(steps):
    if len(steps) <= VIEW_COLUMNS:
        return steps
    n = len(steps) - 1
    return sorted({steps[round(k * n / (VIEW_COLUMNS - 1))] for k in range(VIEW_COLUMNS)})


def check_views(folder, doc, series):
    """The series that have at least one box view in `folder`; fails where none has."""
    with_views = [s for s in series if s.structure != "naive" and
                  any(os.path.isfile(os.path.join(folder, s.view_file(st))) for st in s.steps())]
    if not with_views:
        raw = any(f.startswith("boxes_") and f.endswith(".raw") for f in os.listdir(folder))
        if raw:
            fail(f"{folder}: the box views are .raw (tvray built without PNG output); --box-views reads PNG only")
        fail(f"{folder}: no box view of {doc['path']} (boxes_UPDATE_STRUCTURE_STEP.png)")
    return with_views


def plot_box_views(plt, doc, series, folder, path):
    """Figs 5.5/5.7: the box views, a row per series and a column per chosen step."""
    from matplotlib.image import imread

    rows = check_views(folder, doc, series)
    steps = view_steps(all_steps(rows))
    tiles = {}
    for s in rows:
        for st in steps:
            file = os.path.join(folder, s.view_file(st))
            if os.path.isfile(file):
                try:
                    tiles[(s.label, st)] = imread(file)
                except (OSError, ValueError, SyntaxError) as e:
                    fail(f"{file}: cannot read the PNG ({e})")
    first = next(iter(tiles.values()))
    aspect = first.shape[1] / first.shape[0]
    tile = 1.7
    fig, axes = plt.subplots(len(rows), len(steps), squeeze=False,
                             figsize=(len(steps) * tile * aspect + 1.6, len(rows) * (tile + 0.25) + 1.0))
    for i, s in enumerate(rows):
        for j, st in enumerate(steps):
            ax = axes[i][j]
            ax.set_xticks([])
            ax.set_yticks([])
            img = tiles.get((s.label, st))
            r = s.rows.get(st, {})
            if img is None:
                ax.set_facecolor("#eeeeee")
                ax.text(0.5, 0.5, "missing", ha="center", va="center", fontsize=8, color="#777777",
                        transform=ax.transAxes)
            else:
                ax.imshow(img, interpolation="nearest")
            bad = equal(r) is False
            v = int(number(r, "empty_leaf_violations"))
            caption = [str(r["update_action"])] if r.get("update_action") is not None else []
            if v > 0:
                caption.append(f"{v} viol.")
            if bad:
                caption.append("!= naive")
            ax.set_xlabel(" ".join(caption), fontsize=7, color=UNEQUAL if bad or v > 0 else "black", labelpad=2)
            for spine in ax.spines.values():
                spine.set_color(UNEQUAL if bad else "#444444")
                spine.set_linewidth(2.0 if bad else 0.5)
            if i == 0:
                ax.set_title(f"step {st}", fontsize=9)
            if j == 0:
                ax.set_ylabel(s.label, fontsize=9, rotation=0, ha="right", va="center", labelpad=6)
    fig.suptitle(f"{os.path.basename(doc['name'])}: box views of the first camera (red frame: not bitwise equal "
                 f"to naive)\nkd = {doc.get('kd', '?')}", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    save(fig, path)
    plt.close(fig)


def plot_series(plt, doc, series, prefix, views):
    """The series charts of one document; returns the paths written."""
    written = []
    for suffix, draw in (("series_update", plot_series_update), ("series_render", plot_series_render),
                         ("series_total", plot_series_total), ("series_samples", plot_series_samples)):
        written.append(f"{prefix}_{suffix}.png")
        try:
            draw(plt, doc, series, written[-1])
        except OSError as e:
            fail(f"{written[-1]}: cannot write ({e.strerror})")
    if views:
        written.append(f"{prefix}_box_views.png")
        try:
            plot_box_views(plt, doc, series, views, written[-1])
        except OSError as e:
            fail(f"{written[-1]}: cannot write ({e.strerror})")
    return written


def png_name(name, taken):
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", os.path.splitext(os.path.basename(name))[0]).strip("_") or "bench"
    out, k = stem, 2
    while out in taken:
        out, k = f"{stem}_{k}", k + 1
    taken.add(out)
    return out + ".png"


def main():
    ap = argparse.ArgumentParser(description="Charts of tvray benchmark JSON: structure bench (render, build, "
                                             "samples) and series bench (update, render, total, samples per step).")
    ap.add_argument("json", nargs="+", help="benchmark JSON written by tvray bench --json")
    ap.add_argument("--out", required=True, help="folder for the PNGs (created if missing)")
    ap.add_argument("--box-views", metavar="DIR",
                    help="series bench: the folder tvray bench --box-views DIR filled; tiled into NAME_box_views.png")
    a = ap.parse_args()
    results, docs, playbacks = [], [], []
    for path in a.json:
        rs, doc = load(path)
        results += rs
        if doc is not None and "playback" in doc:
            playbacks += [(doc["path"], p) for p in doc["playback"]]
        elif doc is not None:
            docs.append(doc)
    for path, p in playbacks:
        print_playback(path, p)
    if not results and not docs and not playbacks:
        fail(f"{a.json[0]}: \"results\" is empty, nothing to plot")
    if a.box_views is not None:
        if len(docs) != 1:
            fail(f"--box-views {a.box_views}: needs exactly one series JSON (a document with \"series\"), "
                 f"got {len(docs)}")
        if not os.path.isdir(a.box_views):
            fail(f"{a.box_views}: not a folder (--box-views)")
    by_input = groups(results)
    if results:
        print_table(by_input)
    series = [series_of(doc) for doc in docs]
    for doc, ss in zip(docs, series):
        if results or doc is not docs[0]:
            print()
        print_series_table(doc, ss)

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
    for path, p in playbacks:
        stem = os.path.splitext(os.path.basename(str(p.get("input", path))))[0]
        out = os.path.join(a.out, png_name(stem + "_playback.json", taken))
        try:
            plot_playback(plt, path, p, out)
        except OSError as e:
            fail(f"{out}: cannot write ({e.strerror})")
        print(f"wrote {out}")
    for name, rs in by_input.items():
        path = os.path.join(a.out, png_name(name, taken))
        try:
            plot_input(plt, name, rs, path)
        except OSError as e:
            fail(f"{path}: cannot write ({e.strerror})")
        print(f"wrote {path}")
    taken = set()
    for doc, ss in zip(docs, series):
        prefix = os.path.join(a.out, png_name(doc["name"], taken)[:-len(".png")])
        for path in plot_series(plt, doc, ss, prefix, a.box_views):
            print(f"wrote {path}")


if __name__ == "__main__":
    main()
