"""Smooth stand-ins for max, min and |.|: the predictors are differentiated by NLP solvers (no if_else)."""
from __future__ import annotations

import casadi as ca


def softplus(z, width: float):
    """Smooth max(z, 0) with transition width ``width`` (same unit as z); overflow-safe form."""
    s = z / width
    return width * (ca.fmax(s, 0) + ca.log1p(ca.exp(-ca.fabs(s))))


def smooth_min(a, b, width: float):
    """Smooth min(a, b) = a - softplus(a - b); exact far from a = b."""
    return a - softplus(a - b, width)


def smooth_abs(z, width: float):
    """Smooth |z| = sqrt(z^2 + width^2) >= width > 0, so that sqrt(smooth_abs) stays differentiable."""
    return ca.sqrt(z * z + width * width)
