"""Shared helpers: the repository, the `apsis` binary, and a CLI runner.

The tests compare the Python package with the command line: the same problem run
both ways must give the same JSON document (`--format json`). The binary is
`$APSIS_BIN`, or `target/release/apsis` of this repository (`.ci/run` builds it with
`cargo test --release` before pytest runs).
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", help="run the tests marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow (minutes): run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def apsis_bin():
    path = Path(os.environ.get("APSIS_BIN", REPO / "target" / "release" / "apsis"))
    if not path.is_file():
        pytest.fail(f"no apsis binary at {path}: build it (cargo build --release) or set APSIS_BIN")
    return path


class Cli:
    def __init__(self, binary):
        self.binary = binary

    def run(self, *args, expect=(0,)):
        """Run `apsis ARGS --format json --quiet`; return (exit code, JSON or None, stderr)."""
        p = subprocess.run(
            [str(self.binary), *map(str, args), "--format", "json", "--quiet"],
            capture_output=True,
            text=True,
            cwd=REPO,
        )
        assert p.returncode in expect, f"exit {p.returncode}: {p.stderr}"
        doc = json.loads(p.stdout) if p.stdout.strip() else None
        return p.returncode, doc, p.stderr


@pytest.fixture(scope="session")
def cli(apsis_bin):
    return Cli(apsis_bin)


def differences(a, b, at=""):
    """Key paths where two JSON documents differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{at}.{k}" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            out += differences(a[k], b[k], f"{at}.{k}")
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{at}[{i}]")]
    return [] if a == b else [at]


def same_document(py_doc, cli_doc, py_out, cli_out, wall_times=()):
    """The Python dict (arrays removed) equals the CLI's JSON, once the output folder
    each run was given is spelt the same (file lists name it). `wall_times` lists the
    keys that hold a run's wall-clock times (they differ between any two runs)."""
    text = json.dumps(py_doc, sort_keys=True).replace(str(py_out), "OUT")
    other = json.dumps(cli_doc, sort_keys=True).replace(str(cli_out), "OUT")
    diff = differences(json.loads(text), json.loads(other))
    diff = [d for d in diff if not any(d.startswith(w) for w in wall_times)]
    assert not diff, f"Python and CLI documents differ at {diff[:20]}"
    return True
