"""Bad input raises a Python exception naming the key, never crashes the interpreter;
the message is the command line's."""

import signal
import threading
import tomllib

import pytest

import apsis


def table2(repo):
    with open(repo / "problems/fermi-2022-table2.toml", "rb") as f:
        return tomllib.load(f)


def test_dict_is_the_file(repo):
    # The same schema: the file read as a dict loads to the same problem name.
    d = table2(repo)
    p = apsis.load(d, path=repo / "problems/table2-as-dict.toml")
    assert p.name == d["name"]


def test_wrong_type_names_the_key(repo):
    d = table2(repo)
    d["spacecraft"]["total_mass_kg"] = "heavy"
    with pytest.raises(apsis.InputError, match="spacecraft.total_mass_kg") as e:
        apsis.load(d)
    assert e.value.key == "spacecraft.total_mass_kg"
    assert e.value.exit_code == 2


def test_unknown_key_names_it(repo):
    d = table2(repo)
    d["spacecraft"]["drag_aera_m2"] = 14.18
    with pytest.raises(apsis.InputError, match="drag_aera_m2") as e:
        apsis.load(d)
    assert e.value.key == "drag_aera_m2"


def test_out_of_range_names_key_and_value(repo):
    d = table2(repo)
    d["spacecraft"]["cd"] = -2.1
    with pytest.raises(apsis.InputError, match="cd") as e:
        apsis.load(d)
    assert e.value.exit_code == 2 and e.value.value is not None


def test_same_message_as_cli(repo, cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((repo / "problems/fermi-2022-table2.toml").read_text().replace("cd = 2.1", "cd = -2.1", 1))
    code, _, err = cli.run("evaluate", bad, "-o", tmp_path / "out", expect=(2,))
    with pytest.raises(apsis.InputError) as e:
        apsis.evaluate(bad)
    assert str(e.value) in err


def test_wrong_python_types_raise(repo):
    with pytest.raises(TypeError):
        apsis.load(42)
    with pytest.raises(TypeError, match="spacecraft"):
        apsis.load({"spacecraft": {"cd": object()}})
    with pytest.raises(TypeError):
        apsis.load({1: 2})
    with pytest.raises(TypeError):
        apsis.montecarlo(repo / "problems/fermi-2022-appendix-a-mc.toml", trials="ten")
    with pytest.raises(apsis.InputError, match="K/N"):
        apsis.montecarlo(repo / "problems/fermi-2022-appendix-a-mc.toml", shard="5/4")
    with pytest.raises(apsis.InputError):
        apsis.propagate(repo / "problems/no-such-file.toml")
    with pytest.raises(apsis.InputError, match="propagate"):
        apsis.propagate(repo / "problems/fermi-2022-table2.toml")  # no [propagate] table


def test_progress_callback_error_stops_the_study(repo):
    def fail(report):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        apsis.montecarlo(repo / "problems/fermi-2022-appendix-a-mc.toml", trials=400, progress=fail)


def test_ctrl_c_interrupts_and_the_next_call_works(repo):
    # Python's own Ctrl-C handler, as an interactive session has it. A process started in
    # the background by a non-interactive shell inherits SIGINT ignored, and Python then
    # installs no handler: the signal below would be dropped by the kernel and the study
    # would run to its end (every earlier "lost signal" of this test was that).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    reports = []

    def first_report_then_sigint(report):
        reports.append(report)
        if len(reports) == 1:
            # As Ctrl-C does: one SIGINT to this process, handled by Python's handler.
            # Joined, so that the signal is pending before the call goes on.
            t = threading.Thread(target=signal.raise_signal, args=(signal.SIGINT,))
            t.start()
            t.join()

    try:
        with pytest.raises(KeyboardInterrupt):
            apsis.montecarlo(repo / "problems/fermi-2022-appendix-a-mc.toml", trials=1200, progress=first_report_then_sigint)
        # Stopped at a trial report: far from all 1200 trials reported.
        assert max(r["done"] for r in reports) < 1200
        # The library is free again (its lock released, its observer cleared).
        r = apsis.montecarlo(repo / "problems/fermi-2022-appendix-a-mc.toml", trials=4)
        assert len(r["trial_table"]["trial"]) == 4
    finally:
        signal.signal(signal.SIGINT, previous)
