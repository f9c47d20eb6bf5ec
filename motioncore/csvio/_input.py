"""Input of the CSV readers: bytes, text or a binary stream as UTF-8 blocks ending at line breaks, the delimiter found from the header, quoted cells split."""

from __future__ import annotations

import csv
from collections.abc import Iterator
from typing import Protocol

from ._errors import _BOM, BLOCK_BYTES, TrajectoryError, size_error


class _Readable(Protocol):
    def read(self, n: int = ..., /) -> bytes: ...


Source = bytes | bytearray | memoryview | str | _Readable
"""What the readers accept: content as bytes or text, or a binary file object (read in blocks)."""


# --------------------------------------------------------------------------------------------
# input: size limit, blocks, line breaks


class _Input:
    """A source as ``read(n)`` with the byte limit enforced; rewindable when it can be."""

    def __init__(self, source: Source, max_bytes: int | None):
        self.max_bytes = max_bytes
        self.total = 0
        self._data: bytes | bytearray | None = None
        self._file: _Readable | None = None
        self._start = 0
        self.size: int | None = None
        if isinstance(source, str):
            source = source.encode("utf-8", errors="surrogatepass")
        if isinstance(source, memoryview):
            source = source.tobytes()
        if isinstance(source, bytes | bytearray):
            self._data = source
            self.size = len(source)
        else:
            self._file = source
            try:
                if getattr(source, "seekable", lambda: False)():
                    seek = source.seek  # type: ignore[attr-defined]
                    self._start = int(source.tell())  # type: ignore[attr-defined]
                    self.size = int(seek(0, 2)) - self._start
                    seek(self._start)
            except (OSError, ValueError, AttributeError):
                self.size = None
        if max_bytes is not None and self.size is not None and self.size > max_bytes:
            raise size_error(self.size, max_bytes)
        self._pos = 0

    @property
    def rewindable(self) -> bool:
        return self._data is not None or self.size is not None

    def rewind(self) -> None:
        self._pos = 0
        self.total = 0
        if self._file is not None:
            self._file.seek(self._start)  # type: ignore[attr-defined]

    def read(self, n: int) -> bytes:
        if self._data is not None:
            chunk = bytes(self._data[self._pos : self._pos + n])
            self._pos += len(chunk)
        else:
            assert self._file is not None
            try:
                chunk = self._file.read(n)
            except OSError as e:
                raise TrajectoryError(f"cannot read the file: {e.strerror or e}", fix="check the file") from None
            if not isinstance(chunk, bytes | bytearray):
                raise TrajectoryError("the file was opened as text", fix="open it in binary mode ('rb')")
            chunk = bytes(chunk)
        self.total += len(chunk)
        if self.max_bytes is not None and self.total > self.max_bytes:
            raise size_error(self.size, self.max_bytes)
        return chunk

    def read_all(self) -> bytes:
        parts = []
        while chunk := self.read(BLOCK_BYTES):
            parts.append(chunk)
        return b"".join(parts)

    def count_breaks(self) -> int:
        """Line breaks in the input (an upper bound on its rows); leaves the input rewound."""
        if self._data is not None:
            return _breaks(self._data)
        n = 0
        while chunk := self.read(BLOCK_BYTES):
            n += _breaks(chunk) + 1  # + 1: a \r\n split between two reads
        self.rewind()
        return n


def _breaks(data: bytes | bytearray) -> int:
    return data.count(b"\n") + data.count(b"\r") - data.count(b"\r\n")


def _normalise_breaks(buf: bytes) -> bytes:
    if b"\r" in buf:
        buf = buf.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return buf


def _blocks(inp: _Input, block_bytes: int) -> Iterator[tuple[bytes, int]]:
    """(block, line number of its first line): whole lines, each ending with ``\\n``."""
    line = 1
    carry = b""
    first = True
    while True:
        chunk = inp.read(block_bytes)
        buf = carry + chunk if carry else chunk
        carry = b""
        if not chunk:  # end of input
            if first and buf.startswith(_BOM):
                buf = buf[3:]
            buf = _normalise_breaks(buf)
            if buf:
                yield (buf if buf.endswith(b"\n") else buf + b"\n"), line
            return
        if first:
            if len(buf) < len(_BOM):
                carry = buf
                continue
            if buf.startswith(_BOM):
                buf = buf[3:]
            first = False
        hold_cr = buf.endswith(b"\r")  # may be the first half of a \r\n split between reads
        if hold_cr:
            buf = buf[:-1]
        buf = _normalise_breaks(buf)
        cut = buf.rfind(b"\n") + 1
        if cut == 0:  # a line longer than the block: read on
            carry = buf + (b"\r" if hold_cr else b"")
            continue
        block, carry = buf[:cut], buf[cut:]
        if hold_cr:
            carry += b"\r"
        yield block, line
        line += block.count(b"\n")


# --------------------------------------------------------------------------------------------
# the per-line rules (the reference reader, and the fast reader's fallback)


def _detect_delimiter(text: str) -> str:
    if "," in text:
        return ","
    if "\t" in text:
        return "\t"
    if ";" in text:
        return ";"
    return ","


def _split_quoted(text: str, delim: str, line: int) -> list[str]:
    try:
        return next(csv.reader((text,), delimiter=delim, strict=True))
    except csv.Error as e:
        raise TrajectoryError(f"not valid CSV ({e})", row=line,
                              fix="close every quoted cell on its line, or remove the quotes") from None
    except StopIteration:  # pragma: no cover - one line always gives one row
        return [""]
