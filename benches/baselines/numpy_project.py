"""The projection reference: a vectorised numpy chord projection of 20 000 spheres (radius
6–14 px) on a 1536×1920 detector, I = exp(−Σ μ·chord). Run it right after, on the same machine as
`cargo bench --bench stages -- project/` and compare the medians (README, Results).
Needs numpy only: `python benches/baselines/numpy_project.py`.
"""

import time

import numpy as np

rng = np.random.default_rng(1)
n, (h, w) = 20_000, (1536, 1920)
cy, cz = rng.uniform(0, w, n), rng.uniform(0, h, n)
r = rng.uniform(6, 14, n)
mu = 0.01


def project():
    img = np.zeros((h, w))
    for y, z, rad in zip(cy, cz, r):
        r0, r1 = max(int(z - rad), 0), min(int(z + rad) + 1, h)
        c0, c1 = max(int(y - rad), 0), min(int(y + rad) + 1, w)
        if r0 >= r1 or c0 >= c1:
            continue
        dz = np.arange(r0, r1)[:, None] - z
        dy = np.arange(c0, c1)[None, :] - y
        img[r0:r1, c0:c1] += 2.0 * mu * np.sqrt(np.maximum(rad * rad - dz * dz - dy * dy, 0.0))
    return np.exp(-img)


times = []
for _ in range(7):
    t = time.perf_counter()
    project()
    times.append(time.perf_counter() - t)
print(f"numpy chord projection, 20000 spheres on 1536x1920: median {np.median(times) * 1e3:.0f} ms over 7 runs")
