# SPDX-License-Identifier: MIT
"""Reads the run's bus.pcapng (pcapng, LINKTYPE_I2C_LINUX records), independently of the C++
writer: block layout from the pcapng specification, record layout from Wireshark's I2C
pseudo-header (bus byte, big-endian flags, address byte, data)."""
import struct

SHB, IDB, EPB = 0x0A0D0D0A, 0x00000001, 0x00000006


def blocks(data):
    """(type, body) of every complete block; raises if the file is not pcapng."""
    assert struct.unpack("<I", data[:4])[0] == SHB, "not pcapng"
    assert struct.unpack("<I", data[8:12])[0] == 0x1A2B3C4D, "not little-endian pcapng"
    off = 0
    while off + 12 <= len(data):
        btype, total = struct.unpack("<II", data[off:off + 8])
        assert total >= 12 and total % 4 == 0 and off + total <= len(data), f"cut block at {off}"
        assert struct.unpack("<I", data[off + total - 4:off + total])[0] == total, f"bad trailer at {off}"
        yield btype, data[off + 8:off + total - 4]
        off += total
    assert off == len(data), f"{len(data) - off} trailing bytes"


def options(raw):
    out = {}
    off = 0
    while off + 4 <= len(raw):
        code, length = struct.unpack("<HH", raw[off:off + 4])
        if code == 0:
            break
        out.setdefault(code, []).append(raw[off + 4:off + 4 + length])
        off += 4 + (length + 3) // 4 * 4
    return out


def records(path):
    """Every I2C record: dict(t_ns, bus, flags, address, data, comment)."""
    with open(path, "rb") as f:
        data = f.read()
    out, linktype, tsresol = [], None, 6
    for btype, body in blocks(data):
        if btype == IDB:
            linktype = struct.unpack("<H", body[:2])[0]
            opts = options(body[8:])
            if 9 in opts:
                tsresol = opts[9][0][0]
        elif btype == EPB:
            assert linktype == 209, linktype
            _, hi, lo, cap, _ = struct.unpack("<IIIII", body[:20])
            ticks = (hi << 32) | lo
            t_ns = ticks * 10 ** (9 - tsresol) if tsresol <= 9 else ticks // 10 ** (tsresol - 9)
            pkt = body[20:20 + cap]
            opts = options(body[20 + (cap + 3) // 4 * 4:])
            out.append({"t_ns": t_ns, "bus": pkt[0] & 0x7F, "flags": struct.unpack(">I", pkt[1:5])[0],
                        "address": pkt[5] >> 1, "data": pkt[6:],
                        "comment": opts[1][0].decode() if 1 in opts else None})
    return out
