"""The optional oil-temperature model of the films (rotorjax.model.film_thermal, the Vogel
law of rotorjax.model.oil_viscosity, its use in the run-up's film bank and in model
files): the law against an engine oil's tabulated viscosities, the heat balance's root
against its equation and closed-form limits, transforms, the isothermal default
unchanged, and a short thermal window of the small test machine."""

import tomllib
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from shared_models import SETTINGS, small_turbocharger

import rotorjax as rj
from rotorjax.dynamics.film_bank import FilmBank
from rotorjax.io.config import ConfigError, ConfigWarning, model_from_dict
from rotorjax.model.film_thermal import heat_balance_temperature
from rotorjax.model.films import film_coefficients, film_torques, short_bearing_force
from rotorjax.model.oil_viscosity import CELSIUS, vogel_ratio

EXAMPLE = Path(__file__).parents[1] / "examples" / "turbocharger.toml"
INNER = rj.Film(radius=3.5e-3, length=4.5e-3, clearance=12e-6, viscosity=9.6e-3)
OUTER = rj.Film(radius=5.75e-3, length=5.5e-3, clearance=29e-6, viscosity=9.6e-3)
INLET = CELSIUS + 100.0


def _thermal(film, flow=1e-6, inlet=INLET, **kw):
    return rj.Film(film.radius, film.length, film.clearance, film.viscosity,
                   thermal=rj.FilmThermal(inlet, flow, **kw))


# --- the Vogel law --------------------------------------------------------------------

# A typical SAE 5W-30 data sheet (the defaults' source, rotorjax.model.oil_viscosity):
# kinematic viscosity [m^2/s] at 40 and 100 degC, density 850 kg/m^3 at 15 degC falling
# 0.065 %/K.
SHEET = {40.0: 70.0e-6, 100.0: 12.0e-6}


def _density(celsius):
    return 850.0 * (1.0 - 6.5e-4 * (celsius - 15.0))


def _walther(celsius):
    """ASTM D341 (Walther) through the two sheet values: the kinematic viscosity [m^2/s]."""
    def w(nu):
        return np.log10(np.log10(nu * 1e6 + 0.7))
    T = np.log10(np.array([40.0, 100.0, celsius]) + CELSIUS)
    slope = (w(SHEET[40.0]) - w(SHEET[100.0])) / (T[1] - T[0])
    return (10 ** 10 ** (w(SHEET[100.0]) - slope * (T[2] - T[1])) - 0.7) * 1e-6


def test_vogel_defaults_reproduce_a_5w30_and_keep_the_reference_viscosity():
    law = rj.VogelViscosity()
    assert float(law.ratio(law.t_ref)) == 1.0
    mu_100 = SHEET[100.0] * _density(100.0)
    for celsius in (40.0, 100.0):  # the data sheet, to 0.5 %
        mu = SHEET[celsius] * _density(celsius)
        assert float(law.ratio(celsius + CELSIUS)) * mu_100 == pytest.approx(mu, rel=5e-3)
    # 150 degC: the Walther extrapolation (1 %), and above SAE J300's high-temperature
    # high-shear minimum for a 30 grade (2.9 mPa s; ACEA C3 3.5 mPa s), which the
    # low-shear viscosity of the law must exceed; at 100 degC in the J300 band of grade 30.
    mu_150 = float(law.ratio(150.0 + CELSIUS)) * mu_100
    assert mu_150 == pytest.approx(_walther(150.0) * _density(150.0), rel=1e-2)
    assert 3.5e-3 < mu_150 < mu_100
    assert 9.3e-6 <= SHEET[100.0] < 12.5e-6
    # b = 0: a constant viscosity, exactly.
    assert float(rj.VogelViscosity(b=0.0).ratio(500.0)) == 1.0


