"""How much of the public PIV pair's pixel-noise spike is noise: an upper bound from the
two frames themselves, against the spike xrheo's Gaussian extrapolation reads.

usage: openpiv_noise.py [WINDOW] [--added S]

Reads openpiv/data/test1/exp1_001_{a,b}.bmp as `openpiv_pair.py` does and analyses each
WINDOW-px block (default 32) of L = ln(I + 1), its mean removed:

- the spike: A(0) less the Gaussian through A at shifts ±1 and ±2 along each axis, as a
  share of A(0) (`correlate::pixel_noise_spike`);
- the bound: noise independent from pixel to pixel and from frame to frame has a flat
  power spectrum, and its cross-spectrum between the frames averages to zero. Frame b's
  block is aligned on frame a's (integer peak of their correlation, then the sub-pixel
  offset as a phase ramp fitted at low frequencies), and per frequency the incoherent
  power `(|F_a|² + |F_b|²)/2 − Re(F_a F_b* e^{iθ})` is at least the noise's there. Its
  mean over the highest frequencies (|k| > 0.45 cycles/px), over the mean power of all
  frequencies, bounds the noise's share of the variance from above (texture that
  deforms, turns or leaves between the frames is incoherent too, so the bound is loose
  where the texture is).

Prints both over all blocks; with `--added S` white noise of S times each frame's
standard deviation is added first (a check that the bound sees added noise).
"""
import os
import sys

import numpy as np
from openpiv import pyprocess, tools

argv = sys.argv[1:]
added = 0.0
if "--added" in argv:
    at = argv.index("--added")
    added = float(argv[at + 1])
    del argv[at : at + 2]
window = int(argv[0]) if argv else 32
data = os.path.join(os.path.dirname(pyprocess.__file__), "data", "test1")
frames = [tools.imread(os.path.join(data, f"exp1_001_{x}.bmp")).astype(np.float64) for x in "ab"]
rng = np.random.default_rng(1)
L = [np.log(f + 1.0) for f in frames]
if added > 0:
    L = [x + rng.normal(0.0, added * x.std(), x.shape) for x in L]
a, b = L
w = window
kr = np.fft.fftfreq(w)[:, None]
kc = np.fft.fftfreq(w)[None, :]
k = np.hypot(kr, kc)
hann = np.outer(np.hanning(w), np.hanning(w))


def spike(x):
    F = np.fft.fft2(x, s=(2 * w, 2 * w))
    A = np.real(np.fft.ifft2(np.abs(F) ** 2))
    a0 = A[0, 0]

    def peak(a1, a2):
        return a1 ** (4 / 3) / a2 ** (1 / 3) if 0 < a2 < a1 < a0 else None

    r = peak(0.5 * (A[1, 0] + A[-1, 0]), 0.5 * (A[2, 0] + A[-2, 0]))
    c = peak(0.5 * (A[0, 1] + A[0, -1]), 0.5 * (A[0, 2] + A[0, -2]))
    return 0.0 if r is None or c is None else max(a0 - 0.5 * (r + c), 0.0) / a0


spikes, incoherent, total = [], 0.0, 0.0
reach = 12
for i in range(reach, a.shape[0] - w - reach + 1, w):
    for j in range(reach, a.shape[1] - w - reach + 1, w):
        wa = a[i : i + w, j : j + w] - a[i : i + w, j : j + w].mean()
        spikes.append(spike(wa))
        # Integer alignment: the highest normalised correlation within ±reach.
        best = None
        for di in range(-reach, reach + 1):
            for dj in range(-reach, reach + 1):
                wb = b[i + di : i + di + w, j + dj : j + dj + w]
                wb = wb - wb.mean()
                c = (wa * wb).sum() / np.sqrt((wb * wb).sum())
                if best is None or c > best[0]:
                    best = (c, di, dj)
        _, di, dj = best
        wb = b[i + di : i + di + w, j + dj : j + dj + w]
        wb = wb - wb.mean()
        Fa, Fb = np.fft.fft2(wa * hann), np.fft.fft2(wb * hann)
        S = Fa * np.conj(Fb)
        # The sub-pixel offset: the phase ramp that best aligns the low frequencies.
        low = k < 0.25
        grid = np.linspace(-0.75, 0.75, 31)
        score = [
            (np.real(S * np.exp(2j * np.pi * (kr * dr + kc * dc)))[low].sum(), dr, dc) for dr in grid for dc in grid
        ]
        _, dr, dc = max(score)
        coherent = np.real(S * np.exp(2j * np.pi * (kr * dr + kc * dc)))
        pa = 0.5 * (np.abs(Fa) ** 2 + np.abs(Fb) ** 2)
        high = k > 0.45
        incoherent += (pa - coherent)[high].mean()
        total += pa.mean()

print(
    f"{len(spikes)} blocks of {w} px, ln(I + 1){f', white noise {added} sd added' if added else ''}: "
    f"spike median {100 * np.median(spikes):.1f} % of A(0) (10-90 %: {100 * np.percentile(spikes, 10):.1f}-"
    f"{100 * np.percentile(spikes, 90):.1f} %); noise share at most {100 * incoherent / total:.1f} % "
    f"(incoherent power above 0.45 cycles/px)"
)
