"""Cleaning: duplicates, gaps, jumps, Savitzky-Golay smoothing and re-derived speed/accel."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import savgol_filter

from ngsim_import.clean import CleanParams, clean_arrays, savgol_tracks
from ngsim_import.dataset import load_window
from ngsim_import.frame import local_to_sumo
from ngsim_import.reader import read_ngsim

from .conftest import TRUCK

# Stated tolerance: the smoothed truck positions stay within 0.40 m (max) and 0.05 m (RMS)
# of the recorded ones, longitudinally and laterally.
POS_TOL_MAX = 0.40
POS_TOL_RMS = 0.05


def _raw_cols() -> dict[str, np.ndarray]:
    tab = read_ngsim(TRUCK)
    cols = {n: tab.column(n).to_numpy(zero_copy_only=False) for n in tab.schema.names}
    cols["x_raw"], cols["y_raw"] = local_to_sumo(cols["local_x"], cols["local_y"])
    return cols


def _take(cols: dict[str, np.ndarray], idx: np.ndarray) -> dict[str, np.ndarray]:
    return {k: v[idx] for k, v in cols.items()}


def test_savgol_tracks_equals_scipy_per_track() -> None:
    rng = np.random.default_rng(3)
    lengths = np.array([40, 15, 7, 100, 31, 5])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    v = rng.normal(size=lengths.sum()).cumsum()
    for d in (0, 1, 2):
        got = savgol_tracks(v, starts, lengths, 15, 2, d, 0.1)
        ref = np.concatenate(
            [
                savgol_filter(
                    v[s : s + n],
                    min(15, n if n % 2 else n - 1),
                    2,
                    deriv=d,
                    delta=0.1,
                    mode="interp",
                )
                for s, n in zip(starts, lengths, strict=True)
            ]
        )
        np.testing.assert_allclose(got, ref, atol=1e-10)


def test_quadratic_motion_exact() -> None:
    # x = 5 + 3 t + 0.5 * 1.2 t^2: a quadratic fit is exact; speed and acceleration too.
    t = np.arange(0, 8, 0.1)
    x = 5 + 3 * t + 0.6 * t**2
    n = t.size
    cols = {
        "period": np.full(n, "0400-0415", dtype=object),
        "vehicle_id": np.ones(n, np.int64),
        "frame": np.arange(n),
        "t": 1e9 + t,
        "x_raw": x,
        "y_raw": np.full(n, 5.0),
    }
    out, rep = clean_arrays(cols)
    np.testing.assert_allclose(out["x"], x, atol=1e-9)
    np.testing.assert_allclose(out["vx"], 3 + 1.2 * t, atol=1e-8)
    np.testing.assert_allclose(out["ax"], 1.2, atol=1e-7)
    np.testing.assert_allclose(out["vy"], 0.0, atol=1e-9)
    assert rep.rows_out == n and rep.tracks == 1


def test_duplicates_gaps_spikes_jumps() -> None:
    cols = _raw_cols()
    n = cols["t"].size
    idx = np.concatenate([np.arange(n), [10, 11, 12]])  # three duplicate rows
    idx = np.delete(idx, np.arange(400, 430))  # a 3.1 s gap
    c = _take(cols, idx)
    c["x_raw"] = c["x_raw"].copy()
    c["x_raw"][200] += 30.0  # a spike: 300 m/s there and back
    c["x_raw"][600:] += 40.0  # a lasting jump: 400 m/s once
    out, rep = clean_arrays(c)
    assert rep.duplicates == 3
    assert rep.gaps == 1
    (g,) = rep.gap_examples
    assert g[0] == "0400-0415" and g[1] == 36
    assert g[3] - g[2] == pytest.approx(3.1, abs=1e-6)
    assert rep.spikes == 1 and rep.jumps == 1
    assert rep.tracks == 3  # split at the gap and at the jump
    assert rep.rows_out == n - 30
    assert np.all(np.diff(out["t"][out["track"] == out["track"][0]]) > 0)
    assert sorted(set(out["track"].tolist())) == [0, 1, 2]


def test_smoother_reduces_acceleration_noise_keeps_positions(truck_dataset) -> None:
    d = load_window(truck_dataset).to_pandas()
    dt = 0.1
    a_fd = np.diff(d.x_raw.to_numpy(), 2) / dt**2  # acceleration from the raw positions
    jerk = lambda a: float(np.sqrt(np.mean((np.diff(a) / dt) ** 2)))  # noqa: E731
    j_fd, j_raw, j_sg = jerk(a_fd), jerk(d.a_raw.to_numpy()), jerk(d.ax.to_numpy())
    # Measured: 68 m/s^3 (finite differences), 6.8 (NGSIM v_Acc), 0.62 (Savitzky-Golay).
    assert j_sg < j_raw / 5 and j_sg < j_fd / 50
    rms_fd = float(np.sqrt(np.mean(a_fd**2)))
    assert float(np.sqrt(np.mean(d.ax**2))) < rms_fd / 4
    for c in ("x", "y"):
        err = (d[c] - d[f"{c}_raw"]).to_numpy()
        assert np.abs(err).max() <= POS_TOL_MAX
        assert float(np.sqrt(np.mean(err**2))) <= POS_TOL_RMS
    # Re-derived speed agrees with the recorded v_Vel on average but is not it.
    assert abs(float(d.vx.mean() - d.v_raw.mean())) < 0.05
    assert not np.allclose(d.vx, d.v_raw)


def test_params_validated() -> None:
    with pytest.raises(ValueError, match="window_s"):
        CleanParams(window_s=0)
    with pytest.raises(ValueError, match="gap_factor"):
        CleanParams(gap_factor=1.0)
