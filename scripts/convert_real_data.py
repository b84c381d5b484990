#!/usr/bin/env python3
"""Converts the real data sets that scripts/fetch-real-data.sh downloads into
tvray's raw + JSON sidecar form (x fastest, then y, z, t; little endian).

Standard library only, so it runs on a bare Debian 12 python3. Usage:

  convert_real_data.py cranium Cranium.inv3 OUT_DIR        # InVesalius project (tar.gz)
  convert_real_data.py ocean ocean_atlas_subset.nc OUT_DIR  # NetCDF-3 classic
  convert_real_data.py fmri example4d.nii.gz OUT_DIR        # NIfTI-1 (.nii or .nii.gz)

Each writes NAME.raw and NAME.json under temporary names and renames them, so
an interrupted run never leaves a half file. The value mappings reproduce the
reference conversion bit for bit (the ocean map is computed in float32 on
purpose: that is how the reference was made, and rounding in float64 moves
two voxels by one level).
"""
import array
import gzip
import json
import math
import os
import plistlib
import struct
import sys
import tarfile

LITTLE = sys.byteorder == "little"


def fail(msg):
    sys.exit("convert_real_data.py: error: " + msg)


def f32(x):
    """Rounds a Python float to float32, as one numpy float32 operation would."""
    return struct.unpack("f", struct.pack("f", x))[0]


# ---- shared statistics and writer ---------------------------------------------------


