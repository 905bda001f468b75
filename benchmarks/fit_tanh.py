"""The rational tanh of snnpb/engines/fused_pass.c: fits it, and prints its coefficients and its errors
in float32 beside those of the [13/6] rational of the Eigen library.

    python benchmarks/fit_tanh.py

tanh(x) ~ x P(x^2) / Q(x^2) on [0, 7.905] (the clamp: beyond it both approximations hold their end
value, within 5 units in the last place of tanh), P of degree 4 and Q of degree 4 with Q(0) = 1,
so a [9/8] rational. Fitted for the largest relative error by iteratively reweighted least squares
on the linearised problem (x P - tanh Q, weighted by 1 / (tanh Q)), which converges near the
minimax fit. The errors are those of the float32 Horner evaluation the C code does (one rounding
per operation, without fused multiply-adds: a bound for the FMA form the compiler emits).
"""

from __future__ import annotations

import numpy as np

CLAMP = 7.90531110763549805
EIGEN_P = [
    4.89352455891786e-03,
    6.37261928875436e-04,
    1.48572235717979e-05,
    5.12229709037114e-08,
    -8.60467152213735e-11,
    2.00018790482477e-13,
    -2.76076847742355e-16,
]  # x^1, x^3, ... x^13
EIGEN_Q = [4.89352518554385e-03, 2.26843463243900e-03, 1.18534705686654e-04, 1.19825839466702e-06]  # x^0 ... x^6


def fit(m: int = 5, n: int = 5, rounds: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (P's m, Q's n with Q[0] = 1; lowest power first) of the fitted x P(x^2) / Q(x^2)."""
    x = np.sort(np.concatenate([np.linspace(1e-3, CLAMP, 40000), np.geomspace(1e-5, 1, 2000)]))
    f, x2 = np.tanh(x), x * x
    w, q = np.ones_like(x), np.ones_like(x)
    best = (None, None, np.inf)
    for _ in range(rounds):
        a = np.concatenate(
            [np.stack([x * x2**i for i in range(m)], 1), -np.stack([f * x2**j for j in range(1, n)], 1)], 1
        )
        s = np.sqrt(w) / (f * q)
        sol = np.linalg.lstsq(a * s[:, None], f * s, rcond=None)[0]
        p, d = sol[:m], np.concatenate([[1.0], sol[m:]])
        q = np.polyval(d[::-1], x2)
        err = np.abs(x * np.polyval(p[::-1], x2) / q - f) / f
        if err.max() < best[2]:
            best = (p, d, err.max())
        w = w * (err / err.max()) ** 0.7 + 1e-15
        w /= w.mean()
    return np.float32(best[0]), np.float32(best[1])


def float32_tanh(p, d, x: np.ndarray) -> np.ndarray:
    """x P(x^2) / Q(x^2) evaluated in float32 by Horner's rule, as the C code does."""
    x = np.minimum(np.float32(x), np.float32(CLAMP))
    x2 = x * x
    num = np.float32(p[-1])
    for c in p[-2::-1]:
        num = x2 * num + np.float32(c)
    den = np.float32(d[-1])
    for c in d[-2::-1]:
        den = x2 * den + np.float32(c)
    return (x * num) / den


def errors(p, d) -> tuple[float, float]:
    """Largest and mean distance from tanh, in units in the last place of float32, on [0, 9]."""
    x = np.concatenate([np.linspace(0, 9, 2_000_001)[1:], np.geomspace(1e-8, 1, 200_000)]).astype(np.float32)
    exact = np.tanh(x.astype(np.float64))
    ulps = np.abs(float32_tanh(p, d, x).astype(np.float64) - exact) / np.spacing(np.float32(exact)).astype(np.float64)
    return float(ulps.max()), float(ulps.mean())


def main():
    p, d = fit()
    for name, (a, b) in {"[9/8] fitted": (p, d), "[13/6] Eigen": (EIGEN_P, EIGEN_Q)}.items():
        worst, mean = errors(a, b)
        print(f"{name}: {worst:.1f} ulp at most, {mean:.2f} on average")
    print("P (x^1, x^3, ... x^9):", ", ".join(f"{c!r}f" for c in map(float, p)))
    print("Q (x^0, x^2, ... x^8):", ", ".join(f"{c!r}f" for c in map(float, d)))


if __name__ == "__main__":
    main()
