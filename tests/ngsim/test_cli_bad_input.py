"""Bad input to ``erpf-sumo ngsim`` and ``erpf-sumo replay`` through the real CLI: exit 2 with
one line saying what was wrong, no traceback, and nothing of the user's lost or left behind."""

from __future__ import annotations

import json
import os
import shutil
import warnings
from pathlib import Path

import pandas as pd
import pytest

from erpf_sumo.cli import main
from ngsim_import.dataset import META_NAME

from .conftest import TRUCK


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str], *words: str) -> str:
    code, out, err = _run(argv, capsys)
    assert code == 2, (out, err)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, err
    return err


def _tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def _convert(out: str | Path, *extra: str) -> list[str]:
    return ["ngsim", "convert", str(TRUCK), "--out", str(out), *extra]


# ------------------------------------------------------------------ convert --out, --overwrite
def test_overwrite_never_replaces_a_folder_that_is_not_a_dataset(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    user = tmp_path / "thesis"
    user.mkdir()
    (user / "thesis.tex").write_text("\\chapter{NGSIM}\n")
    before = _tree(tmp_path)
    _refused(_convert(user, "--overwrite"), capsys, "is a folder that is not an NGSIM dataset",
             "never replaced")
    assert _tree(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]  # no hidden leftovers


def test_overwrite_keeps_a_dataset_folder_holding_a_users_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ds = tmp_path / "ds"
    assert main(_convert(ds)) == 0
    (ds / "notes.txt").write_text("my notes\n")
    before = _tree(tmp_path)
    _refused(_convert(ds, "--overwrite"), capsys, "not an NGSIM dataset")
    assert _tree(tmp_path) == before


def test_overwrite_replaces_a_dataset_and_leaves_nothing_hidden(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ds = tmp_path / "ds"
    assert main(_convert(ds)) == 0
    (ds / META_NAME).write_text("{damaged")  # a damaged dataset may be replaced too
    code, out, _ = _run(_convert(ds, "--overwrite"), capsys)
    assert code == 0 and "wrote" in out
    assert '"periods"' in (ds / META_NAME).read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]
    _refused(_convert(ds), capsys, "already exists; remove it or pass --overwrite")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(_convert(empty)) == 0 and (empty / META_NAME).is_file()


@pytest.mark.parametrize("overwrite", [False, True])
def test_out_at_an_existing_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], overwrite: bool
) -> None:
    f = tmp_path / "results.txt"
    f.write_text("keep me\n")
    _refused(_convert(f, *(["--overwrite"] if overwrite else [])), capsys,
             "is an existing file, not a folder")
    assert f.read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.txt"]


@pytest.mark.parametrize("out", [".", "inner/..", "inner/../.."])
def test_out_at_the_current_folder_or_above_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, out: str
) -> None:
    work = tmp_path / "work"
    (work / "inner").mkdir(parents=True)
    (work / "paper.tex").write_text("x\n")
    monkeypatch.chdir(work)
    before = _tree(tmp_path)
    _refused(_convert(out, "--overwrite"), capsys, f"--out {out!r} is the current folder"
             if out != "inner/../.." else "is above it")
    assert _tree(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["work"]


def test_out_holding_the_source_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ds = tmp_path / "ds"
    assert main(_convert(ds)) == 0
    src = ds / "period=0400-0415" / "truck.csv"
    shutil.copy(TRUCK, src)
    before = _tree(ds)
    _refused(["ngsim", "convert", str(src), "--out", str(ds), "--overwrite"], capsys,
             "holds the source file")
    assert _tree(ds) == before


def test_out_in_a_folder_that_cannot_be_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m: False if Path(p) == locked else real(p, m))
    _refused(_convert(locked / "ds"), capsys, "is not writable; choose a folder")
    assert list(locked.iterdir()) == []


# ------------------------------------------------------------------ convert: the data
def _with(tmp_path: Path, name: str, **changes: object) -> Path:
    df = pd.read_csv(TRUCK)
    for col, val in changes.items():
        df[col] = val
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def test_a_file_whose_positions_are_all_nan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = _with(tmp_path, "nanpos.csv", Local_X=float("nan"), Local_Y=float("nan"))
    _refused(["ngsim", "convert", str(src), "--out", str(tmp_path / "ds")], capsys,
             "nanpos.csv: no rows left after cleaning (1005 read: 0 duplicates, 1005 with a "
             "missing or non-finite time or position")
    _refused(["replay", str(src), "--out", str(tmp_path / "rp")], capsys, "1005 with a missing")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nanpos.csv"]


