"""How long does a 200-speed Campbell diagram take, in JAX and with NumPy?

The reference rotor (26 Timoshenko elements, 108 DOF, state matrix 216 x 216) on two
linear journal bearings. Prints compile time and wall time after compilation of

- ``jax campbell``: ``rj.campbell`` (``vmap`` of the state-space eigen-solution over the
  speeds, eigenvectors and whirl labels included);
- ``jax campbell, Craig-Bampton``: the same on the reduced model (journal x, y + 12
  fixed-interface modes), plus the reduction itself;
- ``numpy eig loop``: ``numpy.linalg.eig`` of the state matrix in a Python loop
  (M^-1 K, M^-1 C, M^-1 G formed once; eigenvalues and eigenvectors), once with the DOFs
  scaled by ``diag(M)^-1/2`` as ``rj.modal_analysis`` does and once unscaled (shaft
  rotations and translations then differ by ~1e8 in ``M^-1 K``, and LAPACK's QR
  iteration needs far more sweeps).

Compile time is ahead-of-time (``.lower().compile()``); run times are the best of
``REPEATS`` calls. Also printed: the largest relative difference of the lowest 8
frequencies against NumPy.
Run: ``python benchmarks/campbell.py [n_speeds]``.
"""

import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import rotorjax as rj
from rotorjax.reduction.modal import supported_matrices

N_COMPARED = 8
REPEATS = 2


def numpy_campbell(structure, speeds_hz, supports, scaled):
    M, K, C, G = (np.asarray(a) for a in supported_matrices(structure, supports))
    if scaled:
        s = 1.0 / np.sqrt(np.diagonal(M))
        M, K, C, G = (s[:, None] * X * s[None, :] for X in (M, K, C, G))
    n = M.shape[0]
    stiffness, damping, gyro = (np.linalg.solve(M, X) for X in (K, C, G))
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -stiffness
    freqs = []
    for speed in speeds_hz:
        A[n:, n:] = -(damping + 2 * np.pi * speed * gyro)
        lam, _ = np.linalg.eig(A)
        freqs.append(np.sort(lam.imag[lam.imag > 0])[:N_COMPARED] / (2 * np.pi))
    return np.array(freqs)


def best_time(fn, *args):
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        out = jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - start)
    return out, min(times)


def compile_and_time(fn, *args):
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    out, run_s = best_time(compiled, *args)
    return out, compile_s, run_s


def main(n_speeds=200):
    rotor = rj.reference_rotor()
    nodes = rj.REFERENCE_ROTOR_NODES
    journals = (nodes.compressor_bearing, nodes.turbine_bearing)
    supports = tuple(rj.LinearBearing(node=k, kxx=1e6, kyy=1e6, cxx=30.0, cyy=30.0)
                     for k in journals)
    speeds = jnp.linspace(0.0, 3500.0, n_speeds)
    interface = [f"{d}{k}" for k in journals for d in "xy"]

    def full_campbell(r, s):
        return rj.campbell(r, s, supports).frequencies_hz

    def reduced_campbell(r, s):
        return rj.campbell(rj.craig_bampton(r, interface, n_modes=12), s, supports).frequencies_hz

    f_full, compile_s, run_s = compile_and_time(full_campbell, rotor, speeds)
    rows = [("jax campbell", compile_s, run_s)]
    f_red, compile_s, run_s = compile_and_time(reduced_campbell, rotor, speeds)
    rows.append(("jax campbell, Craig-Bampton 4+12", compile_s, run_s))
    reference, run_s = best_time(numpy_campbell, rotor, np.asarray(speeds), supports, True)
    rows.append(("numpy eig loop, scaled DOFs", float("nan"), run_s))
    _, run_s = best_time(numpy_campbell, rotor, np.asarray(speeds), supports, False)
    rows.append(("numpy eig loop, unscaled", float("nan"), run_s))

    f_full = np.asarray(f_full)[:, :N_COMPARED]
    f_red = np.asarray(f_red)[:, :N_COMPARED]
    print(f"Campbell diagram, {n_speeds} speeds, reference rotor ({rotor.shaft.n_elements} "
          f"elements, {rotor.n_dof} DOF), {jax.devices()[0].device_kind}")
    print(f"{'method':36s} {'compile [s]':>12s} {'run [s]':>9s} {'per speed [ms]':>15s}")
    for name, compile_s, run_s in rows:
        print(f"{name:36s} {compile_s:12.2f} {run_s:9.2f} {1e3 * run_s / n_speeds:15.2f}")
    print(f"max rel. difference of the lowest {N_COMPARED} frequencies vs numpy: "
          f"full {np.abs(f_full / reference - 1).max():.1e}, "
          f"Craig-Bampton {np.abs(f_red / reference - 1).max():.1e}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
