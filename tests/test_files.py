"""Output files: refused before any work when they cannot be written, written atomically, never
over a device, with a new file's usual permissions.

The tests run as root, for whom ``chmod`` does not make a folder read-only; what stands for it
here: a missing folder, a non-regular target (/dev/full, a folder, a FIFO), and a really full
file system (a 64 KiB tmpfs, when mounting is allowed; else that test is skipped).
"""

import errno
import os
import stat
import subprocess
import uuid

import numpy as np
import pytest
from problems import SPATIAL_3R

import tracker as tk
from tracker.cli import commands as cli
from tracker.exceptions import OutputFileError
from tracker.files import atomic_write, atomic_write_text, check_output_folder, check_output_path

LINE = ["--path", "line direction=0,1,1", "--quiet"]


@pytest.mark.parametrize("target", ["", "   ", "/dev/full", "/dev/null", "/tmp"])
def test_unusable_targets_are_refused(target):
    with pytest.raises(OutputFileError):
        check_output_path(target, "output file")


def test_missing_folder_is_refused(tmp_path):
    with pytest.raises(OutputFileError, match="does not exist"):
        check_output_path(tmp_path / "missing" / "run.npz")


def test_fifo_is_refused(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OutputFileError, match="not a regular file"):
        check_output_path(fifo)


def test_folder_checks(tmp_path):
    """A folder that exists or can be created passes; one under a file does not."""
    assert check_output_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputFileError, match="not a folder"):
        check_output_folder(tmp_path / "file" / "sub")
    with pytest.raises(OutputFileError, match="empty"):
        check_output_folder("")


def test_atomic_write_gives_the_usual_permissions(tmp_path):
    """0o666 without the umask bits (0o644 with umask 022), not mkstemp's 0o600."""
    old = os.umask(0o022)
    try:
        target = atomic_write_text(tmp_path / "page.html", "hello")
    finally:
        os.umask(old)
    assert target.read_text() == "hello"
    assert stat.S_IMODE(target.stat().st_mode) == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page.html"]


@pytest.mark.parametrize("failure", [KeyboardInterrupt, OSError(errno.ENOSPC, "No space left on device")])
def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, failure):
    target = tmp_path / "run.npz"
    target.write_bytes(b"old")

    def write(handle):
        handle.write(b"half")
        raise failure

    expected = KeyboardInterrupt if failure is KeyboardInterrupt else OutputFileError
    with pytest.raises(expected) as info:
        atomic_write(target, write)
    if expected is OutputFileError:
        assert "disk is full" in str(info.value)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]


