"""Numpy-only math: frames from points, least-squares rigid fits, rotations, decompositions.

Conventions, stated once: column vectors, the matrix on the left. ``R_G_A`` of shape (..., 3, 3)
maps coordinates in A to coordinates in G (its columns are A's axes in G); ``t_G_A`` (..., 3) is
A's origin in G, so ``p_G = R_G_A @ p_A + t_G_A``. Angles are radians here.
"""
