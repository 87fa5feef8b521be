#!/usr/bin/env python3
"""Independent reader and writer of candump logs, for stance's fixtures (not run by CI).

Uses python-can (``pip install python-can``; written against 4.6) as the reference
implementation of the can-utils log format:

(a) reads ``stance_written.candump`` (recorded by can-io's cycle and frame-log writer, see
    processes/can-io/tests/it/frame_log.rs) with ``can.CanutilsLogReader`` and dumps every
    message to ``stance_written.python-can.json``;
(b) writes ``python_written.candump`` with ``can.CanutilsLogWriter`` from the known frame
    list below, dumps that list to ``python_written.frames.json`` (the truth a replay must
    reproduce) and python-can's own reading of the file to
    ``python_written.python-can.json``.

The Rust tests (shared/canbus/tests/it/candump_fixture.rs, tests/tests/it/can_tools.rs) check
stance's parser and ``stance can replay`` against these files.

    python3 scripts/candump_fixture.py            # writes into tests/fixtures/candump/
"""

import argparse
import json
import os
import sys

try:
    import can
except ImportError:  # pragma: no cover
    sys.exit("candump_fixture.py needs python-can: pip install python-can")

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_DIR = os.path.join(HERE, "..", "tests", "fixtures", "candump")

# (t since start in s, id, extended, remote, fd, brs, error, is_rx, data hex, dlc for remote)
T0 = 1700000100.0
FRAMES = [
    # knee (id 1) enter motor mode, its reply on the host id 0
    (0.000000, 0x001, False, False, False, False, False, False, "FFFFFFFFFFFFFFFC", None),
    (0.000180, 0x000, False, False, False, False, False, True, "017FFF7FF7FF1E00", None),
    # knee torque command (kp = kd = 0), reply
    (0.001000, 0x001, False, False, False, False, False, False, "7FFF7FF000000900", None),
    (0.001210, 0x000, False, False, False, False, False, True, "0180107F083F1F00", None),
    # LoadCell_Force 0x110: Fx = 12.3 N, Fy = -4.5 N, Fz = -600.0 N, counter 1
    (0.001300, 0x110, False, False, False, False, False, True, "7B00D3FF90E80100", None),
    # ThighImu_Gyro 0x120 (big endian): 1.5, -0.25, 0.03 rad/s
    (0.002000, 0x120, False, False, False, False, False, True, "05DCFF06001E", None),
    # Insole_Pressure 0x130, CAN FD with bit-rate switch, 12 bytes
    (0.002500, 0x130, False, False, True, True, False, True, "0A80C0FF0F00010008D4BB04", None),
    # an id nobody uses, an extended id, a remote request, an empty frame
    (0.003000, 0x555, False, False, False, False, False, True, "AB", None),
    (0.004000, 0x18FF0001, True, False, False, False, False, True, "0102030405060708", None),
    (0.005000, 0x123, False, True, False, False, False, True, "", 4),
    (0.005500, 0x7FF, False, False, False, False, False, True, "", None),
    # a 20 ms gap, then a bus error frame and the knee's exit motor mode
    (0.025500, 0x000, False, False, False, False, True, True, "", None),
    (0.026000, 0x001, False, False, False, False, False, False, "FFFFFFFFFFFFFFFD", None),
]


def message_json(m):
    return {
        "timestamp": m.timestamp,
        "timestamp_us": int(round(m.timestamp * 1e6)),
        "arbitration_id": m.arbitration_id,
        "is_extended_id": m.is_extended_id,
        "is_remote_frame": m.is_remote_frame,
        "is_error_frame": m.is_error_frame,
        "is_fd": m.is_fd,
        "bitrate_switch": m.bitrate_switch,
        "error_state_indicator": m.error_state_indicator,
        "is_rx": m.is_rx,
        "dlc": m.dlc,
        "data": bytes(m.data or b"").hex().upper(),
        "channel": m.channel,
    }


def read(path):
    with can.CanutilsLogReader(path) as r:
        return [message_json(m) for m in r]


def dump(obj, path):
    with open(path, "w", encoding="utf-8") as f:
        json.dump(obj, f, indent=1)
        f.write("\n")
    print(f"wrote {path} ({len(obj)} messages)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dir", default=DEFAULT_DIR, help="fixture directory")
    args = ap.parse_args()
    d = os.path.abspath(args.dir)
    print(f"python-can {can.__version__}")

    # (a) stance's log, read by python-can.
    stance_log = os.path.join(d, "stance_written.candump")
    dump(read(stance_log), os.path.join(d, "stance_written.python-can.json"))

    # (b) a log written by python-can from a known frame list.
    msgs = []
    for t, i, ext, rtr, fd, brs, err, rx, hexdata, rdlc in FRAMES:
        data = bytes.fromhex(hexdata)
        kw = {}
        if rtr:
            kw["dlc"] = rdlc
        msgs.append(
            can.Message(
                timestamp=T0 + t,
                arbitration_id=i,
                is_extended_id=ext,
                is_remote_frame=rtr,
                is_fd=fd,
                bitrate_switch=brs,
                is_error_frame=err,
                is_rx=rx,
                data=None if rtr else data,
                channel="can0",
                check=True,
                **kw,
            )
        )
    py_log = os.path.join(d, "python_written.candump")
    with can.CanutilsLogWriter(py_log, channel="can0") as w:
        for m in msgs:
            w.on_message_received(m)
    print(f"wrote {py_log}")
    dump([message_json(m) for m in msgs], os.path.join(d, "python_written.frames.json"))
    dump(read(py_log), os.path.join(d, "python_written.python-can.json"))


if __name__ == "__main__":
    main()
