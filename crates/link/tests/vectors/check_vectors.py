#!/usr/bin/env python3
"""Independent check of the link protocol test vectors, with no Rust involved.

1. Builds every vector datagram with Python's struct + hmac from a hand-written layout and
   compares it with the .hex files next to this script (which tests/vectors.rs checks the
   crate against byte for byte).
2. Reads docs/protocol.md: its section 12 hex blocks must be those files, and its section 4
   layout tables (offset, size, field, type), read row by row the way a client author would,
   must rebuild every vector (contiguous offsets, sizes matching types, same bytes).

Run: python3 check_vectors.py  (exit 0 = all match).
     python3 check_vectors.py --write  (after a layout change: rewrite the .hex files and
     the section 12 hex blocks of docs/protocol.md from this script's layout, then check).
"""
import hashlib
import hmac
import pathlib
import re
import struct
import sys

KEY = bytes(range(32))
NONCE = bytes(range(0xA0, 0xB0))
SESSION = bytes(range(0xC0, 0xD0))
HERE = pathlib.Path(__file__).parent
VERSION = 4
N_REJECT_REASONS = 17
# Reject-reason indices (docs/protocol.md section 6 table).
BAD_TAG, REPLAYED = 5, 14


def sign(signed: bytes) -> bytes:
    return signed + hmac.new(KEY, signed, hashlib.sha256).digest()[:16]


def header(msg_type: int) -> bytes:
    return b"OCTL" + bytes([VERSION, msg_type])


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
              stats, rejected, link, io, rejects, v4, tip, sections, discs=()):
    body = SESSION + struct.pack("<QQQQ", seq, t, last, echo)
    body += struct.pack("<BBBB", state, fault, mode, direct)
    body += struct.pack("<III", *masks)
    body += struct.pack("<fff", alpha, kdot, ldot)
    body += struct.pack("<IIIII", *stats) + struct.pack("<I", rejected)
    body += struct.pack("<BII", *link) + struct.pack("<IIIIII", *io)
    assert len(rejects) == N_REJECT_REASONS
    body += struct.pack(f"<{N_REJECT_REASONS}I", *rejects)
    # (loop_rate_hz, hellos_answered, hellos_superseded, sensor_invalid)
    body += struct.pack("<fIIQ", *v4)
    body += struct.pack("<fff", *tip)
    body += bytes([len(sections), len(discs)])
    for s in sections:
        assert len(s) == 11
        body += struct.pack("<11f", *s)
    for cx, cz, r, touching, penetrating, clearance, wrap in discs:
        body += struct.pack("<fffIIff", cx, cz, r, touching, penetrating, clearance, wrap)
    return sign(header(4) + body)


nan = float("nan")
V5_REJECTS = [0] * N_REJECT_REASONS
V5_REJECTS[BAD_TAG], V5_REJECTS[REPLAYED] = 10, 2
V6_REJECTS = [0] * N_REJECT_REASONS
v5_sections = []
for i in range(3):
    f = float(i)
    v5_sections.append([0.25 + 0.0625 * f, 2.0 - 2.0 * f, 0.25, 0.25 + 0.0625 * f, 0.3125,
                        100.0 + f, 150.5, 0.0, 0.5, 0.25, 1.0])
# (centre_x_m, centre_z_m, radius_m, touching, penetrating, min_clearance_m, wrap_rad)
v5_discs = [(0.125, 0.5, 0.0625, 0b110, 0b100, -0.001953125, 1.5),
            (-0.25, 0.375, 0.03125, 0, 0, 0.125, 0.0)]

# The fields version 4 added: loop_rate_hz, hellos_answered, hellos_superseded,
# sensor_invalid (v5: actuator 2 of section 2, bit 8, has no valid reading).
V5_V4 = (487.5, 2, 1, 0x100)
V6_V4 = (nan, 1, 0, 0)
V6_SECTION = [0.2, nan, 0.2, 0.2, 0.2, nan, nan, nan, 0.0, 0.0, 0.0]

vectors = {
    "v1_hello": hello(NONCE, 1_000_000),
    "v2_welcome": welcome(NONCE, SESSION, 3),
    # mode 1 = WrapAndPull, flags 0b001 = enable
    "v3_command": command(1, 1_020_000, 1, 0b001, 2, 0.5, -0.25, 0b111, 0b100, 0b110,
                          1.5, 2.0, 0.0625),
    # mode 0 = Direct, flags 0b1110 = estop + rearm + sweep_right
    "v4_command": command(2, 1_040_000, 0, 0b1110, 15, -1.0, 1.0, 0x8001, 0, 0,
                          0.0, 0.5, 0.0),
    # state 2 = Moving, fault 0 = None
    "v5_telemetry": telemetry(7, 5_000_000, 1, 1_020_000, 2, 0, 1, 2, (0b111, 0b100, 0b110),
                              1.5, 2.0, 0.0625, (2000, 2150, 4800, 3, 90), 12,
                              (0, 2, 1_500), (4, 1, 60_000, 45_000, 2, 3), V5_REJECTS,
                              V5_V4, (0.125, -0.5, 0.75), v5_sections, v5_discs),
    # state 4 = Fault, fault 3 = EStop; link_flags 7 = commands_late + sweep_right +
    # estop_vents; NaN = n/a
    "v6_telemetry": telemetry(8, 5_600_000, 2, 1_040_000, 4, 3, 0, 0, (1, 0, 0),
                              0.0, 0.5, 0.0, (0, 0, 0, 0, 0), 0, (7, 7, 150_000), (0, 0, 0, 0, 0, 0),
                              V6_REJECTS, V6_V4, (0.0, 0.0, 0.6), [V6_SECTION] * 3),
}

