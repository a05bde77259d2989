"""The core's N f_r line window by window (fenics_barring.forced_line) and the `line` command, on
synthetic records whose line is known in closed form."""

import json

import numpy as np
import pytest

from fenics_barring import cli, config, forced_line, io
from fenics_barring.errors import InputError

OMEGA = 146.1                      # rad/s
F9 = 9 * OMEGA / (2 * np.pi)       # 209.27 Hz
FN = 205.8                         # Hz, a nipped free vibration 3.5 Hz below the line
SIGMA, A0 = 0.2, 0.3e-6            # 1/s, m


def record(free=0.0, end=6.0, dt=1e-4):
    """y = static offset + slow drift + a growing 9 f_r line A0 e^{σt} (+ an undamped free vibration of ``free`` m)."""
    t = np.arange(0.0, end, dt)
    y = -70e-6 + 1e-7 * t + A0 * np.exp(SIGMA * t) * np.cos(2 * np.pi * F9 * t + 0.4)
    y += free * np.cos(2 * np.pi * FN * t + 1.0)
    return t, y, np.full_like(t, OMEGA)


def test_a_growing_line_gives_its_amplitude_mean_and_rate():
    t, y, omega = record()
    h = forced_line.line_history(t, y, omega, order=9, t0=1.0, t1=5.5)
    assert h.starts[0] == 1.0 and h.starts[-1] == pytest.approx(5.5) and len(h.starts) == 10
    np.testing.assert_allclose(h.frequency, F9, rtol=1e-12)
    np.testing.assert_allclose(h.amplitude, A0 * np.exp(SIGMA * h.centres), rtol=1e-3)
    np.testing.assert_allclose(h.mean, -70e-6 + 1e-7 * h.centres, rtol=0, atol=2e-2 * A0)
    assert h.growth.sigma == pytest.approx(SIGMA, rel=1e-3) and h.growth.r2_exp > 0.999
    # half the peak-to-peak of y less its moving average: the line's amplitude, as its own growth
    np.testing.assert_allclose(h.half_peak_to_peak, A0 * np.exp(SIGMA * h.centres), rtol=0.02)
    assert h.half_growth.sigma == pytest.approx(SIGMA, rel=0.02)


def test_a_free_vibration_stays_out_of_windows_of_whole_beat_periods():
    """2 µm at f_n beside a 0.3-1 µm line: in windows of two beat periods it leaks < 0.1 % of itself into the
    line; in 0.25-s windows (0.87 beat periods) far more, within the stated bound 1/(π Δf T)."""
    t, y, omega = record(free=2e-6)
    beat = 1.0 / abs(F9 - FN)
    for window, most in ((2 * beat, 1e-3), (0.25, 1.0 / (np.pi * abs(F9 - FN) * 0.25))):
        h = forced_line.line_history(t, y, omega, t0=0.5, t1=5.0, window=window)
        leak = np.abs(h.amplitude - A0 * np.exp(SIGMA * h.centres)).max() / 2e-6
        assert leak < most, (window, leak)
        if window == 0.25:
            assert leak > 0.05                     # the short window does not separate them


def test_a_steady_line_reports_that_no_growth_fits():
    """A line of constant amplitude: no rate is printed as if it fitted (R² below analysis.FIT_R2_MIN)."""
    t = np.arange(0.0, 4.0, 1e-4)
    y = -70e-6 + A0 * np.cos(2 * np.pi * F9 * t) + 1e-9 * np.sin(2 * np.pi * 3.0 * t)
    h = forced_line.line_history(t, y, np.full_like(t, OMEGA), t0=0.5, t1=3.5)
    np.testing.assert_allclose(h.amplitude, A0, rtol=1e-2)
    text = forced_line.report(h)[-2]
    assert "no exponential growth or decay fits (R²" in text and "no linear trend fits (R²" in text
    assert "σ =" not in text


def test_too_few_windows_is_an_input_error():
    t, y, omega = record(end=1.0)
    with pytest.raises(InputError, match="at least 3 are needed"):
        forced_line.line_history(t, y, omega, t0=0.2, t1=0.6)
    with pytest.raises(InputError, match="order = 0"):
        forced_line.line_history(t, y, omega, order=0)


