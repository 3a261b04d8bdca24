"""The one weighted norm triple every comparison reports."""
import numpy as np


def weighted_norms(error: np.ndarray, weights: np.ndarray, scale: float) -> dict:
    """Volume-weighted L1 and L2 and the L-infinity of an error, each divided by scale (1 when scale is 0)."""
    scale = scale if scale > 0.0 else 1.0
    magnitude = np.abs(error)
    w = weights / weights.sum()
    return {"L1": float(np.sum(w * magnitude) / scale), "L2": float(np.sqrt(np.sum(w * magnitude ** 2)) / scale),
            "Linf": float(magnitude.max() / scale)}