ok = True
DOC_PATH = (HERE / "../../../../docs/protocol.md").resolve()


def wrapped(hexstr, width=64):
    return "\n".join(hexstr[i:i + width] for i in range(0, len(hexstr), width))


if "--write" in sys.argv[1:]:
    # Rewrite each vector file, and replace the hex block that follows each vector's
    # heading ("**V5 Telemetry**" ...) in section 12 of the spec.
    doc = DOC_PATH.read_text()
    for i, (name, datagram) in enumerate(vectors.items(), start=1):
        (HERE / f"{name}.hex").write_text(datagram.hex() + "\n")
        head = doc.index(f"**V{i} ")
        start = doc.index("```\n", head) + 4
        end = doc.index("```", start)
        doc = doc[:start] + wrapped(datagram.hex()) + "\n" + doc[end:]
        print(f"wrote {name} ({len(datagram)} bytes)")
    DOC_PATH.write_text(doc)


def check(what, good, detail=""):
    global ok
    print(f"{what}: {'ok' if good else 'MISMATCH'}")
    if not good:
        ok = False
        if detail:
            print(f"  {detail}")


# --- The spec itself: docs/protocol.md --------------------------------------------------
# 1. The hex blocks of section 12 are the .hex files (so doc, files, Python and Rust agree).
DOC = DOC_PATH.read_text()
blocks = ["".join(b.split()) for b in re.findall(r"```\n([0-9a-f\n]+)```", DOC)]
for name in vectors:
    want = (HERE / f"{name}.hex").read_text().strip()
    check(f"docs/protocol.md lists {name}", want in blocks)

# 2. The layout tables of section 4, read as a client author would, rebuild every vector:
#    offsets must be contiguous, sizes must match the types, and packing the vector's
#    field values in table order must give the same bytes.
SIZES = {"u8": 1, "u32": 4, "u64": 8, "f32": 4}
FMT = {"u8": "<B", "u32": "<I", "u64": "<Q", "f32": "<f"}


def doc_table(heading):
    """Rows (offset, size, field, type) of the first table after `heading`."""
    start = DOC.index(heading)
    rows = []
    for line in DOC[start:].splitlines()[1:]:
        if rows and not line.startswith("|"):
            break
        cells = [c.strip().strip("`") for c in line.strip().strip("|").split("|")]
        if len(cells) >= 3 and re.fullmatch(r"[0-9]+", cells[0]):
            size = int(cells[1]) if cells[1].isdigit() else cells[1]  # "44·n"
            rows.append((int(cells[0]), size, cells[2], cells[3] if len(cells) > 3 else ""))
        elif len(cells) >= 3 and re.match(r"[0-9]+\+", cells[0]):  # "241+44n | 16 | tag"
            rows.append((cells[0], cells[1], cells[2], cells[3]))
    return rows


def pack(ty, size, value):
    kind = ty.split(",")[0].strip().split(" ")[0]
    m = re.match(r"([0-9]+) × (u32|f32)", ty)  # "3 × f32, m", "17 × u32"
    if m:
        count, kind = int(m.group(1)), m.group(2)
        assert count * SIZES[kind] == size, (ty, size)
        return struct.pack(f"<{count}{FMT[kind][1]}", *value)
    if kind in FMT:
        assert SIZES[kind] == size, (ty, size)
        return struct.pack(FMT[kind], value)
    assert len(value) == size, (ty, size)
    return bytes(value)


def build_from_doc(msg_type, heading, values, sections=(), discs=()):
    out = b"OCTL" + bytes([VERSION, msg_type])
    for off, size, field, ty in doc_table(heading):
        if field == "tag":
            break
        if field == "sections":
            rec_rows = doc_table("Section record")
            for s in sections:
                rec = b""
                for roff, rsize, rfield, unit in rec_rows:
                    assert roff == len(rec), (rfield, roff)
                    vals = s[rfield.split("[")[0]]
                    rec += struct.pack(f"<{rsize // 4}f", *(vals if isinstance(vals, list) else [vals]))
                out += rec
            continue
        if field == "discs":
            rec_rows = doc_table("Disc record")
            for d in discs:
                rec = b""
                for roff, rsize, rfield, ty in rec_rows:
                    assert roff == len(rec), (rfield, roff)
                    rec += pack(ty, rsize, d[rfield])
                out += rec
            continue
        assert off == len(out), f"{heading}: {field} at {off}, expected {len(out)}"
        out += pack(ty, size, values[field])
    return out + hmac.new(KEY, out, hashlib.sha256).digest()[:16]


