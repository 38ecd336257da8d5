"""Reads damaged copies of an RCS run log with the PyPI `mcap` package, independently of the
Rust reader, and says for each whether it reads as intact and identical to the original.

A file reads as intact when `mcap.stream_reader.StreamReader(f, validate_crcs=True)` walks
every record without raising (it checks each chunk's CRC and the data section CRC) and the
footer checks the library leaves out hold: the footer is the last record before the end
magic, its summary CRC matches the bytes from summary_start through summary_offset_start,
and summary_start points just past the DataEnd record.

usage: check_mcap_flips.py ORIGINAL.mcap DAMAGED.mcap... ; prints one JSON object per line
for each damaged file: {"file", "intact", "identical", "error"}.
"""

import json
import struct
import sys
import zlib

from mcap.records import DataEnd, Footer, Message
from mcap.stream_reader import StreamReader

MAGIC = b"\x89MCAP0\r\n"


def read(path):
    """(messages, error): the messages read and the first failure (None: intact)."""
    with open(path, "rb") as f:
        data = f.read()
    messages = []
    footer = None
    try:
        with open(path, "rb") as f:
            for r in StreamReader(f, validate_crcs=True).records:
                if isinstance(r, Message):
                    messages.append((r.channel_id, r.sequence, r.log_time, bytes(r.data)))
                elif isinstance(r, Footer):
                    footer = r
                elif isinstance(r, DataEnd):
                    pass
    except Exception as e:  # any failure of the library is a failure of the file
        return messages, f"{type(e).__name__}: {e}"
    if footer is None:
        return messages, "no footer"
    if not data.endswith(MAGIC) or len(data) < 8 + 29:
        return messages, "no end magic"
    at = len(data) - 8 - 29
    op, length = struct.unpack_from("<BQ", data, at)
    start, offset_start, crc = struct.unpack_from("<QQI", data, at + 9)
    if op != 0x02 or length != 20 or (start, offset_start, crc) != (
        footer.summary_start,
        footer.summary_offset_start,
        footer.summary_crc,
    ):
        return messages, "the footer is not the last record"
    if start != 0:
        if not 13 <= start <= at or data[start - 13] != 0x0F:
            return messages, "summary_start does not follow the DataEnd record"
        if crc != 0 and zlib.crc32(data[start : at + 9 + 16]) != crc:
            return messages, "summary CRC mismatch"
    return messages, None


def main():
    original, damaged = sys.argv[1], sys.argv[2:]
    want, err = read(original)
    if err is not None:
        sys.exit(f"the original {original} does not read as intact: {err}")
    for path in damaged:
        got, err = read(path)
        print(
            json.dumps(
                {
                    "file": path,
                    "intact": err is None,
                    "identical": err is None and got == want,
                    "error": err,
                }
            )
        )


if __name__ == "__main__":
    main()
