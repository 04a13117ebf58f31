"""Digital weightings: ISO 8041-1 tolerance vs the analog definition at every supported rate,
closed-form steady-state RMS of sines, streaming == batch (hypothesis), steady-state start."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from comfort_nodes.weighting import (
    WEIGHTINGS,
    SosFilter,
    analog_response,
    design_sos,
    digital_response,
    weight,
)
from comfort_nodes.weighting.sosfilter import FilterRows

RATES = [200.0, 256.0, 400.0, 500.0, 1000.0, 2000.0, 4096.0]


def _tolerance_band(name: str, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ISO 8041-1 Tables 4/5 (weightings.md): +12/-11 % central band, +26/-21 % skirts."""
    if name == "Wf":
        central = (f >= 0.126) & (f <= 0.398)
    else:
        central = (f >= 0.631) & (f <= 63.1)
    lo = np.where(central, 0.89, 0.79)
    hi = np.where(central, 1.12, 1.26)
    return lo, hi


@pytest.mark.parametrize("fs", RATES)
@pytest.mark.parametrize("name", sorted(WEIGHTINGS))
def test_digital_within_iso8041_tolerance_to_80_hz(name: str, fs: float) -> None:
    f_lo = 0.0501 if name == "Wf" else 0.251
    f = np.geomspace(f_lo, 80.0, 400)
    sos = design_sos(name, fs)
    ratio = np.abs(digital_response(sos, f, fs)) / np.abs(analog_response(name, f))
    lo, hi = _tolerance_band(name, f)
    assert np.all(ratio >= lo) and np.all(ratio <= hi), (ratio.min(), ratio.max())
    # what the design actually achieves (docs/notes/weighting.md): within 3.5 % everywhere
    assert np.max(np.abs(ratio - 1)) < 0.035


@pytest.mark.parametrize("fs", RATES)
@pytest.mark.parametrize("name", sorted(WEIGHTINGS))
def test_design_is_stable_sos(name: str, fs: float) -> None:
    sos = design_sos(name, fs)
    assert sos.dtype == np.float64 and sos.ndim == 2 and sos.shape[1] == 6
    _, p, _ = signal.sos2zpk(sos)
    assert np.all(np.abs(p) < 1)


def test_plain_bilinear_at_200_hz_fails_where_ours_passes() -> None:
    """The pitfall of weightings.md: bilinear Wb at 200 Hz drops to ~0.12 of analog at 80 Hz."""
    from comfort_nodes.weighting import stages_s

    num, den = np.array([1.0]), np.array([1.0])
    for n_, d_ in stages_s("Wb"):
        num, den = np.polymul(num, n_), np.polymul(den, d_)
    b, a = signal.bilinear(num, den, fs=200.0)
    _, h = signal.freqz(b, a, worN=[80.0], fs=200.0)
    assert abs(h[0]) / abs(analog_response("Wb", 80.0)) < 0.2
    ours = abs(digital_response(design_sos("Wb", 200.0), 80.0, 200.0)) / abs(analog_response("Wb", 80.0))
    assert 0.97 < ours < 1.03


SINE_CASES = [
    ("Wb", 4.0, 200.0), ("Wb", 63.0, 200.0), ("Wc", 8.0, 256.0), ("Wd", 1.0, 256.0), ("Wd", 50.0, 200.0),
    ("We", 1.0, 500.0), ("Wf", 0.2, 200.0), ("Wj", 8.0, 1000.0), ("Wk", 40.0, 200.0), ("Wk", 6.3, 2000.0),
    ("Wp", 0.5, 200.0),
]


@pytest.mark.parametrize(("name", "f0", "fs"), SINE_CASES)
def test_sine_rms_equals_analog_gain(name: str, f0: float, fs: float) -> None:
    """Steady-state RMS of A·sin(2πf0 t) through the digital weighting = |H(f0)|·A/√2.

    Tolerance: the ISO 8041-1 band (+12/-11 %) is the requirement; the design achieves 3.5 %.
    """
    amp = 2.0
    settle_s, avg_s = (100.0, 100.0) if name == "Wf" else (20.0, 20.0)
    t = np.arange(int((settle_s + avg_s) * fs)) / fs
    y = weight(amp * np.sin(2 * np.pi * f0 * t), fs, name)
    tail = y[int(settle_s * fs):]  # steady state, integer number of cycles
    rms = np.sqrt(np.mean(tail**2))
    expected = abs(analog_response(name, f0)) * amp / np.sqrt(2)
    assert 0.89 * expected <= rms <= 1.12 * expected
    assert rms == pytest.approx(expected, rel=0.035)


def test_design_rejects_low_rate_and_bad_rate() -> None:
    with pytest.raises(ValueError, match="below 200"):
        design_sos("Wb", 100.0)
    with pytest.raises(ValueError, match="positive"):
        design_sos("Wb", float("nan"))


