#!/usr/bin/env python3
"""Write seed inputs for the `solvers` fuzz target (see fuzz/src/harness.rs, `decode`).

Layout: header byte (n = 1 + h % 5, m = 1 + (h // 5) % 3, p = 1 + (h // 15) % 3), flag byte
(weight modes: Q = f & 3, R = (f >> 2) & 3, V = (f >> 4) & 3 with 3 = multiple of I; bit 6 set:
K is absolute, else a perturbation of K*; bit 7: complex pole pairs), then A, B, C, Q, R, V, K,
lambda, epsilon and the poles. Every number here is written raw (tag 255 + 8 bytes LE).
"""
import struct, pathlib

def num(x):
    return bytes([255]) + struct.pack('<d', x)

def seed(n, m, p, flags, a, b, c, q, r, v, k, lam, eps, poles):
    h = (n - 1) + 5 * (m - 1) + 15 * (p - 1)
    out = bytes([h, flags])
    for mat in (a, b, c, q, r, v, k):
        for row in mat:
            for x in row:
                out += num(x)
    for x in [lam, eps] + poles:
        out += num(x)
    return out

S = 0x3F  # scalar weights, K a perturbation of K*
seeds = {
    # The paper's intuitive example (Section V-A).
    'intuitive': seed(2, 1, 1, S, [[0, 1], [0, 0]], [[1], [1]], [[1, 0]], [[0.2]], [[1]], [[1]],
                      [[0, 0]], 0.01, 1e-4, [-1, -2]),
    # Stabilizable, not controllable.
    'uncontrollable': seed(2, 1, 1, S, [[-1, 0], [0, 1]], [[0], [1]], [[1, 1]], [[1]], [[1]], [[1]],
                           [[0.1, 0.1]], 0.1, 1e-3, [-1, -3]),
    # Oscillator with a tiny state weight: closed loop near the imaginary axis.
    'near_axis': seed(2, 2, 1, S, [[0, 1], [-1, 0]], [[1, 0], [0, 1]], [[1, 0]], [[1e-16]], [[1]],
                      [[1]], [[0, 0], [0, 0]], 1e-3, 1e-9, [-1, -2]),
    # Ill-conditioned R and V (full-matrix modes would need more bytes; diagonal modes: 1).
    'ill_conditioned': seed(3, 2, 2, 0x15, [[0, 1, 0], [0, 0, 1], [-1, -2, -3]],
                            [[1, 0], [0, 1], [1, 1]], [[1, 0, 0], [0, 0, 1]],
                            [[1, 1, 1]], [[1, 1e-12]], [[1, 1, 1e-12]], [[0, 0, 0], [0, 0, 0]],
                            1e6, 1e-9, [-1, -2, -3]),
}
d = pathlib.Path(__file__).parent / 'solvers'
d.mkdir(exist_ok=True)
for name, data in seeds.items():
    (d / name).write_bytes(data)
print(f'wrote {len(seeds)} seeds to {d}')
