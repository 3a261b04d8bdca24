"""Mirror ghost particles for plane solid walls of a box (paper sec. 5.4, eq. 19; Fig. 21).

A fluid particle closer to a wall than the kernel support is mirrored across it; the
ghost copies density (and pressure) and takes u_G = 2 u_W - u_F. Where two walls meet,
a particle close to both is also mirrored through the corner; that ghost's velocity
makes the vertex velocity the average of the four particles around it (F, the two
wall ghosts and the corner ghost), the vertex taking the mean of the two walls'
velocities (Szewc et al.): u_C = 4 u_v - (2 u_A - u_F) - (2 u_B - u_F) - u_F = u_F.

A ghost is an affine image of its source: position R r_F (+ shift), velocity
a + s u_F with s = -1 (wall) or +1 (corner), scalars copied. Its MLS derivatives follow
by the chain rule (grad phi_G = s_phi R grad phi_F, Hess_G = s_phi R Hess_F R), so
reconstruction at a wall pair needs no extra fit. Ghosts are rebuilt from the fluid
state at every Runge-Kutta stage; their rates are never computed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Wall:
    axis: int            # 0: x = position, 1: y = position
    position: float
    inward: float        # +1 when the fluid lies at coordinates above position, -1 below
    velocity: np.ndarray  # (D,)


@dataclass(frozen=True)
class Ghosts:
    source: np.ndarray      # (G,) fluid index each ghost copies
    position: np.ndarray    # (G, D)
    reflect: np.ndarray     # (G, D) +1 / -1 per axis
    offset: np.ndarray      # (G, D) velocity offset a
    sign: np.ndarray        # (G,) velocity sign s

    @property
    def count(self) -> int:
        return self.source.size


def make_ghosts(x: np.ndarray, walls: list[Wall], reach: float) -> Ghosts:
    """Ghosts of every fluid particle within ``reach`` of a wall, and of corners between two walls."""
    dim = x.shape[1]
    parts = []
    distance = {id(w): (x[:, w.axis] - w.position) * w.inward for w in walls}
    for w in walls:
        near = np.flatnonzero(distance[id(w)] < reach)
        pos = x[near].copy()
        pos[:, w.axis] = 2.0 * w.position - pos[:, w.axis]
        reflect = np.ones((near.size, dim))
        reflect[:, w.axis] = -1.0
        parts.append((near, pos, reflect, np.tile(2.0 * w.velocity, (near.size, 1)), -np.ones(near.size)))
    for a, first in enumerate(walls):
        for second in walls[a + 1:]:
            if first.axis == second.axis:
                continue
            near = np.flatnonzero((distance[id(first)] < reach) & (distance[id(second)] < reach))
            pos = x[near].copy()
            for w in (first, second):
                pos[:, w.axis] = 2.0 * w.position - pos[:, w.axis]
            parts.append((near, pos, -np.ones((near.size, dim)), np.zeros((near.size, dim)), np.ones(near.size)))
    if not parts:
        return Ghosts(np.empty(0, np.int64), np.empty((0, dim)), np.empty((0, dim)), np.empty((0, dim)),
                      np.empty(0))
    return Ghosts(*(np.concatenate(p) for p in zip(*parts)))


def extend_fields(ghosts: Ghosts, prim, U, V, p, c, energy: bool):
    """Fluid rows followed by ghost rows for every per-particle array the kernels read."""
    src = ghosts.source
    dim = ghosts.position.shape[1]
    prim_g = prim[src].copy()
    prim_g[:, 1:1 + dim] = ghosts.offset + ghosts.sign[:, None] * prim[src, 1:1 + dim]
    U_g = np.empty((src.size, U.shape[1]))
    U_g[:, 0] = prim_g[:, 0]
    U_g[:, 1:1 + dim] = prim_g[:, :1] * prim_g[:, 1:1 + dim]
    if energy:
        internal = U[src, -1] - 0.5 * (U[src, 1:1 + dim] ** 2).sum(axis=1) / U[src, 0]
        U_g[:, -1] = internal + 0.5 * prim_g[:, 0] * (prim_g[:, 1:1 + dim] ** 2).sum(axis=1)
    return (np.concatenate([prim, prim_g]), np.concatenate([U, U_g]), np.concatenate([V, V[src]]),
            np.concatenate([p, p[src]]), np.concatenate([c, c[src]]))


def extend_slopes(ghosts: Ghosts, grad: np.ndarray, hess: np.ndarray, n_velocity_start: int = 1):
    """MLS derivatives of the ghosts by the chain rule through their reflection."""
    src = ghosts.source
    dim = ghosts.position.shape[1]
    var_sign = np.ones((src.size, grad.shape[1]))
    var_sign[:, n_velocity_start:n_velocity_start + dim] = ghosts.sign[:, None]
    grad_g = grad[src] * var_sign[:, :, None] * ghosts.reflect[:, None, :]
    if hess.shape[2] == 0:
        hess_g = hess[src]
    else:
        pair = (np.ones((src.size, 1)) if dim == 1 else
                np.column_stack([np.ones(src.size), ghosts.reflect[:, 0] * ghosts.reflect[:, 1], np.ones(src.size)]))
        hess_g = hess[src] * var_sign[:, :, None] * pair[:, None, :]
    return np.concatenate([grad, grad_g]), np.concatenate([hess, hess_g])
