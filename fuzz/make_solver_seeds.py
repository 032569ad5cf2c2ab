#!/usr/bin/env python3
"""Writes the seed corpus of fuzz_care_solver (corpus/fuzz_care_solver/*.bin).

The target decodes its input with libFuzzer's FuzzedDataProvider, whose integer reads take bytes
from the END of the input, most significant byte first. So a seed is built as the list of values
in the order the target reads them (see fuzz_care_solver.cpp: n, m, shape, options, then the
entries of A, B, Q's factor, R's factor, each a kind byte and its payload) and written reversed.
"""
import math
import os
import sys

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "fuzz_care_solver")


class Seed:
    def __init__(self):
        self.consumed = bytearray()  # in reading order

    def int_in_range(self, lo, hi, v):
        rng, nbytes = hi - lo, 0
        while nbytes < 8 and (rng >> (8 * nbytes)) > 0:
            nbytes += 1
        self.consumed += (v - lo).to_bytes(nbytes, "big") if nbytes else b""

    def byte(self, v):
        self.int_in_range(0, 255, v)

    def entry(self, x):
        """An entry as the cheapest kind that reproduces it exactly."""
        if x == 0:
            self.byte(0)
        elif isinstance(x, str):  # "nan", "inf", "-inf"
            if x == "nan":
                self.byte(5)
            else:
                self.byte(6)
                self.byte(1 if x == "inf" else 0)
        elif float(x).is_integer() and -8 <= x <= 8:
            self.byte(1)
            self.int_in_range(-8, 8, int(x))
        else:  # +-2^e
            m, e = math.frexp(abs(x))
            assert m == 0.5, f"{x} is not a power of two"
            self.byte(3)
            self.byte(1 if x < 0 else 0)
            self.int_in_range(-1074, 1023, e - 1)

    def matrix(self, rows):  # column-major, as the target reads
        for j in range(len(rows[0]) if rows else 0):
            for row in rows:
                self.entry(row[j])

    def data(self):
        return bytes(reversed(self.consumed))


def seed(n, m, A, B, F, D, shape=0, opts=0, extra=()):
    s = Seed()
    s.int_in_range(0, 8, n)
    s.int_in_range(0, 3, m)
    s.byte(shape)
    s.byte(opts)
    s.matrix(A)
    if not shape & 0x10:
        s.matrix(B)
    s.matrix(F)
    s.matrix(D)
    for x in extra:
        s.entry(x)
    return s.data()


I2 = [[1, 0], [0, 1]]
DI_A, DI_B = [[0, 1], [0, 0]], [[0], [1]]
DIAG, SYM, GRAM = 3, 1, 2  # Weight() modes for Q (bits 0-1) and R (bits 2-3)


def main():
    os.makedirs(OUT, exist_ok=True)
    seeds = {
        "double_integrator_schur": seed(2, 1, DI_A, DI_B, I2, [[1]], DIAG | DIAG << 2),
        "double_integrator_slicot": seed(2, 1, DI_A, DI_B, I2, [[1]], DIAG | DIAG << 2, opts=1),
        "double_integrator_unbalanced_verified_refined":
            seed(2, 1, DI_A, DI_B, I2, [[1]], DIAG | DIAG << 2, opts=2 | 4 | 3 << 3),
        "reused_workspace": seed(2, 1, DI_A, DI_B, I2, [[1]], DIAG | DIAG << 2, opts=0x20),
        "controller_warm_start":
            seed(2, 1, DI_A, DI_B, I2, [[1]], DIAG | DIAG << 2, opts=0x40,
                 extra=[0, 0.5, 0.25, 0, 0.125]),  # E column-major, then the step in x1
        "controller_with_fallback":
            seed(2, 1, [[0, 1], [-1, 0]], DI_B, [[1, 0], [0, 0]], [[1]], GRAM | DIAG << 2,
                 opts=0x40 | 0x80, extra=[1, 0, 0, 1, 2]),
        "multiprecision_96": seed(2, 1, DI_A, DI_B, I2, [[1]], DIAG | DIAG << 2, opts=0x80),
        "multiprecision_192": seed(2, 1, DI_A, DI_B, I2, [[1]], DIAG | DIAG << 2 | 0x40, opts=0x80),
        "nan_in_a": seed(2, 1, [["nan", 1], [0, 0]], DI_B, I2, [[1]], DIAG | DIAG << 2),
        "inf_in_q": seed(2, 1, DI_A, DI_B, [[1, "inf"], ["inf", 1]], [[1]], SYM | DIAG << 2),
        "singular_r": seed(2, 2, DI_A, [[1, 1], [1, 1]], I2, [[1, 1], [1, 1]], DIAG | GRAM << 2),
        "indefinite_r": seed(2, 1, DI_A, DI_B, I2, [[-1]], DIAG | 0 << 2),
        "asymmetric_q": seed(2, 1, DI_A, DI_B, [[1, 2], [0, 1]], [[1]], 0 | DIAG << 2),
        "zero_b": seed(2, 1, DI_A, None, I2, [[1]], DIAG | DIAG << 2 | 0x10),
        "unstabilisable": seed(2, 1, I2, [[1], [0]], I2, [[1]], DIAG | DIAG << 2),
        "uncontrollable_stable":
            seed(3, 1, [[1, 1, 0], [0, 2, 1], [0, 0, -1]], [[0], [1], [1]],
                 [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[1]], DIAG | DIAG << 2 | 0x20),
        "imaginary_axis": seed(2, 1, [[0, 1], [-1, 0]], DI_B, [[0, 0], [0, 0]], [[1]], GRAM | DIAG << 2),
        "huge_and_tiny":
            seed(2, 1, [[2.0**1000, 2.0**-1074], [-(2.0**1023), 2.0**-1022]], [[2.0**-1000], [2.0**900]],
                 [[2.0**500, 0], [0, 2.0**-537]], [[2.0**-1074]], GRAM | DIAG << 2),
        "n0_m0": seed(0, 0, [], [], [], [], 0),
        "n3_m0": seed(3, 0, [[-1, 0, 0], [0, -2, 0], [0, 0, -3]], [[], [], []], [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [], DIAG),
        "n1_m3": seed(1, 3, [[1]], [[1, 1, 1]], [[1]], [[2, 1, 0], [1, 2, 1], [0, 1, 2]], DIAG | SYM << 2),
        "n8_m3_integrators":
            seed(8, 3, [[1 if j == i + 1 else 0 for j in range(8)] for i in range(8)],
                 [[1 if (i, j) in ((7, 0), (5, 1), (2, 2)) else 0 for j in range(3)] for i in range(8)],
                 [[1 if i == j else 0 for j in range(8)] for i in range(8)],
                 [[1, 0, 0], [0, 1, 0], [0, 0, 1]], DIAG | DIAG << 2, opts=0x20 | 0x40),
    }
    for name, data in seeds.items():
        with open(os.path.join(OUT, name + ".bin"), "wb") as f:
            f.write(data)
    print(f"{len(seeds)} seeds in {OUT}", file=sys.stderr)


if __name__ == "__main__":
    main()
