"""Type stubs of teleop_fmi (see the docstrings in __init__.py)."""

import os
from concurrent.futures import Executor
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

__version__: str

PathLike = Union[str, os.PathLike]

class Error(RuntimeError):
    """A run that could not be done: the message is the master's one line."""

def simulate_ssp(
    filename: PathLike,
    stop_time: Optional[float] = ...,
    step_size: Optional[float] = ...,
    parameter_set: Optional[Union[PathLike, Any]] = ...,
    parameters: Optional[Mapping[str, Union[float, int, bool, str]]] = ...,
    output_interval: Optional[float] = ...,
    outputs: Optional[Sequence[str]] = ...,
    mode: str = ...,
    interfaces: Optional[Union[str, Mapping[str, str]]] = ...,
    solver: str = ...,
    relative_tolerance: Optional[float] = ...,
    absolute_tolerance: Optional[float] = ...,
    threads: Optional[int] = ...,
    isolate: Optional[Union[str, Sequence[str]]] = ...,
    isolate_groups: Optional[Sequence[Union[str, Sequence[str]]]] = ...,
    call_timeout: Optional[float] = ...,
) -> np.ndarray: ...
def simulate_fmu(
    filename: PathLike,
    stop_time: Optional[float] = ...,
    step_size: Optional[float] = ...,
    start_values: Optional[Mapping[str, Union[float, int, bool, str]]] = ...,
    output_interval: Optional[float] = ...,
    outputs: Optional[Sequence[str]] = ...,
    fmi_type: Optional[str] = ...,
    solver: str = ...,
    relative_tolerance: Optional[float] = ...,
    absolute_tolerance: Optional[float] = ...,
    isolate: bool = ...,
    call_timeout: Optional[float] = ...,
) -> np.ndarray: ...
def info(filename: PathLike) -> dict: ...
def sweep(
    filename: PathLike,
    cases: Iterable[Mapping[str, Union[float, int, bool, str]]],
    metrics: Optional[Sequence[str]] = ...,
    executor: Optional[Union[Executor, Any]] = ...,
    **simulate_args: Any,
) -> list: ...
