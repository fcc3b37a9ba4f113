#!/usr/bin/env python3
"""Independent reference for the sag of a solid under its own weight.

Linear elasticity with P1 tetrahedra in scikit-fem (ElementVector(ElementTetP1())),
Lame parameters from E and nu (3D), body force -rho*g along z (g = 9.81 m/s^2),
u = 0 on the given nodes, solved with scipy.sparse.linalg.spsolve (skfem.solve).

    pip install scikit-fem==12.0.2 meshio==5.3.5 numpy scipy   # (gmsh==4.15.2 for --selftest)

Library use:
    from skfem_sag import sag
    u = sag(points, tets, fixed, E, nu, rho)   # points n x 3 (m), tets m x 4 (0-based) -> n x 3 (m)

Command line (compare with the JSON that the Rust program prints):
    python3 skfem_sag.py MESH.msh --young E --poisson NU --density RHO --fixed-json FILE.json
FILE.json holds "nodes" [[x,y,z],...] (m), "displacement" [[ux,uy,uz],...] (m) and
"fixed" [0-based node indices], all in the node order of MESH.msh. MESH.msh is read with
meshio (MSH 2.2 or 4.1; only its 4-node tetrahedra are used); meshio numbers the nodes
0..n-1 in the order they appear in the file and maps the element node *tags* to those
indices, so tags need not be 1..n nor sorted. Prints JSON:
    {"max_displacement": max_i |u_skfem_i|,
     "max_abs_difference": max_i |u_skfem_i - u_json_i|,
     "relative_difference": max_abs_difference / max_displacement, ...}
where |.| is the Euclidean norm of a node's displacement vector (the largest single
component difference is printed too, as "max_component_difference").
Exit status 0 if the points match "nodes" (to 1e-12 relative to the mesh size), 2 if not.

    python3 skfem_sag.py --selftest     # validation: column vs 1D solution, symmetry, tag mapping
"""
import argparse
import json
import sys

import numpy as np

G = 9.81


def sag(points, tets, fixed, E, nu, rho, g=G):
    """Displacement (n x 3, metres) of the tet mesh under its own weight."""
    from skfem import Basis, ElementTetP1, ElementVector, LinearForm, MeshTet, asm, condense, solve
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    P = np.asarray(points, float)
    T = np.asarray(tets, np.int64)
    n = len(P)
    used = np.zeros(n, bool)
    used[T.ravel()] = True
    # skfem wants positively oriented tets only for nothing here (P1 integrals use |det J|),
    # but keep the input order as given: no renumbering, so dof i <-> node i.
    mesh = MeshTet(P.T.copy(), T.T.copy(), validate=True)
    basis = Basis(mesh, ElementVector(ElementTetP1()))
    K = asm(linear_elasticity(*lame_parameters(E, nu)), basis)

    @LinearForm
    def weight(v, w):
        return -rho * g * v.value[2]

    f = asm(weight, basis)
    nd = basis.nodal_dofs            # 3 x n: nd[c, i] = dof of component c at node i
    fixed = np.asarray(sorted(set(int(i) for i in fixed)), np.int64)
    if fixed.size == 0:
        raise ValueError("no fixed node: the problem is singular")
    # nodes that belong to no tet have no stiffness: hold them at 0 as well
    hold = np.union1d(fixed, np.flatnonzero(~used))
    D = nd[:, hold].ravel()
    x = solve(*condense(K, f, D=D))
    return np.ascontiguousarray(x[nd].T)


def read_msh(path):
    import meshio
    m = meshio.read(path)
    blocks = [c.data for c in m.cells if c.type == "tetra"]
    if not blocks:
        raise SystemExit(f"{path}: no 4-node tetrahedra")
    return np.asarray(m.points, float)[:, :3], np.concatenate(blocks).astype(np.int64)


def compare(u, uj):
    nrm = np.linalg.norm(u, axis=1)
    d = np.linalg.norm(u - uj, axis=1)
    umax = float(nrm.max())
    return {"max_displacement": umax,
            "max_abs_difference": float(d.max()),
            "relative_difference": float(d.max() / umax) if umax > 0 else float("inf"),
            "max_component_difference": float(np.abs(u - uj).max()),
            "min_uz_skfem": float(u[:, 2].min())}


