#!/usr/bin/env python3
"""What a Python user picks for `softgrasp gravity`: scikit-fem assembly + PARDISO solve.

Meshes a 0.1 m cube with Gmsh (about 20.8k vertices), writes it as MSH 4.1 for softgrasp,
solves the same problem with scikit-fem (linear tetrahedra, isotropic elasticity, gravity
-z, base z = 0 fixed) and pypardiso, then times the whole `softgrasp gravity` process on the
same mesh, in the same run. Prints JSON with every time and the ratio.

    pip install gmsh scikit-fem pypardiso
    python3 benches/python/gravity_skfem.py [path/to/softgrasp]

Not committed code of those projects: this script only calls their public APIs.
"""

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gmsh
import numpy as np
import pypardiso
import skfem
from skfem.helpers import ddot, sym_grad, trace
from skfem.models.elasticity import lame_parameters

E, NU, RHO, G = 5.0e4, 0.3, 30.0, 9.81
SIZE = 0.00355  # gives about 20.8k vertices on the 0.1 m cube


def make_cube(path: Path) -> tuple[np.ndarray, np.ndarray]:
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("cube")
    gmsh.model.occ.addBox(-0.05, -0.05, 0.0, 0.1, 0.1, 0.1)
    gmsh.model.occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMin", SIZE)
    gmsh.option.setNumber("Mesh.MeshSizeMax", SIZE)
    gmsh.model.addPhysicalGroup(3, [1], 1)
    gmsh.model.mesh.generate(3)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.option.setNumber("Mesh.SaveAll", 0)
    gmsh.write(str(path))
    tags, coords, _ = gmsh.model.mesh.getNodes()
    _, _, conn = gmsh.model.mesh.getElements(3)
    gmsh.finalize()
    order = np.argsort(tags)
    index = np.empty(int(tags.max()) + 1, dtype=np.int64)
    index[tags[order].astype(np.int64)] = np.arange(len(tags))
    p = coords.reshape(-1, 3)[order].T
    t = index[np.asarray(conn[0], dtype=np.int64)].reshape(-1, 4).T
    return p, t


def skfem_gravity(p: np.ndarray, t: np.ndarray) -> dict:
    t0 = time.perf_counter()
    mesh = skfem.MeshTet(p, t)
    basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP1()))
    lam, mu = lame_parameters(E, NU)

    @skfem.BilinearForm
    def stiffness(u, v, w):
        eps_u, eps_v = sym_grad(u), sym_grad(v)
        return 2.0 * mu * ddot(eps_u, eps_v) + lam * trace(eps_u) * trace(eps_v)

    @skfem.LinearForm
    def weight(v, w):
        return -RHO * G * v[2]

    K = stiffness.assemble(basis)
    f = weight.assemble(basis)
    t1 = time.perf_counter()
    base = basis.get_dofs(lambda x: np.isclose(x[2], 0.0)).all()
    A, b, x, interior = skfem.condense(K, f, D=base)
    A = A.tocsr()
    t2 = time.perf_counter()
    u = pypardiso.spsolve(A, b)
    t3 = time.perf_counter()
    full = np.zeros(K.shape[0])
    full[interior] = u
    return {
        "vertices": int(p.shape[1]),
        "tetrahedra": int(t.shape[1]),
        "dofs": int(K.shape[0]),
        "assembly_s": t1 - t0,
        "condense_s": t2 - t1,
        "pardiso_solve_s": t3 - t2,
        "whole_s": t3 - t0,
        "max_displacement": float(np.abs(full).max()),
    }


def main() -> None:
    exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/softgrasp"
    with tempfile.TemporaryDirectory() as tmp:
        msh = Path(tmp) / "cube_gmsh.msh"
        p, t = make_cube(msh)
        python = skfem_gravity(p, t)
        args = [exe, "gravity", str(msh), "--young", str(E), "--poisson", str(NU), "--density", str(RHO), "--json"]
        start = time.perf_counter()
        out = subprocess.run(args, check=True, capture_output=True)
        whole = time.perf_counter() - start
        ours = json.loads(out.stdout)
        bench = subprocess.run(
            [exe, "bench", "fem3d", "--mesh", str(msh), "--reps", "1", "--json"], check=True, capture_output=True
        )
        row = json.loads(bench.stdout)["rows"][0]
    # The factorization and solve `softgrasp gravity` runs: single precision refined in double
    # for large factors ("mixed"), double otherwise.
    mixed = row.get("precision") == "mixed"
    factor_and_solve = (
        row["mixed_numeric_s"] + row["mixed_solve_s"] if mixed else row["numeric_s"] + row["solve_s"]
    )
    report = {
        "skfem_pardiso": python,
        "softgrasp": {
            "whole_process_s": whole,
            "precision": row.get("precision", "double"),
            "factor_and_solve_s": factor_and_solve,
            "double_factor_and_solve_s": row["numeric_s"] + row["solve_s"],
            "bench_row": row,
            "max_displacement": ours["max_displacement"],
        },
        "whole_ratio": python["whole_s"] / whole,
        "solve_ratio": python["pardiso_solve_s"] / factor_and_solve,
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
