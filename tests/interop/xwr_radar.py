"""Send xwr's own IWR1843/AWR1843 configuration to the radar CLI emulator on a pty.

Opens `--port` (the emulator's pty) with xwr's `AWR1843` radar class at the demo's 115,200 baud, runs
its `setup()` (sensorStop, flushCfg, dfeDataOutputMode, adcCfg, adcbufCfg, profileCfg, channelCfg,
chirpCfg x3, frameCfg, compRangeBiasAndRxChanPhase, lvdsStreamCfg, lowPower and the demo's
boilerplate), then `start()` and `stop()`. xwr raises `XWRError` on any answer that is not `Done` (or
one of the forms it tolerates) and `TimeoutError` when no prompt comes back; either makes this script
exit 1 with the command and the answer on stderr.

Prints one JSON line on stdout: {"sent": [every line xwr sent, in order], "answers": [xwr's reading
of each answer, in order]}.
"""

import argparse
import json
import logging
import sys

from xwr.radar import AWR1843, XWRError


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--port", required=True, help="path of the emulator's pty")
    parser.add_argument("--baud", type=int, default=115200)
    parser.add_argument("--timeout-s", type=float, default=10.0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)

    answers = []

    class Answers(logging.Handler):
        # xwr logs its reading of every answer as "Response: ..." at debug level.
        def emit(self, record: logging.LogRecord) -> None:
            message = record.getMessage()
            if message.startswith("Response: "):
                answers.append(message[len("Response: "):])

    xwr_log = logging.getLogger("xwr/AWR1843")
    xwr_log.setLevel(logging.DEBUG)
    xwr_log.addHandler(Answers())
    xwr_log.propagate = False

    radar = AWR1843(port=args.port, baudrate=args.baud)
    sent = []
    send = radar.send

    def recording_send(cmd: str, timeout: float = args.timeout_s) -> None:
        # xwr splits multi-line strings and calls send() per line; record the leaves only.
        if "\n" not in cmd:
            sent.append(cmd)
        send(cmd, timeout=min(timeout, args.timeout_s))

    radar.send = recording_send
    step = "setup"
    try:
        radar.setup()
        step = "start"
        radar.start()
        step = "stop"
        radar.stop()
    except XWRError as exc:
        last = sent[-1] if sent else "?"
        print(f"xwr_radar: xwr rejected the answer to '{last}' during {step}: {exc}", file=sys.stderr)
        sys.exit(1)
    except TimeoutError:
        last = sent[-1] if sent else "?"
        print(f"xwr_radar: no prompt after '{last}' within {args.timeout_s} s during {step}",
              file=sys.stderr)
        sys.exit(1)
    print(json.dumps({"sent": sent, "answers": answers}))


if __name__ == "__main__":
    main()
