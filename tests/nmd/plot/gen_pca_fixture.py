"""Writes pca_fixture.txt: a small random data set and its PCA computed with
numpy's SVD (the outside reference for nmd::plot::pca). Run from this folder:
    /usr/bin/python3 gen_pca_fixture.py   (Debian python3-numpy)
Layout: "D N k", then X (D rows of N), then the k x N projection, then the k
explained-variance shares. Signs follow nmd's convention: each axis's
largest-magnitude loading is positive."""
import numpy as np

rng = np.random.default_rng(6)
D, N, k = 5, 14, 3
# Correlated data so the axes are well separated: a random mixing of scaled noise.
X = rng.standard_normal((D, D)) @ np.diag([4.0, 2.5, 1.2, 0.5, 0.1]) @ rng.standard_normal((D, N)) + 3.0
Xc = X - X.mean(axis=1, keepdims=True)
U, S, _ = np.linalg.svd(Xc, full_matrices=False)  # columns of U: principal axes
axes = U[:, :k].copy()
for a in range(k):
    if axes[np.argmax(np.abs(axes[:, a])), a] < 0:
        axes[:, a] = -axes[:, a]
proj = axes.T @ Xc
explained = S[:k] ** 2 / np.sum(S ** 2)
with open("pca_fixture.txt", "w") as f:
    f.write(f"{D} {N} {k}\n")
    for M in (X, proj, explained[None, :]):
        for row in M:
            f.write(" ".join(f"{v:.9g}" for v in row) + "\n")