def cli(args):
    P, T = read_msh(args.mesh)
    data = json.load(open(args.fixed_json))
    nodes = np.asarray(data["nodes"], float)
    uj = np.asarray(data["displacement"], float)
    fixed = data["fixed"]
    L = float(np.ptp(P, axis=0).max())
    out = {"mesh": args.mesh, "nodes": int(len(P)), "tets": int(len(T)), "fixed": len(set(fixed))}
    if nodes.shape != P.shape:
        out["error"] = f"'nodes' has shape {list(nodes.shape)}, the mesh has {list(P.shape)}"
        print(json.dumps(out))
        return 2
    dev = float(np.abs(nodes - P).max())
    out["max_node_deviation"] = dev
    if dev > 1e-12 * L:
        out["error"] = "points differ from 'nodes' by more than 1e-12 relative"
        print(json.dumps(out))
        return 2
    u = sag(P, T, fixed, args.young, args.poisson, args.density)
    out.update(compare(u, uj))
    print(json.dumps(out))
    return 0


# ----------------------------------------------------------------- self test
def gmsh_column(w=0.02, H=0.1, h=0.005):
    import gmsh
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.RandomFactor", 1e-9)
    gmsh.model.occ.addBox(-w / 2, -w / 2, 0, w, w, H)
    gmsh.model.occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    gmsh.option.setNumber("Mesh.MeshSizeMin", h)
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)
    gmsh.model.addPhysicalGroup(3, [1], 1)
    gmsh.model.mesh.generate(3)
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    order = np.argsort(tags)
    tags, xyz = tags[order], xyz.reshape(-1, 3)[order]
    _, nt = gmsh.model.mesh.getElementsByType(4)
    T = np.searchsorted(tags, nt.reshape(-1, 4))
    gmsh.finalize()
    return xyz, T


