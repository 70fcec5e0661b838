"""controller.io: atomic writes (text, bytes, figures), permissions, missing folders, failures."""

import os

import pytest

from controller.analysis.plots import new_figure
from controller.io import atomic_write, atomic_write_bytes, atomic_write_text, write_figure
from controller.io import check_writable_folder


def test_text_is_utf8_and_bytes_are_kept_as_they_are(tmp_path):
    atomic_write_text(tmp_path / "t.txt", "é\n")
    assert (tmp_path / "t.txt").read_bytes() == "é\n".encode("utf-8")
    data = "N10 G1 X1 ; ü\r\n".encode("latin-1")
    atomic_write_bytes(tmp_path / "p.mpf", data)
    assert (tmp_path / "p.mpf").read_bytes() == data


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "keep.csv"
    target.write_text("old")

    def boom(f):
        f.write("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        atomic_write(target, boom)
    assert target.read_text() == "old" and not list(tmp_path.glob(".keep.csv.*"))


def test_a_missing_folder_is_an_error_unless_parents_are_asked_for(tmp_path):
    with pytest.raises(FileNotFoundError):
        atomic_write_text(tmp_path / "a" / "b.txt", "x")
    assert not (tmp_path / "a").exists()
    assert atomic_write_text(tmp_path / "a" / "b.txt", "x", parents=True).read_text() == "x"


def test_new_files_get_the_umask_permissions_and_old_ones_keep_theirs(tmp_path):
    old = os.umask(0o022)
    try:
        new = atomic_write_text(tmp_path / "new.txt", "x")
        assert new.stat().st_mode & 0o777 == 0o644
        os.chmod(new, 0o600)
        atomic_write_text(new, "y")
        assert new.stat().st_mode & 0o777 == 0o600 and new.read_text() == "y"
    finally:
        os.umask(old)


def test_figures_take_their_format_from_the_suffix(tmp_path):
    fig = new_figure(2.0, 1.0)
    fig.add_subplot().plot([0, 1], [0, 1])
    assert write_figure(tmp_path / "f.png", fig, dpi=50).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert write_figure(tmp_path / "f.svg", fig, dpi=50).read_text().lstrip().startswith("<?xml")
    assert write_figure(tmp_path / "f.pdf", fig, dpi=50).read_bytes()[:5] == b"%PDF-"
    png = write_figure(tmp_path / "g.png", fig, dpi=50, metadata={"Software": None}).read_bytes()
    assert b"matplotlib" not in png and b"matplotlib" in (tmp_path / "f.png").read_bytes()


def test_a_writable_folder_check_leaves_nothing_behind(tmp_path):

    target = tmp_path / "a" / "b" / "c"
    assert check_writable_folder(target) == target
    assert not (tmp_path / "a").exists()  # the folders made for the probe are gone again
    (tmp_path / "keep").mkdir()
    check_writable_folder(tmp_path / "keep")
    assert list((tmp_path / "keep").iterdir()) == []
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotADirectoryError):
        check_writable_folder(tmp_path / "file" / "sub")
    with pytest.raises(OSError):
        check_writable_folder("/proc/vcnc-probe")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "keep"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_is_not_writable(tmp_path):

    ro = tmp_path / "ro"
    ro.mkdir(mode=0o555)
    with pytest.raises(PermissionError):
        check_writable_folder(ro / "sub")
