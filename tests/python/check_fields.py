"""Reads a run's field files back with VTK's own reader (vtkHDFReader, what ParaView uses) and checks
them against the run's summary.json, history.csv and profile.csv.

    python check_fields.py cube DIR        frames vs history.csv: the joint's area-weighted mean opening
                                           and normal stress (u_n, sigma_n) and the count of softened
                                           sub-contacts (damaged_now)
    python check_fields.py cylinder DIR T  last frame vs profile.csv written per zone (bins = 0):
                                           r, T (above the reference T, K), sigma_r, sigma_theta, sigma_z
                                           of every zone

Prints one line per check and exits non-zero on the first mismatch. Used by tests/fields.rs.
"""
import csv
import json
import math
import os
import sys

import numpy as np
# Only the modules needed: no rendering (no OpenGL or X libraries on a CI machine).
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import VTK_TETRA
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
from vtkmodules.vtkFiltersVerdict import vtkCellSizeFilter
from vtkmodules.vtkIOHDF import vtkHDFReader

TENSION_SOFT = 2


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def reader(path):
    r = vtkHDFReader()
    if not r.CanReadFile(path):
        fail(f"{path}: vtkHDFReader cannot read it")
    r.SetFileName(path)
    r.UpdateInformation()
    info = r.GetOutputInformation(0)
    times = info.Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS()) or ()
    return r, list(times)


def frame(r, k):
    r.SetStep(k)
    r.Update()
    return r.GetOutput()


def cells(o, name):
    a = o.GetCellData().GetArray(name)
    if a is None:
        fail(f"no cell array {name}")
    return vtk_to_numpy(a)


def points(o, name):
    a = o.GetPointData().GetArray(name)
    if a is None:
        fail(f"no point array {name}")
    return vtk_to_numpy(a)


def close(a, b, rel, what):
    if not abs(a - b) <= rel * max(abs(a), abs(b)) + 1e-300:
        fail(f"{what}: fields {a!r} vs {b!r}")


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def counts(out, blocks, joints):
    s = json.load(open(os.path.join(out, "summary.json")))["counts"]
    b, j = frame(blocks, 0), frame(joints, 0)
    if b.GetNumberOfPoints() != s["gridpoints"]:
        fail(f"blocks: {b.GetNumberOfPoints()} points, summary {s['gridpoints']} gridpoints")
    if b.GetNumberOfCells() < s["zones"]:
        fail(f"blocks: {b.GetNumberOfCells()} cells, summary {s['zones']} zones")
    if j.GetNumberOfCells() != s["subcontacts"]:
        fail(f"joints: {j.GetNumberOfCells()} cells, summary {s['subcontacts']} sub-contacts")
    print(f"counts: {b.GetNumberOfPoints()} points, {b.GetNumberOfCells()} cells, {j.GetNumberOfCells()} joint polygons")
    return s


def check_cube(out):
    blocks, bt = reader(os.path.join(out, "fields", "blocks.vtkhdf"))
    joints, jt = reader(os.path.join(out, "fields", "joints.vtkhdf"))
    if bt != jt or len(bt) < 3:
        fail(f"time steps: blocks {bt[:5]}..., joints {jt[:5]}...")
    counts(out, blocks, joints)
    head, rows = read_csv(os.path.join(out, "history.csv"))
    col = {n: i for i, n in enumerate(head)}
    by_time = {float(r[col["time"]]): r for r in rows}
    matched = 0
    for k, t in enumerate(jt):
        o = frame(joints, k)
        area = cells(o, "area")
        # The polygons stand for the area shares: VTK's own polygon areas must agree.
        sizes = vtkCellSizeFilter()
        sizes.SetInputData(o)
        sizes.Update()
        poly = vtk_to_numpy(sizes.GetOutput().GetCellData().GetArray("Area"))
        if np.max(np.abs(poly - area) / area) > 1e-9:
            fail(f"frame {k}: polygon areas differ from the area shares by {np.max(np.abs(poly - area) / area)}")
        if t not in by_time:
            continue
        r = by_time[t]
        u = float(np.sum(area * cells(o, "opening")) / np.sum(area))
        s = float(np.sum(area * cells(o, "normal_stress")) / np.sum(area))
        soft = int(np.sum((cells(o, "state_now") & TENSION_SOFT) != 0))
        close(u, float(r[col["u_n"]]), 1e-12, f"frame {k} (t = {t}) u_n")
        close(s, float(r[col["sigma_n"]]), 1e-12, f"frame {k} (t = {t}) sigma_n")
        if soft != int(float(r[col["damaged_now"]])):
            fail(f"frame {k}: {soft} softened sub-contacts, history {r[col['damaged_now']]}")
        b = frame(blocks, k)
        if b.GetNumberOfPoints() != len(points(b, "displacement")):
            fail("blocks: displacement rows")
        matched += 1
    if matched < 3:
        fail(f"only {matched} frames at recorded steps")
    print(f"cube: {matched} of {len(jt)} frames match history.csv (u_n, sigma_n to 1e-12, damaged_now exactly)")


