"""The irregular sea (issue 23): spectra against an independent implementation, records whose
statistics meet the spectrum, directions and the drawn components."""

import math

import numpy as np
import pytest
from scipy.signal import welch

from formation_mj.environment.spectra import (GRAVITY, PHILLIPS, SEA_STATES, WaveSpectrum,
                                              fully_developed_peak_period, sea_state)
from formation_mj.environment.waves import Sea, direction_toward, spreading_density
from formation_mj.errors import ParameterError


def test_jonswap_agrees_with_wavespectra():
    """wavespectra's JONSWAP (MIT, MetOcean Solutions; its own code) scaled to Hs on a fine grid."""
    from wavespectra.construct import frequency  # the [test] extra installs it

    grid = np.arange(0.005, 2.0, 0.0005)
    for hs, tp, gamma in ((2.0, 10.0, 3.3), (0.5, 4.0, 1.0), (4.0, 12.0, 6.0)):
        theirs = np.asarray(frequency.jonswap(grid, fp=1.0 / tp, gamma=gamma, hs=hs))  # m^2/Hz
        ours = WaveSpectrum("jonswap", hs=hs, tp=tp, gamma=gamma).density(2 * math.pi * grid) * 2 * math.pi
        near = theirs > 0.01 * theirs.max()
        assert np.allclose(ours[near], theirs[near], rtol=5e-3), (hs, tp, gamma)


def test_pierson_moskowitz_is_phillips_form_when_fully_developed():
    """With Tp of a fully developed sea, S_PM(Hs, Tp) is alpha g^2 w^-5 exp(-B w^-4), B = 4 alpha g^2 / Hs^2."""
    for hs in (0.3, 1.875, 5.0):
        s = WaveSpectrum("pierson-moskowitz", hs=hs, tp=fully_developed_peak_period(hs))
        w = np.linspace(0.2, 4.0, 50)
        b = 4 * PHILLIPS * GRAVITY**2 / hs**2
        assert np.allclose(s.density(w), PHILLIPS * GRAVITY**2 * w**-5 * np.exp(-b * w**-4), rtol=1e-12)
    assert fully_developed_peak_period(1.0) == pytest.approx(4.99, abs=0.01)  # Tp = 4.99 sqrt(Hs)


def test_spectra_hold_their_significant_height_and_peak():
    for s in (WaveSpectrum("jonswap", hs=1.5, tp=7.0, gamma=3.3), WaveSpectrum("pierson-moskowitz", hs=3.0, tp=9.0),
              WaveSpectrum("jonswap", hs=0.02, tp=0.8, gamma=7.0)):
        assert 4 * math.sqrt(s.moment(0)) == pytest.approx(s.hs, rel=2e-4)
        grid = s.grid()
        assert grid[np.argmax(s.density(grid))] == pytest.approx(2 * math.pi / s.tp, rel=1e-3)


def test_table_spectrum_interpolates_and_scales():
    table = WaveSpectrum("table", table_frequency=(0.05, 0.1, 0.2), table_density=(0.0, 2.0, 0.0))
    assert table.density(2 * math.pi * 0.075) == pytest.approx(1.0 / (2 * math.pi))
    assert table.moment(0) == pytest.approx(0.5 * 2.0 * 0.15, rel=1e-6)  # a triangle: 0.15 m^2
    model = table.froude_scaled(49.0)
    assert model.moment(0) == pytest.approx(table.moment(0) / 49.0**2, rel=1e-6)  # lengths / 49
    assert model.peak_frequency == pytest.approx(table.peak_frequency * 7.0)  # times / 7


def test_froude_scaling_of_a_parametric_sea():
    full = WaveSpectrum("jonswap", hs=1.875, tp=6.846, gamma=3.3)
    model = full.froude_scaled(70.0)
    assert (model.hs, model.tp) == pytest.approx((1.875 / 70, 6.846 / math.sqrt(70)))


def test_sea_states_are_wmo_codes():
    assert sea_state(4)[0] == pytest.approx(1.875)  # WMO code 4: 1.25-2.5 m
    assert sea_state(0) == (0.0, 0.0)
    assert [SEA_STATES[c][0] for c in range(10)] == sorted(SEA_STATES[c][0] for c in range(10))
    with pytest.raises(ParameterError, match="WMO sea-state code"):
        sea_state(10)


