"""Type stubs of the compiled extension ``auv_gym._core`` (rust/py)."""

from collections.abc import Callable
from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CONTEXT_DIM",
    "CONTEXT_NAMES",
    "EVAL_NAMES",
    "EXT_NAMES",
    "FLAG_NAMES",
    "INFO_NAMES",
    "OBS_DIM",
    "OBS_NAMES",
    "PARALLEL_MIN_ENVS",
    "Controller",
    "Kernel",
    "__version__",
    "controller_preset_json",
    "controller_preset_names",
    "convergence_time",
    "default_config_json",
    "default_random_family_json",
    "eval_trajectory_json",
    "simulate_closed_loop",
    "validate_config_json",
    "validate_controller_json",
]

__version__: str
OBS_DIM: int
OBS_NAMES: list[str]
EXT_NAMES: list[str]
INFO_NAMES: list[str]
FLAG_NAMES: list[str]
EVAL_NAMES: list[str]
CONTEXT_DIM: int
CONTEXT_NAMES: list[str]
PARALLEL_MIN_ENVS: int

def default_config_json() -> str: ...
def default_random_family_json() -> str: ...
def validate_config_json(config_json: str) -> str: ...
def eval_trajectory_json(trajectory_json: str, t: list[float]) -> list[list[float]]: ...

@final
class Kernel:
    def __new__(
        cls, config_json: str, num_envs: int, autoreset: str = "disabled", num_threads: int | None = None
    ) -> Kernel: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def autoreset(self) -> str: ...
    @property
    def num_threads(self) -> int: ...
    def set_num_threads(self, num_threads: int | None) -> None: ...
    @property
    def simd_level(self) -> str: ...
    def set_simd_level(self, level: str) -> None: ...
    def obs_bounds(self) -> list[float]: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def context_mode(self) -> str: ...
    def context(self, i: int) -> list[float] | None: ...
    def contexts_into(self, out: NDArray[np.float64]) -> bool: ...
    def config_json(self) -> str: ...
    def reset_env(
        self,
        i: int,
        seed: int | None,
        state: list[float] | None,
        obs: NDArray[np.float32],
        reward: NDArray[np.float64],
        flags: NDArray[np.bool_],
        info: NDArray[np.float64],
    ) -> None: ...
    def reset_env_cols(
        self,
        i: int,
        seed: int | None,
        state: list[float] | None,
        obs: NDArray[np.float32],
        reward: NDArray[np.float64],
        flags: NDArray[np.bool_],
        info: NDArray[np.float64],
    ) -> None: ...
    def reset_all(
        self,
        seeds: list[int] | None,
        obs: NDArray[np.float32],
        reward: NDArray[np.float64],
        flags: NDArray[np.bool_],
        info: NDArray[np.float64],
    ) -> None: ...
    def reset_all_cols(
        self,
        seeds: list[int | None] | None,
        obs: NDArray[np.float32],
        reward: NDArray[np.float64],
        flags: NDArray[np.bool_],
        info: NDArray[np.float64],
    ) -> None: ...
    def step(
        self,
        actions: NDArray[np.floating],
        obs: NDArray[np.float32],
        reward: NDArray[np.float64],
        flags: NDArray[np.bool_],
        info: NDArray[np.float64],
        final_obs: NDArray[np.float32] | None = None,
        final_info: NDArray[np.float64] | None = None,
        final_flags: NDArray[np.bool_] | None = None,
    ) -> None: ...
    def step_cols(
        self,
        actions: NDArray[np.floating],
        obs: NDArray[np.float32],
        reward: NDArray[np.float64],
        flags: NDArray[np.bool_],
        info: NDArray[np.float64],
        final_obs: NDArray[np.float32] | None = None,
        final_flags: NDArray[np.bool_] | None = None,
        final_info: NDArray[np.float64] | None = None,
    ) -> None: ...
    def step_fresh(
        self,
        actions: NDArray[np.floating],
        final_obs: NDArray[np.float32] | None = None,
        final_flags: NDArray[np.bool_] | None = None,
        final_info: NDArray[np.float64] | None = None,
    ) -> tuple[NDArray[Any], ...]: ...
    def step_single(
        self, action: object
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]: ...
    def set_action_parser(self, parser: Callable[[object], NDArray[Any]]) -> None: ...
    def reset_single(
        self, seed: int | None, state: list[float] | None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]: ...
    def evaluate_baseline(
        self,
        params_json: str,
        nominal_json: str | None = None,
        episodes_per_env: int = 1,
        seeds: list[int] | None = None,
        record_trace: bool = False,
    ) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.float64] | None, int]: ...
    def state(self, i: int) -> list[float]: ...
    def set_state(self, i: int, state: list[float]) -> None: ...
    def elapsed_steps(self, i: int) -> int: ...
    def pending_reset(self, i: int) -> bool: ...
    def trajectory_json(self, i: int) -> str: ...
    def medium(self, i: int) -> list[float]: ...
    def reference(self, i: int, t: float) -> list[float]: ...
    def snapshot_json(self) -> str: ...
    def restore_json(self, snapshot: str) -> None: ...
    def __getnewargs__(self) -> tuple[str, int, str, int | None]: ...
    def __getstate__(self) -> str: ...
    def __setstate__(self, state: str) -> None: ...

# --- controllers ---

@final
class Controller:
    def __new__(
        cls,
        params_json: str,
        nominal_json: str | None,
        tau_u_max_n: float,
        tau_r_max_nm: float,
        dt_s: float,
        num_envs: int = 1,
    ) -> Controller: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def limits(self) -> tuple[float, float]: ...
    @property
    def dt_s(self) -> float: ...
    def params_json(self) -> str: ...
    def nominal_json(self) -> str: ...
    def predict(
        self, obs: NDArray[np.float32], episode_start: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float32]: ...
    def reset(self, mask: NDArray[np.bool_] | None = None) -> None: ...
    def resize(self, num_envs: int) -> None: ...
    def ue_int(self) -> list[float]: ...
    def stats(self) -> dict[str, int]: ...
    def reset_stats(self) -> None: ...
    def __getnewargs__(self) -> tuple[str, str | None, float, float, float, int]: ...
    def __getstate__(self) -> tuple[list[tuple[float, int, int]], list[int]]: ...
    def __setstate__(self, state: tuple[list[tuple[float, int, int]], list[int]]) -> None: ...

def controller_preset_json(name: str, ntsmc: bool = False) -> str: ...
def controller_preset_names() -> list[str]: ...
def validate_controller_json(params_json: str) -> str: ...
def simulate_closed_loop(
    params_json: str,
    trajectory_json: str,
    *,
    plant_json: str | None = None,
    nominal_json: str | None = None,
    disturbance: tuple[float, float, float] = ...,
    current: tuple[float, float] = ...,
    init: list[float] = ...,
    dt_s: float = 0.001,
    horizon_s: float = 20.0,
    limits: tuple[float, float] | None = None,
    record_every: int = 1,
) -> dict[str, NDArray[np.float64] | int]: ...
def convergence_time(t: NDArray[np.float64], e: NDArray[np.float64], eps: float) -> float | None: ...
