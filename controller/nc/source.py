"""NC program text, one line at a time, with random access for jumps.

The file is read in 1 MiB binary chunks and split into lines the way Python's
``splitlines`` does for ``\\n``, ``\\r\\n`` and a lone ``\\r`` (some CAM
programs mix them).  Only the byte offset of each line start is kept (8 bytes a
line), so a million-line program is never held in memory as text; a backward
jump (``GOTOB``, loops) seeks to the offset of the target line.

Lines are decoded as UTF-8, falling back to Latin-1 per line (old posts write
``Ø`` and ``°`` in Latin-1).  A Ctrl-Z (0x1A) end-of-file marker ends the text.
A text with other control characters (NUL, ESC, ...: a binary file, UTF-16 text) is not
an NC program: :class:`NotText` names the first one, as soon as its chunk is read.
"""

from __future__ import annotations

import bisect
import io
import os
import re
from array import array
from collections.abc import Iterator
from itertools import accumulate
from pathlib import Path

from controller.errors import NcProgramError, SourceLocation

CHUNK_BYTES = 1 << 20
#: Bytes no NC program text contains: the C0 control characters but TAB, LF, FF and CR
#: (and Ctrl-Z, which ends the text before this check), and DEL.
_CONTROL = re.compile(rb"[\x00-\x08\x0b\x0e-\x19\x1b-\x1f\x7f]")


class NotText(NcProgramError):
    """The file holds control characters that no NC program has (a binary file?)."""


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


class LineSource:
    """Sequential line reader with ``seek_line`` for jumps.

    Parameters
    ----------
    name : str
        Name used in messages (the path as the user typed it).
    data : bytes | None
        Program text as bytes; if None, ``name`` is opened as a file.

    ``next_index`` is the 0-based index of the line the next ``read_line``
    returns; right after a ``read_line`` it is the 1-based number of the line
    just returned (the reader's hot loop reads it instead of the property).
    """

    def __init__(self, name: str, data: bytes | None = None):
        self.name = name
        if data is None:
            self._fh: io.BufferedIOBase = open(Path(name), "rb")  # noqa: SIM115 (closed by close())
            self.bytes_total = os.fstat(self._fh.fileno()).st_size
        else:
            self._fh = io.BytesIO(data)
            self.bytes_total = len(data)
        self._offsets = array("q")  # byte offset of the start of line i (0-based), lines read so far
        self._furthest = 0  # bytes read, furthest position
        self._reset(0, 0)

    def _reset(self, byte_offset: int, line_index: int) -> None:
        self._fh.seek(byte_offset)
        self._chunk_offset = byte_offset  # byte offset of the next unread chunk text
        self._rest = b""  # incomplete last line of the previous chunk
        self._lines: list[str] = []  # the decoded lines of the current chunk, without endings
        self._i = 0
        self.next_index = line_index  # 0-based index of the next line returned (read it, do not set it)
        self._eof = False

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> LineSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def lines_known(self) -> int:
        """Lines read from the text so far (each at most once, whatever the jumps)."""
        return len(self._offsets)

    @property
    def bytes_read(self) -> int:
        """Bytes of the text read so far, furthest position (for progress: of ``bytes_total``)."""
        return self._furthest

    @property
    def next_line_number(self) -> int:
        """1-based number of the line the next ``read_line`` returns."""
        return self.next_index + 1

    def _load(self) -> bool:
        """Read the next chunk into ``self._lines``; False at the end of the text."""
        while True:
            if self._eof:
                return False
            data = self._fh.read(CHUNK_BYTES)
            if data:
                data = self._rest + data
                cut = data.rfind(b"\n")
                if cut < 0:
                    cut = data.rfind(b"\r", 0, len(data) - 1)  # a CR-only file
                if cut < 0:
                    self._rest = data  # a line longer than a chunk
                    continue
                head, self._rest = data[: cut + 1], data[cut + 1 :]
            elif self._rest:
                head, self._rest = self._rest, b""
            else:
                self._eof = True
                return False
            if b"\x1a" in head:  # DOS end-of-file marker: the text ends there
                head = head[: head.index(b"\x1a")]
                self._eof = True
                self._rest = b""
                if not head:
                    return False
            first, known = self.next_index, len(self._offsets)  # first <= known: we only seek to known lines
            if head.isascii() and b"\r" not in head:
                # the common case, split in one go: ASCII (1 byte a character), '\n' endings only
                lines = head.decode("ascii").split("\n")
                if head.endswith(b"\n"):
                    lines.pop()  # the empty text after the last '\n'
                if first + len(lines) > known:
                    starts = list(accumulate(map((1).__add__, map(len, lines[:-1])), initial=self._chunk_offset))
                    self._offsets.extend(starts[known - first :])
            else:
                pieces = head.splitlines(keepends=True)
                if first + len(pieces) > known:
                    starts = list(accumulate((len(p) for p in pieces[:-1]), initial=self._chunk_offset))
                    self._offsets.extend(starts[known - first :])
                lines = [_decode(p.rstrip(b"\r\n")) for p in pieces]
            bad = _CONTROL.search(head)
            if bad is not None:
                self._not_text(self._chunk_offset + bad.start(), head[bad.start()])
            self._chunk_offset += len(head)
            self._furthest = max(self._furthest, self._chunk_offset)
            self._lines = lines
            self._i = 0
            return True

    def _not_text(self, byte_offset: int, byte: int) -> None:
        """Raise :class:`NotText` for the control character at ``byte_offset``."""
        index = bisect.bisect_right(self._offsets, byte_offset) - 1
        start = self._offsets[index]
        self._fh.seek(start)
        line = _decode(self._fh.read(min(byte_offset - start + 200, CHUNK_BYTES)).splitlines()[0])
        raise NotText(f"not an NC program: control character 0x{byte:02x} (a binary file, or text that is "
                      f"not ASCII/UTF-8/Latin-1 such as UTF-16)", SourceLocation(self.name, index + 1,
                      byte_offset - start + 1, line), "x")

    def read_line(self) -> str | None:
        """Return the next line (without its ending) or None at the end."""
        i = self._i
        if i >= len(self._lines):
            if not self._load():
                return None
            i = 0
        self._i = i + 1
        self.next_index += 1
        return self._lines[i]

    def seek_line(self, line_number: int) -> None:
        """Make ``line_number`` (1-based) the next line returned.

        Lines after the furthest one read so far are reached by reading on.
        """
        index = line_number - 1
        if index < 0:
            raise ValueError("line numbers start at 1")
        first = self.next_index - self._i  # index of the first line of the current chunk
        if first <= index < first + len(self._lines):  # a loop within the chunk: no new read
            self._i = index - first
            self.next_index = index
            return
        if index < len(self._offsets):
            self._reset(self._offsets[index], index)
            return
        while self.next_index < index:
            if self.read_line() is None:
                return

    def __iter__(self) -> Iterator[tuple[int, str]]:
        while True:
            number = self.next_line_number
            line = self.read_line()
            if line is None:
                return
            yield number, line
