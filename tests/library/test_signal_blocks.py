"""Clock, Ramp, Pulse, SquareWave, Table and Noise against independent computations: closed
forms, scipy.signal's square wave, scipy.interpolate, and statistics of a fixed-seed run."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal as scipy_signal
from scipy.interpolate import interp1d

from blocks.core import DiagramBuilder, DiagramError, Simulator
from blocks.io import diagram_from_text, load_diagram
from blocks.library import Clock, Noise, Pulse, Ramp, SquareWave, Table

T = 0.01


def ticks(n, T=T):
    return np.arange(n) * T


def test_clock_gives_the_time(run_alone):
    y = run_alone(Clock(), n=50)["y"][:, 0, 0]
    np.testing.assert_array_equal(y, [k * T for k in range(50)])


def test_ramp_starts_at_its_start_time(run_alone):
    y = run_alone(Ramp(slope=[2.0, -1.0], start=0.105, offset=[1.0, 0.0]), n=30)["y"][:, 0]
    expected = [[offset + (slope * (t - 0.105) if t >= 0.105 else 0.0)
                 for slope, offset in ((2.0, 1.0), (-1.0, 0.0))] for t in ticks(30)]
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("period, duty, delay", [(0.1, 0.5, 0.0), (0.08, 0.25, 0.03), (0.05, 0.6, 0.2)])
def test_pulse_against_scipy_square(run_alone, period, duty, delay):
    n = 120
    y = run_alone(Pulse(period=period, duty=duty, delay=delay, high=2.0, low=-0.5), n=n)["y"][:, 0, 0]
    # each tick's level is the wave's a quarter sample later: no edge falls in between, so the
    # reference never sits on an edge, where round-off would pick the side
    t = ticks(n) + T / 4
    wave = scipy_signal.square(2 * np.pi * (t - delay) / period, duty=duty)
    np.testing.assert_array_equal(y, np.where((t >= delay) & (wave > 0), 2.0, -0.5))


def test_square_wave_levels_and_period(run_alone):
    y = run_alone(SquareWave(period=0.2, amplitude=[1.0, 3.0], offset=0.5), n=80)["y"][:, 0]
    wave = scipy_signal.square(2 * np.pi * (ticks(80) + T / 4) / 0.2)
    np.testing.assert_array_equal(y, 0.5 + np.outer(wave, [1.0, 3.0]))


def test_pulse_times_must_be_whole_samples(run_alone):
    with pytest.raises(DiagramError, match="parameter 'period'.*whole number of the block's samples"):
        run_alone(Pulse(period=0.015), n=2)


TIMES = [0.0, 0.05, 0.12, 0.2]
VALUES = [[0.0, 1.0], [2.0, -1.0], [1.0, 0.5], [-3.0, 4.0]]


@pytest.mark.parametrize("interpolation, kind", [("zoh", "previous"), ("linear", "linear")])
def test_table_against_scipy(run_alone, interpolation, kind):
    n = 30  # beyond the last time: the last value held
    y = run_alone(Table(time=TIMES, values=VALUES, interpolation=interpolation), n=n)["y"][:, 0]
    reference = interp1d(TIMES, VALUES, kind=kind, axis=0, bounds_error=False,
                         fill_value=(VALUES[0], VALUES[-1]))
    # zoh: a tick on a sample time takes that sample (a quarter sample later is the same sample)
    t = ticks(n) + (T / 4 if interpolation == "zoh" else 0.0)
    np.testing.assert_allclose(y, reference(t), rtol=1e-14, atol=1e-14)


def test_table_per_row_series_and_every(run_alone):
    rows = [[0.0, 1.0, 2.0, 3.0], [5.0, 4.0, 3.0, 2.0]]
    y = run_alone(Table(time=TIMES, values={"per_row": rows}, every=2), n=30, batch=2)["y"][:, :, 0]
    for r, series in enumerate(rows):
        held = interp1d(TIMES, series, kind="previous", bounds_error=False,
                        fill_value=(series[0], series[-1]))
        # every 2: samples at even ticks, held over the odd ones
        np.testing.assert_array_equal(y[:, r], held(2 * T * (np.arange(30) // 2) + T / 4))


def test_table_from_a_csv_file_relative_to_the_diagram(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "series.csv").write_text(
        "time,a,b\n" + "\n".join(f"{t},{a},{b}" for t, (a, b) in zip(TIMES, VALUES)) + "\n")
    diagram = tmp_path / "d.yaml"
    diagram.write_text("T: 0.01\nduration: 0.3\nblocks:\n"
                       "  tab: {type: Table, params: {file: data/series.csv, interpolation: linear}}\n")
    monkeypatch.chdir("/")  # the file is found next to the diagram, not in the working folder
    d = load_diagram(str(diagram))
    assert d.blocks["tab"].depends_on_files() == {"file": tmp_path / "data" / "series.csv"}
    key = d.key_material()
    (tmp_path / "data" / "series.csv").write_text("0,1,2\n")
    assert load_diagram(str(diagram)).key_material() != key  # the run cache sees the file's bytes
    (tmp_path / "data" / "series.csv").write_text(
        "time,a,b\n" + "\n".join(f"{t},{a},{b}" for t, (a, b) in zip(TIMES, VALUES)) + "\n")
    assert load_diagram(str(diagram)).key_material() == key
    y = Simulator(d).run()["tab.y"][:, 0]
    np.testing.assert_allclose(y, interp1d(TIMES, VALUES, axis=0, bounds_error=False,
                                           fill_value=(VALUES[0], VALUES[-1]))(ticks(30)),
                               rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("content, message", [
    ("0,1\n0.1,x\n", r"series.csv:2: not a row of numbers"),
    ("0,1\n0.1,2,3\n", r"series.csv:2: 3 columns, the file's first line has 2"),
    ("0,1\n0,2\n", "strictly increasing"),
    (None, "cannot read"),
])
def test_table_file_errors_name_the_block_parameter_and_line(tmp_path, content, message):
    if content is not None:
        (tmp_path / "series.csv").write_text(content)
    diagram = tmp_path / "d.yaml"
    diagram.write_text("T: 0.01\nblocks:\n  tab: {type: Table, params: {file: series.csv}}\n")
    with pytest.raises(DiagramError, match=f"block 'tab'.*parameter 'file'.*{message}") as err:
        load_diagram(str(diagram))
    assert "d.yaml:3" in str(err.value)


def test_table_needs_a_series(run_alone):
    with pytest.raises(DiagramError, match="parameter 'values'.*is needed"):
        run_alone(Table(time=[0.0, 1.0]), n=2)
    with pytest.raises(DiagramError, match="parameter 'values'.*2 samples for 3 times"):
        run_alone(Table(time=[0.0, 1.0, 2.0], values=[1.0, 2.0]), n=2)


def test_noise_statistics_with_sigma(run_alone):
    """Fixed seed, 20000 samples of σ = 0.5: mean, σ and the lag-1 correlation of white
    noise, each within 4 standard errors (deterministic: the seed fixes every draw)."""
    n, sigma = 20000, 0.5
    y = run_alone(Noise(sigma=sigma, mean=[0.0, 2.0]), n=n, seed=7)["y"][:, 0]
    assert np.all(np.abs(y.mean(axis=0) - [0.0, 2.0]) < 4 * sigma / np.sqrt(n))
    assert np.all(np.abs(y.std(axis=0) / sigma - 1) < 4 / np.sqrt(2 * n))
    centred = y - y.mean(axis=0)
    lag1 = (centred[1:] * centred[:-1]).mean(axis=0) / centred.var(axis=0)
    assert np.all(np.abs(lag1) < 4 / np.sqrt(n))
    assert abs(np.corrcoef(y[:, 0], y[:, 1])[0, 1]) < 4 / np.sqrt(n)  # elements independent


def test_noise_with_a_psd_has_that_psd(run_alone):
    """σ = √(psd/dt); Welch's two-sided estimate of the PSD is flat at psd, within 5 %."""
    n, psd, dt = 40000, 2e-3, 0.005
    y = run_alone(Noise(psd=psd), n=n, T=dt, seed=3)["y"][:, 0, 0]
    assert abs(y.std() / np.sqrt(psd / dt) - 1) < 4 / np.sqrt(2 * n)
    _, estimate = scipy_signal.welch(y, fs=1 / dt, nperseg=256, return_onesided=False)
    assert abs(estimate.mean() / psd - 1) < 0.05


