"""Tests of nonred.instrument.noise: radiometer equation, HERA-like budget, noise draws."""

import numpy as np
import pytest

from nonred.instrument.noise import (
    HERA_DEFAULT,
    NoiseBudget,
    add_noise,
    hera_noise_budget,
    noise_rng,
    noise_std,
    sefd_jy,
    sky_temperature,
)
from nonred.streams import STREAM, standard_deviates

K_B = 1.380649e-23  # J/K, exact (SI 2019)
JY = 1.0e-26  # W m^-2 Hz^-1


def test_sefd_against_hand_calculation():
    # 2 k_B T / A: 2 * 1.380649e-23 * 389.16 / 92.363 W m^-2 Hz^-1
    assert sefd_jy(t_sys_k=389.16, a_eff_m2=92.363) == pytest.approx(2 * K_B * 389.16 / 92.363 / JY, rel=1e-12)
    # 1000 K on 100 m^2 is 27 613 Jy
    assert sefd_jy(t_sys_k=1000.0, a_eff_m2=100.0) == pytest.approx(27613.0, abs=0.5)
    with pytest.raises(ValueError, match="positive"):
        sefd_jy(t_sys_k=0.0, a_eff_m2=10.0)


def test_sky_temperature_power_law():
    assert sky_temperature(180e6) == pytest.approx(180.0, rel=1e-14)
    assert sky_temperature(90e6) == pytest.approx(180.0 * 2**2.6, rel=1e-14)
    assert sky_temperature(150e6) == pytest.approx(289.16, abs=0.01)


def test_hera_default_budget_numbers():
    b = HERA_DEFAULT
    assert isinstance(b, NoiseBudget)
    assert b.freq_hz == 150e6
    assert b.t_sys_k == pytest.approx(b.t_sky_k + 100.0, rel=1e-15)
    assert b.a_eff_m2 == pytest.approx(0.6 * np.pi * 49.0, rel=1e-14)
    t_sys = 180.0 * (150.0 / 180.0) ** -2.6 + 100.0
    assert b.sefd_jy == pytest.approx(2 * K_B * t_sys / (0.6 * np.pi * 49.0) / JY, rel=1e-12)
    assert 11_600 < b.sefd_jy < 11_700
    assert b.integration_s == pytest.approx(1070.0, rel=1e-14)
    assert b.as_dict()["sefd_jy"] == b.sefd_jy
    with pytest.raises(AttributeError):
        b.sefd_jy = 1.0  # frozen
    # a different receiver or dish changes the SEFD as T_sys / A_eff
    c = hera_noise_budget(t_rcv_k=200.0, aperture_efficiency=0.3)
    assert c.sefd_jy == pytest.approx(b.sefd_jy * (c.t_sys_k / b.t_sys_k) * 2.0, rel=1e-12)
    with pytest.raises(ValueError, match="exceed 1"):
        hera_noise_budget(aperture_efficiency=1.5)
    with pytest.raises(ValueError, match="n_nights"):
        hera_noise_budget(n_nights=0)


def test_noise_std_radiometer_equation():
    assert noise_std(sefd_jy=10_000.0, channel_width_hz=1e5, integration_s=10.0) == pytest.approx(
        10_000.0 / np.sqrt(2e6), rel=1e-15
    )
    # the config's channels and the HERA default: about 0.56 Jy
    n = noise_std(sefd_jy=HERA_DEFAULT.sefd_jy, channel_width_hz=20e6 / 99, integration_s=HERA_DEFAULT.integration_s)
    assert n == pytest.approx(0.5596, abs=1e-3)
    assert noise_std(sefd_jy=0.0, channel_width_hz=1e5, integration_s=1.0) == 0.0
    for bad in ({"sefd_jy": -1.0}, {"channel_width_hz": 0.0}, {"integration_s": np.nan}):
        kw = {"sefd_jy": 1.0, "channel_width_hz": 1.0, "integration_s": 1.0} | bad
        with pytest.raises(ValueError):
            noise_std(**kw)


def test_added_noise_has_the_stated_std_and_is_independent_and_zero_mean():
    rng = np.random.default_rng(12345)
    vis = (3.0 + 2.0j) * np.exp(1j * np.linspace(0, 6, 200))[:, None] * np.ones((1, 1000))
    std = 0.7
    noisy = add_noise(vis, std=std, rng=rng)
    n = noisy - vis
    size = n.size  # 2e5 per component: relative error of a std ~ 1/sqrt(2 size) = 0.16 %
    assert np.std(n.real) == pytest.approx(std, rel=0.03)
    assert np.std(n.imag) == pytest.approx(std, rel=0.03)
    assert np.mean(np.abs(n) ** 2) == pytest.approx(2 * std**2, rel=0.03)
    assert abs(n.real.mean()) < 5 * std / np.sqrt(size)
    assert abs(n.imag.mean()) < 5 * std / np.sqrt(size)
    assert abs(np.corrcoef(n.real.ravel(), n.imag.ravel())[0, 1]) < 5 / np.sqrt(size)
    # circular: E[n^2] = 0 (equal variances and no real-imaginary correlation)
    assert abs(np.mean(n**2)) < 5 * 2 * std**2 / np.sqrt(size)
    # Gaussian: kurtosis of each part is 3 (std error sqrt(24 / size) = 0.011)
    k = np.mean(n.real**4) / np.mean(n.real**2) ** 2
    assert k == pytest.approx(3.0, abs=0.06)


def test_add_noise_copies_and_reproduces():
    vis = np.ones((4, 5), complex)
    a = add_noise(vis, std=1.0, rng=np.random.default_rng(1))
    b = add_noise(vis, std=1.0, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(vis, 1.0)  # input untouched
    # the draw order: real parts, then imaginary parts
    z = np.random.default_rng(1).standard_normal((2, 4, 5))
    np.testing.assert_array_equal(a, 1.0 + (z[0] + 1j * z[1]))
    np.testing.assert_array_equal(add_noise(vis, std=0.0, rng=np.random.default_rng(2)), vis)
    # a per-channel noise level
    per = add_noise(np.zeros((2, 20000)), std=np.array([[1.0], [3.0]]), rng=np.random.default_rng(3))
    np.testing.assert_allclose(np.std(per.real, axis=1), [1.0, 3.0], rtol=0.03)


def test_add_noise_bad_input():
    with pytest.raises(TypeError, match="Generator"):
        add_noise(np.ones(3), std=1.0, rng=1)
    with pytest.raises(ValueError, match="non-negative"):
        add_noise(np.ones(3), std=-1.0, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="broadcast"):
        add_noise(np.ones(3), std=np.ones(4), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="enlarge"):
        add_noise(np.ones(3), std=np.ones((2, 3)), rng=np.random.default_rng(0))


def test_noise_rng_has_its_own_stream():
    a = noise_rng(7).standard_normal(50)
    np.testing.assert_array_equal(a, np.random.default_rng([7, STREAM["noise"]]).standard_normal(50))
    np.testing.assert_array_equal(a, noise_rng(7).standard_normal(50))
    assert not np.allclose(a, noise_rng(8).standard_normal(50))
    for other in set(STREAM) - {"noise"}:
        assert not np.allclose(a, standard_deviates(7, other, (50,)))
