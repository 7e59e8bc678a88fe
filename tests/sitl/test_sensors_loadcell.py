"""Load cells on NAU7802 ADCs: sample clock, noise, tare, inertial force, quantisation,
saturation at the 1 kg rating, aliasing vibration, the column cell's analog filter, seeding."""

import math

import numpy as np
import pytest

from sitl.sensors import loadcell as L

G = 9.80665
MASS = 0.03  # kg carried by each cell (motor, rotor, mount)
QUIET = {  # an ideal cell: everything but quantisation and saturation off
    "cell.noise": 0.0,
    "cell.zero_offset_std": 0.0,
    "cell.drift": 0.0,
    "cell.gain_error_std": 0.0,
    "vibration.imbalance": 0.0,
    "vibration.blade_pass": 0.0,
    "adc.noise": 0.0,
}


class Bench:
    """Cells on a bench, ticked like the World ticks them (state at the end of each 1 ms tick,
    refill and poll every 500 ticks); time carries over between runs."""

    def __init__(self, seed=0, cell="loadcell_beam", n=2, **overrides):
        p = L.load_loadcell_params(cell, overrides=overrides)
        self.lc = L.LoadCells(p, [MASS] * n, np.random.default_rng(seed))
        self.t_us = 0

    def run(self, n_ticks, thrust=0.0, f_axial=G, omega=0.0):
        """Readings (rounds x rotors), their tick times, and the samples polled meanwhile."""
        lc = self.lc
        out = np.zeros(lc.n)
        readings, ticks, polled = [], [], []
        for k in range(n_ticks):
            if k % 500 == 0:
                lc.refill()
                polled += lc.poll(self.t_us)
            th = thrust(k) if callable(thrust) else thrust
            for r in range(lc.n):
                L.loadcell_update(lc.state, lc.params, r, th, f_axial, omega, 1e-3)
            if L.loadcell_convert(lc.state, lc.params, lc.noise.noise, lc.ring, self.t_us, out):
                readings.append(out.copy())
                ticks.append(self.t_us)
            self.t_us += 1000
        assert readings, "no conversion in this run"
        return np.array(readings), np.array(ticks), polled + lc.poll(self.t_us)


def test_320_hz_clock_gives_3200_rounds_in_10_s():
    readings, ticks, polled = Bench().run(10_000)  # ticks ending at 0 .. 9 999 000 us
    assert len(readings) == len(polled) == 3200
    stamps = np.array([s.t_us for s in polled])
    np.testing.assert_array_equal(stamps, (np.arange(3200) * 1_000_000) // 320)
    assert np.all((ticks >= stamps) & (ticks - stamps < 1000))  # first tick at or after the stamp
    np.testing.assert_array_equal([s.thrust for s in polled], readings)  # no conversion latency


def test_white_noise_std_and_tare_at_rest():
    b = Bench(seed=1)
    lc = b.lc
    raw, *_ = b.run(300)
    offsets = lc.state[L.S_ROTORS + L.R_OFFSET :: L.NR][:2]
    assert raw.mean(axis=0) == pytest.approx(offsets - MASS * G, abs=0.02)  # untared: weight + offset
    lc.start_tare(320)
    b.run(500)
    assert not lc.tared  # 160 of 320 rounds averaged
    b.run(600)
    assert lc.tared
    readings, *_ = b.run(10_000)
    sigma = lc.params[L.P_NOISE]
    assert readings.std(axis=0) == pytest.approx([sigma, sigma], rel=0.1)
    assert np.all(np.abs(readings.mean(axis=0)) < 4 * sigma / math.sqrt(320) + 0.01)  # + drift
    beam, column = (L.load_loadcell_params(c)[L.P_NOISE] for c in ("loadcell_beam", "loadcell_column"))
    assert beam > column  # paper: the beam cell is the noisier


def test_reading_is_thrust_minus_inertial_force_quantised_to_the_adc_lsb():
    b = Bench(**QUIET)
    lc = b.lc
    lc.start_tare(10)
    b.run(100)
    readings, *_ = b.run(10, thrust=0.6, f_axial=G + 2.0)  # mount accelerating up at 2 m/s^2
    expected = 0.6 - MASS * 2.0
    lsb = lc.params[L.P_LSB]
    assert lsb == pytest.approx(3.3 / 128 / 2**24 / (1e-3 * 3.3 / G))  # VREF/gain over 2^24 codes
    assert np.all(np.abs(readings - expected) <= lsb)
    codes = (readings + lc.state[L.S_ROTORS + L.R_TARE]) / lsb
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-6)
    ramp, *_ = b.run(200, thrust=lambda k: 0.6 + 1e-7 * k)  # 0.1 uN per tick: steps of one LSB
    steps = np.diff(ramp[:, 0])
    assert set(np.round(steps[steps != 0] / lsb).astype(int)) == {1}


