"""``open_loop``: the planned control, sampled with the plan's own interpolant."""
from __future__ import annotations

from validate.controllers.base import Controller


class OpenLoop(Controller):
    """u_k = u_plan(t_k) (zero-order hold over each 2 ms simulation step)."""

    name = "open_loop"

    def control(self, k, x):
        return self.U_ref[k]
