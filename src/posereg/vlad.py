"""VLAD global image descriptors over local SIFT descriptors, with no pretrained weights.

VLAD (Jégou et al., CVPR 2010) sums, per word of a k-means codebook, the residuals of the local
descriptors assigned to it; each word's sum is L2-normalised (intra-normalisation, Arandjelović &
Zisserman, CVPR 2013, which damps bursts of repeated texture) and then the whole vector. The local
descriptors are RootSIFT (Arandjelović & Zisserman, CVPR 2012): L1-normalised SIFT, square-rooted,
so that a dot product is the Hellinger kernel. Two users: the retrieve baseline
(:mod:`posereg.baselines.retrieval`), over OpenCV's SIFT of the frames, and SfM's retrieval matching
(:func:`posereg.sfm.extract_and_match`), over the SIFT descriptors pycolmap wrote to its database.
"""

from __future__ import annotations

import cv2
import numpy as np


def to_root_sift(descriptors: np.ndarray) -> np.ndarray:
    """RootSIFT (n, 128) float32 of SIFT descriptors (n, 128), any dtype (OpenCV's float, pycolmap's uint8)."""
    desc = np.asarray(descriptors, dtype=np.float64)
    desc = desc / np.maximum(desc.sum(axis=1, keepdims=True), 1e-12)  # L1, then sqrt: the Hellinger kernel
    return np.sqrt(desc).astype(np.float32)


def kmeans_vocabulary(pool: np.ndarray, size: int, seed: int) -> np.ndarray:
    """(size, 128) k-means++ centres of the descriptors ``pool`` (at least ``size`` rows), seeded."""
    cv2.setRNGSeed(seed)  # OpenCV's k-means++ draws from its own global generator
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1e-4)
    _, _, centres = cv2.kmeans(np.ascontiguousarray(pool, np.float32), size, None, criteria, 1, cv2.KMEANS_PP_CENTERS)
    return centres


def vlad(descriptors: np.ndarray, vocabulary: np.ndarray) -> np.ndarray:
    """Intra-normalised, L2-normalised VLAD (K * 128,) of one image's descriptors; zeros when none."""
    k, dim = vocabulary.shape
    out = np.zeros((k, dim))
    if len(descriptors):
        nearest = np.argmin(np.sum(vocabulary**2, axis=1) - 2.0 * descriptors @ vocabulary.T, axis=1)  # (n,)
        d, v = descriptors.astype(np.float64), vocabulary.astype(np.float64)
        one_hot = np.zeros((len(d), k))
        one_hot[np.arange(len(d)), nearest] = 1.0
        out = one_hot.T @ d - one_hot.sum(axis=0)[:, None] * v  # (K, 128) residuals summed per word
        norms = np.linalg.norm(out, axis=1, keepdims=True)
        out = np.divide(out, norms, out=np.zeros_like(out), where=norms > 0)
    out = out.ravel()
    norm = np.linalg.norm(out)
    return out / norm if norm > 0 else out