def test_a_noise_row_of_a_batch_is_its_lone_run(run_alone):
    block = dict(sigma={"per_row": [1.0, 0.5, 2.0]})
    batch = run_alone(Noise(**block), n=50, batch=3, seed=[4, 5, 6])["y"]
    alone = run_alone(Noise(sigma=0.5), n=50, seed=5)["y"]
    np.testing.assert_array_equal(batch[:, 1], alone[:, 0])
    assert not np.allclose(batch[:, 0], batch[:, 2] / 2.0)  # rows draw from their own streams


def test_noise_from_yaml_is_seeded_by_the_diagram():
    text = "T: 0.01\nduration: 0.5\nseed: 11\nblocks:\n  n: {type: Noise, params: {sigma: 0.2}}\n"
    a = Simulator(diagram_from_text(text)).run()["n.y"]
    b = Simulator(diagram_from_text(text)).run()["n.y"]
    c = Simulator(diagram_from_text(text, ["seed=12"])).run()["n.y"]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    with pytest.raises(DiagramError, match="parameter 'psd'.*sigma or psd, not both"):
        diagram_from_text("T: 0.01\nblocks:\n  n: {type: Noise, params: {sigma: 1, psd: 1}}\n")


def test_a_table_too_long_to_tabulate_samples_each_tick_with_the_same_values(run_alone, monkeypatch):
    from blocks.library import signals

    tabulated = run_alone(Table(time=TIMES, values=VALUES, interpolation="linear"), n=30)["y"]
    monkeypatch.setattr(signals, "_MAX_TABULATED", 1)
    b = DiagramBuilder(T)
    b.add("tab", Table(time=TIMES, values=VALUES, interpolation="linear"))
    sim = Simulator(b.build())
    assert sim.diagram.blocks["tab"].tick_ops(sim.contexts["tab"]) == (None, None)
    np.testing.assert_array_equal(sim.run(steps=30)["tab.y"], tabulated)
