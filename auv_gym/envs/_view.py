"""Read-only queries of one env of a kernel batch, shared by :class:`~auv_gym.TrackingEnv`
(env 0 of its own kernel) and the sub-env views of the batched envs."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_gym import _core


class KernelView:
    """Mixin: ``state``, ``elapsed_steps``, ``reference``, ``trajectory``, ``disturbance``,
    ``context`` of env
    ``self.index`` of ``self._kernel``; needs ``_kernel``, ``index`` and ``dt_s``."""

    _kernel: _core.Kernel
    index: int
    dt_s: float

    @property
    def state(self) -> NDArray[np.float64]:
        """The true vehicle state ``[x, y, psi, u, v, r]`` (float64)."""
        return np.asarray(self._kernel.state(self.index), dtype=np.float64)

    @property
    def elapsed_steps(self) -> int:
        """Steps taken in the current episode."""
        return int(self._kernel.elapsed_steps(self.index))

    def reference(self, t: float | None = None) -> NDArray[np.float64]:
        """The reference ``[x_d, y_d, x_d', y_d', x_d'', y_d'', x_d''', y_d''']`` at time ``t``
        (default: now)."""
        if t is None:
            t = self.elapsed_steps * self.dt_s
        return np.asarray(self._kernel.reference(self.index, float(t)), dtype=np.float64)

    def trajectory(self) -> dict[str, Any]:
        """The current episode's reference trajectory, as a dict."""
        return self._kernel.trajectory(self.index)

    def disturbance(self) -> dict[str, float]:
        """The current episode's constant disturbance accelerations and current (the task's
        ``disturbance``; with ``randomization`` its processes and current add to these, and
        :meth:`context` describes them)."""
        d = self._kernel.medium(self.index)
        return {"d_u": d[0], "d_v": d[1], "d_r": d[2], "vc_x": d[3], "vc_y": d[4]}

    def context(self) -> NDArray[np.float64] | None:
        """The current episode's randomisation context (22 values named by
        :data:`auv_gym.randomization.CONTEXT_NAMES`: parameter scales, mean/amplitude/frequency
        of the disturbance accelerations, current, actuator lag and delay), or ``None`` when
        randomisation is off. Available whatever ``randomization.context`` says."""
        c = self._kernel.context(self.index)
        return None if c is None else np.asarray(c, dtype=np.float64)
