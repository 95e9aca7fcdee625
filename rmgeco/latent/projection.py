"""Two-dimensional projections of latent vectors: PCA (numpy, always there) and UMAP (the
``umap`` optional extra, ``umap-learn``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Method = Literal["pca", "umap"]


@dataclass(frozen=True)
class Projection:
    """Points ``[N, 2]`` of one method; PCA also gives the share of the variance each of
    its two components explains."""

    method: Method
    coords: np.ndarray
    explained_variance_ratio: tuple[float, float] | None = None


def pca(vectors: np.ndarray) -> Projection:
    """The first two principal components (centred; each component's sign fixed so that its
    largest loading is positive, so the picture does not flip between runs)."""
    x = np.asarray(vectors, np.float64)
    x = x - x.mean(axis=0) if len(x) else x
    if len(x) < 2:
        return Projection("pca", np.zeros((len(x), 2)), (0.0, 0.0))
    _, singular, components = np.linalg.svd(x, full_matrices=False)
    signs = np.sign(components[np.arange(len(components)), np.abs(components).argmax(axis=1)])
    components = components * np.where(signs == 0, 1, signs)[:, None]
    coords = x @ components[:2].T
    variance = singular**2
    ratio = variance / variance.sum() if variance.sum() > 0 else np.zeros_like(variance)
    if coords.shape[1] < 2:  # one feature, or all points on a line through one direction
        coords = np.pad(coords, ((0, 0), (0, 2 - coords.shape[1])))
        ratio = np.pad(ratio, (0, 2 - len(ratio)))
    return Projection("pca", coords, (float(ratio[0]), float(ratio[1])))


def umap(vectors: np.ndarray, seed: int = 0) -> Projection:
    """UMAP to two dimensions (``umap-learn``, seeded); an error that names the extra when
    it is not installed."""
    try:
        import umap as umap_learn  # type: ignore[import-not-found]
    except ImportError:
        raise ValueError("--method umap needs the umap extra: pip install 'rmgeco[umap]'") from None
    x = np.asarray(vectors, np.float32)
    if len(x) < 4:
        raise ValueError(f"UMAP needs at least 4 points; there are {len(x)}")
    reducer = umap_learn.UMAP(n_components=2, n_neighbors=min(15, len(x) - 1), random_state=seed)
    return Projection("umap", np.asarray(reducer.fit_transform(x), np.float64))


def project(vectors: np.ndarray, method: Method) -> Projection:
    """The projection named ``method``."""
    if method == "pca":
        return pca(vectors)
    if method == "umap":
        return umap(vectors)
    raise ValueError(f"unknown projection {method!r}; allowed: pca, umap")
