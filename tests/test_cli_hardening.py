"""The command line under bad input and interruption: one stderr line and exit 2 for every
TrackerError, 130 on Ctrl-C, nothing from the libraries on stderr."""

import subprocess
import sys

import pytest
from problems import SPATIAL_3R

import tracker as tk
from tracker import cli

LINE = ["--path", "line direction=0,1,1"]


def run_cli(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    "argv, words",
    [
        (["reproduce", "--step-degrees", "0"], "--step-degrees"),
        (["reproduce", "--step-degrees", "nan"], "--step-degrees"),
        (["reproduce", "--order", "0"], "--order"),
        (["demo", "--order", "100"], "<= 40"),
        (["ratios", SPATIAL_3R, *LINE, "--q0", "nan", "0", "0"], "--q0"),
        (["ratios", SPATIAL_3R, *LINE, "--offset", "0", "0", "inf"], "--offset"),
        (["track", SPATIAL_3R, *LINE, "--step", "0"], "--step"),
        (["track", SPATIAL_3R, *LINE, "--error-limit", "-1"], "--error-limit"),
        (["track", SPATIAL_3R, *LINE, "--length", "inf"], "--length"),
        (["track", SPATIAL_3R, *LINE, "--out", ""], "empty"),
        (["view", SPATIAL_3R, *LINE, "--run", "/nonexistent.npz"], "no such file"),
        (["view", SPATIAL_3R, *LINE, "--run", SPATIAL_3R], "not a run"),
        (["ratios", "x" * 5000, *LINE], "at most"),
        (["inspect", "y" * 300], "cannot be looked up"),
        (["ratios", SPATIAL_3R, "--path", "nope.json"], "file not found"),
    ],
)
def test_bad_arguments_are_one_line(capsys, argv, words):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("tracker: error: ") and words in err, err


def test_help_and_usage_errors_return_their_status(capsys):
    assert run_cli(capsys, "--help")[0] == 0
    code, _, err = run_cli(capsys, "ratios")
    assert code == 2 and len(err.splitlines()) == 1


def test_multi_line_messages_become_one_line(capsys, monkeypatch):
    def fail(args):
        raise tk.InvalidPathError("first line\nsecond line")

    parser = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: _with_handler(parser(), "demo", fail))
    code, _, err = run_cli(capsys, "demo")
    assert code == 2 and err == "tracker: error: first line second line\n"


def _with_handler(parser, command, handler):
    sub = next(a for a in parser._actions if a.dest == "command")
    sub.choices[command].set_defaults(handler=handler)
    return parser


def test_ctrl_c_is_one_line_and_130(capsys, monkeypatch):
    """Ctrl-C anywhere in a subcommand (also a second one while a partial result is assembled,
    which reaches main as the same KeyboardInterrupt) gives one line and status 130."""

    def interrupted(args):
        try:
            raise KeyboardInterrupt
        finally:  # a second Ctrl-C during the clean-up of the first
            raise KeyboardInterrupt

    parser = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: _with_handler(parser(), "demo", interrupted))
    code, _, err = run_cli(capsys, "demo")
    assert code == 130 and err == "tracker: interrupted\n"
    import signal

    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored for the caller


@pytest.mark.slow
def test_malformed_urdf_prints_only_our_line(tmp_path):
    """urdfdom's "Error: ..." lines and yourdfpy's "Using different parsing approach." stay off
    stderr (in a real process, where C++ writes to file descriptor 2)."""
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    done = subprocess.run(
        [sys.executable, "-m", "tracker.cli", "ratios", str(bad), *LINE], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2
    assert len(done.stderr.splitlines()) == 1 and "not well-formed XML" in done.stderr, done.stderr
