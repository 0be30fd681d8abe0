"""What a replay controller provides."""
from __future__ import annotations

import numpy as np


class Controller:
    """Base class.

    The replay calls :meth:`prepare` once (offline work such as gains) with the plan, the
    environment and the reference sampled at the simulation steps, then :meth:`control` at
    every step. Shapes: ``X_ref`` (T, 2 nv) = (q, v) of the plan at the step times ``t``
    (T,), s; ``U_ref`` (T, nu); ``x`` (2 nv,); returns ``u`` (nu,) before clipping.
    """

    name = "base"

    def __init__(self, **options):
        if options:
            raise ValueError(f"controller {self.name!r} takes no options, got {sorted(options)}")

    def prepare(self, plan, env, t: np.ndarray, X_ref: np.ndarray, U_ref: np.ndarray) -> None:
        self.X_ref, self.U_ref = X_ref, U_ref

    def control(self, k: int, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def describe(self) -> dict:
        """Gains and weights, for the replay's metadata."""
        return {}
