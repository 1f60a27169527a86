"""The command line under bad input and interruption: one stderr line and exit 2 for every
TrackerError, 130 on Ctrl-C, nothing from the libraries on stderr."""

import json
import os
import stat
import subprocess
import sys

import numpy as np
import pytest
from problems import SPATIAL_3R

import tracker as tk
from tracker.cli import commands as cli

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
        (["ratios", SPATIAL_3R, "--path", "nope.json"], "nope.json does not exist"),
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


def _strict(constant):
    raise ValueError(f"not JSON: {constant}")


def test_ratios_json_at_a_singular_pose_is_strict_json(capsys):
    """At the straight elbow the condition number is infinite: JSON has no Infinity (a strict
    parser refuses it), so it is null, with the reason under "null_reasons"."""
    code, out, _ = run_cli(capsys, "ratios", SPATIAL_3R, "--q0", 0, 0, 0, *LINE, "--json")
    assert code == 0
    data = json.loads(out, parse_constant=_strict)
    assert data["condition"] is None and data["rank"] == 2
    assert "singular" in data["null_reasons"]["condition"]
    code, out, _ = run_cli(capsys, "ratios", SPATIAL_3R, "--q0", 40, 10, 70, "--degrees", *LINE, "--json")
    data = json.loads(out, parse_constant=_strict)
    assert code == 0 and data["condition"] > 0 and data["null_reasons"] == {}


# -- nothing lost, nothing overwritten ------------------------------------------------------


def _good_run_file(capsys, folder):
    good = folder / "good.npz"
    argv = ["track", SPATIAL_3R, "--q0", 40, 10, 70, "--degrees", *LINE, "--length", 0.05, "--quiet", "--out", good]
    code, _, err = run_cli(capsys, *argv)
    assert code == 0, err
    return good, good.read_bytes()


def test_a_failed_run_never_replaces_a_good_run_file(capsys, tmp_path, monkeypatch):
    """A run that exits 1 (it stopped at the error limit) is not saved: the good run file --out
    names stays as it was, and the error line says so."""
    import dataclasses

    track_module = sys.modules["tracker.tracking.track"]  # the module (tracker.track is the function)
    good, before = _good_run_file(capsys, tmp_path)
    tracked = track_module.track

    def failing(*args, **kwargs):
        run = tracked(*args, **kwargs)
        return dataclasses.replace(run, stop_reason="error limit", message="a step of 5 would break the error limit")

    monkeypatch.setattr(track_module, "track", failing)
    code, _, err = run_cli(capsys, "track", SPATIAL_3R, *LINE, "--length", 0.05, "--step", 5, "--quiet", "--out", good)
    assert code == 1 and "not saved" in err, err
    assert good.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.npz"]


def _inputs(folder):
    urdf = folder / "robot.urdf"
    urdf.write_bytes(SPATIAL_3R.read_bytes())
    spec = folder / "line.json"
    spec.write_text(json.dumps({"kind": "line", "direction": [0, 1, 1]}))
    csv = folder / "seam.csv"
    csv.write_text("\n".join(f"{0.6 + 0.01 * i},{0.1 * i},{0.05 * i * i}" for i in range(8)) + "\n")
    return urdf, spec, csv


@pytest.mark.parametrize("which", ["SOURCE", "SPEC file", "spline points file", "hard link"])
def test_the_out_file_is_never_an_input(capsys, tmp_path, which):
    """--out naming SOURCE, the SPEC's .json file or a spline's CSV (also spelled another way, or
    through a hard link) is refused before anything runs; the input is left as it was."""
    urdf, spec, csv = _inputs(tmp_path)
    path = ["--path", str(spec)]
    out = {"SOURCE": urdf, "SPEC file": spec, "hard link": tmp_path / "link.urdf"}.get(which)
    if which == "spline points file":
        path, out = ["--path", f"spline points={csv}"], tmp_path / "sub" / ".." / "seam.csv"
        (tmp_path / "sub").mkdir()
    if which == "hard link":
        os.link(urdf, out)
    before = {f: f.read_bytes() for f in (urdf, spec, csv)}
    code, stdout, err = run_cli(capsys, "track", urdf, *path, "--length", 0.05, "--quiet", "--out", out)
    assert code == 2 and stdout == "" and "an input of this command" in err, err
    assert ("SOURCE" if which == "hard link" else which) in err
    assert {f: f.read_bytes() for f in (urdf, spec, csv)} == before


def test_the_html_page_is_never_the_run_it_shows(capsys, tmp_path):
    good, before = _good_run_file(capsys, tmp_path)
    code, _, err = run_cli(capsys, "view", SPATIAL_3R, *LINE, "--run", good, "--html", tmp_path / "." / "good.npz")
    assert code == 2 and "the --run file" in err, err
    assert good.read_bytes() == before


def test_a_read_only_run_file_is_refused_not_replaced(capsys, tmp_path):
    good, before = _good_run_file(capsys, tmp_path)
    good.chmod(0o444)
    code, _, err = run_cli(capsys, "track", SPATIAL_3R, *LINE, "--length", 0.05, "--quiet", "--out", good)
    assert code == 2 and "read-only" in err, err
    assert good.read_bytes() == before and stat.S_IMODE(good.stat().st_mode) == 0o444


REPRODUCE = ["reproduce", "--order", 2, "--step-degrees", 2]


