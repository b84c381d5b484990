#!/usr/bin/env python3
"""Speed against error from `tvray quality --json` (issue 25). Usage:

  plot_quality.py quality.json [more.json ...] --out DIR [--no-flip]

Per input document, DIR gets:
  NAME_quality.json      the document with each result's "flip" added (the mean FLIP error of its first frame
                         against the reference's, LDR, 67 pixels per degree; needs the images written by
                         `tvray quality --images` and the `flip-evaluator` package; null where either is missing)
  NAME_speed_psnr.png    render ms (log) against PSNR dB (the worst frame's), the Pareto front marked
                         (configurations no other beats in both), dashed lines at 45 and 50 dB
  NAME_speed_flip.png    render ms against FLIP (lower is better), its Pareto front marked
  NAME_errors.png        contact sheet: the reference, then per configuration its first frame and its absolute
                         error (x ERROR_GAIN, so 1/255 is visible), with PSNR and max error in the title
and stdout a table: config, render ms, speed-up over "default", samples, PSNR, SSIM, max abs, fractions over
1/255 and 4/255, FLIP, Pareto.

Images are tvray's premultiplied RGBA shown over black, as a PNG of `tvray render` is. Needs matplotlib and
numpy (`pip install matplotlib numpy flip-evaluator`). Errors are one line naming the file.
"""
import argparse
import json
import math
import os
import sys

ERROR_GAIN = 16


def fail(msg):
    sys.exit(f"plot_quality.py: {msg}")


def load(path):
    try:
        with open(path) as f:
            doc = json.load(f)
    except OSError as e:
        fail(f"{path}: cannot read ({e.strerror})")
    except json.JSONDecodeError as e:
        fail(f"{path}: not JSON ({e.msg} at line {e.lineno})")
    if not isinstance(doc, dict) or not isinstance(doc.get("results"), list) or not doc["results"]:
        fail(f"{path}: expected a `tvray quality` document with a non-empty \"results\" list")
    for i, r in enumerate(doc["results"]):
        for key in ("config", "render_ms", "ssim", "max_abs_any"):
            if key not in r:
                fail(f"{path}: results[{i}] lacks {key}")
    return doc


def psnr(r):
    """PSNR in dB; identical images (null in JSON) count as 100 dB on the plots."""
    v = r.get("psnr")
    return 100.0 if v is None else float(v)


def load_raw(path):
    import numpy as np
    meta_path = path[:-4] + ".json"
    try:
        with open(meta_path) as f:
            meta = json.load(f)
        data = np.fromfile(path, dtype="<f4")
    except OSError as e:
        fail(f"{path}: cannot read ({e.strerror})")
    w, h = meta["width"], meta["height"]
    if data.size != w * h * 4:
        fail(f"{path}: holds {data.size} floats, its sidecar says {w}x{h}x4")
    return data.reshape(h, w, 4)


def rgb(img):
    import numpy as np
    return np.clip(np.nan_to_num(img[:, :, :3], nan=1.0), 0.0, 1.0)


def add_flip(doc, base_dir, want):
    images = doc.get("images", {})
    flip = None
    if want and images:
        try:
            import flip_evaluator as flip
        except ImportError:
            print("plot_quality.py: flip-evaluator not installed (pip install flip-evaluator): FLIP left out",
                  file=sys.stderr)
    ref_path = images.get("reference")
    ref = rgb(load_raw(resolve(ref_path, base_dir))) if (flip and ref_path) else None
    for r in doc["results"]:
        r["flip"] = None
        path = images.get(r["config"])
        if flip and ref is not None and path:
            test = rgb(load_raw(resolve(path, base_dir)))
            _, mean, _ = flip.evaluate(ref.astype("float32"), test.astype("float32"), "LDR", inputsRGB=True,
                                       applyMagma=False)
            r["flip"] = float(mean)


def resolve(path, base_dir):
    return path if os.path.isabs(path) or os.path.exists(path) else os.path.join(base_dir, path)


def pareto(points):
    """Indices of points (cost, error) that no other point beats in both (lower is better in both)."""
    front = []
    for i, (c, e) in enumerate(points):
        if not any((c2 <= c and e2 <= e) and (c2 < c or e2 < e) for j, (c2, e2) in enumerate(points) if j != i):
            front.append(i)
    return front


