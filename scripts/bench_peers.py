#!/usr/bin/env python3
"""Peer benchmark: tvray against VTK's volume ray casters on the same frame.

Renders one raw volume with the same transfer function, camera, image size,
sample distance, opacity unit and early-termination threshold in tvray
(`tvray bench`, its exact skipping structures and the naive renderer) and in
VTK's vtkFixedPointVolumeRayCastMapper (the CPU ray caster of ParaView and
VTK), plus vtkGPUVolumeRayCastMapper where an OpenGL driver on a GPU exists.
Rounds alternate between the two so that both see the same machine state;
each reports the median of its frames per round, and the medians of the
rounds are compared. The images are compared as well (mean absolute
difference of RGB over black).

Conventions converted exactly:
  - world: tvray's box is centred at 0 with the longest side spanning [-1, 1];
    VTK's image data has its voxel centres at (i + 0.5) * spacing, so the box is
    [0, n * spacing] and a tvray point p is p * L / 2 + extent / 2 (L the longest
    extent);
  - sample distance and opacity unit distance scale by L / 2 (VTK's
    SetScalarOpacityUnitDistance against tvray's --opacity-unit);
  - transfer function: tvray's own lookup table (`tvray tf`), its entry i at
    value lo + i / (n - 1) * (hi - lo), given to VTK point for point, so both
    interpolate the same piecewise-linear function;
  - shading: off in both (VTK's volume property shades nothing by default;
    tvray would light the CT presets, whose material says Shade);
  - early ray termination: VTK's fixed-point caster stops a ray once the
    remaining opacity drops below 0xff / 0x7fff, i.e. at opacity 0.9922; tvray
    runs with --ert 0.9922 here.

Needs numpy, vtk and matplotlib (pip install numpy vtk matplotlib).

Example:
  build/tvray generate blobs --dims 256,256,256 --steps 1 --out data/generated/blobs256.raw
  python3 scripts/bench_peers.py data/generated/blobs256.raw --tf grayscale \\
      --size 1024x1024 --json out/peers/blobs256.json --chart out/peers/blobs256.png
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

VTK_ERT = 1.0 - 0xFF / 0x7FFF  # vtkFixedPointVolumeRayCastCompositeHelper's stop
NUMPY_TYPES = {"uint8": "u1", "uint16": "<u2", "int16": "<i2", "float32": "<f4"}


def die(msg):
    print(f"bench_peers: error: {msg}", file=sys.stderr)
    sys.exit(1)


def run_json(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        die(f"{' '.join(cmd)} failed: {p.stderr.strip().splitlines()[-1] if p.stderr.strip() else p.returncode}")
    return json.loads(p.stdout)


def config_name(res, cell_sizes=None):
    t = res.get("traversal", "")
    name = res["structure"] + ("/" + t if t and t != "none" else "")
    if cell_sizes and len(cell_sizes) > 1 and res["structure"] != "naive":
        name += f"@{res['cell_size']}"
    return name


def orbit_camera(azimuth, elevation, distance, fov):
    az, el = math.radians(azimuth), math.radians(elevation)
    eye = [distance * math.cos(el) * math.cos(az), distance * math.cos(el) * math.sin(az), distance * math.sin(el)]
    return {"eye": eye, "target": [0.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0], "fov": fov}


class Geometry:
    """tvray world space <-> VTK world space for one volume."""

    def __init__(self, dims, spacing):
        self.extent = [dims[a] * spacing[a] for a in range(3)]
        self.longest = max(self.extent)
        self.spacing = spacing

    def to_vtk(self, p):
        return [p[a] * self.longest / 2 + self.extent[a] / 2 for a in range(3)]

    def distance_to_vtk(self, d):
        return d * self.longest / 2


def load_volume(path, info):
    import numpy as np

    if not path.endswith(".raw"):
        die(f"{path}: only .raw volumes (with sidecar or Open SciVis name) are supported here")
    dims, vtype = info["dims"], info["type"]
    if vtype not in NUMPY_TYPES:
        die(f"{path}: voxel type {vtype} not supported")
    count = dims[0] * dims[1] * dims[2]
    data = np.fromfile(path, dtype=NUMPY_TYPES[vtype], count=count)
    if data.size != count:
        die(f"{path}: holds {data.size} voxels, dims say {count}")
    return data


class VtkScene:
    """One VTK renderer holding the volume, TF and camera of the frame."""

    def __init__(self, mapper_kind, data, info, table, value_range, camera, size, step, unit, geometry):
        import vtk
        from vtk.util import numpy_support

        self.vtk = vtk
        dims, spacing = info["dims"], info["spacing"]
        img = vtk.vtkImageData()
        img.SetDimensions(*dims)
        img.SetSpacing(*spacing)
        img.SetOrigin(*[0.5 * s for s in spacing])
        arr = numpy_support.numpy_to_vtk(data, deep=True)
        arr.SetName("scalars")
        img.GetPointData().SetScalars(arr)

        lo, hi = value_range
        n = len(table)
        ctf, otf = vtk.vtkColorTransferFunction(), vtk.vtkPiecewiseFunction()
        for i, (r, g, b, a) in enumerate(table):
            x = lo + (hi - lo) * i / (n - 1)
            ctf.AddRGBPoint(x, r, g, b)
            otf.AddPoint(x, a)
        prop = vtk.vtkVolumeProperty()
        prop.SetColor(ctf)
        prop.SetScalarOpacity(otf)
        prop.SetInterpolationTypeToLinear()
        prop.ShadeOff()
        prop.SetScalarOpacityUnitDistance(geometry.distance_to_vtk(unit))

        if mapper_kind == "fixed-point":
            mapper = vtk.vtkFixedPointVolumeRayCastMapper()
            mapper.SetImageSampleDistance(1.0)
            mapper.SetMinimumImageSampleDistance(1.0)
            mapper.SetMaximumImageSampleDistance(1.0)
        else:
            mapper = vtk.vtkGPUVolumeRayCastMapper()
            mapper.SetUseJittering(0)
        mapper.AutoAdjustSampleDistancesOff()
        if hasattr(mapper, "LockSampleDistanceToInputSpacingOff"):
            mapper.LockSampleDistanceToInputSpacingOff()
        mapper.SetSampleDistance(geometry.distance_to_vtk(step))
        mapper.SetInputData(img)
        self.mapper = mapper

        volume = vtk.vtkVolume()
        volume.SetMapper(mapper)
        volume.SetProperty(prop)
        ren = vtk.vtkRenderer()
        ren.AddVolume(volume)
        ren.SetBackground(0, 0, 0)
        cam = ren.GetActiveCamera()
        cam.SetPosition(*geometry.to_vtk(camera["eye"]))
        cam.SetFocalPoint(*geometry.to_vtk(camera["target"]))
        cam.SetViewUp(*camera["up"])
        cam.SetViewAngle(camera["fov"])
        ren.ResetCameraClippingRange()
        win = vtk.vtkRenderWindow()
        win.SetOffScreenRendering(1)
        win.AddRenderer(ren)
        win.SetSize(*size)
        self.ren, self.win = ren, win

    def render_ms(self):
        t0 = time.perf_counter()
        self.win.Render()
        return (time.perf_counter() - t0) * 1e3

    def image(self):
        import numpy as np
        from vtk.util import numpy_support

        grab = self.vtk.vtkWindowToImageFilter()
        grab.SetInput(self.win)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.Update()
        out = grab.GetOutput()
        w, h, _ = out.GetDimensions()
        rgb = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, 3)
        return np.flipud(rgb).astype(np.float32) / 255.0  # VTK's row 0 is the bottom


def gpu_driver_present():
    """An OpenGL renderer on a GPU (not Mesa's software llvmpipe)."""
    import vtk

    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(8, 8)
    win.Render()
    caps = win.ReportCapabilities() if hasattr(win, "ReportCapabilities") else ""
    soft = any(s in caps.lower() for s in ("llvmpipe", "softpipe", "swrast"))
    return bool(caps) and not soft


def tvray_image(tvray, volume, tf, value_range, cam_file, size, step, unit, ert, structure, traversal, cell_size,
                workdir):
    import numpy as np

    out = os.path.join(workdir, f"tvray_{structure}.raw")
    cmd = [tvray, "render", volume, "--tf", tf, "--range", f"{value_range[0]}:{value_range[1]}", "--camera", cam_file,
           "--size", f"{size[0]}x{size[1]}", "--step", repr(step), "--opacity-unit", repr(unit), "--ert", repr(ert),
           "--structure", structure, "--out", out, "--force", "--no-progress", "--stats", os.path.join(workdir, "s.jsonl"),
           "--shade", "off"]
    if traversal:
        cmd += ["--traversal", traversal]
    if cell_size:
        cmd += ["--cell-size", str(cell_size)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        die(f"tvray render failed: {p.stderr.strip()}")
    rgba = np.fromfile(out, dtype="<f4").reshape(size[1], size[0], 4)
    return np.clip(rgba[:, :, :3], 0.0, 1.0)  # premultiplied colour: over black as it is


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("input", help="raw volume (Open SciVis name or JSON sidecar)")
    ap.add_argument("--tf", default="grayscale", help="transfer function preset or ParaView JSON")
    ap.add_argument("--range", default="", help="LO:HI mapped onto the TF (default: the volume's range)")
    ap.add_argument("--size", default="1024x1024")
    ap.add_argument("--azimuth", type=float, default=30.0)
    ap.add_argument("--elevation", type=float, default=20.0)
    ap.add_argument("--distance", type=float, default=3.5)
    ap.add_argument("--fov", type=float, default=30.0)
    ap.add_argument("--step-voxels", type=float, default=1.0, help="sample distance in voxels of the finest axis")
    ap.add_argument("--frames", type=int, default=3, help="timed frames per round and renderer")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds")
    ap.add_argument("--structures", default="naive,kdtree,macrocell,distmap", help="tvray structures to time")
    ap.add_argument("--cell-sizes", default="8,16",
                    help="emptiness cell sizes to time each structure with (comma separated; naive once)")
    ap.add_argument("--tvray", default=os.path.join(os.path.dirname(__file__), "..", "build", "tvray"))
    ap.add_argument("--no-gpu", action="store_true", help="skip VTK's GPU mapper even where OpenGL runs on a GPU")
    ap.add_argument("--json", required=True)
    ap.add_argument("--chart", default="")
    ap.add_argument("--images", default="", help="folder for both images as PNG")
    a = ap.parse_args()
    try:
        import numpy as np  # noqa: F401
        import vtk  # noqa: F401
    except ImportError as e:
        die(f"{e}; install with: python3 -m pip install numpy vtk matplotlib")

    tvray = os.path.abspath(a.tvray)
    if not os.access(tvray, os.X_OK):
        die(f"{tvray}: no tvray binary (build first, or pass --tvray)")
    try:
        size = [int(v) for v in a.size.lower().split("x")]
        assert len(size) == 2 and min(size) > 0
    except (ValueError, AssertionError):
        die(f"--size: expected WxH, got '{a.size}'")

    info = run_json([tvray, "info", a.input, "--json", "--tf", a.tf])
    table = run_json([tvray, "tf", a.tf])["table"]
    value_range = [float(v) for v in a.range.split(":")] if a.range else info["range"]
    geometry = Geometry(info["dims"], info["spacing"])
    step = a.step_voxels * 2.0 * min(info["spacing"]) / geometry.longest
    unit = step
    camera = orbit_camera(a.azimuth, a.elevation, a.distance, a.fov)
    data = load_volume(a.input, info)

    workdir = tempfile.mkdtemp(prefix="bench_peers_")
    cam_file = os.path.join(workdir, "camera.json")
    with open(cam_file, "w") as f:
        json.dump(camera, f)
    with open(os.path.join(workdir, "cameras.json"), "w") as f:
        json.dump([camera], f)

    mappers = ["fixed-point"]
    if not a.no_gpu and gpu_driver_present():
        mappers.append("gpu")
    scenes = {m: VtkScene(m, data, info, table, value_range, camera, size, step, unit, geometry) for m in mappers}
    prepare_ms = {m: scenes[m].render_ms() for m in mappers}  # first frame: min/max volume, tables, upload

    bench_cmd = [tvray, "bench", a.input, "--tf", a.tf, "--range", f"{value_range[0]}:{value_range[1]}",
                 "--sizes", f"{size[0]}x{size[1]}", "--cameras", os.path.join(workdir, "cameras.json"),
                 "--repeat", str(a.frames), "--step", repr(step), "--opacity-unit", repr(unit),
                 "--ert", repr(VTK_ERT), "--structures", a.structures, "--max-depths", "18",
                 "--node-layouts", "compact2", "--slab-searches", "summed", "--mixed-leaves", "dda",
                 "--build-repeat", "1", "--shade", "off"]
    cell_sizes = [int(c) for c in a.cell_sizes.split(",")]
    tv_rounds, vtk_rounds = {}, {m: [] for m in mappers}
    tv_last = None
    for r in range(a.rounds):
        last = []
        for i, cs in enumerate(cell_sizes):
            out = os.path.join(workdir, f"bench_{r}_{cs}.json")
            p = subprocess.run(bench_cmd + ["--cell-size", str(cs), "--json", out], capture_output=True, text=True)
            if p.returncode != 0:
                die(f"tvray bench failed: {p.stderr.strip()}")
            doc = json.load(open(out))
            # naive does not depend on the cell size: timed once per round
            last += [res for res in doc["results"] if i == 0 or res["structure"] != "naive"]
        tv_last = dict(doc, results=last)
        for res in tv_last["results"]:
            tv_rounds.setdefault(config_name(res, cell_sizes), []).append(res["render_ms"])
        for m in mappers:
            vtk_rounds[m].append(statistics.median(scenes[m].render_ms() for _ in range(a.frames)))
        print(f"bench_peers: round {r + 1}/{a.rounds}: "
              + ", ".join(f"{k} {v[-1]:.0f} ms" for k, v in list(tv_rounds.items()) + list(vtk_rounds.items())),
              file=sys.stderr)

    exact, cell_size_of = {}, {}
    for res in tv_last["results"]:
        exact[config_name(res, cell_sizes)] = bool(res.get("bitwise_equal_naive", res["structure"] == "naive"))
        cell_size_of[config_name(res, cell_sizes)] = res.get("cell_size", 0)
    tv_median = {k: statistics.median(v) for k, v in tv_rounds.items()}
    fastest = min((k for k in tv_median if exact[k]), key=lambda k: tv_median[k])
    vtk_median = {m: statistics.median(v) for m, v in vtk_rounds.items()}

    # Images: tvray's fastest exact configuration against each VTK mapper.
    structure, _, traversal = fastest.split("@")[0].partition("/")
    tv_img = tvray_image(tvray, a.input, a.tf, value_range, cam_file, size, step, unit, VTK_ERT, structure, traversal,
                         cell_size_of[fastest] if structure != "naive" else 0, workdir)
    diffs = {}
    for m in mappers:
        vimg = scenes[m].image()
        diffs[m] = {"mean_abs_rgb": float(abs(vimg - tv_img).mean()), "max_abs_rgb": float(abs(vimg - tv_img).max()),
                    "mean_rgb_tvray": float(tv_img.mean()), "mean_rgb_vtk": float(vimg.mean())}
        if a.images:
            save_png(os.path.join(a.images, f"vtk_{m}.png"), vimg)
    if a.images:
        save_png(os.path.join(a.images, f"tvray_{structure}.png"), tv_img)

    doc = {
        "input": a.input, "dims": info["dims"], "type": info["type"], "transfer_function": a.tf,
        "range": value_range, "size": size, "camera": camera, "step_tvray": step, "sample_distance_vtk":
        geometry.distance_to_vtk(step), "opacity_unit_tvray": unit, "ert": VTK_ERT, "frames": a.frames,
        "rounds": a.rounds, "tvray_device": tv_last["device"], "vtk_version": __import__("vtk").vtkVersion.GetVTKVersion(),
        "tvray_render_ms": tv_median, "tvray_render_ms_rounds": tv_rounds, "tvray_exact": exact,
        "tvray_fastest_exact": fastest, "tvray_cell_sizes": cell_sizes, "tvray_build_ms": {
            config_name(res, cell_sizes): res.get("build_ms", 0.0) for res in tv_last["results"]},
        "vtk_render_ms": vtk_median, "vtk_render_ms_rounds": vtk_rounds, "vtk_first_frame_ms": prepare_ms,
        "speedup_vs_vtk": {m: vtk_median[m] / tv_median[fastest] for m in mappers},
        "image_difference": diffs, "empty_fraction": info["steps"][0]["empty_fraction"],
    }
    os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
    tmp = a.json + ".tmp"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=1)
    os.replace(tmp, a.json)
    for m in mappers:
        print(f"bench_peers: {os.path.basename(a.input)} {size[0]}x{size[1]}: tvray {fastest} "
              f"{tv_median[fastest]:.0f} ms, VTK {m} {vtk_median[m]:.0f} ms: {vtk_median[m] / tv_median[fastest]:.2f}x; "
              f"mean |RGB diff| {diffs[m]['mean_abs_rgb']:.4f}")
    if a.chart:
        chart(doc, a.chart)


def save_png(path, rgb):
    import numpy as np
    from PIL import Image

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    Image.fromarray((np.clip(rgb, 0, 1) * 255 + 0.5).astype("uint8")).save(path)


def chart(doc, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [f"tvray {k}" for k in doc["tvray_render_ms"]] + [f"VTK {m}" for m in doc["vtk_render_ms"]]
    values = list(doc["tvray_render_ms"].values()) + list(doc["vtk_render_ms"].values())
    colours = ["tab:blue"] * len(doc["tvray_render_ms"]) + ["tab:orange"] * len(doc["vtk_render_ms"])
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(names) + 1.5))
    ax.barh(names, values, color=colours)
    for y, v in enumerate(values):
        ax.text(v, y, f" {v:.0f}", va="center", fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("render ms per frame (median)")
    ax.set_title(f"{os.path.basename(doc['input'])} at {doc['size'][0]}x{doc['size'][1]}, {doc['tvray_device']}",
                 fontsize=9)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
