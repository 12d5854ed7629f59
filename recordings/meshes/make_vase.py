"""Writes vase.obj: a 12 cm vase (a solid of revolution, open at the top, walls 4 mm thick), z up,
standing on z = 0 at the origin, metres. The demo's virtual object: ours, so it needs no licence.
usage: python3 make_vase.py > vase.obj"""
import math

H, SEG, ROWS, WALL = 0.12, 64, 32, 0.004


def outer(t):  # radius at height t * H: a foot, a belly, a neck, a lip
    return 0.022 + 0.016 * math.sin(math.pi * min(t / 0.8, 1.0)) ** 1.5 + 0.008 * max(0.0, t - 0.8) / 0.2


profile = [(outer(i / ROWS), H * i / ROWS) for i in range(ROWS + 1)]  # up the outside
profile += [(outer(i / ROWS) - WALL, H * i / ROWS) for i in range(ROWS, 1, -1)]  # down the inside
print("# vase.obj, written by make_vase.py")
for r, z in profile:
    for k in range(SEG):
        a = 2 * math.pi * k / SEG
        print("v %.6f %.6f %.6f" % (r * math.cos(a), r * math.sin(a), z))
print("v 0 0 0")                       # the outer bottom's centre
print("v 0 0 %.6f" % profile[-1][1])  # the inner bottom's centre
n = len(profile)
bottom, inner_bottom = n * SEG + 1, n * SEG + 2
for i in range(n - 1):
    for k in range(SEG):
        a, b = i * SEG + k + 1, i * SEG + (k + 1) % SEG + 1
        c, d = a + SEG, b + SEG
        print("f %d %d %d" % (a, b, d))
        print("f %d %d %d" % (a, d, c))
for k in range(SEG):  # the outer bottom faces down, the inner bottom up
    print("f %d %d %d" % (bottom, (k + 1) % SEG + 1, k + 1))
    last = (n - 1) * SEG
    print("f %d %d %d" % (inner_bottom, last + k + 1, last + (k + 1) % SEG + 1))
