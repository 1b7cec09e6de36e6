#!/usr/bin/env python3
"""Coefficients of 2^f on [-1/2, 1/2] for the kernel's exp2 (src/sim/mod.rs, `EXP2_POLY`).

2^f = 1 + f q(f), with q a Chebyshev fit (near-minimax) of (2^f - 1) / f, so that the constant
term is exactly 1 and 2^0 = 1. Prints, per degree, the coefficients (constant first) and the
largest relative error in exact arithmetic on a fine grid. Needs mpmath.
"""
import mpmath as mp

mp.mp.dps = 50


def q(f):
    return (mp.power(2, f) - 1) / f if f != 0 else mp.log(2)


for degree in (6, 11):
    coeffs = mp.chebyfit(q, [-0.5, 0.5], degree)
    worst = max(
        abs((1 + f * mp.polyval(coeffs, f)) / mp.power(2, f) - 1)
        for f in (mp.mpf(i) / 4000 for i in range(-2000, 2001))
    )
    print(f"degree {degree}: relative error {mp.nstr(worst, 3)}")
    print("  " + ", ".join(["1.0"] + [repr(float(c)) for c in coeffs[::-1]]))