def test_rows_dropped_for_missing_values_are_counted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines = TRUCK.read_text().splitlines()
    head = lines[0].split(",")
    for row, col, val in ((10, "Global_Time", "nan"), (20, "Local_X", "inf"),
                          (30, "Local_Y", "")):
        f = lines[row + 1].split(",")
        f[head.index(col)] = val
        lines[row + 1] = ",".join(f)
    src = tmp_path / "holes.csv"
    src.write_text("\n".join(lines) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a NaN time gives no numpy warning
        code, out, err = _run(["ngsim", "convert", str(src), "--out", str(tmp_path / "ds")],
                              capsys)
    assert code == 0, err
    first = out.splitlines()[0]
    assert "1005 rows read, 1002 kept; dropped 0 duplicates, 3 with a missing or non-finite " \
        "time or position, 0 in too-short tracks" in first, first


def test_location_on_a_file_without_a_location_column(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _refused(_convert(tmp_path / "ds", "--location", "us-101"), capsys,
             "--location 'us-101', but the file has no Location column")
    assert list(tmp_path.iterdir()) == []
    assert main(_convert(tmp_path / "ds", "--location", "I-80")) == 0


def test_impossible_vehicle_values_name_the_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    df = pd.read_csv(TRUCK)
    df.loc[40, "v_Length"] = -14.0
    src = tmp_path / "neglen.csv"
    df.to_csv(src, index=False)
    _refused(["ngsim", "convert", str(src), "--out", str(tmp_path / "ds")], capsys,
             "neglen.csv: line 42, column v_Length: value '-14' is not a length > 0 ft; fix "
             "or remove that row")
    _refused(["replay", str(src), "--out", str(tmp_path / "rp")], capsys,
             "line 42, column v_Length")
    df = pd.read_csv(TRUCK)
    df.loc[7, "Lane_ID"] = 99
    df.to_csv(src, index=False)
    _refused(["ngsim", "convert", str(src), "--out", str(tmp_path / "ds")], capsys,
             "line 9, column Lane_ID: value '99' is not an I-80 lane (1 to 6 mainline, "
             "7 on-ramp)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["neglen.csv"]


def test_source_that_is_a_folder_or_binary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "downloads"
    folder.mkdir()
    _refused(["ngsim", "convert", str(folder), "--out", str(tmp_path / "ds")], capsys,
             f"{folder}: is a folder, not a CSV file")
    binary = tmp_path / "trajectories.csv"
    binary.write_bytes(b"PK\x03\x04\x14\x00\x00\x00\x08\x00" + bytes(range(11, 256)) * 50)
    err = _refused(["ngsim", "convert", str(binary), "--out", str(tmp_path / "ds")], capsys,
                   "line 1 is not text (it starts 'PK\\x03\\x04\\x14\\x00")
    assert err.rstrip("\n").isprintable(), err
    assert len(err) < len(str(binary)) + 250, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["downloads", "trajectories.csv"]


def test_convert_period_not_in_the_file_lists_its_periods(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _refused(_convert(tmp_path / "ds", "--period", "bogus"), capsys,
             "no rows for location 'i-80', period 'bogus'; the file's rows of location "
             "'i-80' are of period(s) 0400-0415: pick one with --period")
    later = pd.read_csv(TRUCK).assign(Global_Time=lambda d: d["Global_Time"] + 3_600_000)
    two = tmp_path / "two.csv"
    pd.concat([pd.read_csv(TRUCK), later.assign(Vehicle_ID=37)]).to_csv(two, index=False)
    _refused(["ngsim", "convert", str(two), "--out", str(tmp_path / "ds"), "--period",
              "0415-0430"], capsys, "are of period(s) 0400-0415, 0500-0515: pick one")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["two.csv"]


@pytest.mark.parametrize("mb", ["nan", "inf", "0", "-4", "1e12"])
def test_block_mb_out_of_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], mb: str
) -> None:
    _refused(_convert(tmp_path / "ds", "--block-mb", mb), capsys,
             "give a block size from 0.0625 to 1024 MiB")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ segments
@pytest.mark.parametrize(
    ("flag", "value", "says"),
    [
        ("--radius", "0", "--radius 0.0: must be a finite number > 0"),
        ("--min-dv", "-1", "--min-dv -1.0: must be a finite number >= 0"),
        ("--min-dv", "nan", "--min-dv nan: must be a finite number >= 0"),
        ("--min-duration", "inf", "--min-duration inf: must be a finite number > 0"),
        ("--top", "0", "--top 0: must be at least 1"),
    ],
)
def test_segments_parameters(
    truck_dataset: Path, capsys: pytest.CaptureFixture[str], flag: str, value: str, says: str
) -> None:
    _refused(["ngsim", "segments", str(truck_dataset), flag, value], capsys, says)


def test_segments_csv_that_cannot_be_written(
    truck_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _refused(["ngsim", "segments", str(truck_dataset), "--csv", str(tmp_path / "no" / "s.csv")],
             capsys, "does not exist")
    _refused(["ngsim", "segments", str(truck_dataset), "--csv", str(tmp_path)], capsys,
             "is a folder; give a file name")
    assert list(tmp_path.iterdir()) == []
    afile = tmp_path / "afile"
    afile.write_text("keep\n")
    for csv in (afile / "x.csv", afile / "sub" / "x.csv"):
        _refused(["ngsim", "segments", str(truck_dataset), "--csv", str(csv)], capsys,
                 f"--csv {str(csv)!r}: {str(afile)!r} is a file, not a folder")
    assert afile.read_text() == "keep\n"
    afile.unlink()
    code, _, _ = _run(["ngsim", "segments", str(truck_dataset), "--min-dv", "0", "--csv",
                       str(tmp_path / "s.csv")], capsys)
    assert code == 0 and (tmp_path / "s.csv").read_text().startswith("vehicle_id")


# ------------------------------------------------------------------ damaged datasets
def _damaged(truck_dataset: Path, tmp_path: Path, how: str) -> Path:
    ds = tmp_path / f"ds-{how}"
    shutil.copytree(truck_dataset, ds)
    if how == "part":
        part = sorted(ds.rglob("*.parquet"))[1]
        part.write_bytes(part.read_bytes()[:300])
    elif how == "json":
        (ds / META_NAME).write_text('{"periods": ')
    elif how == "no-periods":
        meta = json.loads((ds / META_NAME).read_text())
        (ds / META_NAME).write_text(json.dumps({**meta, "periods": {}}))
    else:
        (ds / META_NAME).write_text("[1, 2]")
    return ds


@pytest.mark.parametrize("how", ["part", "json", "json-list", "no-periods"])
def test_a_damaged_dataset(
    truck_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], how: str
) -> None:
    ds = _damaged(truck_dataset, tmp_path, how)
    before = _tree(ds)
    says = {"part": "a data file of the dataset cannot be read",
            "no-periods": f"{ds}: holds no periods (its _ngsim.json lists none)"}.get(
                how, "damaged dataset summary")
    _refused(["ngsim", "segments", str(ds)], capsys, says, "ngsim convert SRC --out DATASET")
    out = tmp_path / "rp"
    _refused(["replay", str(ds), "--leader", "36", "--out", str(out)], capsys, says)
    assert _tree(ds) == before and not out.exists()


# ------------------------------------------------------------------ replay
def test_replay_out_at_an_existing_file(
    truck_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "results"
    f.write_text("keep me\n")
    _refused(["replay", str(truck_dataset), "--leader", "36", "--out", str(f)], capsys,
             "is an existing file, not a folder")
    assert f.read_text() == "keep me\n"


@pytest.mark.parametrize("seed", ["-1", "2147483648", "1.5"])
def test_replay_seed_out_of_range(
    truck_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], seed: str
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["replay", str(truck_dataset), "--seed", seed, "--out", str(tmp_path / "rp")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "argument --seed" in err and "from 0 to 2147483647" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.sumo
def test_replay_takes_no_progress_and_writes_every_file(
    truck_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rp"
    out.mkdir()
    (out / "mine.txt").write_text("keep\n")
    code, stdout, err = _run(["replay", str(truck_dataset), "--leader", "36", "--window",
                              "50:53", "--no-progress", "--seed", "2147483647", "--out",
                              str(out)], capsys)
    assert code == 0, err
    assert "leader_min_clearance_m" in stdout
    names = sorted(p.name for p in out.iterdir())
    assert names == ["lanes.parquet", "mine.txt", "neighbours.parquet", "replay.json",
                     "replay_trace.parquet", "steps.parquet", "summary.json", "tmp"]
    assert (out / "mine.txt").read_text() == "keep\n"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
