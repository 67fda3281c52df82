#!/usr/bin/python3
"""Seeds for the frame-decoder fuzzer: one valid frame of each type and joint count, written
with the layout of docs/usb_protocol.md (CRC-32 as zlib computes it), into
tests/fuzz/corpus/frame_decoder/."""

import struct
import zlib
from pathlib import Path

OUT = Path(__file__).resolve().parents[2] / "tests/fuzz/corpus/frame_decoder"


def frame(kind, seq, payload):
    body = struct.pack("<HBBHH", 0x5146, 1, kind, seq, len(payload)) + payload
    return body + struct.pack("<I", zlib.crc32(body))


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    seeds = {"hello": frame(0x01, 1, bytes([1, 0, 0, 0])),
             "hello_reply": frame(0x81, 2, struct.pack("<BBHI16sII", 1, 4, 50, 0xC0FFEE, b"QARM-EMU-0001", 4096, 1))}
    for n in (1, 4, 8):
        seeds[f"command_{n}"] = frame(0x02, 3, struct.pack("<BBH", 1, 1, 0) + b"".join(
            struct.pack("<h", 100 * i - 300) for i in range(n)))
        seeds[f"state_{n}"] = frame(0x82, 4, struct.pack("<HHIB3x", 3, 4, 123456, 1) + b"".join(
            struct.pack("<iihhH", 1000 * i - 2048, -500 + i, 12, 300, 0) for i in range(n)))
    for name, data in seeds.items():
        (OUT / name).write_bytes(data)
    print(f"{len(seeds)} seeds in {OUT}")


if __name__ == "__main__":
    main()