@settings(max_examples=40, deadline=None)
@given(
    cuts=st.lists(st.integers(min_value=0, max_value=600), max_size=30),
    channels=st.sampled_from([0, 1, 3]),
    name=st.sampled_from(["Wb", "Wd", "Wk", "Wf"]),
    steady=st.booleans(),
)
def test_streaming_equals_batch(cuts: list[int], channels: int, name: str, steady: bool) -> None:
    rng = np.random.default_rng(len(cuts) * 7 + channels)
    n = 600
    x = rng.standard_normal((n, channels) if channels else n) + 9.81
    sos = design_sos(name, 200.0)
    x0 = x[0]
    if steady:
        zi1 = signal.sosfilt_zi(sos)
        zi = zi1 * x0 if channels == 0 else zi1[:, :, None] * x0[None, None, :]
        ref = signal.sosfilt(sos, x, axis=0, zi=zi)[0]
    else:
        ref = signal.sosfilt(sos, x, axis=0)
    filt = SosFilter(sos)
    if steady:
        filt.reset_steady_state(x0)
    edges = [0, *sorted(cuts), n]
    # include 1-sample blocks explicitly at the start
    parts = [filt.process(x[i:i + 1]) for i in range(min(3, n))]
    edges = [max(e, 3) for e in edges]
    parts += [filt.process(x[a:b]) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    got = np.concatenate(parts, axis=0)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


def test_steady_state_gravity_gives_no_transient() -> None:
    """A constant 9.81 m/s² on z through Wb, state initialised by reset_steady_state: output ~0."""
    fs = 200.0
    x = np.zeros((int(10 * fs), 3))
    x[:, 2] = 9.81
    filt = SosFilter(design_sos("Wb", fs))
    filt.reset_steady_state(x[0])
    assert np.max(np.abs(filt.process(x))) < 1e-9
    # from rest the same signal gives a large transient (weightings.md: ~0.8 m/s² rms in 5 s)
    y = weight(x, fs, "Wb")
    assert np.sqrt(np.mean(y[: int(5 * fs), 2] ** 2)) > 0.3


def test_copy_state_and_channel_mismatch() -> None:
    sos = design_sos("Wd", 500.0)
    x = np.random.default_rng(1).standard_normal((1000, 2))
    a = SosFilter(sos)
    a.process(x[:500])
    b = a.copy()
    np.testing.assert_array_equal(a.process(x[500:]), b.process(x[500:]))
    assert a.state is not None and a.state.shape == (sos.shape[0], 2, 2)
    with pytest.raises(ValueError, match="channel"):
        a.process(x[:10, :1])
    a.reset()
    assert a.state is None


def test_bit_identical_to_public_sosfilt_and_state_layout() -> None:
    """The fast kernel path equals scipy.signal.sosfilt bit for bit; state uses sosfilt's zi layout."""
    sos = design_sos("Wk", 400.0)
    x = np.random.default_rng(5).standard_normal((4001, 3))
    ref, zf = signal.sosfilt(sos, x, axis=0, zi=np.zeros((sos.shape[0], 2, 3)))
    f = SosFilter(sos)
    got = np.concatenate([f.process(x[:1]), f.process(x[1:1000]), f.process(x[1000:])])
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(f.state, zf)
    g = SosFilter(sos)
    g.state = zf
    np.testing.assert_array_equal(g.process(x[:50]), signal.sosfilt(sos, x[:50], axis=0, zi=zf)[0])
    one = SosFilter(sos)
    np.testing.assert_array_equal(one.process(x[:, 0]), signal.sosfilt(sos, x[:, 0]))
    assert one.state is not None and one.state.shape == (sos.shape[0], 2)


def test_filter_rows_bit_identical_to_public_sosfilt() -> None:
    """The axes advanced together in one compiled pass (FilterRows: Wd, Wd, Wb as on a floor sensor,
    and Wk/Wc/Wp/We of other section counts, 1 to 5 channels) equal scipy.signal.sosfilt of each row bit
    for bit (the int64 view of the floats compared: the sign of a zero too), from
    rest and from a steady state, over any split, and carry sosfilt's final state."""
    fs = 200.0
    rng = np.random.default_rng(11)
    x = rng.standard_normal((5, 5003)) * 0.5 + np.array([[0.0], [0.3], [9.81], [0.1], [-0.2]])
    # four channels of up to 4 sections per AVX vector (5 channels: two vectors, the second with one lane)
    # a cascade of more than 4 sections (Wb+Wp, 6): the scalar loop, which machines without AVX take
    for names in (("Wd", "Wd", "Wb"), ("Wk", "Wc", "Wp"), ("We",), ("Wb", "Wd"), ("Wd", "Wb", "Wp", "Wk"),
                  ("Wd", "Wd", "Wb", "Wc", "Wp"), ("Wb+Wp", "Wd")):
        soses = [np.vstack([design_sos(part, fs) for part in n.split("+")]) for n in names]
        xs = x[: len(names)]
        for steady in (False, True):
            zi = [signal.sosfilt_zi(s) * xs[i, 0] if steady else np.zeros((s.shape[0], 2)) for i, s in enumerate(soses)]
            refs = [signal.sosfilt(s, xs[i], zi=zi[i]) for i, s in enumerate(soses)]
            filters = [SosFilter(s) for s in soses]
            if steady:
                for i, f in enumerate(filters):
                    f.reset_steady_state(xs[i, 0])
            rows = FilterRows(filters)
            got = np.concatenate([rows.process(xs[:, a:b]) for a, b in ((0, 1), (1, 777), (777, 5003))], axis=1)
            for i in range(len(names)):
                np.testing.assert_array_equal(got[i].view(np.int64), refs[i][0].view(np.int64))
                np.testing.assert_array_equal(filters[i].state, refs[i][1])
            # a state replaced between blocks (a restart at a steady state) is picked up
            filters[0].reset_steady_state(xs[0, -1])
            zr = filters[0].state
            np.testing.assert_array_equal(rows.process(xs[:, :300])[0], signal.sosfilt(soses[0], xs[0, :300], zi=zr)[0])
    with pytest.raises(ValueError, match="FilterRows"):
        FilterRows([SosFilter(design_sos("Wd", fs))]).process(x)
