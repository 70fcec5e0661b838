"""``vcnc``: exit codes (a bug in vcnc is exit 4 with its traceback, Ctrl-C 130, usage errors 2),
the registered commands, a light start-up."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import controller.nc
from controller import __version__
from controller.cli.app import COMMANDS, app, main
from controller.cli.console import EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED
from controller.cli.options import LoopLimitOption
from controller.nc.interpreter import LOOP_LIMIT
from controller.cli import console

PROGRAM = "G1 X10 F3000\nM30\n"
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def program(tmp_path):
    path = tmp_path / "p.mpf"
    path.write_text(PROGRAM)
    return path


def _raising(exc):
    def stage(*args, **kwargs):
        raise exc

    return stage


def test_an_exception_of_a_stage_is_an_internal_error_with_its_traceback(program, monkeypatch, capsys):
    monkeypatch.setattr(controller.nc, "read_program", _raising(RuntimeError("boom in the reader")))
    assert main(["check", str(program)]) == EXIT_INTERNAL == 4
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "RuntimeError: boom in the reader" in err
    assert err.rstrip().endswith(f"internal error: this is a bug in vcnc {__version__}; please report it with the "
                                 "command line")


def test_ctrl_c_is_exit_130(program, monkeypatch, capsys):
    monkeypatch.setattr(controller.nc, "read_program", _raising(KeyboardInterrupt()))
    assert main(["check", str(program)]) == EXIT_INTERRUPTED
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["nosuch"], "No such command"),
    (["simulate"], "Missing argument"),
    (["path", "p.mpf", "--step-mm", "0"], "--step-mm"),
])
def test_usage_errors_are_exit_2_without_a_traceback(argv, message, capsys):
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_every_command_module_is_registered():
    names = {c.name for c in app.registered_commands} | {g.name for g in app.registered_groups}
    assert names == {"check", "machine", "path", "simulate", "compare", "testpiece", "compensate", "sweep", "study",
                     "validate", "calibrate"}
    assert len(COMMANDS) == len(names)


def test_the_app_starts_without_the_heavy_stages():
    """``vcnc --help`` imports neither scipy, matplotlib nor the simulation (the commands import what they use)."""
    code = ("import sys, controller.cli.app; "
            "print(sorted(m for m in ('scipy', 'matplotlib', 'controller.simulate', 'controller.study') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert out.stdout.strip() == "[]"


def test_version_prints_the_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"vcnc {__version__}"


HELPS = [["--help"], ["check", "--help"], ["path", "--help"], ["simulate", "--help"], ["compare", "--help"],
         ["testpiece", "--help"], ["compensate", "--help"], ["sweep", "--help"], ["machine", "show", "--help"],
         ["machine", "check", "--help"], ["study", "paper", "--help"]]


@pytest.mark.parametrize("argv", HELPS, ids=" ".join)
def test_help_texts_name_values_by_their_metavar_not_a_python_type(argv, capsys):
    assert main(argv) == 0
    out = capsys.readouterr().out
    for python_type in ("<bool>", "<str>", "<int>", "<float>", "<path>", "<list[", "list[str]", "<float range>"):
        assert python_type not in out
    assert "Usage:" in out and "--help" in out


def test_the_loop_limit_default_in_the_help_is_the_readers():

    assert f"(default {LOOP_LIMIT})" in LoopLimitOption.__metadata__[0].help


def test_the_help_lists_every_exit_code(capsys):

    assert main(["--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    codes = [v for k, v in vars(console).items() if k.startswith("EXIT_")]
    assert sorted(codes) == [0, 1, 2, 3, 4, 130]
    assert out.count("Exit codes:") == 1 and all(f" {c} " in out.split("Exit codes:")[1] + " " for c in codes)