@pytest.mark.parametrize("seed", [0, 1, 7, 123])
@pytest.mark.parametrize("hs,tp,spreading", [(1.875, 6.85, 0.0), (0.027, 0.82, 10.0), (3.25, 9.0, 2.0)])
def test_a_twenty_minute_record_meets_the_spectrum(seed, hs, tp, spreading):
    """Issue 23's acceptance: 4 sqrt(m0) of a 20-minute record within 5 % of Hs, its spectral peak within 10 % of Tp."""
    spectrum = WaveSpectrum("jonswap", hs=hs, tp=tp, gamma=3.3)
    components = Sea(spectrum, spreading=spreading, components=200).draw(seed)
    duration = 1200.0 * math.sqrt(tp / 6.85)  # 20 minutes at full scale, Froude-scaled with the period
    dt = tp / 40
    times = np.arange(0.0, duration, dt)
    record = components.elevation_series(times, (12.0, -5.0))
    assert 4 * record.std() == pytest.approx(hs, rel=0.05)
    f, p = welch(record - record.mean(), fs=1 / dt, nperseg=len(record) // 8)
    smooth = np.convolve(p, np.ones(3) / 3, mode="same")
    assert 1 / f[np.argmax(smooth)] == pytest.approx(tp, rel=0.10)


def test_frequencies_do_not_repeat_and_fill_their_bins():
    c = Sea(WaveSpectrum("jonswap", hs=2.0, tp=8.0), components=150).draw(3)
    gaps = np.diff(c.frequency)
    assert np.all(gaps > 0) and gaps.std() > 0.1 * gaps.mean()  # not an equally spaced (periodic) set
    low, high = WaveSpectrum("jonswap", hs=2.0, tp=8.0).energy_band()
    assert low <= c.frequency.min() and c.frequency.max() <= high
    assert np.allclose(c.wavenumber, c.frequency**2 / GRAVITY)
    assert 4 * math.sqrt(c.variance) == pytest.approx(2.0, rel=0.02)


def test_components_are_a_function_of_the_seed():
    sea = Sea(WaveSpectrum("jonswap", hs=1.0, tp=6.0), spreading=5.0, components=40)
    a, b, c = sea.draw(5), sea.draw(5), sea.draw(6)
    assert all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("frequency", "phase", "direction"))
    assert not np.array_equal(a.phase, c.phase)


def test_directions_come_from_the_compass():
    """Waves from north travel south (-y in the testbed's east-north world); from east, west."""
    assert direction_toward(0.0) == pytest.approx(-math.pi / 2)
    assert abs(direction_toward(math.pi / 2)) == pytest.approx(math.pi)
    assert direction_toward(math.radians(225.0)) == pytest.approx(math.radians(45.0))  # from south-west: toward north-east
    c = Sea(WaveSpectrum("jonswap", hs=1.0, tp=6.0), components=1).draw(0)
    celerity = c.frequency[0] / c.wavenumber[0]
    for t in (1.0, 4.5):  # a crest seen at the origin at t = 0 is at y = -c t later
        assert c.elevation(t, np.array([[3.0, -celerity * t]]))[0] == pytest.approx(c.elevation(0.0, np.array([[3.0, 0.0]]))[0])


def test_spreading_density_and_drawn_directions():
    theta = np.linspace(-math.pi, math.pi, 20001)
    for s in (1.0, 4.0, 15.0):
        assert np.trapezoid(spreading_density(theta, s), theta) == pytest.approx(1.0, abs=1e-6)
    s = 6.0
    c = Sea(WaveSpectrum("jonswap", hs=1.0, tp=6.0), from_direction=math.radians(30.0), spreading=s,
            components=4000).draw(1)
    offsets = np.angle(np.exp(1j * (c.direction - direction_toward(math.radians(30.0)))))
    assert abs(np.mean(offsets)) < 0.02
    expected = math.sqrt(np.trapezoid(theta**2 * spreading_density(theta, s), theta))
    assert np.std(offsets) == pytest.approx(expected, rel=0.05)


def test_bad_sea_parameters_are_named():
    with pytest.raises(ParameterError, match="hs must be positive"):
        WaveSpectrum("jonswap", hs=-1.0, tp=5.0)
    with pytest.raises(ParameterError, match="gamma must be in"):
        WaveSpectrum("jonswap", hs=1.0, tp=5.0, gamma=0.5)
    with pytest.raises(ParameterError, match="increasing"):
        WaveSpectrum("table", table_frequency=(0.2, 0.1), table_density=(1.0, 1.0))
    with pytest.raises(ParameterError, match="components"):
        Sea(WaveSpectrum("jonswap", hs=1.0, tp=5.0), components=0)
    with pytest.raises(ParameterError, match="spreading"):
        Sea(WaveSpectrum("jonswap", hs=1.0, tp=5.0), spreading=-1.0)
