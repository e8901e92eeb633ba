"""Drive `radartrack emulate-dca` with xwr's own DCA1000EVM class (a client nobody on the project wrote).

Brings the emulated card up the way xwr does (`setup`: SYSTEM_ALIVENESS, READ_FPGA_VERSION,
CONFIG_RECORD, CONFIG_FPGA, SYSTEM_ALIVENESS), starts a recording, receives frames with xwr's
`stream` (its C receiver), stops the recording, and prints one JSON line on stdout:

    {"version": [major, minor, playback], "frames": [{"complete": bool, "dropped_bytes": n,
     "equal_to_sent": bool}, ...], "stop_reply": {...}}

With `--received FILE` the frames are also written back to back to FILE.

The emulator wrote what it sent to `--sent FILE`. Without `--allow-loss` every frame must be complete
and byte-equal to the sent frame; with it, every frame xwr calls complete must still be byte-equal
(the caller checks the incomplete ones against the emulator's dropped byte ranges). On any mismatch
the script prints the reason on stderr and exits 1.

xwr's limit, documented here rather than worked around in the emulator: the real card sends an
unsolicited SYSTEM_ERROR (0x0A) status packet with REC_COMPLETED to the host's config port when a
recording ends, and xwr's `_config_request` takes the next datagram on that socket as the reply to
whatever it sent, without looking at the command code. So the `stop()` after a finished recording
reads the status packet instead of RECORD_STOP's reply and raises `DCAError` (status 0x100 is not 0),
and RECORD_STOP's real reply is still waiting in the socket. The script records both datagrams.
"""

import argparse
import json
import logging
import struct
import sys
import time

from xwr.capture import DCA1000EVM
from xwr.capture.api import DCAError


def fail(message: str) -> None:
    print(f"xwr_capture: {message}", file=sys.stderr)
    sys.exit(1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--host-ip", default="127.0.0.1")
    parser.add_argument("--card-ip", default="127.0.0.2")
    parser.add_argument("--config-port", type=int, required=True)
    parser.add_argument("--data-port", type=int, required=True)
    parser.add_argument("--frame-bytes", type=int, required=True)
    parser.add_argument("--frames", type=int, required=True, help="frames the emulator streams")
    parser.add_argument("--delay-us", type=float, default=25.0)
    parser.add_argument("--sent", required=True, help="file of the bytes the emulator sent")
    parser.add_argument("--received", help="write the received frames here")
    parser.add_argument("--allow-loss", action="store_true")
    parser.add_argument("--timeout-s", type=float, default=3.0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)

    dca = DCA1000EVM(
        sys_ip=args.host_ip, fpga_ip=args.card_ip, data_port=args.data_port,
        config_port=args.config_port, timeout=args.timeout_s)
    try:
        dca.setup(delay=args.delay_us)
        version = dca.read_fpga_version()
        dca.flush()
        dca.start()
    except (TimeoutError, OSError, DCAError) as exc:
        fail(f"bringing the emulated card up failed: {exc!r}")

    # xwr's receiver reports each frame's zero-filled byte count only to its warning hook; record it.
    dropped_counts = []
    warn_dropped = dca._warn_dropped

    def record_dropped(dropped: int) -> None:
        dropped_counts.append(dropped)
        warn_dropped(dropped)

    dca._warn_dropped = record_dropped

    frames = []
    received = open(args.received, "wb") if args.received else None
    deadline = time.monotonic() + 60.0
    # `stream` returns after `timeout` seconds without data: the emulator stops after N frames.
    for frame in dca.stream([args.frame_bytes // 2]):
        data = bytes(frame.data)
        if len(data) != args.frame_bytes:
            fail(f"frame {len(frames)} has {len(data)} bytes, expected {args.frame_bytes}")
        dropped = 0 if frame.complete else (dropped_counts.pop(0) if dropped_counts else -1)
        frames.append({"complete": bool(frame.complete), "dropped_bytes": dropped, "data": data})
        if received:
            received.write(data)
        if len(frames) > args.frames:
            fail(f"xwr produced more frames ({len(frames)}) than the emulator streams ({args.frames})")
        if time.monotonic() > deadline:
            fail("no end of stream within 60 s")
    if received:
        received.close()

    # The end-of-recording status packet is already in the config socket: see the module docstring.
    stop_reply = {"xwr_raised": None, "next_datagram": None}
    try:
        dca.stop()
    except DCAError as exc:
        stop_reply["xwr_raised"] = str(exc)
    except TimeoutError:
        fail("RECORD_STOP got no answer at all")
    dca.config_socket.settimeout(1.0)
    try:
        raw, _ = dca.config_socket.recvfrom(2048)
        header, code, status, footer = struct.unpack("<HHHH", raw)
        stop_reply["next_datagram"] = {"code": code, "status": status,
                                       "well_formed": header == 0xA55A and footer == 0xEEAA}
    except (TimeoutError, OSError, struct.error):
        pass

    with open(args.sent, "rb") as f:
        sent = f.read()
    out_frames = []
    for i, frame in enumerate(frames):
        expected = sent[i * args.frame_bytes:(i + 1) * args.frame_bytes]
        equal = frame["data"] == expected
        if frame["complete"] and not equal:
            first = next(k for k in range(len(expected)) if frame["data"][k] != expected[k]) \
                if len(expected) == len(frame["data"]) else 0
            fail(f"frame {i}: xwr calls it complete but its bytes differ from what the emulator sent "
                 f"(first difference at byte {first})")
        if not args.allow_loss and not frame["complete"]:
            fail(f"frame {i}: xwr flagged it incomplete although no loss was injected "
                 "(a receive buffer overflow on a loaded machine?)")
        out_frames.append({"complete": frame["complete"], "dropped_bytes": frame["dropped_bytes"],
                           "equal_to_sent": equal})
    if not args.allow_loss and len(frames) != args.frames:
        fail(f"xwr received {len(frames)} frames, the emulator streams {args.frames}")

    print(json.dumps({"version": list(version), "frames": out_frames, "stop_reply": stop_reply}))


if __name__ == "__main__":
    main()
