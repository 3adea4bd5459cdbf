"""The inf-sup table: β_h of every displacement/pressure pair on a sequence of meshes.

    python benchmarks/infsup_table.py [--levels 4 8 16 32] [--diagonals right crossed] [--bilayer]

For each pair of `lce_core.fem.infsup.PAIRS` and each mesh family (the unit
square, n × n cells, triangles split along each of `--diagonals`;
quadrilaterals) prints β_h at h = 1/n, with the number of spurious pressure
modes in brackets when there are any, the ratio of the last two β_h (about
1 for a stable pair, 1/2 for β_h = O(h)) and the time. u = 0 on the whole
boundary, the constant pressure counted out (Chapelle & Bathe's test).
`--bilayer` adds the bending bilayer's rectangle, 10 × 1 with 10 ny × ny
cells ('right' diagonal; ny = 8 is the published 80 × 8 mesh).

Up to `--dense-cells` cells every eigenvalue is computed (dense); beyond, the
`--keep` smallest by shift-invert Lanczos, and where the kernel fills them
the entry reads `0 [≥k]`.
"""

from __future__ import annotations

import argparse
import time

import dolfinx_solver  # noqa: F401  (must precede dolfinx/petsc4py)
import numpy as np
from dolfinx import mesh
from mpi4py import MPI

from lce_core.fem.infsup import PAIRS, inf_sup, pair_elements

DIAGONALS = ("right", "left", "crossed", "left_right")


def _mesh(cell, nx, ny, lx, diagonal):
    kw = {"diagonal": getattr(mesh.DiagonalType, diagonal)} if diagonal else {}
    ct = mesh.CellType.triangle if cell == "triangle" else mesh.CellType.quadrilateral
    return mesh.create_rectangle(MPI.COMM_SELF, [np.zeros(2), np.array([lx, 1.0])], [nx, ny], ct, **kw)


def _entry(msh, u, p, dense_cells, keep):
    cells = msh.topology.index_map(msh.topology.dim).size_local
    try:
        r = inf_sup(msh, u, p, method="dense" if cells <= dense_cells else "sparse", keep=keep)
    except ValueError:  # the kernel fills the `keep` smallest: β_h = 0 with ≥ keep - 1 spurious modes
        return 0.0, f"{0:.4f} [≥{keep - 1}]"
    return r.beta, f"{r.beta:.4f}" + (f" [{r.spurious}]" if r.spurious else "")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, nargs="+", default=[4, 8, 16], help="n: h = 1/n")
    ap.add_argument("--diagonals", nargs="+", default=list(DIAGONALS), choices=DIAGONALS)
    ap.add_argument("--pairs", nargs="+", default=list(PAIRS), choices=list(PAIRS))
    ap.add_argument("--bilayer", action="store_true", help="also the 10 x 1 rectangle, ny = the levels / 2")
    ap.add_argument("--dense-cells", type=int, default=1100, help="dense eigh up to this many cells")
    ap.add_argument("--keep", type=int, default=16, help="eigenvalues the sparse solver finds")
    args = ap.parse_args(argv)

    families = []  # (label, cell, [(level label, nx, ny, lx, diagonal)])
    for cell in ("triangle", "quadrilateral"):
        for d in args.diagonals if cell == "triangle" else [None]:
            families.append((f"square {d or 'quad'}", cell, [(f"1/{n}", n, n, 1.0, d) for n in args.levels]))
        if args.bilayer:
            ny = sorted({max(n // 2, 1) for n in args.levels})
            d = "right" if cell == "triangle" else None
            families.append((f"10x1 {d or 'quad'}", cell, [(f"{10 * m}x{m}", 10 * m, m, 10.0, d) for m in ny]))

    last_head = None
    for label, cell, levels in families:
        names = [n for n in args.pairs if PAIRS[n][0].name == cell]
        if not names:
            continue
        head = f"{'pair':15s} {'mesh':15s} " + " ".join(f"{lv[0]:>13s}" for lv in levels) + "   ratio  time [s]"
        if head != last_head:
            print(("\n" if last_head else "") + head, flush=True)
            last_head = head
        for name in names:
            _, u, p = pair_elements(name)
            t0 = time.perf_counter()
            betas, cols = zip(*(_entry(_mesh(cell, *lv[1:]), u, p, args.dense_cells, args.keep) for lv in levels))
            ratio = betas[-1] / betas[-2] if len(betas) > 1 and betas[-2] > 0 else float("nan")
            row = f"{name:15s} {label:15s} " + " ".join(f"{c:>13s}" for c in cols)
            print(f"{row}   {ratio:5.2f}  {time.perf_counter() - t0:8.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
