"""The trajectory-tracking task as a :class:`gymnasium.Env` whose step runs in Rust."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from auv_gym import _core
from auv_gym._layout import EXT_NAMES as EXT_NAMES
from auv_gym._layout import INFO_NAMES as INFO_NAMES
from auv_gym._layout import INT_NAMES as INT_NAMES
from auv_gym._layout import OBS_DIM as OBS_DIM
from auv_gym._layout import OBS_NAMES as OBS_NAMES
from auv_gym.config import check_seed, merge_config
from auv_gym.envs._batch import check_max_episode_steps, with_step_limit
from auv_gym.envs._view import KernelView

__all__ = ["EXT_NAMES", "INT_NAMES", "OBS_NAMES", "TrackingEnv"]

_UINT64_SPAN = 2**64
_OPTION_KEYS = frozenset({"state"})


def _as_action(action: Any, n: int) -> NDArray[np.floating[Any]]:
    """Validates one action (``n == 0``: shape ``(2,)``) or a batch (shape ``(n, 2)``) and
    returns a C-contiguous float32/float64 array of shape ``(max(n, 1), 2)``."""
    a = action
    if not (type(a) is np.ndarray and a.dtype in (np.float32, np.float64)):
        a = np.asarray(action)
        if a.dtype.kind not in "fiu" or a.dtype.kind == "b":
            raise TypeError(
                f"action must hold real numbers (float32 expected), got dtype {a.dtype}"
            )
        if a.dtype not in (np.float32, np.float64):
            a = a.astype(np.float64)
    want = (2,) if n == 0 else (n, 2)
    if a.shape != want:
        raise ValueError(f"action has shape {a.shape}, expected {want}")
    if not a.flags.c_contiguous:
        a = np.ascontiguousarray(a)
    out: NDArray[np.floating[Any]] = a.reshape(max(n, 1), 2)
    return out


def _single_action(action: Any) -> NDArray[np.floating[Any]]:
    """The single env's action as a float array of shape ``(2,)`` (see :func:`_as_action`)."""
    a: NDArray[np.floating[Any]] = _as_action(action, 0)[0]
    return a


