"""Independent check of config/octarm-valve-node.eds and config/octarm-valves.dbc against
the Rust code, with PyPI's canopen (EDS parser) and cantools (DBC codec).

Usage: check_eds_dbc.py EDS DBC DUMP.json
DUMP.json (written by crates/rcs/tests/eds_dbc.rs):
  "od": [[index, sub, value, length, access], ...]  every entry the node's SDO server answers
  "frames": [{"id": ..., "data": "hex", "expect": {"Signal": value, ...}, "tol": ...}, ...]
"""
import json
import sys

import canopen
import cantools

SIZES = {0x0001: 1, 0x0002: 1, 0x0003: 2, 0x0004: 4, 0x0005: 1, 0x0006: 2, 0x0007: 4}
# Values the node samples or sets at run time (the EDS gives the power-on default 0).
LIVE = {0x6401, 0x6411}

eds, dbc, dump = sys.argv[1], sys.argv[2], json.load(open(sys.argv[3]))
errors = []

od = canopen.import_od(eds, node_id=1)
rust = {(i, s): (v, n, a) for i, s, v, n, a in dump["od"]}
seen = set()
for obj in od.values():
    entries = [(obj.index, 0, obj)] if isinstance(obj, canopen.objectdictionary.ODVariable) else [
        (obj.index, sub.subindex, sub) for sub in obj.values()
    ]
    for index, sub, var in entries:
        key = (index, sub)
        seen.add(key)
        name = f"{index:04X}h:{sub} {var.name}"
        if key not in rust:
            errors.append(f"{name}: in the EDS but the node's SDO server does not answer it")
            continue
        value, length, access = rust[key]
        if SIZES.get(var.data_type) != length:
            errors.append(f"{name}: EDS type 0x{var.data_type:04X} is {SIZES.get(var.data_type)} bytes, node answers {length}")
        if var.access_type != access:
            errors.append(f"{name}: EDS access {var.access_type}, node {access}")
        if index not in LIVE and var.default is not None:
            default = var.default
            if var.data_type in (0x0002, 0x0003, 0x0004):
                default &= (1 << (8 * length)) - 1
            if default != value:
                errors.append(f"{name}: EDS default {default:#x}, node value {value:#x}")
for key in rust:
    if key not in seen:
        errors.append(f"{key[0]:04X}h:{key[1]}: the node answers it but the EDS does not list it")
print(f"EDS: {len(seen)} entries compared with the node's object dictionary")

db = cantools.database.load_file(dbc)
for f in dump["frames"]:
    data = bytes.fromhex(f["data"])
    msg = db.get_message_by_frame_id(f["id"])
    decoded = msg.decode(data, decode_choices=False)
    for sig, want in f["expect"].items():
        got = decoded[sig]
        if abs(got - want) > f["tol"]:
            errors.append(f"{msg.name} {sig}: cantools decodes {got}, the code means {want}")
    # And cantools encodes the same bytes back.
    again = msg.encode(decoded, scaling=True, strict=False)
    if again != data:
        errors.append(f"{msg.name}: cantools re-encodes {again.hex()} for {data.hex()}")
print(f"DBC: {len(dump['frames'])} frames of the Rust encoder decoded by cantools")

if errors:
    print("\n".join(errors))
    sys.exit(1)
print("EDS and DBC agree with the code")