def scatter(ax, results, err_of, ylabel, higher_is_better):
    xs = [float(r["render_ms"]) for r in results]
    ys = [err_of(r) for r in results]
    keep = [i for i, y in enumerate(ys) if y is not None and math.isfinite(y)]
    pts = [(xs[i], -ys[i] if higher_is_better else ys[i]) for i in keep]
    front = {keep[i] for i in pareto(pts)}
    for i in keep:
        on = i in front
        ax.scatter(xs[i], ys[i], s=42 if on else 22, c="#c0392b" if on else "#2c3e50", zorder=3)
        ax.annotate(results[i]["config"], (xs[i], ys[i]), fontsize=6, xytext=(3, 3), textcoords="offset points")
    line = sorted(front, key=lambda i: xs[i])
    if line:
        ax.plot([xs[i] for i in line], [ys[i] for i in line], c="#c0392b", lw=1, zorder=2, label="Pareto front")
        ax.legend(fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("render ms per frame (device events, median)")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    return front


def name_of(doc, path):
    base = os.path.splitext(os.path.basename(str(doc.get("input", path))))[0]
    return base.replace("%", "")


def plot(doc, path, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    name = name_of(doc, path)
    results = doc["results"]
    title = f"{doc.get('input', path)} {doc.get('width')}x{doc.get('height')}, {doc.get('device', '?')}"
    ref = doc.get("reference", {})
    sub = f"reference: double, step/{ref.get('factor', '?')}, no ERT; metrics: worst frame"

    fig, ax = plt.subplots(figsize=(8, 5.5))
    front = scatter(ax, results, psnr, "PSNR dB (higher is better)", True)
    for level in (45, 50):
        ax.axhline(level, ls="--", lw=0.8, c="grey")
    ax.set_title(title + "\n" + sub, fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, f"{name}_speed_psnr.png"), dpi=130)
    plt.close(fig)

    if any(r.get("flip") is not None for r in results):
        fig, ax = plt.subplots(figsize=(8, 5.5))
        scatter(ax, results, lambda r: r.get("flip"), "mean FLIP, first frame (lower is better)", False)
        ax.set_title(title + "\n" + sub, fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, f"{name}_speed_flip.png"), dpi=130)
        plt.close(fig)

    images = doc.get("images", {})
    base_dir = os.path.dirname(path)
    if images.get("reference"):
        import numpy as np
        cols = 4
        tiles = [("reference", images["reference"], 1)]
        for r in results:
            if r["config"] in images:
                tiles.append((r["config"], images[r["config"]], 1))
            if r["config"] + ".error" in images:
                tiles.append((f"{r['config']} error x{ERROR_GAIN}", images[r["config"] + ".error"], ERROR_GAIN))
        rows = (len(tiles) + cols - 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 3.1 * rows), squeeze=False)
        by_name = {r["config"]: r for r in results}
        for k, ax in enumerate(axes.flat):
            ax.axis("off")
            if k >= len(tiles):
                continue
            label, p, gain = tiles[k]
            img = load_raw(resolve(p, base_dir))
            ax.imshow(np.clip(np.nan_to_num(img[:, :, :3] * gain, nan=1.0), 0, 1))
            r = by_name.get(label)
            extra = f"\n{psnr(r):.1f} dB, max {r['max_abs_any']:.2e}" if r else ""
            ax.set_title(label + extra, fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, f"{name}_errors.png"), dpi=110)
        plt.close(fig)
    return front


def print_table(doc, front):
    results = doc["results"]
    default = next((r for r in results if r["config"] == "default"), None)
    head = ("config", "render_ms", "speedup", "samples", "psnr", "ssim", "max_abs", ">1/255", ">4/255", "flip",
            "pareto")
    print(f"# {doc.get('input')} {doc.get('width')}x{doc.get('height')} on {doc.get('device')}; reference step/"
          f"{doc.get('reference', {}).get('factor')}")
    print(" | ".join(head))
    for i, r in enumerate(results):
        speed = float(default["render_ms"]) / float(r["render_ms"]) if default and r["render_ms"] else float("nan")
        flip = r.get("flip")
        print(" | ".join([r["config"], f"{r['render_ms']:.2f}", f"{speed:.2f}", f"{r.get('samples', 0):.0f}",
                          "inf" if r.get("psnr") is None else f"{r['psnr']:.2f}", f"{r['ssim']:.5f}",
                          f"{r['max_abs_any']:.2e}", f"{r.get('frac_over_1', 0):.4f}",
                          f"{r.get('frac_over_4', 0):.4f}", "-" if flip is None else f"{flip:.5f}",
                          "yes" if i in front else ""]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("json", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--no-flip", action="store_true", help="leave FLIP out")
    a = ap.parse_args()
    try:
        os.makedirs(a.out, exist_ok=True)
    except OSError as e:
        fail(f"{a.out}: cannot make the folder ({e.strerror})")
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        fail(f"needs matplotlib and numpy ({e})")
    for path in a.json:
        doc = load(path)
        add_flip(doc, os.path.dirname(path), not a.no_flip)
        front = plot(doc, path, a.out)
        print_table(doc, front)
        with open(os.path.join(a.out, f"{name_of(doc, path)}_quality.json"), "w") as f:
            json.dump(doc, f, indent=1)


if __name__ == "__main__":
    main()
