"""A small XDF writer for the tests, after the format's specification (the ``sccn/xdf`` wiki):
the magic ``XDF:``, then chunks ``[NumLengthBytes][Length][Tag][Content]``, little-endian,
the length counting the tag and the content, and a stream id first in the content of tags 2
(StreamHeader), 3 (Samples), 4 (ClockOffset) and 6 (StreamFooter)."""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

DTYPES = {"int8": "<i1", "int16": "<i2", "int32": "<i4", "int64": "<i8", "float32": "<f4",
          "double64": "<f8"}  # fmt: skip
BOUNDARY = bytes.fromhex("43a546dccbf5410fb30ed5467383cbe4")


def varlen(n: int) -> bytes:
    """A variable-length integer: 1, 4 or 8 bytes after a byte saying how many."""
    if n < 256:
        return b"\x01" + struct.pack("<B", n)
    if n < 2**32:
        return b"\x04" + struct.pack("<I", n)
    return b"\x08" + struct.pack("<Q", n)


def chunk(tag: int, content: bytes, stream_id: int | None = None) -> bytes:
    body = struct.pack("<H", tag) + (struct.pack("<I", stream_id) if stream_id is not None else b"")
    body += content
    return varlen(len(body)) + body


@dataclass
class XdfStream:
    """A stream to write: numeric ``values`` (samples x channels) or strings (a list of one
    text per sample), with time stamps ``stamps``; ``stamped[k]`` False leaves sample k's
    stamp out (the reader deduces it from the nominal rate)."""

    id: int
    name: str
    type: str
    fmt: str
    rate_hz: float
    values: np.ndarray | list[str]
    stamps: np.ndarray
    labels: list[str] | None = None
    units: list[str] | None = None
    stamped: np.ndarray | None = None
    offsets: list[tuple[float, float]] = field(default_factory=list)
    per_chunk: int = 16

    @property
    def channels(self) -> int:
        return 1 if self.fmt == "string" else np.asarray(self.values).shape[1]

    def header(self) -> bytes:
        desc = ""
        if self.labels is not None:
            units = self.units or [""] * len(self.labels)
            desc = (
                "<channels>"
                + "".join(
                    f"<channel><label>{a}</label><unit>{u}</unit><type>Position</type></channel>"
                    for a, u in zip(self.labels, units)
                )
                + "</channels>"
            )
        xml = (
            f"<?xml version='1.0'?><info><name>{self.name}</name><type>{self.type}</type>"
            f"<channel_count>{self.channels}</channel_count>"
            f"<nominal_srate>{self.rate_hz}</nominal_srate>"
            f"<channel_format>{self.fmt}</channel_format><created_at>1</created_at>"
            f"<desc>{desc}</desc><uid>test-{self.id}</uid></info>"
        )
        return xml.encode()

    def sample_chunks(self) -> list[bytes]:
        n = len(self.stamps)
        stamped = np.ones(n, bool) if self.stamped is None else self.stamped
        out = []
        for a in range(0, n, self.per_chunk):
            parts = [varlen(min(self.per_chunk, n - a))]
            for k in range(a, min(a + self.per_chunk, n)):
                parts.append(b"\x08" + struct.pack("<d", self.stamps[k]) if stamped[k] else b"\x00")
                if self.fmt == "string":
                    text = self.values[k].encode()
                    parts.append(varlen(len(text)) + text)
                else:
                    parts.append(np.asarray(self.values[k], dtype=DTYPES[self.fmt]).tobytes())
            out.append(b"".join(parts))
        return out


def write_xdf(path: str | Path, streams: list[XdfStream]) -> Path:
    """Write ``streams`` as LabRecorder does: the file header, each stream's header, their
    sample chunks interleaved, clock offsets, a boundary chunk, and each stream's footer."""
    parts = [b"XDF:", chunk(1, b"<?xml version='1.0'?><info><version>1.0</version></info>")]
    parts += [chunk(2, s.header(), s.id) for s in streams]
    # the first clock offset of each stream comes early, the others at the end (LabRecorder
    # measures one every few seconds, interleaved with the samples)
    parts += [chunk(4, struct.pack("<dd", *s.offsets[0]), s.id) for s in streams if s.offsets]
    chunks = [(s, c) for s in streams for c in s.sample_chunks()]
    order = sorted(range(len(chunks)), key=lambda i: (i % 7, i))  # interleaved, each in order
    seen: dict[int, int] = {}
    by_stream = {s.id: [c for t, c in chunks if t is s] for s in streams}
    for i in order:
        s = chunks[i][0]
        k = seen.get(s.id, 0)
        seen[s.id] = k + 1
        parts.append(chunk(3, by_stream[s.id][k], s.id))
        if k == 1:
            parts.append(chunk(5, BOUNDARY))
    for s in streams:
        parts += [chunk(4, struct.pack("<dd", t, v), s.id) for t, v in s.offsets[1:]]
    parts += [chunk(6, b"<?xml version='1.0'?><info><sample_count>0</sample_count></info>", s.id)
              for s in streams]  # fmt: skip
    path = Path(path)
    path.write_bytes(b"".join(parts))
    return path