def emptiness(values, dims, steps):
    """How much of the data is (near) empty: voxel fractions below 1 % / 5 % of
    the range and the fraction of 16^3 / 8^3 bricks (edge bricks partial)
    whose maximum is below 5 %, pooled over all time steps."""
    lo, hi = float(min(values)), float(max(values))
    n = len(values)
    thr1, thr5 = lo + 0.01 * (hi - lo), lo + 0.05 * (hi - lo)
    out = {
        "lo": lo,
        "hi": hi,
        "frac_below_1pct": sum(1 for v in values if v < thr1) / n,
        "frac_below_5pct": sum(1 for v in values if v < thr5) / n,
    }
    X, Y, Z = dims
    for B in (16, 8):
        nbx, nby, nbz = -(-X // B), -(-Y // B), -(-Z // B)
        empty = 0
        for t in range(steps):
            mx = [-math.inf] * (nbx * nby * nbz)
            base_t = t * X * Y * Z
            for z in range(Z):
                for y in range(Y):
                    row = base_t + (z * Y + y) * X
                    b = ((z // B) * nby + y // B) * nbx
                    for bx in range(nbx):
                        m = max(values[row + bx * B : row + min(X, (bx + 1) * B)])
                        if m > mx[b + bx]:
                            mx[b + bx] = m
            empty += sum(1 for m in mx if m < thr5)
        out["empty_bricks_%d^3_at_5pct" % B] = empty / (nbx * nby * nbz * steps)
    return out


def write_pair(out_dir, name, values, meta):
    """values: an array.array of the final dtype; meta: the sidecar, in order."""
    os.makedirs(out_dir, exist_ok=True)
    raw_path = os.path.join(out_dir, name + ".raw")
    json_path = os.path.join(out_dir, name + ".json")
    data = array.array(values.typecode, values)
    if not LITTLE:
        data.byteswap()
    for path, payload in ((raw_path, data.tobytes()), (json_path, json.dumps(meta, indent=2).encode())):
        tmp = path + ".tmp"
        with open(tmp, "wb") as f:
            f.write(payload)
        os.replace(tmp, path)
        print("  wrote %s (%d bytes)" % (path, len(payload)))


def sidecar(name, dims, dtype, spacing, steps, values, fields):
    meta = {
        "file": name + ".raw",
        "dims": list(dims),
        "dtype": dtype,
        "endianness": "little",
        "layout": "x fastest, then y, then z, then t (volumes back to back)" if steps > 1 else "x fastest, then y, then z",
        "spacing": list(spacing),
        "time_steps": steps,
        "bytes": len(values) * values.itemsize,
        "value_range": [float(min(values)), float(max(values))],
    }
    meta.update(fields)
    return meta


# ---- InVesalius project: head CT -----------------------------------------------------


def convert_cranium(src, out_dir, package="invesalius-examples 3.1.99998-4"):
    # An .inv3 is a tar.gz: main.plist gives shape (z, y, x), dtype and spacing
    # of matrix.dat, a raw array in C order (x fastest), native (little) endian.
    with tarfile.open(src, "r:gz") as tar:
        members = {os.path.basename(m.name): m for m in tar.getmembers() if m.isfile()}
        if "main.plist" not in members:
            fail(src + ": no main.plist inside (not an InVesalius project?)")
        plist = plistlib.loads(tar.extractfile(members["main.plist"]).read())
        mat = plist["matrix"]
        if mat["dtype"] != "int16":
            fail("%s: matrix dtype %s, expected int16" % (src, mat["dtype"]))
        member = members.get(mat["filename"])
        if member is None:
            fail("%s: %s named by main.plist is missing" % (src, mat["filename"]))
        raw = tar.extractfile(member).read()
        inner = member.name
    z, y, x = mat["shape"]
    if len(raw) != x * y * z * 2:
        fail("%s: %s has %d bytes but shape %s int16 needs %d" % (src, inner, len(raw), mat["shape"], x * y * z * 2))
    hu = array.array("h")
    hu.frombytes(raw)
    if not LITTLE:
        hu.byteswap()
    # HU + 1024 so that air is ~0 and the type is unsigned; the range fits uint16.
    if min(hu) < -1024:
        fail("%s: HU below -1024 (%d) would not fit uint16 after +1024" % (src, min(hu)))
    values = array.array("H", [v + 1024 for v in hu])
    name = "cranium_ct_%dx%dx%d_uint16" % (x, y, z)
    sr = plist.get("scalar_range", [min(hu), max(hu)])
    spacing = [float(s) for s in plist["spacing"]]
    meta = sidecar(name, (x, y, z), "uint16", spacing, 1, values, {
        "source": "Debian bookworm package %s, /usr/share/doc/invesalius-examples/examples/%s (tar.gz; %s, shape/spacing from main.plist)"
                  % (package, os.path.basename(src), inner),
        "description": "%s: clinical head CT (skull in air), original int16 Hounsfield units" % plist.get("name", "CT"),
        "value_mapping": "uint16 = HU + 1024 (air ~ 0, water = 1024, bone > 1250); original HU range [%d, %d]" % (sr[0], sr[1]),
        "license": "GPL-2 (debian/copyright of invesalius-examples, 'Files: *')",
    })
    meta["emptiness"] = emptiness(values, (x, y, z), 1)
    write_pair(out_dir, name, values, meta)


# ---- NetCDF-3 classic: ocean temperature -----------------------------------------------

NC_TYPES = {1: ("b", 1), 2: ("c", 1), 3: ("h", 2), 4: ("i", 4), 5: ("f", 4), 6: ("d", 8)}


def read_netcdf3(path):
    """Minimal reader of the NetCDF classic / 64-bit-offset format (big endian)."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:3] != b"CDF" or data[3] not in (1, 2):
        fail("%s: not a NetCDF-3 classic file (magic %r; NetCDF-4/HDF5 is not supported)" % (path, data[:4]))
    pos = [4]

    def u32():
        v = struct.unpack_from(">I", data, pos[0])[0]
        pos[0] += 4
        return v

    def u64():
        v = struct.unpack_from(">Q", data, pos[0])[0]
        pos[0] += 8
        return v

    def name():
        n = u32()
        s = data[pos[0] : pos[0] + n].decode()
        pos[0] += (n + 3) // 4 * 4
        return s

    def values(t, n):
        code, size = NC_TYPES[t]
        raw = data[pos[0] : pos[0] + n * size]
        pos[0] += (n * size + 3) // 4 * 4
        if t == 2:
            return raw.rstrip(b"\0").decode("latin-1")
        return list(struct.unpack(">%d%s" % (n, code), raw))

    def attrs():
        u32()  # NC_ATTRIBUTE tag (or ABSENT)
        out = {}
        for _ in range(u32()):
            k = name()
            t = u32()
            out[k] = values(t, u32())
        return out

    numrecs = u32()
    u32()
    dims = [(name(), u32()) for _ in range(u32())]
    attrs()
    u32()
    variables = {}
    for _ in range(u32()):
        vn = name()
        ids = [u32() for _ in range(u32())]
        va = attrs()
        t = u32()
        vsize = u32()
        begin = u64() if data[3] == 2 else u32()
        variables[vn] = {"dims": [dims[i] for i in ids], "attrs": va, "type": t, "vsize": vsize, "begin": begin}
    # Records interleave all record variables; a lone record variable is unpadded.
    record_vars = [v for v in variables.values() if v["dims"] and v["dims"][0][1] == 0]
    recsize = sum(v["vsize"] for v in record_vars)
    if len(record_vars) == 1:
        v = record_vars[0]
        recsize = math.prod(n for _, n in v["dims"][1:]) * NC_TYPES[v["type"]][1]

    def read_var(vn, typecode):
        v = variables[vn]
        code, size = NC_TYPES[v["type"]]
        if code != typecode:
            fail("%s: variable %s has type %s, expected %s" % (path, vn, code, typecode))
        shape = [numrecs if n == 0 else n for _, n in v["dims"]]
        out = array.array(typecode)
        if v["dims"] and v["dims"][0][1] == 0:
            per = math.prod(shape[1:]) * size
            for r in range(numrecs):
                out.frombytes(data[v["begin"] + r * recsize : v["begin"] + r * recsize + per])
        else:
            out.frombytes(data[v["begin"] : v["begin"] + math.prod(shape) * size])
        if len(out) != math.prod(shape):
            fail("%s: variable %s is truncated" % (path, vn))
        if LITTLE:
            out.byteswap()
        return out, shape

    return variables, read_var


def convert_ocean(src, out_dir, package="ferret-datasets 7.6.0-5"):
    variables, read_var = read_netcdf3(src)
    if "TEMP" not in variables:
        fail(src + ": no TEMP variable")
    dim_names = [n for n, _ in variables["TEMP"]["dims"]]
    temp, shape = read_var("TEMP", "f")
    nt, nz, ny, nx = shape
    fill = f32(variables["TEMP"]["attrs"].get("_FillValue", variables["TEMP"]["attrs"].get("missing_value"))[0])
    good = [v for v in temp if v != fill and math.isfinite(v)]
    lo, hi = -3.0, max(good)  # -3 degC: a round floor just below sea water's freezing point
    if min(good) < lo:
        fail("%s: temperature %g below the mapped floor %g" % (src, min(good), lo))
    # 0 = missing, 1..255 = lo..hi; float32 steps and round-half-even like numpy's rint.
    span = f32(hi - lo)
    values = array.array("B", [0 if (v == fill or not math.isfinite(v)) else 1 + round(f32(f32(f32(v - lo) / span) * 254))
                               for v in temp])
    depth, _ = read_var(dim_names[1], "d")
    lon, _ = read_var(dim_names[3], "d")
    lat, _ = read_var(dim_names[2], "d")
    name = "ocean_temp_4d_%dx%dx%dx%d_uint8" % (nx, ny, nz, nt)
    meta = sidecar(name, (nx, ny, nz), "uint8", [1.0, 1.0, 2.0], nt, values, {
        "source": "Debian bookworm package %s, /usr/share/ferret-vis/data/%s (variable TEMP, dims %s)"
                  % (package, os.path.basename(src), " x ".join(dim_names)),
        "axes": "x = longitude from %gE eastwards, y = latitude from %gS northwards, z = depth (index 0 = surface)"
                % (lon[0], -lat[0]),
        "description": "Monthly climatological ocean temperature (NOAA ocean atlas subset), %d monthly time steps, "
                       "%d depth levels %g..%g m (z index 0 = surface), 2-degree global grid; land and below-sea-floor "
                       "cells are missing (stored as 0)" % (nt, nz, depth[0], depth[-1]),
        "value_mapping": "0 = missing; 1..255 = linear map of [%.3f, %.3f] degC" % (lo, hi),
        "spacing_note": "nominal display spacing; true grid: x,y 2-degree cells, z levels uneven (see depth_m); spacing is not physical",
        "depth_m": list(depth),
        "lon_first_last": [lon[0], lon[-1]],
        "lat_first_last": [lat[0], lat[-1]],
        "time": "12 monthly climatology steps (Jan..Dec)",
        "license": "Ferret License Agreement (open source, public domain, NOAA/PMEL; debian/copyright of ferret)",
    })
    meta["emptiness"] = emptiness(values, (nx, ny, nz), nt)
    meta["emptiness"]["frac_missing_land_or_below_seafloor"] = values.count(0) / len(values)
    write_pair(out_dir, name, values, meta)


# ---- NIfTI-1: fMRI series ----------------------------------------------------------------


def convert_fmri(src, out_dir, package="nibabel 5.5.0"):
    opener = gzip.open if src.endswith(".gz") else open
    with opener(src, "rb") as f:
        data = f.read()
    if len(data) < 348:
        fail(src + ": truncated NIfTI header")
    e = "<" if struct.unpack_from("<i", data, 0)[0] == 348 else ">"
    if struct.unpack_from(e + "i", data, 0)[0] != 348 or data[344:348] != b"n+1\0":
        fail(src + ": not a single-file NIfTI-1 image")
    dim = struct.unpack_from(e + "8h", data, 40)
    datatype = struct.unpack_from(e + "h", data, 70)[0]
    pixdim = struct.unpack_from(e + "8f", data, 76)
    vox_offset, slope, inter = struct.unpack_from(e + "3f", data, 108)
    srow = struct.unpack_from(e + "12f", data, 280)
    if dim[0] != 4 or datatype != 4:
        fail("%s: expected a 4-D int16 series, found dim %s datatype %d" % (src, dim[:dim[0] + 1], datatype))
    x, y, z, t = dim[1:5]
    n = x * y * z * t
    raw = array.array("h")
    raw.frombytes(data[int(vox_offset) : int(vox_offset) + 2 * n])
    if len(raw) != n:
        fail(src + ": data shorter than the header says")
    if (e == "<") != LITTLE:
        raw.byteswap()
    if slope not in (0.0, 1.0) or inter != 0.0 or min(raw) < 0:
        fail("%s: expected unscaled non-negative int16 (slope %g, inter %g, min %d)" % (src, slope, inter, min(raw)))
    values = array.array("H", raw)  # all >= 0: the same numbers as uint16
    name = "fmri_example4d_%dx%dx%dx%d_uint16" % (x, y, z, t)
    meta = sidecar(name, (x, y, z), "uint16", [abs(p) for p in pixdim[1:4]], t, values, {
        "source": "PyPI wheel %s, nibabel/tests/data/%s (also in Debian python3-nibabel 5.0.0-2)" % (package, os.path.basename(src)),
        "description": "Real BOLD fMRI EPI series (head), %d time points, TR = %g s" % (t, pixdim[4] / 1000.0),
        "nifti_affine": [list(srow[0:4]), list(srow[4:8]), list(srow[8:12]), [0.0, 0.0, 0.0, 1.0]],
        "value_mapping": "original int16 intensities (all >= 0)",
        "license": "MIT (nibabel COPYING)",
    })
    meta["emptiness"] = emptiness(values, (x, y, z), t)
    write_pair(out_dir, name, values, meta)


def main(argv):
    kinds = {"cranium": convert_cranium, "ocean": convert_ocean, "fmri": convert_fmri}
    if len(argv) not in (4, 5) or argv[1] not in kinds:
        sys.exit("usage: convert_real_data.py {cranium|ocean|fmri} SOURCE_FILE OUT_DIR [PACKAGE_AND_VERSION]")
    if not os.path.isfile(argv[2]):
        fail(argv[2] + ": file not found")
    print("converting %s -> %s/" % (argv[2], argv[3]))
    kinds[argv[1]](argv[2], argv[3], *argv[4:])


if __name__ == "__main__":
    main(sys.argv)
