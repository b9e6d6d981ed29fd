from __future__ import annotations

from pathlib import Path

import pytest

FIXTURES = Path(__file__).resolve().parent / "fixtures"
TRUCK = FIXTURES / "i80_0400-0415_veh36_raw.csv"
DERIVED = FIXTURES / "i80_0400-0415_first60s_derived_compact.csv"


@pytest.fixture(scope="session")
def truck_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from ngsim_import.dataset import convert

    out = tmp_path_factory.mktemp("truck") / "ds"
    convert(TRUCK, out)
    return out


@pytest.fixture(scope="session")
def derived_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from ngsim_import.dataset import convert

    out = tmp_path_factory.mktemp("derived") / "ds"
    convert(DERIVED, out)
    return out
