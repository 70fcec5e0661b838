"""LineSource: line endings, encodings, Ctrl-Z, chunking and seeking."""

from __future__ import annotations

import pytest

import controller.nc.source as source
from controller.nc.source import LineSource


def test_line_source_line_endings_ctrl_z_latin1_and_seek():
    data = b"L1\r\nL2\rL3\nL\xd84\n\x1aJUNK\n"
    src = LineSource("x", data)
    lines = [src.read_line() for _ in range(5)]
    assert lines == ["L1", "L2", "L3", "L\u00d84", None]
    src.seek_line(2)
    assert src.read_line() == "L2" and src.next_line_number == 3


def test_line_source_chunks(monkeypatch):
    monkeypatch.setattr(source, "CHUNK_BYTES", 7)
    data = b"".join(f"G1 X{i}\r\n".encode() if i % 2 else f"G1 X{i}\r".encode() for i in range(50))
    src = LineSource("x", data)
    assert [src.read_line() for _ in range(50)] == [f"G1 X{i}" for i in range(50)]
    src.seek_line(17)
    assert src.read_line() == "G1 X16"


def test_line_source_ascii_chunks_mixed_with_other_chunks(monkeypatch):
    monkeypatch.setattr(source, "CHUNK_BYTES", 16)
    # ASCII '\n'-only chunks (split as text) between chunks with '\r' or Latin-1 bytes
    rows = [f"G1 X{i}".encode() + (b"\xb0" if i % 9 == 4 else b"") + (b"\r\n" if i % 7 == 3 else b"\n")
            for i in range(60)]
    src = LineSource("x", b"".join(rows) + b"\nX9")
    expected = [r.rstrip(b"\r\n").decode("latin-1") for r in rows] + ["", "X9", None]
    assert [src.read_line() for _ in range(63)] == expected
    for line in (1, 2, 17, 40, 61, 62):
        src.seek_line(line)
        assert src.next_line_number == line and src.read_line() == expected[line - 1]


@pytest.mark.parametrize("chunk", [5, 1 << 20])
def test_next_index_is_the_number_of_the_line_just_read(monkeypatch, chunk):
    # the reader's hot loop takes the line number from next_index right after read_line
    monkeypatch.setattr(source, "CHUNK_BYTES", chunk)
    src = LineSource("x", b"A\nB\r\nC\rD\n")
    numbers = []
    while (text := src.read_line()) is not None:
        numbers.append((src.next_index, text))
    assert numbers == [(1, "A"), (2, "B"), (3, "C"), (4, "D")]
    src.seek_line(3)
    assert src.next_index == 2 and src.read_line() == "C" and src.next_index == 3


def test_seek_before_the_first_line_is_refused():
    with pytest.raises(ValueError):
        LineSource("x", b"A\n").seek_line(0)


def test_iteration_gives_line_numbers():
    assert list(LineSource("x", b"A\n\nC")) == [(1, "A"), (2, ""), (3, "C")]


@pytest.mark.parametrize("chunk", [7, 1 << 20])
def test_a_seek_within_the_chunk_and_one_outside_read_the_same_lines(monkeypatch, chunk):
    monkeypatch.setattr(source, "CHUNK_BYTES", chunk)
    text = b"".join(b"L%d\n" % i for i in range(1, 40))
    src = LineSource("x", text)
    for line in (5, 3, 30, 1, 39, 30, 31):
        src.seek_line(line)
        assert (src.read_line(), src.next_index) == (f"L{line}", line)
    assert src.lines_known <= 39 and src.bytes_read <= src.bytes_total == len(text)


@pytest.mark.parametrize("data, line, column, byte", [
    (b"G1 X1\nG1 X\x002\n", 2, 5, 0x00),
    (b"\x89PNG\r\n\x1a\n", None, None, None),  # ends at Ctrl-Z: no control character left
    (b"G1 X1\n\x1b[31mred\n", 2, 1, 0x1b),
    ("G1 X1\n".encode("utf-16"), 1, 4, 0x00),  # BOM, "G", then the NUL of UTF-16
])
def test_text_with_control_characters_is_not_an_nc_program(data, line, column, byte):
    src = LineSource("bin.nc", data)
    if line is None:
        assert list(src) == [(1, "\x89PNG")]
        return
    with pytest.raises(source.NotText) as info:
        list(src)
    e = info.value
    assert (e.loc.line, e.loc.column) == (line, column) and f"control character 0x{byte:02x}" in e.message
    rendered = e.render()
    assert not any(ch < " " and ch != "\n" for ch in rendered)  # no raw control bytes on the terminal


def test_tabs_form_feeds_and_ctrl_z_are_text():
    assert list(LineSource("x", b"G1\tX1\n\x0c\nX2\x1a\x00junk")) == [(1, "G1\tX1"), (2, "\x0c"), (3, "X2")]