def test_vogel_law_and_thermal_model_refuse_bad_values():
    with pytest.raises(ValueError, match="t_ref must be above t_inf"):
        rj.VogelViscosity(t_inf=400.0)
    with pytest.raises(ValueError, match="inlet_temperature .* above the viscosity law"):
        rj.FilmThermal(inlet_temperature=100.0, flow=1e-6)  # degC given as kelvin
    with pytest.raises(ValueError, match="heat_fraction must be <= 1"):
        rj.FilmThermal(INLET, 1e-6, heat_fraction=1.5)
    with pytest.raises(ValueError, match="flow must be > 0"):
        rj.FilmThermal(INLET, 0.0)
    with pytest.raises(TypeError, match="Film.thermal must be a FilmThermal"):
        rj.Film(INNER.radius, INNER.length, INNER.clearance, INNER.viscosity, thermal=1.0)
    with pytest.raises(ValueError, match="no thermal model"):
        rj.film_temperature(INNER, 1000.0, 0.0)


# --- the heat balance -------------------------------------------------------------------

def _power(film, temperature, dw):
    """theta P(T) [W]: Petroff power at the viscosity of temperature T."""
    law, thermal = film.thermal.viscosity_law, film.thermal
    return (thermal.heat_fraction * film.couette_coefficient * law.ratio(temperature)
            * dw**2)


@pytest.mark.parametrize("flow, heat_fraction", [(1e-6, 1.0), (2e-7, 0.5), (5e-8, 1.0)])
def test_heat_balance_root_satisfies_its_equation_and_rises_with_speed(flow, heat_fraction):
    film = _thermal(INNER, flow, heat_fraction=heat_fraction)
    dw = jnp.linspace(0.0, 2 * np.pi * 3000.0, 61)
    T = rj.film_temperature(film, dw, 0.0)
    lhs = film.thermal.capacity_rate * (T - INLET)
    rhs = _power(film, T, dw)
    np.testing.assert_array_less(np.abs(lhs - rhs)[1:], 1e-10 * np.abs(lhs)[1:])
    assert float(T[0]) == INLET  # no relative spin, no heating: the inlet, exactly
    assert np.all(np.diff(np.asarray(T)) > 0)
    assert float(rj.film_temperature(film, 3000.0, 3000.0)) == INLET  # w_a = w_b
    # The heating lowers the viscosity: mu(T) < mu(T_in) = mu_ref here.
    assert float(rj.film_viscosity(film, dw[-1], 0.0)) < float(film.viscosity)


def test_heat_balance_converges_over_its_whole_domain():
    # Inlets from -30 degC to 177 degC, oils from constant to steep, rises 1e-8 to 1e4 K.
    rise = jnp.geomspace(1e-8, 1e4, 120)[:, None, None]
    inlet = jnp.linspace(243.15, 450.0, 7)[None, :, None]
    b = jnp.array([0.0, 700.0, 1072.7, 1500.0])[None, None, :]
    T = heat_balance_temperature(rise, inlet, b, 151.9, 373.15)
    s = T - inlet
    residual = np.abs(np.asarray(s - rise * vogel_ratio(T, b, 151.9, 373.15)))
    # To 1e-10 relative, or to the rounding of T itself where the rise is tiny.
    np.testing.assert_array_less(residual, 1e-10 * np.asarray(s) + 4e-16 * np.asarray(T))
    assert np.all(np.asarray(s) > 0) and np.all(np.isfinite(np.asarray(T)))


def test_constant_viscosity_limit_is_the_closed_form_rise():
    # b -> 0: rho c_p Q (T - T_in) = theta P with P at the constant viscosity.
    film = _thermal(INNER, 3e-7, heat_fraction=0.7, viscosity_law=rj.VogelViscosity(b=0.0))
    dw = 2 * np.pi * 2000.0
    rise = 0.7 * float(film.couette_coefficient) * dw**2 / float(film.thermal.capacity_rate)
    assert float(rj.film_temperature(film, dw, 0.0)) - INLET == pytest.approx(rise, rel=1e-12)
    # A small b (T_ref = T_in): to first order in b,
    # T - T_in = rise (1 - b rise / ((T_in - T_inf)(T_in + rise - T_inf))).
    b = 1e-3
    small = eqx.tree_at(lambda f: f.thermal.viscosity_law.b, film, b)
    expected = rise * (1.0 - b * rise / ((INLET - 151.9) * (INLET + rise - 151.9)))
    assert float(rj.film_temperature(small, dw, 0.0)) - INLET == pytest.approx(expected,
                                                                              rel=1e-8)


