"""How fast is one film force + torque evaluation, in JAX and in NumPy?

For 1, 4 and 1024 films (a batched ``Film`` pytree, ``vmap``-ped ``film_state``) it prints
film evaluations per second of

- ``jax call``: one jitted call from Python per batch (includes dispatch overhead, the
  cost a Python-driven loop would pay);
- ``jax in-graph``: the same evaluation repeated inside one compiled ``lax.fori_loop``,
  the cost inside a run-up right-hand side (the loop perturbs the state each pass so
  XLA cannot hoist the work out of it);
- ``numpy``: the identical formula (``short_bearing_force(..., xp=numpy)`` and
  ``film_torques``) on NumPy arrays, one call per batch.

Run: ``python benchmarks/film_force.py``.
"""

import time

import jax
import jax.numpy as jnp
import numpy as np

import rotorjax as rj
from rotorjax.model.films import film_torques, short_bearing_force

BATCHES = (1, 4, 1024)
IN_GRAPH_PASSES = 2000


def _films_and_states(n, seed=0):
    rng = np.random.default_rng(seed)
    radius = rng.uniform(3e-3, 6e-3, n)
    length = rng.uniform(4e-3, 6e-3, n)
    clearance = rng.uniform(10e-6, 30e-6, n)
    viscosity = rng.uniform(5e-3, 12e-3, n)
    eps = 0.9 * np.sqrt(rng.uniform(0, 1, n))
    angle = rng.uniform(0, 2 * np.pi, n)
    r_a = clearance[:, None] * eps[:, None] * np.stack([np.cos(angle), np.sin(angle)], -1)
    v_a = clearance[:, None] * rng.normal(0, 300.0, (n, 2))
    w_a = rng.uniform(500.0, 20000.0, n)
    w_b = 0.2 * w_a
    params = (radius, length, clearance, viscosity)
    return params, (r_a, v_a, w_a, np.zeros((n, 2)), np.zeros((n, 2)), w_b)


def _numpy_film(params, state):
    radius, length, clearance, viscosity = params
    r_a, v_a, w_a, r_b, v_b, w_b = state
    X, Y = ((r_a - r_b) / clearance[:, None]).T
    Xd, Yd = ((v_a - v_b) / clearance[:, None]).T
    k = viscosity * radius * length**3 / (4.0 * clearance**2)
    couette = 2.0 * np.pi * viscosity * radius**3 * length / clearance
    out = short_bearing_force(X, Y, Xd, Yd, w_a + w_b, k, xp=np)
    torque_a, torque_b = film_torques(
        X, Y, out.force_x, out.force_y, out.inv_sqrt_q, w_a, w_b, couette, clearance
    )
    return out.force_x, out.force_y, torque_a, torque_b


def _batched_state(films, state):
    res = jax.vmap(rj.film_state)(films, *state)
    return res.force, res.torque_a, res.torque_b


def _in_graph(films, state):
    r_a, *rest = state

    def body(i, acc):
        force, torque_a, torque_b = _batched_state(films, (r_a * (1.0 + 1e-9 * i), *rest))
        return acc + jnp.sum(force) + jnp.sum(torque_a) + jnp.sum(torque_b)

    return jax.lax.fori_loop(0, IN_GRAPH_PASSES, body, 0.0)


def _best_time(fn, repeats=5, min_time=0.2):
    """Best time per call [s] over ``repeats`` rounds of at least ``min_time`` seconds."""
    fn()
    calls = 1
    while True:
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        if time.perf_counter() - start > min_time:
            break
        calls *= 4
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def main():
    call = jax.jit(_batched_state)
    in_graph = jax.jit(_in_graph)
    rows = []
    for n in BATCHES:
        params, state = _films_and_states(n)
        films = rj.Film(*params)
        jstate = tuple(jnp.asarray(a) for a in state)
        t_call = _best_time(lambda: jax.block_until_ready(call(films, jstate)))  # noqa: B023
        t_graph = _best_time(lambda: in_graph(films, jstate).block_until_ready()) / IN_GRAPH_PASSES  # noqa: B023
        t_numpy = _best_time(lambda: _numpy_film(params, state))  # noqa: B023
        np.testing.assert_allclose(np.asarray(call(films, jstate)[0])[:, 1], _numpy_film(params, state)[1], rtol=1e-12)
        rows.append((n, n / t_call, n / t_graph, n / t_numpy, t_graph / n))

    print(f"film force + torques, evaluations per second ({jax.devices()[0].device_kind}, float64)")
    print(f"{'films':>6} | {'jax call':>12} | {'jax in-graph':>12} | {'numpy':>12} | {'in-graph/numpy':>14} | {'ns per film':>11}")
    print("-" * 84)
    for n, e_call, e_graph, e_numpy, per_film in rows:
        print(f"{n:>6} | {e_call:>12.3e} | {e_graph:>12.3e} | {e_numpy:>12.3e} | {e_graph / e_numpy:>14.1f} | {per_film * 1e9:>11.1f}")


if __name__ == "__main__":
    main()