def sec(v):
    return {"length_m": v[0], "signed_curvature_per_m": v[1], "actuator_lengths_m": v[2:5],
            "pressures_kpa": v[5:8], "valve_commands": v[8:11]}


def cmd_values(seq, sent, mode, flags, direct, sx, sy, act, tun, wrap, alpha, kdot, ldot):
    return {"session": SESSION, "sequence": seq, "sent_at_us": sent, "mode": mode,
            "flags": flags, "direct_section": direct, "stick_x": sx, "stick_y": sy,
            "active_sections": act, "tuned_sections": tun, "wrapping_sections": wrap,
            "alpha": alpha, "max_curvature_rate_per_m_s": kdot, "max_length_rate_m_s": ldot}


def tel_values(seq, t, last, echo, state, fault, mode, direct, masks, alpha, kdot, ldot,
               stats, rejected, link, io, rejects, v4, tip, n, d):
    return {"session": SESSION, "sequence": seq, "rcs_time_us": t,
            "last_applied_command": last, "echo_sent_at_us": echo, "state": state,
            "fault": fault, "mode": mode, "direct_section": direct,
            "active_sections": masks[0], "tuned_sections": masks[1],
            "wrapping_sections": masks[2], "alpha": alpha,
            "max_curvature_rate_per_m_s": kdot, "max_length_rate_m_s": ldot,
            "period_p50_us": stats[0], "period_p99_us": stats[1], "period_max_us": stats[2],
            "overruns": stats[3], "wake_latency_p99_us": stats[4], "rejected": rejected,
            "link_flags": link[0], "delayed": link[1], "last_excess_delay_us": link[2],
            "valve_write_failures": io[0], "sensor_read_failures": io[1],
            "bus_rx_frames": io[2], "bus_tx_frames": io[3], "bus_timeouts": io[4],
            "bus_errors": io[5],
            "reject_counts": rejects, "loop_rate_hz": v4[0], "hellos_answered": v4[1],
            "hellos_superseded": v4[2], "sensor_invalid": v4[3],
            "tip_m": tip, "section_count": n, "disc_count": d}


def disc(v):
    return dict(zip(["centre_x_m", "centre_z_m", "radius_m", "touching", "penetrating",
                     "min_clearance_m", "wrap_rad"], v))


from_doc = {
    "v1_hello": build_from_doc(1, "### 4.1 Hello", {"client_nonce": NONCE, "client_time_us": 1_000_000}),
    "v2_welcome": build_from_doc(2, "### 4.2 Welcome", {"client_nonce": NONCE, "session": SESSION, "section_count": 3}),
    "v3_command": build_from_doc(3, "### 4.3 Command", cmd_values(1, 1_020_000, 1, 1, 2, 0.5, -0.25, 7, 4, 6, 1.5, 2.0, 0.0625)),
    "v4_command": build_from_doc(3, "### 4.3 Command", cmd_values(2, 1_040_000, 0, 14, 15, -1.0, 1.0, 0x8001, 0, 0, 0.0, 0.5, 0.0)),
    "v5_telemetry": build_from_doc(4, "### 4.4 Telemetry", tel_values(
        7, 5_000_000, 1, 1_020_000, 2, 0, 1, 2, (7, 4, 6), 1.5, 2.0, 0.0625,
        (2000, 2150, 4800, 3, 90), 12, (0, 2, 1_500), (4, 1, 60_000, 45_000, 2, 3), V5_REJECTS,
        V5_V4, (0.125, -0.5, 0.75), 3, 2), [sec(s) for s in v5_sections], [disc(d) for d in v5_discs]),
    "v6_telemetry": build_from_doc(4, "### 4.4 Telemetry", tel_values(
        8, 5_600_000, 2, 1_040_000, 4, 3, 0, 0, (1, 0, 0), 0.0, 0.5, 0.0, (0, 0, 0, 0, 0), 0,
        (7, 7, 150_000), (0, 0, 0, 0, 0, 0), V6_REJECTS,
        V6_V4, (0.0, 0.0, 0.6), 3, 0), [sec(V6_SECTION)] * 3),
}
lengths = {"v1_hello": 46, "v2_welcome": 55, "v3_command": 89, "v4_command": 89,
           "v5_telemetry": 257 + 44 * 3 + 28 * 2, "v6_telemetry": 257 + 44 * 3}
for name, d in from_doc.items():
    check(f"{name} rebuilt from the section 4 tables", d == vectors[name],
          f"doc tables give {d.hex()}")
    check(f"{name} has the section 3 length", len(d) == lengths[name])

# --- The vector files, built from the layout above ---------------------------------------
for name, datagram in vectors.items():
    expected = (HERE / f"{name}.hex").read_text().strip()
    got = datagram.hex()
    status = "ok" if got == expected else "MISMATCH"
    ok &= got == expected
    print(f"{name}: {len(datagram)} bytes {status}")
    if got != expected:
        print(f"  expected {expected}\n  got      {got}")
sys.exit(0 if ok else 1)
