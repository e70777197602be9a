"""Make a solid FE housing with scikit-fem, export it, import it as a user would, reduce it.

1. A thick-walled tube with a bore (the bearing housing), linear tetrahedra, cast
   iron: stiffness and consistent mass assembled by scikit-fem
   (``rotorjax.solid_housing_model``), with the node sets an FE user would export
   (bore rings at the two bearings, the clamped turbine-end face, two probe nodes).
2. Written to Matrix Market, MATLAB and NumPy files (``rotorjax.write_fe_model``).
3. Read back from each file (``rotorjax.read_fe_model``), exactly as an export from
   another FE program would be read, and reduced once by sparse Craig-Bampton with the
   bearing shells as RBE3-style bore averages (``rotorjax.housing_from_fe``).
4. The Housing is reduced to its shells (``rotorjax.reduce_housing``) and its modes are
   compared with the full model's (ARPACK on the full sparse model).

    python examples/make_fe_housing.py --out results/fe_housing [--layers 3 24 27]
"""

import argparse
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg

import rotorjax as rj
from rotorjax.io.solid_housing import solid_housing_model

SHELLS = {"compressor": "bore_compressor", "turbine": "bore_turbine"}
PROBES = {"compressor": "probe_compressor", "turbine": "probe_turbine"}
CUTOFF_HZ = 3 * 3500.0 * 4  # generous for this stiff little tube: keep several modes


def full_frequencies(model, n_modes):
    """Lowest frequencies of the clamped full model (reference)."""
    clamped = model.dofs(model.node_sets["clamp"]).ravel()
    free = np.setdiff1d(np.arange(model.n_dof), clamped)
    K, M = model.K[free][:, free], model.M[free][:, free]
    omega2 = scipy.sparse.linalg.eigsh(K, k=n_modes, M=M, sigma=0.0, which="LM")[0]
    return np.sqrt(np.sort(omega2)) / (2 * np.pi)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/fe_housing"))
    parser.add_argument("--layers", type=int, nargs=3, default=(3, 24, 27),
                        metavar=("RADIAL", "AROUND", "AXIAL"))
    args = parser.parse_args()

    start = time.perf_counter()
    model = solid_housing_model(*args.layers)
    print(f"scikit-fem model: {model.n_dof} DOF, {len(model.nodes)} nodes "
          f"({time.perf_counter() - start:.1f} s)")

    files = {}
    for suffix in (".mtx", ".mat", ".npz"):
        files[suffix] = rj.write_fe_model(model, args.out / f"housing{suffix}")
        print(f"wrote {', '.join(str(p) for p in files[suffix])}")

    reference = full_frequencies(model, 8)
    for suffix in (".mtx", ".mat", ".npz"):
        start = time.perf_counter()
        imported = rj.read_fe_model(args.out / f"housing{suffix}")
        housing = rj.housing_from_fe(imported, shells=SHELLS, probes=PROBES,
                                     clamped=("clamp",), cutoff_hz=CUTOFF_HZ)
        reduced = rj.reduce_housing(housing, cutoff_hz=CUTOFF_HZ)
        freqs = np.asarray(reduced.modes().frequencies_hz)[: len(reference)]
        print(f"\n{suffix}: imported and reduced to {housing.n_dof} coordinates, then to "
              f"{reduced.n_dof} ({time.perf_counter() - start:.1f} s)")
        print(" mode   full model [Hz]   reduced [Hz]   error")
        for k, (f_full, f_red) in enumerate(zip(reference, freqs)):
            print(f" {k:4d} {f_full:15.1f} {f_red:14.1f} {f_red / f_full - 1:+9.2e}")
    labels = rj.label_housing_modes(housing, rj.modal_analysis(housing, n_modes=6))
    print("\nmode labels:", [(row["frequency_hz"], row["direction"], row["moving_most"])
                             for row in labels.table(4)])


if __name__ == "__main__":
    main()
