# An uncompressed scanline OpenEXR file written byte by byte (arlux's own writer refuses NaN and Inf), for
# the tests of maps that hold them.
# usage: exr_write.py OUT.exr W H MODE   (MODE: nan = every texel NaN, some = one row Inf, black = 0, else 1.0)
import struct, sys
out, w, h, mode = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
def attr(name, typ, value): return name.encode() + b"\0" + typ.encode() + b"\0" + struct.pack("<i", len(value)) + value
ch = b"".join(c.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for c in "BGR") + b"\0"
box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
head = b"\x76\x2f\x31\x01" + struct.pack("<i", 2)
head += attr("channels", "chlist", ch) + attr("compression", "compression", b"\0") + attr("dataWindow", "box2i", box)
head += attr("displayWindow", "box2i", box) + attr("lineOrder", "lineOrder", b"\0")
head += attr("pixelAspectRatio", "float", struct.pack("<f", 1)) + attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0))
head += attr("screenWindowWidth", "float", struct.pack("<f", 1)) + b"\0"
chunks, at = [], len(head) + 8 * h
for y in range(h):
    v = float("nan") if mode == "nan" else float("inf") if (mode == "some" and y == 0) else 0.0 if mode == "black" else 1.0
    data = struct.pack("<%df" % (3 * w), *([v] * (3 * w)))
    chunks.append(struct.pack("<ii", y, len(data)) + data)
offsets = []
for c in chunks: offsets.append(at); at += len(c)
open(out, "wb").write(head + b"".join(struct.pack("<Q", o) for o in offsets) + b"".join(chunks))
