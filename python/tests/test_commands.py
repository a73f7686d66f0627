"""One test per command: the Python result is the command line's JSON document.

Each runs the same problem file through `apsis <command> --format json` (a separate
process, the binary's own path from argument parsing to printing) and through the
Python function, and asserts the two documents are equal, number for number (both
print Rust's shortest round-trip floats, so equality is exact). The bulk arrays the
JSON does not hold are checked against the files the command line writes beside it.
"""

import numpy as np
import pytest

import apsis
from conftest import same_document


def test_propagate_matches_cli(repo, cli, tmp_path):
    problem = repo / "problems/fermi-2022-appendix-a.toml"
    _, doc, _ = cli.run("propagate", problem, "-o", tmp_path / "cli")
    py = apsis.propagate(problem, output=tmp_path / "py")
    eph = py.pop("ephemeris")
    assert same_document(py, doc, tmp_path / "py", tmp_path / "cli")
    # The ephemeris arrays against the CLI's CSV (a second writer: text at 1e-6 km,
    # 1e-9 km/s; epochs as ISO strings to the millisecond, parsed here by NumPy).
    rows = np.genfromtxt(tmp_path / "cli/ephemeris.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert eph["epoch"].dtype == np.dtype("datetime64[ns]")
    np.testing.assert_array_equal(eph["epoch"], rows["epoch_utc"].astype("datetime64[ns]"))
    pos = np.column_stack([rows["x_km"], rows["y_km"], rows["z_km"]])
    vel = np.column_stack([rows["vx_kms"], rows["vy_kms"], rows["vz_kms"]])
    np.testing.assert_allclose(eph["position_km"], pos, rtol=0, atol=0.6e-6)
    np.testing.assert_allclose(eph["velocity_kms"], vel, rtol=0, atol=0.6e-9)
    np.testing.assert_allclose(eph["mass_kg"], rows["mass_kg"], rtol=0, atol=0.6e-6)
    # Elapsed TAI seconds: the output step (60 s) apart, no leap second in the arc.
    np.testing.assert_array_equal(np.diff(eph["elapsed_s"]), 60.0)
    # The final sample is the JSON's final state.
    np.testing.assert_array_equal(eph["position_km"][-1], doc["final"]["position_km"])


def test_target_matches_cli(repo, cli, tmp_path):
    problem = repo / "problems/fermi-2022-appendix-a-burn.toml"
    _, doc, _ = cli.run("target", problem, "-o", tmp_path / "cli", expect=(0, 1))
    py = apsis.target(problem, output=tmp_path / "py")
    assert same_document(py, doc, tmp_path / "py", tmp_path / "cli")
    assert py["burn"]["duration_s"] > 0


def test_evaluate_matches_cli(repo, cli, tmp_path):
    problem = repo / "problems/fermi-2022-table2.toml"
    _, doc, _ = cli.run("evaluate", problem, "-o", tmp_path / "cli", expect=(0, 1))
    py = apsis.evaluate(problem, output=tmp_path / "py")
    assert same_document(py, doc, tmp_path / "py", tmp_path / "cli")


def test_eol_matches_cli(repo, cli, tmp_path):
    problem = repo / "problems/fermi-2022-table2.toml"
    _, doc, _ = cli.run("eol", problem, "-o", tmp_path / "cli", expect=(0, 1))
    py = apsis.eol(problem, output=tmp_path / "py")
    assert same_document(py, doc, tmp_path / "py", tmp_path / "cli")


def test_optimize_matches_cli(repo, cli, tmp_path):
    # The cheapest whole `optimize`: a spacecraft 33.5 kg short of fuel, which the
    # feasibility screen refuses before the SCvx loop (exit 1 naming the reserve),
    # with the hand design flown as the baseline. The bundled optimization takes
    # minutes: test_optimize_bundled_matches_cli below, --runslow.
    problem = repo / "tests/fixtures/optimize/short-of-fuel.toml"
    code, doc, _ = cli.run("optimize", problem, "-o", tmp_path / "cli", expect=(1,))
    events = []
    py = apsis.optimize(problem, output=tmp_path / "py", progress=events.append)
    assert same_document(py, doc, tmp_path / "py", tmp_path / "cli")
    assert py["exit_code"] == code == 1
    assert "reserve" in py["statement"]


@pytest.mark.slow
def test_optimize_bundled_matches_cli(repo, cli, tmp_path):
    problem = repo / "problems/fermi-2022-optimized.toml"
    _, doc, _ = cli.run("optimize", problem, "-o", tmp_path / "cli")
    events = []
    py = apsis.optimize(problem, output=tmp_path / "py", progress=events.append)
    assert same_document(py, doc, tmp_path / "py", tmp_path / "cli")
    iterations = [e for e in events if e.get("event") == "iteration"]
    assert iterations and all(e["kind"] == "optimizer" for e in iterations)


def test_montecarlo_matches_cli(repo, cli, tmp_path):
    problem = repo / "problems/fermi-2022-appendix-a-mc.toml"
    _, doc, _ = cli.run("montecarlo", problem, "--trials", 16, "-o", tmp_path / "cli")
    seen = []
    py = apsis.montecarlo(problem, trials=16, output=tmp_path / "py", progress=seen.append)
    trials = py.pop("trial_table")
    assert same_document(py, doc, tmp_path / "py", tmp_path / "cli")
    # The trial columns are the CLI's trials.csv, bit for bit.
    lines = [l for l in (tmp_path / "cli/trials.csv").read_text().splitlines() if not l.startswith("#")]
    header, rows = lines[0].split(","), [l.split(",") for l in lines[1:]]
    assert list(trials) == header and len(rows) == 16
    for j, name in enumerate(header):
        column = [float(r[j]) if r[j] else np.nan for r in rows]
        np.testing.assert_array_equal(trials[name], column, err_msg=name)
    np.testing.assert_array_equal(trials["trial"], np.arange(16))
    # Progress: every trial of the 16-trial batch reported, the last report 16 of 16.
    batch = [p for p in seen if p["kind"] == "trials" and p["total"] == 16]
    assert batch and max(p["done"] for p in batch) == 16


def test_montecarlo_merge_matches_cli_and_refuses_gaps(repo, cli, tmp_path):
    problem = repo / "problems/fermi-2022-appendix-a-mc.toml"
    files = []
    for k in (1, 2, 3):
        r = apsis.montecarlo(problem, trials=9, shard=f"{k}/3", output=tmp_path / f"s{k}")
        assert list(r["trial_table"]["trial"]) == list(range(3 * (k - 1), 3 * k))
        files.append(tmp_path / f"s{k}/trials-shard-{k}-of-3.csv")
    _, doc, _ = cli.run("montecarlo-merge", *files, "--problem", problem, "-o", tmp_path / "cli")
    py = apsis.montecarlo_merge(files, problem=problem, output=tmp_path / "py")
    trials = py.pop("trial_table")
    assert same_document(py, doc, tmp_path / "py", tmp_path / "cli")
    assert (tmp_path / "py/trials.csv").read_bytes() == (tmp_path / "cli/trials.csv").read_bytes()
    np.testing.assert_array_equal(trials["trial"], np.arange(9))
    # A gap is refused naming the missing shard, by both.
    with pytest.raises(apsis.InputError, match="3/3") as e:
        apsis.montecarlo_merge(files[:2], output=tmp_path / "gap")
    assert e.value.key == "shard" and e.value.exit_code == 2
    code, _, err = cli.run("montecarlo-merge", *files[:2], "-o", tmp_path / "gap-cli", expect=(2,))
    assert "3/3" in err
    with pytest.raises(apsis.InputError, match="also given as"):
        apsis.montecarlo_merge([files[0], files[1], files[1], files[2]], output=tmp_path / "dup")