def test_temperature_is_jittable_vmappable_and_differentiable():
    film = _thermal(INNER, 4e-7)
    dw = 2 * np.pi * 1500.0
    eager = rj.film_temperature(film, dw, 0.0)
    assert float(jax.jit(rj.film_temperature)(film, dw, 0.0)) == pytest.approx(float(eager),
                                                                             rel=1e-14)

    def at(inlet, flow):
        changed = eqx.tree_at(lambda f: (f.thermal.inlet_temperature, f.thermal.flow), film,
                              (inlet, flow))
        return rj.film_temperature(changed, dw, 0.0)

    inlets = jnp.array([360.0, 373.15, 390.0])
    batched = jax.vmap(at, in_axes=(0, None))(inlets, 4e-7)
    for k in range(3):
        assert float(batched[k]) == pytest.approx(float(at(inlets[k], 4e-7)), rel=1e-14)
    # A hotter inlet: a hotter film, but a smaller rise (thinner oil, less friction).
    assert np.all(np.diff(np.asarray(batched)) > 0)
    assert np.all(np.diff(np.asarray(batched - inlets)) < 0)

    grads = jax.grad(at, argnums=(0, 1))(373.15, 4e-7)
    for k, (x, h) in enumerate(((373.15, 1e-3), (4e-7, 1e-12))):
        def one(v, k=k):
            return float(at(v, 4e-7) if k == 0 else at(373.15, v))
        central = (one(x + h) - one(x - h)) / (2 * h)
        assert float(grads[k]) == pytest.approx(central, rel=1e-6)
    assert 0.0 < float(grads[0]) < 1.0 and float(grads[1]) < 0.0

    # Second derivative in the speed (the run-up Jacobian's derivatives need it).
    def slope(w):
        return jax.grad(lambda v: rj.film_temperature(film, v, 0.0))(w)

    h = 1.0
    central = (float(slope(dw + h)) - float(slope(dw - h))) / (2 * h)
    assert float(jax.grad(slope)(dw)) == pytest.approx(central, rel=1e-6)


_ring_speed = jax.jit(lambda bearing, w: bearing.centred_ring_speed(w))


def test_centred_ring_speed_ratio_falls_with_speed_when_the_films_heat():
    iso = rj.FloatingRingBearing(node=3, inner=INNER, outer=OUTER, ring_mass=2.5e-3,
                                 ring_inertia=5.7e-8)
    omega = 2 * np.pi * jnp.array([200.0, 1000.0, 2000.0, 3000.0])
    np.testing.assert_allclose(_ring_speed(iso, omega),
                               omega * iso.centred_ring_speed_ratio, rtol=1e-13)
    hot = eqx.tree_at(lambda b: (b.inner, b.outer), iso,
                      (_thermal(INNER, 3e-7), _thermal(OUTER, 1.5e-6)))
    ratio = np.asarray(_ring_speed(hot, omega) / omega)
    assert np.all(np.diff(ratio) < 0) and np.all(ratio < float(iso.centred_ring_speed_ratio))
    # The balance holds at the films' temperatures.
    w_r = _ring_speed(hot, omega[2])
    _, c_inner = film_coefficients(hot.inner, omega[2], w_r)
    _, c_outer = film_coefficients(hot.outer, w_r, 0.0)
    assert float(c_inner * (omega[2] - w_r)) == pytest.approx(float(c_outer * w_r), rel=1e-12)

    def speed(flow):
        return _ring_speed(eqx.tree_at(lambda b: b.inner.thermal.flow, hot, flow), omega[2])

    h = 1e-12
    central = (float(speed(3e-7 + h)) - float(speed(3e-7 - h))) / (2 * h)
    assert float(jax.grad(speed)(3e-7)) == pytest.approx(central, rel=1e-5)


# --- the run-up's film bank -------------------------------------------------------------

def _today(bank, Z):
    """FilmBank.outputs as it was before the thermal model (the isothermal reference)."""
    X, Y, Xd, Yd, w_a, w_b = (Z[:, k] for k in range(6))
    force = short_bearing_force(X, Y, Xd, Yd, w_a + w_b, bank.force_coefficient)
    torque_a, torque_b = film_torques(X, Y, force.force_x, force.force_y, force.inv_sqrt_q,
                                      w_a, w_b, bank.couette_coefficient, bank.clearance)
    return jnp.stack([force.force_x, force.force_y, torque_a, torque_b], axis=1)