def test_line_command_prints_the_windows_and_writes_json(tmp_path, capsys):
    t, y, omega = record()
    run = tmp_path / "run"
    run.mkdir()
    io.write_time_series(run / "timeseries.h5", {"t": t, "y": y, "omega": omega}, config.load_case("default"))
    out = tmp_path / "line.json"
    assert cli.main(["line", str(run), "--from", "1", "--to", "5.5", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.count("9 f_r = ") == 10 and "9 f_r line over 10 windows: σ = +0.2000" in text
    data = json.loads(out.read_text())
    assert data["order"] == 9 and len(data["amplitude_m"]) == 10
    assert data["growth"]["sigma"] == pytest.approx(SIGMA, rel=1e-3)
    assert cli.main(["line", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "timeseries.h5 not found" in err


def free_record(end=0.6, dt=2e-5):
    """y = offset + a damped free vibration (σ = -1.7 1/s, f_n, 4 µm at t = 0.15 s) + a steady 1.2 µm 9 f_r line."""
    t = np.arange(0.0, end, dt)
    tau = t - 0.15
    y = (-66e-6 + 4e-6 * np.exp(-1.7 * tau) * np.cos(2 * np.pi * FN * tau + 0.3)
         + 1.2e-6 * np.cos(2 * np.pi * F9 * t + 1.1))
    return t, y, np.full_like(t, OMEGA)


def test_free_vibration_and_steady_line_are_told_apart_after_a_reference_is_subtracted(tmp_path, capsys):
    """The line 3.5 Hz from the free vibration, 0.45 s of record: σ, f_n and the line's amplitude as built; a
    reference run's own 0.5 µm line (and offset) subtracted with --subtract, left in without it."""
    t, y, omega = free_record()
    own = 2e-6 + 0.5e-6 * np.cos(2 * np.pi * F9 * t + 2.0)
    case = config.load_case("default")
    for name, rec in (("run", y + own), ("reference", own)):
        (tmp_path / name).mkdir()
        io.write_time_series(tmp_path / name / "timeseries.h5", {"t": t, "y": rec, "omega": omega}, case)
    fit = forced_line.free_and_line(t, y, omega, t0=0.15)
    assert fit.sigma == pytest.approx(-1.7, rel=1e-3) and fit.f == pytest.approx(FN, rel=1e-6)
    assert fit.forced_amplitude == pytest.approx(1.2e-6, rel=1e-3)
    assert fit.free_amplitude == pytest.approx(4e-6, rel=1e-3)
    out = tmp_path / "free.json"
    assert cli.main(["line", str(tmp_path / "run"), "--free", "--from", "0.15",
                     "--subtract", str(tmp_path / "reference"), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "free vibration σ = -1.700 1/s at f = 205.80 Hz" in text and "steady 9 f_r line 1.2000 µm" in text
    assert json.loads(out.read_text())["forced_amplitude"] == pytest.approx(1.2e-6, rel=1e-3)
    without = forced_line.free_and_line(t, y + own, omega, t0=0.15)
    assert abs(without.forced_amplitude - 1.2e-6) > 0.2e-6     # the reference's line is in it


def test_free_fit_that_does_not_fit_says_so_and_bad_flags_are_one_line_errors(tmp_path, capsys):
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 0.6, 2e-5)
    fit = forced_line.free_and_line(t, rng.normal(0.0, 1e-6, t.size), np.full_like(t, OMEGA), t0=0.15)
    text = forced_line.report_free(fit, 9)[0]
    assert "does not fit (R²" in text and "σ =" not in text
    with pytest.raises(InputError, match="at least 100 are needed"):
        forced_line.free_and_line(t, t, np.full_like(t, OMEGA), t0=0.5999)
    (tmp_path / "run").mkdir()
    io.write_time_series(tmp_path / "run" / "timeseries.h5", {"t": t, "y": t, "omega": np.full_like(t, OMEGA)},
                         config.load_case("default"))
    for args, fragment in ((["--subtract", str(tmp_path)], "--subtract: allowed only with --free"),
                           (["--free", "--subtract", str(tmp_path / "none")], "--subtract: ")):
        assert cli.main(["line", str(tmp_path / "run"), *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, err