def write_msh22_shuffled(path, P, T, seed=0):
    """MSH 2.2 with non-contiguous node tags listed in a shuffled order."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(P))           # file line k holds node perm[k]
    tag = 7 + 3 * np.arange(len(P))          # tag of node i (gaps, not 1..n)
    rng.shuffle(tag)
    with open(path, "w") as fh:
        fh.write("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n%d\n" % len(P))
        for k in perm:
            fh.write("%d %.17g %.17g %.17g\n" % (tag[k], *P[k]))
        fh.write("$EndNodes\n$Elements\n%d\n" % len(T))
        for e, t in enumerate(T):
            fh.write("%d 4 2 1 1 %d %d %d %d\n" % (e + 1, *tag[t]))
        fh.write("$EndElements\n")
    return perm   # meshio point j == original node perm[j]


def selftest():
    import os
    import subprocess
    import tempfile
    E, rho, H = 1.0e5, 1000.0, 0.1
    res = {}
    P, T = gmsh_column(h=0.005)
    base = np.flatnonzero(np.abs(P[:, 2]) < 1e-12)
    z = P[:, 2]
    exact = -rho * G * (H * z - z ** 2 / 2) / E
    u0 = sag(P, T, base, E, 0.0, rho)
    res["column_h5mm"] = {"nodes": len(P), "tets": len(T), "fixed": len(base),
                          "tip_exact": -rho * G * H ** 2 / (2 * E),
                          "tip_min_uz": float(u0[:, 2].min()),
                          "max_abs_err_uz_rel": float(np.abs(u0[:, 2] - exact).max() / np.abs(exact).max()),
                          "max_abs_uxy_over_tip": float(np.abs(u0[:, :2]).max() / np.abs(exact).max())}
    P2, T2 = gmsh_column(h=0.0025)
    base2 = np.flatnonzero(np.abs(P2[:, 2]) < 1e-12)
    z2 = P2[:, 2]
    exact2 = -rho * G * (H * z2 - z2 ** 2 / 2) / E
    u2 = sag(P2, T2, base2, E, 0.0, rho)
    res["column_h2.5mm"] = {"nodes": len(P2), "tets": len(T2),
                            "max_abs_err_uz_rel": float(np.abs(u2[:, 2] - exact2).max() / np.abs(exact2).max())}
    # rotation about z by 90 degrees: u(R p) = R u(p) (same mesh, rotated)
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    u3 = sag(P, T, base, E, 0.3, rho)
    u3r = sag(P @ R.T, T, base, E, 0.3, rho)
    res["rotation_z90_nu0.3"] = float(np.abs(u3r - u3 @ R.T).max() / np.abs(u3).max())
    # mirror x -> -x (tets re-oriented): u_x flips sign, u_y, u_z unchanged
    M = np.diag([-1.0, 1.0, 1.0])
    u3m = sag(P @ M, T[:, [0, 2, 1, 3]], base, E, 0.3, rho)
    res["mirror_x_nu0.3"] = float(np.abs(u3m - u3 @ M).max() / np.abs(u3).max())
    # node permutation: same solution, permuted
    rng = np.random.default_rng(1)
    p = rng.permutation(len(P))
    inv = np.argsort(p)                       # new index of old node i is inv[i]
    u3p = sag(P[p], inv[T], inv[base], E, 0.3, rho)
    res["permutation_nu0.3"] = float(np.abs(u3p - u3[p]).max() / np.abs(u3).max())
    # nu = 0.3 column: lateral bulge symmetric about the axis; u_z at the top centre
    res["column_nu0.3_tip_min_uz"] = float(u3[:, 2].min())
    # CLI on a MSH 2.2 with shuffled, gapped tags; JSON from the exact 1D solution and
    # from skfem itself (must give 0 difference)
    with tempfile.TemporaryDirectory() as d:
        msh = os.path.join(d, "col.msh")
        perm = write_msh22_shuffled(msh, P, T)
        nodes = P[perm]
        fixed = np.flatnonzero(np.abs(nodes[:, 2]) < 1e-12).tolist()
        zz = nodes[:, 2]
        ue = np.zeros_like(nodes)
        ue[:, 2] = -rho * G * (H * zz - zz ** 2 / 2) / E
        for label, disp in (("cli_vs_exact_1d", ue), ("cli_vs_own_solution", u0[perm])):
            js = os.path.join(d, "u.json")
            json.dump({"nodes": nodes.tolist(), "displacement": disp.tolist(), "fixed": fixed}, open(js, "w"))
            out = subprocess.run([sys.executable, os.path.abspath(__file__), msh, "--young", str(E),
                                  "--poisson", "0", "--density", str(rho), "--fixed-json", js],
                                 capture_output=True, text=True, check=True).stdout
            res[label] = json.loads(out)
        # a wrong node order must be refused
        json.dump({"nodes": P.tolist(), "displacement": u0.tolist(), "fixed": fixed}, open(js, "w"))
        rc = subprocess.run([sys.executable, os.path.abspath(__file__), msh, "--young", str(E),
                             "--poisson", "0", "--density", str(rho), "--fixed-json", js],
                            capture_output=True, text=True).returncode
        res["cli_wrong_node_order_exit_code"] = rc
    print(json.dumps(res, indent=1))
    ok = (res["column_h5mm"]["max_abs_err_uz_rel"] < 0.05
          and res["column_h2.5mm"]["max_abs_err_uz_rel"] < res["column_h5mm"]["max_abs_err_uz_rel"]
          and res["column_h5mm"]["max_abs_uxy_over_tip"] < 0.01
          and res["rotation_z90_nu0.3"] < 1e-9 and res["mirror_x_nu0.3"] < 1e-9
          and res["permutation_nu0.3"] < 1e-9
          and res["cli_vs_own_solution"]["relative_difference"] < 1e-12
          and res["cli_vs_exact_1d"]["relative_difference"] < 0.05
          and res["cli_wrong_node_order_exit_code"] == 2)
    print("selftest", "passed" if ok else "FAILED")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh", nargs="?")
    ap.add_argument("--young", type=float)
    ap.add_argument("--poisson", type=float)
    ap.add_argument("--density", type=float)
    ap.add_argument("--fixed-json")
    ap.add_argument("--selftest", action="store_true")
    a = ap.parse_args()
    if a.selftest:
        return selftest()
    if None in (a.mesh, a.young, a.poisson, a.density, a.fixed_json):
        ap.error("MESH.msh, --young, --poisson, --density and --fixed-json are required")
    return cli(a)


if __name__ == "__main__":
    sys.exit(main())
