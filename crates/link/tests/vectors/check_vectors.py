#!/usr/bin/env python3
"""Independent check of the link protocol test vectors, written from docs/protocol.md only.

Builds every vector datagram with Python's struct + hmac (no Rust involved) and compares it
with the .hex files next to this script. Run: python3 check_vectors.py  (exit 0 = all match).
"""
import hashlib
import hmac
import pathlib
import struct
import sys

KEY = bytes(range(32))
NONCE = bytes(range(0xA0, 0xB0))
SESSION = bytes(range(0xC0, 0xD0))
HERE = pathlib.Path(__file__).parent


def sign(signed: bytes) -> bytes:
    return signed + hmac.new(KEY, signed, hashlib.sha256).digest()[:16]


def header(msg_type: int) -> bytes:
    return b"OCTL" + bytes([1, msg_type])


def hello(nonce, t_us):
    return sign(header(1) + nonce + struct.pack("<Q", t_us))


def welcome(nonce, session, n):
    return sign(header(2) + nonce + session + bytes([n]))


def command(seq, sent, mode, flags, direct, sx, sy, active, tuned, wrap, alpha, kdot, ldot):
    body = SESSION + struct.pack("<QQ", seq, sent)
    body += struct.pack("<BBB", mode, flags, direct)
    body += struct.pack("<ffIIIfff", sx, sy, active, tuned, wrap, alpha, kdot, ldot)
    return sign(header(3) + body)


def telemetry(seq, t, last, echo, state, fault, mode, direct, masks, alpha, kdot, ldot,
              stats, rejected, tip, sections):
    body = SESSION + struct.pack("<QQQQ", seq, t, last, echo)
    body += struct.pack("<BBBB", state, fault, mode, direct)
    body += struct.pack("<III", *masks)
    body += struct.pack("<fff", alpha, kdot, ldot)
    body += struct.pack("<IIIII", *stats) + struct.pack("<I", rejected)
    body += struct.pack("<fff", *tip)
    body += bytes([len(sections)])
    for s in sections:
        assert len(s) == 11
        body += struct.pack("<11f", *s)
    return sign(header(4) + body)


nan = float("nan")
v5_sections = []
for i in range(3):
    f = float(i)
    v5_sections.append([0.25 + 0.0625 * f, 2.0 - 2.0 * f, 0.25, 0.25 + 0.0625 * f, 0.3125,
                        100.0 + f, 150.5, 0.0, 0.5, 0.25, 1.0])

vectors = {
    "v1_hello": hello(NONCE, 1_000_000),
    "v2_welcome": welcome(NONCE, SESSION, 3),
    # mode 1 = WrapAndPull, flags 0b001 = enable
    "v3_command": command(1, 1_020_000, 1, 0b001, 2, 0.5, -0.25, 0b111, 0b100, 0b110,
                          1.5, 2.0, 0.0625),
    # mode 0 = Direct, flags 0b110 = estop + rearm
    "v4_command": command(2, 1_040_000, 0, 0b110, 15, -1.0, 1.0, 0x8001, 0, 0,
                          0.0, 0.5, 0.0),
    # state 2 = Moving, fault 0 = None
    "v5_telemetry": telemetry(7, 5_000_000, 1, 1_020_000, 2, 0, 1, 2, (0b111, 0b100, 0b110),
                              1.5, 2.0, 0.0625, (2000, 2150, 4800, 3, 90), 12,
                              (0.125, -0.5, 0.75), v5_sections),
    # state 4 = Fault, fault 3 = EStop; NaN = reading not available
    "v6_telemetry": telemetry(8, 5_600_000, 2, 1_040_000, 4, 3, 0, 0, (1, 0, 0),
                              0.0, 0.5, 0.0, (0, 0, 0, 0, 0), 0, (0.0, 0.0, 0.2),
                              [[0.2, nan, 0.2, 0.2, 0.2, nan, nan, nan, 0.0, 0.0, 0.0]]),
}

ok = True
for name, datagram in vectors.items():
    expected = (HERE / f"{name}.hex").read_text().strip()
    got = datagram.hex()
    status = "ok" if got == expected else "MISMATCH"
    ok &= got == expected
    print(f"{name}: {len(datagram)} bytes {status}")
    if got != expected:
        print(f"  expected {expected}\n  got      {got}")
sys.exit(0 if ok else 1)
