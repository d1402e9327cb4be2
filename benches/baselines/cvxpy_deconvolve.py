"""The deconvolution reference: one 41×41-support QP with a 17×17 kernel (the
`deconvolve/` bench's `qp_case`, rebuilt here in numpy), `min ‖C − A*f‖² + α‖Df‖²`,
`f ≥ 0`, `Σf = 1`, α = 0.01, solved by cvxpy + Clarabel and by Clarabel's own Python
interface (P = 2(KᵀK + αDᵀD) as a sparse upper triangle). Run it right after, on the same machine as
`cargo bench --bench stages -- deconvolve/` and compare the medians (README, Results).
Needs numpy, scipy, cvxpy and clarabel: `pip install numpy scipy cvxpy clarabel`, then
`python benches/baselines/cvxpy_deconvolve.py`.
"""

import time

import clarabel
import cvxpy as cp
import numpy as np
import scipy.sparse as sp

s, k, m, alpha = 28, 8, 20, 0.01
n, nf = 2 * s + 1, 2 * m + 1
r = np.arange(-k, k + 1)
kernel = np.exp(-(r[:, None] ** 2 + r[None, :] ** 2) / 18.0)
i = np.arange(nf)
f_true = np.exp(-((i[:, None] - 24.0) ** 2 + (i[None, :] - 17.0) ** 2) / 20.0)
f_true /= f_true.sum()

# K: f (41×41) → the full convolution with the 17×17 kernel (57×57), as in qp_case.
rows, cols, vals = [], [], []
for fi in range(nf):
    for fj in range(nf):
        for ki in range(2 * k + 1):
            for kj in range(2 * k + 1):
                x, y = fi + ki + (s - k) - m, fj + kj + (s - k) - m
                if 0 <= x < n and 0 <= y < n:
                    rows.append(x * n + y)
                    cols.append(fi * nf + fj)
                    vals.append(kernel[ki, kj])
K = sp.csc_matrix((vals, (rows, cols)), shape=(n * n, nf * nf))
c = K @ f_true.ravel()

# First differences along both axes.
d1 = sp.diags([-np.ones(nf - 1), np.ones(nf - 1)], [0, 1], shape=(nf - 1, nf))
eye = sp.identity(nf)
D = sp.vstack([sp.kron(d1, eye), sp.kron(eye, d1)]).tocsc()


def with_cvxpy():
    f = cp.Variable(nf * nf)
    obj = cp.sum_squares(K @ f - c) + alpha * cp.sum_squares(D @ f)
    prob = cp.Problem(cp.Minimize(obj), [f >= 0, cp.sum(f) == 1])
    prob.solve(solver=cp.CLARABEL)
    return f.value, prob.value


def with_clarabel():
    P = sp.triu(2.0 * (K.T @ K + alpha * (D.T @ D))).tocsc()
    q = -2.0 * (K.T @ c)
    A = sp.vstack([sp.csc_matrix(np.ones((1, nf * nf))), -sp.identity(nf * nf)]).tocsc()
    b = np.concatenate([[1.0], np.zeros(nf * nf)])
    cones = [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(nf * nf)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    sol = clarabel.DefaultSolver(P, q, A, b, cones, settings).solve()
    return np.array(sol.x), sol.obj_val + c @ c


for name, run in [("cvxpy + Clarabel", with_cvxpy), ("Clarabel (Python)", with_clarabel)]:
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        x, obj = run()
        times.append(time.perf_counter() - t0)
    l1 = np.abs(x - f_true.ravel()).sum()
    print(f"{name}: median {np.median(times):.3f} s over 5 (min {min(times):.3f}), objective {obj:.6e}, L1 {l1:.2e}")
