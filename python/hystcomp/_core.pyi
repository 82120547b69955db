"""Type stubs of the compiled core (private: use the hystcomp namespace).

Checked against the built module by ``tests/test_stubs.py`` (``python -m mypy.stubtest
hystcomp._core``). PyO3 classes are final and construct in ``__new__``.
"""

from typing import final

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "Operator",
    "Stepper",
    "MimoOperator",
    "MimoStepper",
    "DiscreteTF",
    "Pid",
    "Repetitive",
    "LoopStepper",
    "Controller",
    "q_from_cutoff",
    "simulate_loop",
    "preisach_inverse",
    "preisach_properties",
    "preisach_everett",
    "preisach_gaussian_weights",
    "inverse_saturation",
    "SHAN_LEANG_PI",
    "read_model",
    "MODEL_SCHEMA",
    "MODEL_MAX_BYTES",
    "MODEL_MAX_STRUCTURES",
    "MODEL_MAX_DEPTH",
    "MODEL_KINDS",
    "MAX_PLAYS",
    "MAX_LEVELS",
    "MIN_CAPACITY",
    "MAX_CAPACITY",
    "MAX_PERIOD",
    "DT_MIN",
    "DT_MAX",
    "MAX_DELAY",
    "MAX_CHANNELS",
    "MAX_STATES",
    "MAX_INPUT_DELAY",
    "exponential_density",
    "check_sample_time",
    "design",
    "exponential_pi_jacobian",
    "exponential_pi_reduced",
    "set_threads",
    "get_threads",
    "simd",
    "first_nonfinite",
    "MAX_THREADS",
    "BLOCKED_MIN",
    "PARALLEL_MIN",
]

__version__: str
SHAN_LEANG_PI: dict[str, float]
MODEL_SCHEMA: int
MODEL_MAX_BYTES: int
MODEL_MAX_STRUCTURES: int
MODEL_MAX_DEPTH: int
MODEL_KINDS: list[tuple[str, int]]
MAX_PLAYS: int
MAX_LEVELS: int
MIN_CAPACITY: int
MAX_CAPACITY: int
MAX_PERIOD: int
DT_MIN: float
DT_MAX: float
MAX_DELAY: int
MAX_CHANNELS: int
MAX_STATES: int
MAX_INPUT_DELAY: int
MAX_THREADS: int
BLOCKED_MIN: int
PARALLEL_MIN: int

def read_model(data: bytes) -> dict[str, object]: ...
def design(kind: str, name: str, args: list[float]) -> dict[str, object]: ...

_F = npt.NDArray[np.float64]

def exponential_density(n: int, rho: float, lam: float, delta: float) -> tuple[_F, _F]: ...
def check_sample_time(dt: float) -> float: ...
def set_threads(n: int) -> None: ...
def get_threads() -> int: ...
def simd() -> str: ...
def first_nonfinite(a: _F) -> int | None: ...

_PiParams = tuple[int, tuple[float, float, float, float, float, float, float]]

def exponential_pi_jacobian(x: _F, params: _PiParams, start: int, step: int) -> tuple[_F, _F]: ...
def exponential_pi_reduced(
    x: _F,
    z: _F,
    params: _PiParams,
    drift: tuple[float, float],
    start: int,
    step: int,
    columns: list[int],
) -> tuple[_F, _F, float]: ...

@final
class Operator:
    @staticmethod
    def from_model(data: bytes) -> Operator: ...
    @staticmethod
    def preisach(
        weights: _F,
        levels: int,
        u_min: float,
        u_max: float,
        density: str,
        initial: str,
        capacity: int | None,
        tolerance: float | None,
        strict: bool,
        state: _F | None = None,
    ) -> Operator: ...
    @staticmethod
    def play(r: float, initial: float) -> Operator: ...
    @staticmethod
    def prandtl_ishlinskii(
        thresholds: _F, weights: _F, k: float, g0: float, g1: float, offset: float, initial: _F
    ) -> Operator: ...
    def pi_parameters(
        self,
    ) -> tuple[list[float], list[float], float, float, float, float]: ...
    def pi_inverse_parameters(
        self,
    ) -> tuple[list[float], list[float], float, float, float, float]: ...
    def rest_offset(self, y_rest: float, u_rest: float, inverse: bool) -> float: ...
    @property
    def state_len(self) -> int: ...
    def initial_state(self) -> _F: ...
    def simulate(self, u: _F) -> _F: ...
    def simulate_finite(self, u: _F) -> tuple[_F, bool]: ...
    def stepper(self) -> Stepper: ...