@pytest.fixture
def full_filesystem(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def test_a_full_disk_is_an_output_file_error(full_filesystem):
    """A page larger than the file system: OutputFileError naming the full disk, nothing left."""
    with pytest.raises(OutputFileError, match="disk is full"):
        atomic_write_text(full_filesystem / "page.html", "x" * 200_000)
    assert list(full_filesystem.iterdir()) == []


def run_cli(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("out", ["/dev/full", "", "/tmp", f"/nonexistent-{uuid.uuid4().hex}/run.npz"])
def test_track_out_is_checked_before_the_run(capsys, out, monkeypatch):
    """The bad --out is refused in one line, exit 2, and tracking never starts."""
    import sys

    track_module = sys.modules["tracker.tracking.track"]

    def never(*args, **kwargs):
        raise AssertionError("tracking started")

    monkeypatch.setattr(track_module, "track", never)
    code, stdout, err = run_cli(capsys, "track", SPATIAL_3R, *LINE, "--out", out)
    assert code == 2 and stdout == ""
    assert len(err.splitlines()) == 1 and err.startswith("tracker: error: ") and "--out file" in err


def test_dev_full_is_left_a_device(capsys):
    run_cli(capsys, "track", SPATIAL_3R, *LINE, "--out", "/dev/full")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_view_html_and_reproduce_out_are_checked(capsys, tmp_path):
    (tmp_path / "file").write_text("x")
    for argv in (["view", SPATIAL_3R, *LINE, "--html", tmp_path], ["reproduce", "--out", tmp_path / "file" / "x"]):
        code, _, err = run_cli(capsys, *argv)
        assert code == 2 and len(err.splitlines()) == 1, err


def test_save_html_is_atomic_text(tmp_path):
    """save_html goes through atomic_write: the page is complete and alone in its folder."""
    from tracker.viewer.view import Scene

    class FakeViewer:
        def static_html(self):
            return "<html>" + "x" * 1000 + "</html>"

    scene = Scene(FakeViewer(), None, None)
    target = scene.save_html(tmp_path / "scene.html")
    assert target.read_text().endswith("</html>") and [p.name for p in tmp_path.iterdir()] == ["scene.html"]
    with pytest.raises(OutputFileError):
        scene.save_html("/dev/full")
    assert np.all(stat.S_ISCHR(os.stat("/dev/full").st_mode))


def test_error_is_a_tracker_error():
    assert issubclass(OutputFileError, tk.TrackerError)


def test_several_files_are_written_together_or_not_at_all(tmp_path):
    """atomic_write_all: a failure in the second file's write leaves the first as it was too, and
    no temporary file behind; a success replaces both."""
    from tracker.files import atomic_write_all

    first, second = tmp_path / "a.png", tmp_path / "b.npz"
    first.write_bytes(b"old a")

    def broken(handle):
        handle.write(b"half")
        raise OSError(errno.EIO, "Input/output error")

    with pytest.raises(OutputFileError, match="Input/output error"):
        atomic_write_all([(first, lambda h: h.write(b"new a")), (second, broken)])
    assert first.read_bytes() == b"old a" and sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]
    atomic_write_all([(first, lambda h: h.write(b"new a")), (second, lambda h: h.write(b"new b"))])
    assert first.read_bytes() == b"new a" and second.read_bytes() == b"new b"
    with pytest.raises(OutputFileError, match="named twice"):
        atomic_write_all([(first, lambda h: None), (tmp_path / "." / "a.png", lambda h: None)])


def test_a_link_or_a_read_only_file_is_refused(tmp_path):
    """A symbolic link (a rename would replace the link; an open would write through it) and a
    read-only file (even for root, who may write anything) are refused and left as they were."""
    victim = tmp_path / "victim"
    victim.write_bytes(b"precious")
    link = tmp_path / "link.npz"
    link.symlink_to(victim)
    with pytest.raises(OutputFileError, match="symbolic link"):
        atomic_write(link, lambda h: h.write(b"x"))
    assert link.is_symlink() and victim.read_bytes() == b"precious"
    victim.chmod(0o444)
    with pytest.raises(OutputFileError, match="read-only"):
        atomic_write(victim, lambda h: h.write(b"x"))
    assert victim.read_bytes() == b"precious" and stat.S_IMODE(victim.stat().st_mode) == 0o444


def test_a_replaced_file_keeps_its_permissions(tmp_path):
    """A private file (0o600) stays private when replaced, not 0o644."""
    target = tmp_path / "run.npz"
    target.write_bytes(b"old")
    target.chmod(0o600)
    atomic_write(target, lambda h: h.write(b"new"))
    assert target.read_bytes() == b"new" and stat.S_IMODE(target.stat().st_mode) == 0o600


@pytest.mark.parametrize("name", [b"run.npz", 3, None])
def test_an_output_name_that_is_not_text_is_refused(name):
    with pytest.raises(OutputFileError, match=r"must be a file name \(str or pathlib.Path\)"):
        check_output_path(name)


def test_the_not_input_check_sees_hard_links(tmp_path):
    from tracker.files import check_not_input

    source = tmp_path / "robot.urdf"
    source.write_text("<robot/>")
    os.link(source, tmp_path / "other.urdf")
    with pytest.raises(OutputFileError, match="is SOURCE, an input"):
        check_not_input(tmp_path / "other.urdf", {"SOURCE": source})
    check_not_input(tmp_path / "new.npz", {"SOURCE": source, "missing": tmp_path / "nope"})
