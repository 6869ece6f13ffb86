#!/usr/bin/env python3
"""Write seed inputs for the `solvers`, `sweep_bounds` and `discrete` fuzz targets (see
fuzz/src/harness.rs, `decode_with`; `max_n` is 5, 3 and 4 for the three targets).

Layout: header byte (n = 1 + h % 5, m = 1 + (h // 5) % 3, p = 1 + (h // 15) % 3), flag byte
(weight modes: Q = f & 3, R = (f >> 2) & 3, V = (f >> 4) & 3 with 3 = multiple of I; bit 6 set:
K is absolute, else a perturbation of K*; bit 7: complex pole pairs), then A, B, C, Q, R, V, K,
lambda, epsilon, the poles and three extra numbers (sweep_bounds: second lambda, sign bit of
the second extra = also Problem 2; discrete: sample time dt, cross-weight scale). With `max_n`
the header is h = (n - 1) + max_n (m - 1) + 3 max_n (p - 1). Every number here is written raw (tag 255 + 8 bytes LE).
"""
import struct, pathlib

def num(x):
    return bytes([255]) + struct.pack('<d', x)

def seed(n, m, p, flags, a, b, c, q, r, v, k, lam, eps, poles, extra=(), max_n=5):
    assert n <= max_n
    h = (n - 1) + max_n * (m - 1) + 3 * max_n * (p - 1)
    out = bytes([h, flags])
    for mat in (a, b, c, q, r, v, k):
        for row in mat:
            for x in row:
                out += num(x)
    for x in [lam, eps] + poles + list(extra):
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
# sweep_bounds (n <= 3): the intuitive example swept at lambda = 0.01 J* and 0.5 J*, once with
# Problem 2 too; a two-sensor problem for Proposition 3.
sweep_seeds = {
    'intuitive': seed(2, 1, 1, S, [[0, 1], [0, 0]], [[1], [1]], [[1, 0]], [[0.2]], [[1]], [[1]],
                      [[0.1, 0.1]], 0.01, 1e-4, [-1, -2], (0.5, 1.0, 0), max_n=3),
    'intuitive_both': seed(2, 1, 1, S, [[0, 1], [0, 0]], [[1], [1]], [[1, 0]], [[0.2]], [[1]],
                           [[1]], [[0.1, 0.1]], 0.01, 1e-4, [-1, -2], (0.5, -1.0, 0), max_n=3),
    'two_sensors': seed(3, 1, 2, S, [[0, 1, 0], [0, 0, 1], [-1, -2, -3]], [[0], [0], [1]],
                        [[1, 0, 0], [0, 1, 0]], [[1]], [[1]], [[1]], [[0.01, 0.02, 0.03]],
                        0.1, 1e-3, [-1, -2, -3], (2.0, 1.0, 0), max_n=3),
}
# discrete (n <= 4): a discrete double integrator (dt = 0.1 samples), a continuous plant sampled
# at dt = 0.5 with a cross weight, an unstable 3-state plant.
discrete_seeds = {
    'double_integrator': seed(2, 1, 1, S, [[1, 0.1], [0, 1]], [[0.005], [0.1]], [[1, 0]], [[1]],
                              [[1]], [[1]], [[0, 0]], 0.1, 1e-3, [0.5, 0.6], (0.1, 0, 0),
                              max_n=4),
    'sampled_cross': seed(2, 1, 1, S, [[0, 1], [0, 0]], [[1], [1]], [[1, 0]], [[0.2]], [[1]],
                          [[1]], [[0.1, 0.2]], 0.05, 1e-4, [0.5, 0.6], (0.5, 0.3, 0), max_n=4),
    'unstable': seed(3, 2, 2, S, [[1.1, 0.2, 0], [0, 0.9, 0.1], [0, 0, 1.5]],
                     [[1, 0], [0, 0], [0, 1]], [[1, 0, 0], [0, 0, 1]], [[1]], [[1]], [[1]],
                     [[0, 0, 0], [0, 0, 0]], 0.2, 1e-3, [0.1, 0.2, 0.3], (0.01, 0, 0), max_n=4),
}
root = pathlib.Path(__file__).parent
for target, group in [('solvers', seeds), ('sweep_bounds', sweep_seeds),
                      ('discrete', discrete_seeds)]:
    d = root / target
    d.mkdir(exist_ok=True)
    for name, data in group.items():
        (d / name).write_bytes(data)
    print(f'wrote {len(group)} seeds to {d}')