@pytest.mark.parametrize("kind", ["symlink", "symlink to /dev/full", "fifo", "read-only", "folder"])
def test_reproduce_refuses_links_and_special_files_in_its_folder(capsys, tmp_path, kind):
    """A link, a FIFO (which an open for writing would wait on for ever), a read-only file or a
    folder where reproduce writes one of its files: refused in one line before any work, and what
    the link points to is left as it was."""
    out = tmp_path / "figures"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    name = out / "fig3_tracking_error.npz"
    if kind == "symlink":
        name.symlink_to(victim)
    elif kind == "symlink to /dev/full":
        name.symlink_to("/dev/full")
    elif kind == "fifo":
        os.mkfifo(name)
        reader = os.open(name, os.O_RDONLY | os.O_NONBLOCK)  # so that a write would not wait: it would fail here
    elif kind == "read-only":
        name.write_text("old")
        name.chmod(0o444)
    else:
        name.mkdir()
    try:
        code, stdout, err = run_cli(capsys, *REPRODUCE, "--out", out)
    finally:
        if kind == "fifo":
            os.close(reader)
    assert code == 2 and stdout == "" and len(err.splitlines()) == 1 and "--out file" in err, err
    assert victim.read_text() == "precious"
    assert sorted(p.name for p in out.iterdir()) == ["fig3_tracking_error.npz"]


def test_reproduce_keeps_its_folder_consistent(capsys, tmp_path, monkeypatch):
    """The three files are written together: when the last cannot be written, the first two are
    not replaced either (and no temporary file is left); then a good run replaces all three."""
    out = tmp_path / "figures"
    code, _, _ = run_cli(capsys, *REPRODUCE, "--out", out)
    assert code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(before) == sorted(cli.REPRODUCE_FILES)

    def full(handle, **arrays):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cli.np, "savez", full)
    code, _, err = run_cli(capsys, *REPRODUCE[:-1], 3, "--out", out)
    assert code == 2 and "disk is full" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    monkeypatch.undo()
    code, _, _ = run_cli(capsys, *REPRODUCE[:-1], 3, "--out", out)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert code == 0 and sorted(after) == sorted(before)
    assert after["fig2_generated_paths.png"] != before["fig2_generated_paths.png"]  # another λ step


def test_view_of_a_run_file_missing_arrays_is_one_line(capsys, tmp_path):
    """A zip holding the five arrays the CLI once looked for, but not the rest of a run (it was a
    raw KeyError from TrackResult.load): one line naming what it lacks."""
    good, _ = _good_run_file(capsys, tmp_path)
    partial = tmp_path / "partial.npz"
    with np.load(good) as arrays:
        np.savez(partial, **{k: arrays[k] for k in ("q", "s", "ratios", "lambdas", "arc_length_rates")})
    code, out, err = run_cli(capsys, "view", SPATIAL_3R, *LINE, "--run", partial, "--html", tmp_path / "page.html")
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert "--run: run file" in err and "it lacks ['points', 'errors'" in err, err


def _special(folder, kind, name):
    target = folder / name
    if kind == "fifo":
        os.mkfifo(target)
    else:
        target.mkdir()
    return target


@pytest.mark.parametrize("kind, words", [("fifo", "is a pipe (FIFO)"), ("folder", "is a folder")])
@pytest.mark.parametrize("role", ["SOURCE", "SPEC file", "spline points file"])
def test_an_input_that_is_a_pipe_or_a_folder_is_called_so(capsys, tmp_path, kind, words, role):
    """A FIFO (which an open would wait on for ever) or a folder where an input file belongs is
    called what it is — it was reported as "does not exist" — in one line, before it is opened."""
    source, path = SPATIAL_3R, LINE
    if role == "SOURCE":
        source = _special(tmp_path, kind, "robot.urdf")
    elif role == "SPEC file":
        path = ["--path", str(_special(tmp_path, kind, "line.json"))]
    else:
        path = ["--path", f"spline points={_special(tmp_path, kind, 'seam.csv')}"]
    code, out, err = run_cli(capsys, "ratios", source, *path)
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert words in err and "does not exist" not in err, err


@pytest.mark.parametrize(
    "text, words",
    [
        ("0.1,0.2,0.3\nmy password is hunter2\n", "line 2: 1 comma-separated fields, a row needs 3"),
        ("# seam\n0.1,0.2,0.3\n0.1,secret,0.3\n", "line 3: field 2 is not a number"),
        ("\ufeffname,value,unit\n", "line 1: field 1 is not a number"),
        (b"\xff\xfe secret \x00".decode("latin-1"), "line 1: not text (UTF-8)"),
    ],
)
def test_a_bad_spline_file_is_named_by_line_not_echoed(capsys, tmp_path, text, words):
    """The spline file's own text never reaches the message (any readable file could be named,
    and the message may go to a log): the line number and what is wrong with it."""
    csv = tmp_path / "seam.csv"
    csv.write_bytes(text.encode("latin-1") if "\xff" in text else text.encode("utf-8"))
    code, _, err = run_cli(capsys, "ratios", SPATIAL_3R, "--path", f"spline points={csv}")
    assert code == 2 and words in err, err
    said = err.replace(str(csv), "FILE")  # the file's name is said, of course
    for secret in ("password", "hunter2", "secret", "name", "value"):
        assert secret not in said
