"""Independent PNG reader (zlib + numpy, no libpng): prints JSON with the
size, colour type, bit depth and pixel statistics of an 8-bit RGB/RGBA/grey
PNG, so the C++ tests check their pictures with a second implementation.

usage: png_stats.py FILE.png [BACKGROUND_R,G,B]
"""
import json
import struct
import sys
import zlib

import numpy as np


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit("not a PNG")
    pos, idat, ihdr, seen_end = 8, b"", None, False
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        if zlib.crc32(kind + body) & 0xFFFFFFFF != crc:
            raise SystemExit("bad CRC in chunk %r" % kind)
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            seen_end = True
            break
        pos += 12 + length
    if ihdr is None or not seen_end:
        raise SystemExit("missing IHDR or IEND")
    width, height, depth, ctype, _, _, interlace = ihdr
    if depth != 8 or interlace != 0 or ctype not in (0, 2, 6):
        raise SystemExit("unsupported PNG: depth %d type %d interlace %d" % (depth, ctype, interlace))
    channels = {0: 1, 2: 3, 6: 4}[ctype]
    raw = zlib.decompress(idat)
    stride = width * channels
    if len(raw) != height * (stride + 1):
        raise SystemExit("IDAT has %d bytes, expected %d" % (len(raw), height * (stride + 1)))
    out = np.zeros((height, stride), dtype=np.int32)
    prev = np.zeros(stride, dtype=np.int32)
    bpp = channels
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=y * (stride + 1) + 1).astype(np.int32)
        if f == 0:
            cur = line
        elif f == 2:
            cur = (line + prev) & 255
        else:
            cur = np.zeros(stride, dtype=np.int32)
            for x in range(stride):
                a = cur[x - bpp] if x >= bpp else 0
                b = prev[x]
                c = prev[x - bpp] if x >= bpp else 0
                if f == 1:
                    p = a
                elif f == 3:
                    p = (a + b) >> 1
                elif f == 4:
                    pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                    p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                else:
                    raise SystemExit("bad filter %d" % f)
                cur[x] = (line[x] + p) & 255
        out[y] = cur
        prev = cur
    img = out.reshape(height, width, channels)[:, :, :3] if channels >= 3 else np.repeat(out.reshape(height, width, 1), 3, axis=2)
    return width, height, ctype, depth, img


def main():
    width, height, ctype, depth, img = read_png(sys.argv[1])
    background = None
    if len(sys.argv) > 2:
        background = np.array([int(v) for v in sys.argv[2].split(",")])
    lum = img.mean(axis=2)
    stats = {
        "width": width,
        "height": height,
        "color_type": ctype,
        "bit_depth": depth,
        "mean": float(lum.mean()),
        "std": float(lum.std()),
        "distinct": int(len(np.unique(img.reshape(-1, 3), axis=0))),
    }
    if background is not None:
        differs = np.any(img != background, axis=2)
        stats["foreground_fraction"] = float(differs.mean())
    print(json.dumps(stats))


if __name__ == "__main__":
    main()
