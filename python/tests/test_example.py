"""The example examples/table2_campaign.py runs, plots, and reproduces Table 2.

Against the paper's Table 2 (copied in the example), with the tolerances of
tests/campaign_table2.rs: fuel of every burn within 3 %, total fuel within 2 %, the
post-burn perigee and apogee altitudes within 0.5 km (the goals of the controlled
burns; for the fixed 10 s and 20 s burns an output, which the table rounds to 0.1 km
and whose own burn-1 delta-V and thrust disagree by 2.3 %).
"""

import importlib.util

import pytest

from conftest import REPO


def load_example():
    spec = importlib.util.spec_from_file_location("table2_campaign", REPO / "examples/table2_campaign.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_reproduces_table2_and_plots(tmp_path):
    pytest.importorskip("matplotlib")
    example = load_example()
    report, path = example.main(tmp_path / "table2.png")
    assert path.stat().st_size > 10_000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    burns = report["burns"]
    assert len(burns) == len(example.TABLE2)
    for b, (kind, _dur, fuel, perigee, apogee) in zip(burns, example.TABLE2):
        assert b["type"] == kind
        assert abs(b["fuel_kg"] - fuel) <= 0.03 * fuel, (b["index"], b["fuel_kg"], fuel)
        assert abs(b["post_perigee_alt_km"] - perigee) <= 0.5, (b["index"], b["post_perigee_alt_km"])
        assert abs(b["post_apogee_alt_km"] - apogee) <= 0.5, (b["index"], b["post_apogee_alt_km"])
    total = sum(row[2] for row in example.TABLE2)
    assert abs(report["total_fuel_kg"] - total) <= 0.02 * total