@pytest.mark.parametrize("thrust, limit", [(12.0, G), (-12.0, -G)])
def test_saturates_at_the_1_kg_rating_and_flags_unhealthy(thrust, limit):
    b = Bench(**QUIET)
    readings, _, polled = b.run(20, thrust=thrust, f_axial=0.0)
    assert np.all(np.abs(readings - limit) <= b.lc.params[L.P_LSB])
    assert all(s.healthy == (False, False) for s in polled) and b.lc.healthy == (False, False)
    _, _, polled = b.run(20, thrust=5.0, f_axial=0.0)
    assert all(s.healthy == (True, True) for s in polled) and b.lc.healthy == (True, True)


def test_poll_health_is_the_newest_polled_samples_flags():
    """LoadCells.poll_health (the SITL's read when it logs nothing) against poll on a twin: None when
    no round is new, else the newest round's flags, and the same rows consumed, poll after poll."""
    twins = [Bench(**QUIET).lc for _ in range(2)]
    out = np.zeros(2)
    got = []
    for k in range(600):
        thrust = (5.0, 12.0, 20.0)[(k // 45) % 3]  # rotor 1 (twice rotor 0's thrust) saturates, then both
        for lc in twins:
            if k % 500 == 0:
                lc.refill()
            for r in range(lc.n):
                L.loadcell_update(lc.state, lc.params, r, thrust * (r + 1) / 2, 0.0, 0.0, 1e-3)
            L.loadcell_convert(lc.state, lc.params, lc.noise.noise, lc.ring, k * 1000, out)
        if k % 10 in (0, 2):  # gaps of 2 ms (often no 320 Hz round) and 8 ms (two or three)
            samples = twins[0].poll(k * 1000)
            flags = twins[1].poll_health(k * 1000)
            assert flags == (samples[-1].healthy if samples else None), k
            got.append(flags)
    assert got.count(None) > 5
    assert {(True, True), (True, False), (False, False)} <= set(got)


def test_rotor_imbalance_aliases_at_320_hz():
    w = 2 * math.pi * 300.0  # 300 Hz rotor: aliases to 20 Hz at 320 samples/s
    b = Bench(**{**QUIET, "vibration.imbalance": 5e-8})
    readings, *_ = b.run(1000, f_axial=0.0, omega=w)
    x = readings[:, 0]
    spectrum = np.abs(np.fft.rfft(x - x.mean()))
    freq = np.fft.rfftfreq(len(x), 1 / 320)
    assert freq[np.argmax(spectrum)] == pytest.approx(20.0, abs=0.5)
    amplitude = 5e-8 * w**2 * b.lc.params[L.P_COUPLING]
    assert np.abs(x).max() == pytest.approx(amplitude, rel=0.02)


def test_column_cell_analog_filter_lags_steps_and_attenuates_vibration():
    b = Bench(cell="loadcell_column", n=1, **QUIET)
    lc = b.lc
    tau = lc.params[L.P_TAU]
    assert tau == pytest.approx(0.004)
    b.run(100, thrust=0.0, f_axial=0.0)
    readings, ticks, _ = b.run(20, thrust=1.0, f_axial=0.0)  # step over the tick ending at 100 ms
    t = (ticks - 99_000) * 1e-6  # time since the step
    np.testing.assert_allclose(readings[:, 0], 1 - np.exp(-t / tau), atol=2 * lc.params[L.P_LSB])
    w = 2 * math.pi * 300.0
    vib = Bench(cell="loadcell_column", n=1, **{**QUIET, "vibration.imbalance": 5e-8})
    readings, *_ = vib.run(1000, f_axial=0.0, omega=w)
    expected = 5e-8 * w**2 * vib.lc.params[L.P_COUPLING] / math.sqrt(1 + (w * tau) ** 2)
    assert np.abs(readings[:, 0]).max() == pytest.approx(expected, rel=0.02)


def test_analog_filter_and_rotor_phase_follow_the_tick_length_they_are_given():
    # the filter gain is computed once per tick length (state S_ALPHA_DT): a step through 4 ms
    # (one tau) of 1 ms ticks, then 4 ms of 2 ms, 6 ms of 3 ms and a 5 ms tick, settles as
    # 1 - e^-4.75; the rotor phase is the turned angle mod 2 pi at each tick length (2.5 to 12.5 rad a
    # tick: wrapped by one subtraction, or by fmod past two revolutions)
    lc = L.LoadCells(L.load_loadcell_params("loadcell_column", overrides=QUIET), [0.0], np.random.default_rng(0))
    i = L.S_ROTORS
    lc.state[i + L.R_FORCE] = 0.0
    omega, turned, phases = 2500.0, 0.0, []
    for dt, n in ((1e-3, 4), (2e-3, 2), (3e-3, 2), (5e-3, 1)):
        for _ in range(n):
            L.loadcell_update(lc.state, lc.params, 0, 1.0, 0.0, omega, dt)
            turned += omega * dt
            phases.append((lc.state[i + L.R_PHASE], math.fmod(turned, 2 * math.pi)))
    assert lc.state[i + L.R_FORCE] == pytest.approx(1 - math.exp(-0.019 / lc.params[L.P_TAU]), rel=1e-12)
    np.testing.assert_allclose(*zip(*phases), atol=1e-9)


def test_same_seed_bit_identical_different_seed_differs():
    a, *_ = Bench(seed=4).run(2000, thrust=0.5, omega=1500.0)
    b, *_ = Bench(seed=4).run(2000, thrust=0.5, omega=1500.0)
    c, *_ = Bench(seed=5).run(2000, thrust=0.5, omega=1500.0)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_bad_input_is_refused():
    p = L.load_loadcell_params()
    for bad in ([], [0.03] * 5, [-0.01], [math.nan]):
        with pytest.raises(ValueError, match="moving_mass"):
            L.LoadCells(p, bad, np.random.default_rng(0))
    lc = L.LoadCells(p, [MASS], np.random.default_rng(0))
    with pytest.raises(ValueError, match="tare"):
        lc.start_tare(0)
    assert not lc.tared
    with pytest.raises(ValueError, match="cell.rating"):
        L.load_loadcell_params(overrides={"cell.rating": 0.0})


def test_vibration_is_each_harmonic_through_the_first_order_stage():
    """loadcell.vibration's one-sin-one-cos form equals the stage's steady response to each harmonic
    as first written, a_k / sqrt(1 + u^2) sin(k phase - atan u), u = k w tau, to rounding (both
    cells' tau, the beam's 0 and the column's 4 ms; rotor speeds to 3000 rad/s; phases as the ADC
    takes them back from the tick, a little below 0 to 2 pi)."""
    rng = np.random.default_rng(4)
    for tau in (0.0, 0.004):
        for w, a1, a2, phase in zip(rng.uniform(0.0, 3000.0, 400), rng.normal(0.0, 0.5, 400),
                                    rng.normal(0.0, 0.5, 400), rng.uniform(-3.0, 2 * math.pi, 400)):
            first = a1 / math.sqrt(1 + (w * tau) ** 2) * math.sin(phase - math.atan(w * tau))
            second = a2 / math.sqrt(1 + (2 * w * tau) ** 2) * math.sin(2 * phase - math.atan(2 * w * tau))
            assert L.vibration(tau, w, a1, a2, phase) == pytest.approx(first + second, rel=1e-12, abs=1e-15)