@final
class Stepper:
    def step(self, x: float) -> float: ...
    def simulate(self, u: _F) -> _F: ...
    def simulate_finite(self, u: _F) -> tuple[_F, bool]: ...
    def copy(self) -> Stepper: ...
    def reset(self) -> None: ...
    state: _F

@final
class MimoOperator:
    @staticmethod
    def from_model(data: bytes) -> MimoOperator: ...
    @property
    def inputs(self) -> int: ...
    @property
    def outputs(self) -> int: ...
    @property
    def state_len(self) -> int: ...
    @property
    def dt(self) -> float: ...
    def initial_state(self) -> _F: ...
    def simulate_finite(self, u: _F, state: _F | None = None) -> tuple[_F, bool]: ...
    def stepper(self) -> MimoStepper: ...

@final
class MimoStepper:
    def step(self, u: _F) -> _F: ...
    def simulate_finite(self, u: _F) -> tuple[_F, bool]: ...
    def copy(self) -> MimoStepper: ...
    def reset(self) -> None: ...
    state: _F

@final
class DiscreteTF:
    def __new__(cls, num: _F, den: _F) -> DiscreteTF: ...
    @property
    def num(self) -> _F: ...
    @property
    def den(self) -> _F: ...
    def simulate(self, u: _F) -> _F: ...

@final
class Pid:
    def __new__(cls, kp: float, ki: float, kd: float, lo: float, hi: float) -> Pid: ...
    def simulate(self, e: _F) -> _F: ...

@final
class Repetitive:
    def __new__(
        cls, period: int, k_rc: float, a: float, b: float, m1: int, m2: int
    ) -> Repetitive: ...
    def simulate(self, e: _F) -> _F: ...

@final
class LoopStepper:
    def __new__(
        cls,
        plant: DiscreteTF,
        pid: Pid,
        rc: Repetitive | None = None,
        feedforward: Operator | None = None,
        hysteresis: Operator | None = None,
        bound: float = ...,
        dt: float = ...,
    ) -> LoopStepper: ...
    def run(
        self, reference: _F, noise: _F | None = None
    ) -> tuple[_F, _F, _F, int | None, int | None]: ...
    def copy(self) -> LoopStepper: ...
    def reset(self) -> None: ...
    @property
    def samples(self) -> int: ...
    @property
    def diverged(self) -> bool: ...
    def states(self) -> tuple[list[float], list[float], list[float], tuple[float, float]]: ...

@final
class Controller:
    @staticmethod
    def from_model(data: bytes) -> Controller: ...
    @property
    def inputs(self) -> int: ...
    @property
    def outputs(self) -> int: ...
    def step(self, reference: float, measurement: float, reference_ahead: float) -> float: ...
    def step_vec(self, reference: _F, measurement: _F, reference_ahead: _F | None = None) -> _F: ...
    def simulate_vec(
        self,
        plant: MimoOperator,
        reference: _F,
        noise: _F | None = None,
        preview: bool = ...,
        bound: float = ...,
    ) -> tuple[_F, _F, _F, int | None]: ...
    def step_window(self, window: _F, measurement: float) -> float: ...
    def run(self, reference: _F, measurement: _F) -> _F: ...
    def simulate(
        self,
        plant: DiscreteTF,
        reference: _F,
        hysteresis: Operator | None = None,
        noise: _F | None = None,
        offset: float = ...,
        preview: bool = ...,
        bound: float = ...,
    ) -> tuple[_F, _F, _F, int | None, int | None]: ...
    def reset(self) -> None: ...
    def copy(self) -> Controller: ...
    @property
    def state_len(self) -> int: ...
    state: _F

def q_from_cutoff(cutoff_hz: float, dt: float) -> tuple[float, float]: ...
def simulate_loop(
    plant: DiscreteTF,
    pid: Pid,
    reference: _F,
    rc: Repetitive | None = None,
    feedforward: Operator | None = None,
    hysteresis: Operator | None = None,
    noise: _F | None = None,
    bound: float = ...,
    dt: float = ...,
) -> tuple[_F, _F, _F, int | None, int | None]: ...
def preisach_inverse(op: Operator) -> Operator: ...
def preisach_properties(op: Operator) -> dict[str, float]: ...
def preisach_everett(op: Operator, alpha: _F, beta: _F) -> _F: ...
def preisach_gaussian_weights(
    levels: int,
    u_min: float,
    u_max: float,
    output_range: float,
    hysteresis_percent: float,
    density_name: str,
    center: float | None = None,
    center_spread: float | None = None,
) -> _F: ...
def inverse_saturation(stepper: Stepper) -> int: ...
