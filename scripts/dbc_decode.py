#!/usr/bin/env python3
"""Decode a candump -l log with a DBC file using cantools (an independent
DBC reader), printing one JSON object per frame: {"id", "signals"}.
Raw values (not scaled) are printed for signals whose value is a named
"not available" choice. Used by tests/tests/dbc.rs; also handy by hand:
    target/py/bin/python scripts/dbc_decode.py shared/canid.dbc runs/bound/bus.log | head
"""
import json
import re
import sys

import cantools

LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3})#([0-9A-Fa-f]*)$")


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: dbc_decode.py CANID.DBC CANDUMP.LOG")
    db = cantools.database.load_file(sys.argv[1])
    with open(sys.argv[2]) as log:
        for number, line in enumerate(log, 1):
            m = LINE.match(line.strip())
            if not m:
                sys.exit(f"{sys.argv[2]}:{number}: not a candump -l line: {line!r}")
            frame_id = int(m.group(3), 16)
            data = bytes.fromhex(m.group(4))
            message = db.get_message_by_frame_id(frame_id)
            values = message.decode(data, decode_choices=False, scaling=True)
            print(json.dumps({"time": m.group(1), "id": frame_id,
                              "signals": {k: float(v) for k, v in values.items()}}))


if __name__ == "__main__":
    main()