def _inputs(n_films, seed=0):
    rng = np.random.default_rng(seed)
    Z = rng.normal(0.0, 0.3, (n_films, 6))
    Z[:, 2:4] *= 3000.0
    Z[:, 4] = 2 * np.pi * 1500.0 * np.array([1.0, 0.3] * (n_films // 2))
    Z[:, 5] = 2 * np.pi * 1500.0 * np.array([0.3, 0.0] * (n_films // 2))
    return jnp.asarray(Z)


def test_isothermal_bank_is_today_s_computation():
    bank = FilmBank.of([INNER, OUTER, INNER, OUTER])
    assert bank.thermal is None and len(jax.tree_util.tree_leaves(bank)) == 3
    Z = _inputs(4)
    np.testing.assert_array_equal(bank.outputs(Z), _today(bank, Z))
    assert str(jax.make_jaxpr(FilmBank.outputs)(bank, Z)) == str(jax.make_jaxpr(_today)(bank, Z))


def test_isothermal_slopes_from_four_tangents_equal_the_full_jacobian():
    # outputs_and_slopes takes tangents along X, Y, Xd, Yd only and derives the spin
    # columns (the force sees the spins through u, v; the Couette torque exactly); here
    # against jax.jacfwd of the outputs, with offsets below and inside the contact
    # saturation and rings slower and faster than the journal.
    bank = FilmBank.of([INNER, OUTER, INNER, OUTER])
    Z = np.array(_inputs(4, seed=2))
    angles = np.array([0.3, 2.0, 4.0, 5.5])
    Z[:, 0], Z[:, 1] = (np.array([0.2, 0.97, 0.999, 0.6]) * f(angles) for f in (np.cos, np.sin))
    Z[3, 5] = 1.3 * Z[3, 4]
    Z = jnp.asarray(Z)
    value, slopes = jax.jit(lambda z: bank.outputs_and_slopes(z))(Z)
    np.testing.assert_allclose(value, bank.outputs(Z), rtol=1e-12)
    full = jax.jacfwd(bank.outputs)(Z)  # (film, output, film, input): films are independent
    blocks = np.stack([full[j, :, j, :] for j in range(4)])
    scale = np.abs(blocks).max(axis=(0, 2), keepdims=True)  # per output
    np.testing.assert_allclose(slopes / scale, blocks / scale, rtol=0, atol=1e-12)
    assert np.all(np.abs(blocks[:, :, 4:]) > 0)  # every spin column is there to check
    # the derived columns batch and differentiate as the tangents do
    batched = jax.vmap(lambda z: bank.outputs_and_slopes(z)[1])(jnp.stack([Z, 0.9 * Z]))
    np.testing.assert_allclose(batched[0], slopes, rtol=1e-12)
    along_k = jax.jvp(lambda k: eqx.tree_at(lambda b: b.force_coefficient, bank, k)
                      .outputs_and_slopes(Z)[1], (bank.force_coefficient,),
                      (bank.force_coefficient,))[1]
    np.testing.assert_allclose(along_k[:, :2], slopes[:, :2], rtol=1e-12)  # forces ~ k


def test_thermal_bank_scales_k_and_couette_and_its_jacobian_includes_the_heat_balance():
    films = [_thermal(INNER, 4e-7), OUTER, _thermal(INNER, 4e-7), _thermal(OUTER, 1e-6)]
    bank = FilmBank.of(films)
    Z = _inputs(4, seed=1)
    out = bank.outputs(Z)
    for j, film in enumerate(films):  # each film as film_state evaluates it
        k, couette = film_coefficients(film, Z[j, 4], Z[j, 5])
        force = short_bearing_force(*Z[j, :4], Z[j, 4] + Z[j, 5], k)
        torques = film_torques(*Z[j, :2], force.force_x, force.force_y, force.inv_sqrt_q,
                               Z[j, 4], Z[j, 5], couette, film.clearance)
        np.testing.assert_allclose(out[j], [force.force_x, force.force_y, *torques],
                                   rtol=1e-13)
    np.testing.assert_allclose(out[1], FilmBank.of([OUTER]).outputs(Z[1:2])[0], rtol=1e-14)
    temperatures = bank.temperatures(Z)
    for j in (0, 2, 3):
        assert float(temperatures[j]) == pytest.approx(
            float(rj.film_temperature(films[j], Z[j, 4], Z[j, 5])), rel=1e-14)
    with pytest.raises(ValueError, match="no film of this bank has a thermal model"):
        FilmBank.of([INNER]).temperatures(Z[:1])
    _, slopes = bank.outputs_and_slopes(Z)
    full = jax.jacfwd(bank.outputs)(Z)  # (film, output, film, input): films are independent
    blocks = np.stack([full[j, :, j, :] for j in range(4)])
    np.testing.assert_allclose(slopes, blocks, rtol=1e-12, atol=1e-30)
    # The spin columns differ from the isothermal bank's at the same coefficients: the
    # heat balance enters the Jacobian.
    frozen = FilmBank.of([INNER, OUTER, INNER, OUTER])
    frozen = eqx.tree_at(lambda b: (b.force_coefficient, b.couette_coefficient), frozen,
                         (bank.force_coefficient * bank.thermal.viscosity_ratio(Z[:, 4], Z[:, 5]),
                          bank.couette_coefficient * bank.thermal.viscosity_ratio(Z[:, 4],
                                                                                   Z[:, 5])))
    np.testing.assert_allclose(frozen.outputs(Z), out, rtol=1e-13)
    _, frozen_slopes = frozen.outputs_and_slopes(Z)
    np.testing.assert_allclose(frozen_slopes[:, :, :4], slopes[:, :, :4], rtol=1e-12)
    assert not np.allclose(frozen_slopes[0, :, 4:], slopes[0, :, 4:], rtol=1e-3)
    np.testing.assert_allclose(frozen_slopes[1], slopes[1], rtol=1e-13)  # isothermal film


# --- a short window of the small machine ------------------------------------------------

SPEED_HZ = 800.0
FLOW = 3e-7  # m^3/s per film (docs/physics.md, "Oil temperature": its order of magnitude)


def _with_films(model, make):
    bearings = tuple(eqx.tree_at(lambda b: (b.inner, b.outer), b, (make(b.inner), make(b.outer)))
                     for b in model.bearings)
    return eqx.tree_at(lambda m: m.bearings, model, bearings)


def _reference_viscosity(film):
    return eqx.tree_at(lambda f: f.viscosity, film, 9.6e-3)


def _window(model):
    system = rj.build_system(model)
    y0 = system.initial_state()
    ring = system.layout.slices()["w_ring"]
    y0 = y0.at[ring].set(0.3 * SPEED_HZ / 1000.0)  # w_R / OMEGA_REF, about the ring's speed
    profile = rj.LinearRamp(SPEED_HZ, SPEED_HZ, 1.0)
    ts = jnp.linspace(0.002, 0.02, 10)
    return system, rj.solve_window(system, profile, y0, 0.0, 0.02, ts, SETTINGS)


@pytest.fixture(scope="module")
def windows():
    base = _with_films(small_turbocharger(), _reference_viscosity)
    neutral = _with_films(base, lambda f: _thermal(f, FLOW, viscosity_law=rj.VogelViscosity(b=0.0)))
    thermal = _with_films(base, lambda f: _thermal(f, FLOW))
    return {name: (model, *_window(model)) for name, model in
            (("isothermal", base), ("neutral", neutral), ("thermal", thermal))}


def test_a_neutral_thermal_model_is_the_isothermal_window(windows):
    _, _, iso = windows["isothermal"]
    _, system, neutral = windows["neutral"]
    assert system.film_bank.thermal is not None
    assert windows["isothermal"][1].film_bank.thermal is None
    assert bool(iso.result == neutral.result)
    np.testing.assert_allclose(neutral.y_end, iso.y_end, rtol=1e-9, atol=1e-9)


def test_a_thermal_window_thins_the_inner_film_and_slows_the_ring(windows):
    """The inner film shears its oil far faster ((w_J - w_R)/C_i against w_R/C_o), so at
    equal flows it heats more, its viscosity falls more than the outer film's, and the
    ring's drive (inner-film drag) weakens against its brake (outer-film drag): the ring
    turns slower, the measured trend of ring speed ratios that fall with rotor speed."""
    model, system, thermal = windows["thermal"]
    _, _, iso = windows["isothermal"]
    assert bool(thermal.result == iso.result)
    spin = system.physical(thermal.y_end)["ring_spin"]
    omega = 2 * np.pi * SPEED_HZ
    for i, bearing in enumerate(model.bearings):
        T_inner, T_outer = bearing.film_temperatures(omega, spin[i])
        mu_inner, mu_outer = bearing.film_viscosities(omega, spin[i])
        assert float(T_inner) > float(T_outer) > INLET
        assert float(mu_inner) < float(mu_outer) < float(bearing.inner.viscosity)
    iso_spin = windows["isothermal"][1].physical(iso.y_end)["ring_spin"]
    assert np.all(np.asarray(spin) < np.asarray(iso_spin) - 1e-3 * np.asarray(iso_spin))
    # The channels of the window come from the same thermal films (shell force, ...).
    assert np.all(np.isfinite(np.asarray(thermal.channels["shell_force"])))


# --- model files and parameter paths ------------------------------------------------------

THERMAL = {"inlet_temperature": 368.15, "flow": 3e-7, "heat_fraction": 0.8}


def _config(**thermal):
    config = tomllib.loads(EXAMPLE.read_text())
    config["bearings"][0]["inner"]["thermal"] = thermal
    return config


def test_a_model_file_with_a_thermal_table_loads():
    model = model_from_dict(_config(**THERMAL, vogel_b=1000.0, reference_temperature=363.15))
    thermal = model.bearings[0].inner.thermal
    assert isinstance(thermal, rj.FilmThermal)
    assert float(thermal.inlet_temperature) == 368.15 and float(thermal.flow) == 3e-7
    assert float(thermal.heat_fraction) == 0.8 and float(thermal.density) == 805.0
    assert float(thermal.viscosity_law.b) == 1000.0
    assert float(thermal.viscosity_law.t_ref) == 363.15
    assert model.bearings[0].outer.thermal is None and model.bearings[1].inner.thermal is None
    paths = rj.parameter_paths(model)
    assert "bearings[0].inner.thermal.flow" in paths
    assert "bearings[0].outer.thermal.flow" not in paths
    changed = rj.set_parameters(model, ["bearings[0].inner.thermal.vogel_b"], [900.0])
    assert float(changed.bearings[0].inner.thermal.viscosity_law.b) == 900.0
    assert not any("thermal" in p for p in rj.parameter_paths(small_turbocharger()))
    # The bearing of docs/model-files.md, as written there.
    text = (Path(__file__).parents[1] / "docs" / "model-files.md").read_text()
    documented = tomllib.loads(text.split("```toml\n")[1].split("```")[0])["bearings"][0]
    config = tomllib.loads(EXAMPLE.read_text())
    config["bearings"][0] = documented
    bearing = model_from_dict(config).bearings[0]
    assert float(bearing.inner.thermal.heat_fraction) == 0.8
    assert float(bearing.outer.thermal.flow) == 1.5e-6


def test_bad_thermal_tables_list_every_error():
    bad = {"inlet_temperature": 95.0, "flow": -1e-6, "heat_fraction": 2.0, "inlet_temp": 1.0}
    with pytest.raises(ConfigError) as error:
        model_from_dict(_config(**bad))
    message = str(error.value)
    assert message.startswith("4 errors")
    for part in ("bearings[0].inner.thermal: unknown key 'inlet_temp'; did you mean "
                 "'inlet_temperature'?",
                 "bearings[0].inner.thermal.flow: must be > 0",
                 "bearings[0].inner.thermal.heat_fraction: must be > 0 and <= 1",
                 "bearings[0].inner.thermal.inlet_temperature: 95.0 K is not above "
                 "vogel_t_inf", "100 degC is 373.15 K"):
        assert part in message, part
    with pytest.raises(ConfigError, match="missing key 'flow'"):
        model_from_dict(_config(inlet_temperature=368.15))
    with pytest.raises(ConfigError, match=r"thermal: must be a table"):
        config = tomllib.loads(EXAMPLE.read_text())
        config["bearings"][0]["inner"]["thermal"] = 368.15
        model_from_dict(config)
    with pytest.warns(ConfigWarning, match="flow = 0.5 is implausibly large"):
        model_from_dict(_config(inlet_temperature=368.15, flow=0.5))