def check_cylinder(out, t_ref):
    blocks, bt = reader(os.path.join(out, "fields", "blocks.vtkhdf"))
    joints, _ = reader(os.path.join(out, "fields", "joints.vtkhdf"))
    counts(out, blocks, joints)
    o = frame(blocks, len(bt) - 1)
    x = vtk_to_numpy(o.GetPoints().GetData()) - points(o, "displacement")  # reference positions
    temp = points(o, "temperature")
    stress = cells(o, "stress")
    conn = vtk_to_numpy(o.GetCells().GetConnectivityArray())
    offs = vtk_to_numpy(o.GetCells().GetOffsetsArray())
    types = vtk_to_numpy(o.GetCellTypes())
    mine = []
    for c in range(o.GetNumberOfCells()):
        if types[c] != VTK_TETRA:
            continue
        ids = conn[offs[c]:offs[c + 1]]
        p = x[ids].mean(axis=0)
        r = math.hypot(p[0], p[1])
        cs, sn = p[0] / r, p[1] / r
        sxx, syy, szz, sxy = stress[c][0], stress[c][1], stress[c][2], stress[c][3]
        sr = cs * cs * sxx + sn * sn * syy + 2 * cs * sn * sxy
        st = sn * sn * sxx + cs * cs * syy - 2 * cs * sn * sxy
        mine.append((r, temp[ids].mean(), sr, st, szz))
    mine.sort(key=lambda row: row[0])
    head, rows = read_csv(os.path.join(out, "profile.csv"))
    if len(rows) != len(mine):
        fail(f"{len(mine)} zones in the fields, {len(rows)} rows in profile.csv")
    # Zones at the same radius (the model is symmetric) may sort either way at round-off: each zone is
    # matched with the closest row among those within 1e-9 m of its radius.
    prof = [[float(v) for v in b] for b in rows]
    radii = np.array([b[0] for b in prof])
    scale = [1.0, 1.0, 1e6, 1e6, 1e6]
    worst = [0.0] * 5
    for a in mine:
        vals = [a[0], a[1] - t_ref, a[2], a[3], a[4]]
        lo, hi = np.searchsorted(radii, a[0] - 1e-9), np.searchsorted(radii, a[0] + 1e-9)
        if lo == hi:
            fail(f"no profile.csv row at r = {a[0]}")
        diffs = [[abs(vals[i] - prof[j][i]) / scale[i] for i in range(5)] for j in range(lo, hi)]
        best = min(diffs, key=lambda d: max(d[1:]))
        worst = [max(w, d) for w, d in zip(worst, best)]
    # r to round-off of the centroid; T to round-off of the reference; stresses to 1e-6 Pa of MPa.
    if worst[0] > 1e-12 or worst[1] > 1e-9 or max(worst[2:]) > 1e-12:
        fail(f"profile.csv vs fields: worst differences r {worst[0]}, T {worst[1]}, stresses {worst[2:]} (MPa)")
    print(f"cylinder: {len(mine)} zones match profile.csv (worst r {worst[0]:.1e} m, T {worst[1]:.1e} K, "
          f"stress {max(worst[2:]):.1e} MPa)")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "cube":
        check_cube(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "cylinder":
        check_cylinder(sys.argv[2], float(sys.argv[3]))
    else:
        print(__doc__)
        sys.exit(2)
