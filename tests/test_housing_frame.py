"""The built-in beam-frame housing: tuned preset (paper Sec. 2.2, Fig. 2), transforms."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.analysis.housing_tuning import TUNED_PARAMETERS, nodal_points, tune_housing_frame
from rotorjax.linalg.eigen import undamped_modes
from rotorjax.model.housing import label_housing_modes
from rotorjax.model.housing_frame import (
    HousingFrameParams,
    build_housing_frame,
    housing_frame_mass,
    passenger_car_housing,
)

PAPER = {"Mode-in I": (371.0, "x"), "Mode-in II": (526.0, "y"), "Mode-out I": (917.0, "x")}


@pytest.fixture(scope="module")
def housing():
    return passenger_car_housing()


@pytest.fixture(scope="module")
def modal(housing):
    return rj.modal_analysis(housing)


@pytest.fixture(scope="module")
def labels(housing, modal):
    return label_housing_modes(housing, modal)


def test_tuned_frequencies_and_labels_match_the_paper(labels, modal):
    for expected_index, (name, (f_paper, direction)) in enumerate(PAPER.items()):
        k = labels.index(name)
        assert k == expected_index  # the three lowest modes, in the paper's order
        assert float(labels.frequencies_hz[k]) == pytest.approx(f_paper, rel=0.02)
        assert labels.direction[k] == direction
        assert labels.moving_most[k] == "compressor"
        compressor, turbine = np.asarray(labels.section_amplitude[k])
        assert turbine < 0.5 * compressor  # clamped on the turbine side
    assert labels.phase[:3] == ("in", "in", "out")
    np.testing.assert_allclose(modal.damping_ratio[:10], 0.02, rtol=1e-6)  # modal damping


def test_mode_in_2_hardly_moves_the_shells_and_mode_out_1_has_its_node_at_the_turbine_bearing(
    housing, labels
):
    shells = np.asarray(labels.shell_participation)
    assert shells[1].max() < 0.1 < shells[0].min()  # Mode-in II: node near the bearings
    assert shells[2, 1] < 0.05 * shells[2, 0]  # Mode-out I: turbine-side shell at rest
    omega, shapes = undamped_modes(housing.M, housing.K)
    nodes = nodal_points(housing, np.asarray(shapes)[:, 2], axis=0)
    assert len(nodes) == 1 and nodes[0] == pytest.approx(0.080, abs=0.005)


def test_mass_is_about_5_kg():
    assert 4.5 < float(housing_frame_mass(HousingFrameParams())) < 5.5


def _mode_in_1_hz(neck_width_x, clamped=True, mount_stiffness=1e9):
    """Mode-in I; elastic mounts get rotational springs of mount_stiffness x (50 mm)^2."""
    stiffness = jnp.asarray(mount_stiffness, dtype=float)
    params = eqx.tree_at(
        lambda p: (p.neck_width_x, p.mount_stiffness, p.mount_rotational_stiffness),
        HousingFrameParams(clamped=clamped),
        (neck_width_x, stiffness, stiffness * 0.05**2),
    )
    housing = build_housing_frame(params)
    omega, _ = undamped_modes(housing.M, housing.K)
    return omega[0] / (2.0 * jnp.pi)


def test_eigenfrequency_gradient_matches_finite_differences_and_vmap():
    f = jax.jit(_mode_in_1_hz)
    width = jnp.asarray(HousingFrameParams().neck_width_x)
    grad = jax.jit(jax.grad(_mode_in_1_hz))(width)
    h = 1e-3 * width  # eigen round-off limits smaller steps
    fd = (f(width + h) - f(width - h)) / (2.0 * h)
    assert float(grad) == pytest.approx(float(fd), rel=1e-5)
    assert float(grad) > 0.0  # a stiffer neck raises Mode-in I
    widths = width * jnp.array([0.9, 1.0, 1.1])
    batch = jax.vmap(f)(widths)
    np.testing.assert_allclose(batch[1], f(width), rtol=1e-8)
    assert np.all(np.diff(np.asarray(batch)) > 0)


def test_elastic_mounts_approach_the_clamped_housing_and_soften_it():
    width = HousingFrameParams().neck_width_x
    f_clamped = float(_mode_in_1_hz(width))
    f_stiff = float(_mode_in_1_hz(width, clamped=False, mount_stiffness=1e12))
    f_soft = float(_mode_in_1_hz(width, clamped=False, mount_stiffness=1e7))
    assert f_soft < f_stiff < f_clamped
    assert f_stiff == pytest.approx(f_clamped, rel=0.02)


def test_tuning_recovers_the_stored_defaults():
    defaults = HousingFrameParams()
    start = eqx.tree_at(lambda p: (p.neck_width_x, p.leg_thickness_y), defaults,
                        (defaults.neck_width_x * 1.04, defaults.leg_thickness_y * 0.97))
    tuned = tune_housing_frame(start)
    for name in TUNED_PARAMETERS:
        assert float(getattr(tuned, name)) == pytest.approx(float(getattr(defaults, name)),
                                                            rel=1e-6)


def test_bad_parameter_is_rejected():
    with pytest.raises(ValueError, match="neck_wall"):
        HousingFrameParams(neck_wall=-0.001)


def test_mode_shape_figure(housing, modal, tmp_path):
    fig = rj.plot_housing_modes(housing, modal, tmp_path / "fig2.png")
    assert (tmp_path / "fig2.png").stat().st_size > 10_000
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[:3] == ["Mode-in I: 371 Hz", "Mode-in II: 526 Hz", "Mode-out I: 917 Hz"]
    assert len(titles) == 4