class TrackingEnv(KernelView, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """Trajectory tracking with an underactuated AUV in the horizontal plane.

    ## Description

    A REMUS-class AUV (3-DOF surge/sway/yaw, the model of Wang & Du 2024, eqs. 1-6) must follow a
    moving reference point ``p_d(t)``. It has a surge thruster and a yaw moment but no sway
    actuator. The dynamics, the reference, the reward and the termination run in Rust
    (``auv_gym._core``); the single env is the batch kernel at ``n = 1``.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``, clipped to ``[-1, 1]`` and scaled inside Rust:

    | index | name | unit after scaling | scaling |
    |---|---|---|---|
    | 0 | surge thrust ``tau_u`` | N | ``a_0 * tau_u_max_n`` (default 80 N) |
    | 1 | yaw moment ``tau_r`` | N m | ``a_1 * tau_r_max_nm`` (default 50 N m) |

    The action is held for one control period ``dt_s`` (zero-order hold). NaN/inf actions
    raise ``ValueError``; a wrong shape raises ``ValueError``, a non-numeric dtype ``TypeError``.

    ## Observation Space

    ``Box(-b, b, (17,), float32)`` in physical units (bounds ``b`` depend on the configuration:
    ``env.observation_space.high``; 27 components for the -v1 ids, plus 22 with the
    randomisation context appended). Everything a full-state feedback law needs:

    | index | name | unit | bound |
    |---|---|---|---|
    | 0 | ``x_e = x - x_d`` | m | ``2 lost_track_m`` (clipped) |
    | 1 | ``y_e = y - y_d`` | m | ``2 lost_track_m`` (clipped) |
    | 2 | ``cos psi`` | - | 1 |
    | 3 | ``sin psi`` | - | 1 |
    | 4 | surge ``u`` | m/s | ``envelope.u_max_m_s`` |
    | 5 | sway ``v`` | m/s | ``envelope.v_max_m_s`` |
    | 6 | yaw rate ``r`` | rad/s | ``envelope.r_max_rad_s`` |
    | 7, 8 | ``x_d'``, ``y_d'`` | m/s | reference speed bound |
    | 9, 10 | ``x_d''``, ``y_d''`` | m/s² | reference acceleration bound |
    | 11, 12 | ``x_d'''``, ``y_d'''`` | m/s³ | reference jerk bound |
    | 13 | error along the body x axis, ``cos psi x_e + sin psi y_e`` | m | ``2√2 lost_track_m`` |
    | 14 | error along the body y axis, ``-sin psi x_e + cos psi y_e`` | m | ``2√2 lost_track_m`` |
    | 15, 16 | previous normalised action ``(a_u, a_r)`` | - | 1 |

    The extended observation (``observation="extended"``, the -v1 ids) appends the reference
    seen from the vehicle, so that a policy need not learn the rotation by ``psi``
    (:data:`auv_gym.EXT_NAMES`):

    | index | name | unit |
    |---|---|---|
    | 17, 18 | reference velocity in the body frame | m/s |
    | 19, 20 | reference acceleration in the body frame | m/s² |
    | 21, 22 | reference jerk in the body frame | m/s³ |
    | 23, 24 | ``cos``, ``sin`` of the course error ``χ_d - psi`` (0 when the reference is at rest) | - |
    | 25, 26 | position error along and across the reference velocity | m |

    The integral observation (``observation="integral"``, the -v3 ids) appends four more
    (:data:`auv_gym.INT_NAMES`), computed from components 13 and 14 as observed (clipped,
    rounded to float32, and measured under observation noise) with the control period ``dt_s``:

    | index | name | unit | bound |
    |---|---|---|---|
    | 27, 28 | integral of the body-frame error (see below) | m s | 2 |
    | 29, 30 | body-frame error one control step earlier (at reset: the current one) | m | ``2√2 lost_track_m`` |

    The integral grows by ``dt e`` while ``abs(e) <= 1 m`` and is held otherwise, each component
    clamped to 2 m s (anti-windup). Both are zero-based at each episode start and part of the
    env's state (pickled and copied with it).

    The reference bounds are analytic upper bounds of each trajectory (or of the random family),
    so every observation lies inside the space.

    ## Rewards

    ``R = w_track exp(-|e|/track_scale_m) + w_heading (1 + cos Δχ)/2
    - w_effort (a_u² + a_r²)/2 - w_smooth |a - a_prev|²/8`` with ``e = p - p_d`` and ``Δχ``
    the angle between the ground velocity and the reference velocity. Defaults
    ``w_track = 1, w_heading = 0.2, w_effort = 0.05, w_smooth = 0.1, track_scale_m = 1``.
    With ``w_fine > 0`` (task version 3: ``w_fine = 0.5``, ``fine_scale_m = 0.05``) a fine
    tracking term ``w_fine exp(-|e|/fine_scale_m)`` is added, so that the reward is not flat at
    the centimetre level; the default ``w_fine = 0`` leaves it out.
    Each step's reward lies in ``[-(w_effort + w_smooth), w_track + w_heading + w_fine]``; a
    diverged step gets the lower bound. Task version 0 (``reward={"heading": "course"}``)
    compares the ground velocity's course with the reference course; version 1 (``"body"``) the
    hull's heading ``psi``, so that spinning the vehicle no longer pays.

    ## Starting State

    Default (``init="random"``): position uniform in a disc of radius 1 m around ``p_d(0)``,
    heading = reference course at t = 0 plus U(-π/4, π/4), surge U(0, 0.5) m/s, ``v = r = 0``.
    ``init="paper"``: at rest at the origin, heading 0. ``reset(options={"state": [x, y, psi,
    u, v, r]})`` pins the initial state.

    ## Episode End

    - *termination*, lost track: ``|p - p_d| > lost_track_m`` (default 5 m);
      ``info["lost_track"]``.
    - *termination*, blow-up: a non-finite state or body velocities outside the envelope
      (default 10 m/s, 10 m/s, 10 rad/s); the state is rolled back to the last valid one and
      ``info["diverged"]`` is set. Never a NaN, never a panic.
    - *truncation*: after ``round(horizon_s / dt_s)`` steps (default 30 s / 0.05 s = 600).
    - ``step`` before the first ``reset`` or after the episode ended raises
      ``gymnasium.error.ResetNeeded``; after ``close`` ``step`` and ``reset`` raise
      ``gymnasium.error.ClosedEnvironmentError``.

    ``info`` holds ``tau_u``, ``tau_r`` (the applied, saturated inputs in N and N m), ``x_e``,
    ``y_e``, ``pos_error`` (m), ``t`` (s), ``diverged`` and ``lost_track``.

    ## Arguments

    | keyword | type | default | meaning |
    |---|---|---|---|
    | ``trajectory`` | str or dict | ``"circle"`` | preset name (see below) or a dict |
    | ``disturbance`` | str or dict | ``"none"`` | ``none``, ``paper`` (d_u 0.7, d_r 0.45), ``random``, or a dict |
    | ``tau_u_max_n`` | float | 80 | surge thrust limit [N] |
    | ``tau_r_max_nm`` | float | 50 | yaw moment limit [N m] |
    | ``dt_s`` | float | 0.05 | control period [s] |
    | ``substeps`` | int | 1 | RK4 steps per control period |
    | ``horizon_s`` | float | 30 | episode length [s] |
    | ``max_episode_steps`` | int or None | None | episode length in steps (sets ``horizon_s``) |
    | ``lost_track_m`` | float | 5 | termination distance [m] |
    | ``init`` | str or dict | ``"random"`` | initial-state distribution |
    | ``reward`` | dict | see Rewards | reward weights |
    | ``params`` | str or dict | ``"paper"`` | plant parameters (``prestero``: Nr_dot = -4.88) |
    | ``envelope`` | dict | 10, 10, 10 | velocity envelope |
    | ``observation`` | str | ``"base"`` | ``base`` (17), ``extended`` (27, -v1/-v2) or ``integral`` (31, -v3) |
    | ``randomization`` | str or dict | off | domain randomisation (:mod:`auv_gym.randomization`) |
    | ``task_version`` | int | 0 | 0 to 5, applied before the other keywords (:data:`auv_gym.config.TASK_VERSIONS`) |

    Trajectory presets: ``paper_line``, ``paper_circle``, ``line``, ``circle`` (R 5 m,
    0.15 rad/s), ``lemniscate``, ``lawnmower``, ``random`` (:data:`auv_gym.config.TRAJECTORY_PRESETS`).

    >>> import gymnasium as gym, auv_gym
    >>> env = gym.make("auv_gym/Tracking-v0", trajectory="lemniscate", horizon_s=60.0)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (17,)

    Invalid values raise ``ValueError`` naming the field, the value and the allowed range.

    ## Vectorized Environment

    ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` returns
    the native batch (:class:`auv_gym.envs.TrackingVectorEnv`): one Rust call per batch step.

    ## Version History

    - v5 (``task_version=5``, registered for ``RandomTrackingDR`` only): v4 with
      ``normals="single"``: each normal the randomisation draws within an episode (the
      processes' stationary starts and innovations, the observation noise) is a
      single-precision Box-Muller pair of the same two 32-bit words of v4's block, in the same
      pairs and order, and cheaper (issue 16). The normals are v4's to within 1e-6 (1e-4 at
      the smallest radii; at most 6.56 instead of 6.66), not bit for bit: the same task and
      distributions, other results. The episode settings drawn at reset are v4's bit for
      bit, and a task that draws no normal within an episode is v4 bit for bit.
    - v4 (``task_version=4``, registered for ``RandomTrackingDR`` only): v3 with
      ``streams="counter"``: the randomisation's within-episode variates (process innovations
      and switches, observation noise) come from the ChaCha8 block function keyed per episode
      at the episode's step counter, with 32-bit uniforms, computed for many envs at once
      (issue 16). The same task and distributions as v3; other draws, so other results. A
      task that draws nothing within an episode is v3 bit for bit.
    - v3 (``task_version=3``): v2 with ``observation="integral"`` (31 components: 4 appended,
      :data:`auv_gym.INT_NAMES`, the integral of the body-frame error with anti-windup and the
      previous error) and a fine tracking term in the reward (``reward={"w_fine": 0.5,
      "fine_scale_m": 0.05}``: ``0.5 exp(-|e| / 0.05 m)`` beside the broad term), so that the
      reward is not flat near zero error and a policy without memory can remove a steady
      offset (issue 17). Dynamics, distributions, seeds and the first 27 components are v2's.
    - v2 (``task_version=2``): v1 with ``numerics="portable"``: every transcendental that
      affects the random reference, the random start and the randomisation comes from the
      kernel's ``fastmath`` (or the ``libm`` crate) rather than the platform's, and the random
      reference is evaluated in vectorised chunks. The same task as v1 (observation, reward,
      distributions, seeds' draws); results differ from v1's in the last bits and are the same
      bits on every platform.
    - v1 (``task_version=1``): ``observation="extended"`` (27 components: 10 appended,
      :data:`auv_gym.EXT_NAMES`, the reference in the body frame, the course error, along/cross-track
      errors) and ``reward={"heading": "body"}`` (the heading term scores the hull's heading,
      so spinning the vehicle no longer pays). Dynamics, seeds and the first 17 components
      unchanged.
    - v0: initial release.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 20}  # noqa: RUF012
    #: this env is env 0 of its own kernel
    index = 0

    def __init__(self, render_mode: str | None = None, max_episode_steps: int | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"invalid render_mode = {render_mode!r}: expected one of {self.metadata['render_modes']} or None"
            )
        if max_episode_steps is not None:
            # the episode length in steps: horizon_s = max_episode_steps * dt_s
            kwargs = with_step_limit(kwargs, max_episode_steps)
        # the configuration crosses into the kernel once, is validated there, and comes back
        # normalised with the values derived from it
        self._kernel = _core.Kernel(merge_config(**kwargs), 1, "disabled")
        self.config: dict[str, Any] = self._kernel.config()
        derived = self._kernel.derived()
        self.dt_s: float = derived["dt_s"]
        self.max_episode_steps: int = derived["max_steps"]
        self.metadata = {**self.metadata, "render_fps": derived["render_fps"]}
        high = np.asarray(derived["obs_bounds"], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.render_mode = render_mode
        #: The per-step reward lies in ``[-(w_effort + w_smooth), w_track + w_heading]``.
        self.reward_bounds: tuple[float, float] = derived["reward_bounds"]
        self._seeded = False
        self._closed = False
        self._renderer: Any = None
        self._bind_step()

    # --- Gymnasium API -------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        if self._closed:
            raise gym.error.ClosedEnvironmentError("Cannot call env.reset() after env.close()")
        self._match_time_limit(sys._getframe(1))
        super().reset(seed=check_seed(seed))
        state = _parse_options(options)
        kseed: int | None = None
        if seed is not None or not self._seeded:
            kseed = int(self.np_random.integers(_UINT64_SPAN, dtype=np.uint64))
            self._seeded = True
        obs, info = self._kernel.reset_single(kseed, state)
        if self.render_mode is not None:
            if self._renderer is None:
                from auv_gym.render import Renderer

                self._renderer = Renderer(self)
            else:
                self._renderer.reset(self)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(
        self, action: Any
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        # One Rust call validates the action, steps and builds (obs, reward, terminated,
        # truncated, info); anything but a float array of shape (2,) goes through _single_action.
        # It raises gymnasium.error.ResetNeeded before the first reset and after the episode ended.
        out = self._kernel.step_single(action)
        if self._renderer is not None:
            self._renderer.record(self)
        if self.render_mode == "human":
            self.render()
        return out

    def _bind_step(self) -> None:
        """Installs the action parser and, when there is nothing to render, binds ``step`` on
        the instance to the kernel's method: the call every wrapper makes then runs no Python
        frame of ours (same behaviour as :meth:`step`; a subclass that overrides ``step`` keeps
        its own)."""
        self._kernel.set_action_parser(_single_action)
        if self._closed:
            self.step = _step_closed  # type: ignore[method-assign]
        elif self.render_mode is None and type(self).step is TrackingEnv.step:
            self.step = self._kernel.step_single  # type: ignore[method-assign]

    def _match_time_limit(self, caller: Any) -> None:
        """Makes the episode length agree with a ``gymnasium.wrappers.TimeLimit`` over this env,
        found among the callers of :meth:`reset` (``caller`` and the frames above it).

        - An explicit limit (``gym.make(id, max_episode_steps=N)``, or ``TimeLimit(env, N)``)
          sets the horizon to ``N`` steps: TimeLimit truncates at ``N`` and the env's own
          horizon never cuts earlier.
        - The registered limit (the preset's horizon) gives way to ``horizon_s``: a shorter
          horizon ends the episode first anyway; for a longer one the TimeLimit is set to the
          horizon (and the wrappers' cached specs are dropped). A ``TimeAwareObservation``
          that already read the registered limit cannot follow: that raises ``ValueError``
          saying to pass ``max_episode_steps`` as well."""
        tl, wrappers = _enclosing_time_limit(self, caller)
        if tl is None:
            return
        n = tl._max_episode_steps
        m = self.max_episode_steps
        if n == m:
            return
        if n != _registered_steps(self.spec):
            self._set_max_episode_steps(check_max_episode_steps(n))
            return
        if m < n:
            return
        if any(isinstance(w, gym.wrappers.TimeAwareObservation) for w in wrappers):
            raise ValueError(
                f"horizon_s = {self.config['horizon_s']:g} s is {m} steps of dt_s = {self.dt_s:g} s, longer than "
                f"the time limit registered for {self.spec.id if self.spec else 'this env'} (max_episode_steps = "
                f"{n}) that TimeAwareObservation read: pass max_episode_steps={m} to gym.make as well"
            )
        tl._max_episode_steps = m
        for w in wrappers:
            w._cached_spec = None

    def _set_max_episode_steps(self, n: int) -> None:
        """Rebuilds the kernel with a horizon of ``n`` steps, keeping its random stream."""
        cfg = {**self.config, "horizon_s": n * self.dt_s}
        kernel = _core.Kernel(cfg, 1, "disabled")
        if self._kernel.episode_ended is not None:
            kernel.restore_json(self._kernel.snapshot_json())
        self.config = cfg
        self._kernel = kernel
        self.max_episode_steps = int(kernel.max_steps)
        self._bind_step()

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode="rgb_array" or "human" at construction.'
            )
            return None
        if self._renderer is None:
            from auv_gym.render import Renderer

            self._renderer = Renderer(self)
        frame: NDArray[np.uint8] = self._renderer.frame(self)
        if self.render_mode == "human":
            self._renderer.show(frame)
            return None
        return frame

    def close(self) -> None:
        """Closes the renderer; after that ``step`` and ``reset`` raise
        ``gymnasium.error.ClosedEnvironmentError`` (closing twice is allowed)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._closed = True
        self._bind_step()

    # --- helpers -------------------------------------------------------------------------

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        state.pop("step", None)
        state["_episode_ended"] = self._kernel.episode_ended
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        ended = state.pop("_episode_ended", False)
        state.setdefault("_closed", False)
        self.__dict__.update(state)
        self._kernel.episode_ended = ended
        self._bind_step()


def _step_closed(action: Any) -> Any:
    raise gym.error.ClosedEnvironmentError("Cannot call env.step() after env.close()")


_TIME_LIMIT_RESET = gym.wrappers.TimeLimit.reset.__code__
#: frames between TrackingEnv.reset and the TimeLimit.reset of gym.make's wrapper chain (at most 5 in
#: Gymnasium 1.4: the env checker's function, PassiveEnvChecker, OrderEnforcing, Wrapper.reset
#: and TimeLimit.reset itself), with room for a few wrappers a user puts under a TimeLimit
_TIME_LIMIT_DEPTH = 12


def _enclosing_time_limit(env: TrackingEnv, frame: Any) -> tuple[Any, list[Any]]:
    """The ``TimeLimit`` over ``env`` whose ``reset`` is among the callers (``frame``, the
    direct caller of :meth:`TrackingEnv.reset`, and the frames above it), or ``None``; with a
    mismatch to resolve, also the wrappers of ``env`` whose methods are on that stack (else an
    empty list). ``gym.make`` puts at most PassiveEnvChecker and OrderEnforcing (each one or
    two frames) under its TimeLimit, so a reset not called from gymnasium's code returns at
    once and the walk stops after a few frames."""
    if frame is None or not str(frame.f_globals.get("__name__", "")).startswith("gymnasium."):
        return None, []
    start = frame
    tl = None
    for _ in range(_TIME_LIMIT_DEPTH):
        if frame is None:
            break
        if frame.f_code is _TIME_LIMIT_RESET:
            w = frame.f_locals.get("self")
            if isinstance(w, gym.wrappers.TimeLimit) and w.unwrapped is env:
                tl = w
            break
        frame = frame.f_back
    if tl is None or tl._max_episode_steps == env.max_episode_steps:
        return tl, []
    wrappers: list[Any] = []
    frame = start
    for _ in range(64):
        if frame is None:
            break
        w = frame.f_locals.get("self")
        if isinstance(w, gym.Wrapper) and w.unwrapped is env and all(w is not x for x in wrappers):
            wrappers.append(w)
        frame = frame.f_back
    return tl, wrappers


def _registered_steps(spec: Any) -> int | None:
    """The registered ``max_episode_steps`` of ``spec``'s id, or ``None``."""
    if spec is None:
        return None
    registered = gym.registry.get(spec.id)
    return None if registered is None else registered.max_episode_steps


def _parse_options(options: Mapping[str, Any] | None) -> list[float] | None:
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    unknown = set(options) - _OPTION_KEYS
    if unknown:
        raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: {sorted(_OPTION_KEYS)}")
    if "state" not in options or options["state"] is None:
        return None
    s = np.asarray(options["state"])
    if s.dtype.kind not in "fiu":
        raise TypeError(f"options['state'] must hold real numbers, got dtype {s.dtype}")
    if s.shape != (6,):
        raise ValueError(f"options['state'] must have shape (6,) = [x, y, psi, u, v, r], got {s.shape}")
    return [float(x) for x in s]
