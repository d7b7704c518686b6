"""Type stubs of the compiled extension ``auv_gym._core`` (rust/py)."""

from typing import final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FLAG_NAMES",
    "INFO_NAMES",
    "OBS_DIM",
    "OBS_NAMES",
    "Kernel",
    "__version__",
    "default_config_json",
    "default_random_family_json",
    "eval_trajectory_json",
    "validate_config_json",
]

__version__: str
OBS_DIM: int
OBS_NAMES: list[str]
INFO_NAMES: list[str]
FLAG_NAMES: list[str]

def default_config_json() -> str: ...
def default_random_family_json() -> str: ...
def validate_config_json(config_json: str) -> str: ...
def eval_trajectory_json(trajectory_json: str, t: list[float]) -> list[list[float]]: ...

@final
class Kernel:
    def __new__(cls, config_json: str, num_envs: int, autoreset: str = "disabled") -> Kernel: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def max_steps(self) -> int: ...
    def obs_bounds(self) -> list[float]: ...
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
    def reset_all(
        self,
        seeds: list[int] | None,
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
    def state(self, i: int) -> list[float]: ...
    def set_state(self, i: int, state: list[float]) -> None: ...
    def elapsed_steps(self, i: int) -> int: ...
    def trajectory_json(self, i: int) -> str: ...
    def medium(self, i: int) -> list[float]: ...
    def reference(self, i: int, t: float) -> list[float]: ...
    def snapshot_json(self) -> str: ...
    def restore_json(self, snapshot: str) -> None: ...
    def __getnewargs__(self) -> tuple[str, int, str]: ...
    def __getstate__(self) -> str: ...
    def __setstate__(self, state: str) -> None: ...
