#!/usr/bin/env python3
"""The independent sag reference of the corpus test (tests/corpus.rs): every object of
objects.json is meshed and set down on its resting facet by softgrasp (`softgrasp mesh`), its
sag under its own weight on the default support computed by softgrasp (`softgrasp gravity`)
and by scikit-fem on the same mesh and the same fixed nodes (skfem_sag.py). Writes
skfem_reference.json: per object the node count, the fixed-node count, scikit-fem's largest
nodal displacement, its displacement at 16 nodes spread over the mesh, and how far
softgrasp's answer is from it (printed, and kept in the file).

    pip install scikit-fem==12.0.2 meshio==5.3.5 numpy scipy
    python3 make_skfem_reference.py path/to/softgrasp      # run in this folder

Deterministic for a given softgrasp mesher (the corpus test checks the node counts).
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from skfem_sag import read_msh, sag

HERE = os.path.dirname(os.path.abspath(__file__))


def flags(e):
    unit = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}[e["unit"]]
    a = ["--unit", e["unit"], "--up", e["up"]]
    if e["size_m"] is not None:
        a += ["--size", repr(e["size_m"] / unit)]
    return a


def main():
    sg = sys.argv[1]
    entries = json.load(open(os.path.join(HERE, "objects.json")))
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for e in entries:
            if e.get("skip"):
                continue
            msh = os.path.join(tmp, e["name"] + ".msh")
            subprocess.run([sg, "mesh", os.path.join(HERE, e["file"]), *flags(e), "-o", msh],
                           check=True, capture_output=True)
            m = e["material"]
            mat = ["--young", repr(m["young"]), "--poisson", repr(m["poisson"]),
                   "--density", repr(m["density"])]
            ours = json.loads(subprocess.run([sg, "gravity", msh, *mat, "--json"], check=True,
                                             capture_output=True).stdout)
            P, T = read_msh(msh)
            nodes = np.asarray(ours["nodes"])
            assert np.abs(P - nodes).max() <= 1e-12 * np.ptp(P, axis=0).max(), e["name"]
            u = sag(P, T, ours["fixed"], m["young"], m["poisson"], m["density"])
            mine = np.asarray(ours["displacement"])
            umax = float(np.linalg.norm(u, axis=1).max())
            diff = float(np.abs(u - mine).max() / umax)
            picks = np.linspace(0, len(P) - 1, 16).round().astype(int)
            out[e["name"]] = {
                "nodes": int(len(P)),
                "fixed": int(len(ours["fixed"])),
                "max_displacement": umax,
                "softgrasp_relative_difference": diff,
                "samples": [{"node": int(k), "displacement": [float(x) for x in u[k]]} for k in picks],
            }
            print(f"{e['name']:22s} {len(P):6d} nodes {len(ours['fixed']):4d} fixed  "
                  f"max |u| {umax:.6e} m  softgrasp differs by {diff:.2e} of it")
    with open(os.path.join(HERE, "skfem_reference.json"), "w", newline="\n") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")


if __name__ == "__main__":
    main()
