# Type stubs of the kdskip package (docstrings: see __init__.py).
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__all__ = ["BUILDERS", "DEFAULT_BUILDER", "DEFAULT_SKIP", "DTYPES", "HAVE_RENDER", "NODE_DTYPE", "RENDER_TREE_PARAMS",
           "Builder", "Renderer",
           "TransferFunction", "Tree", "build", "load", "render", "transfer_function"]
__version__: str
BUILDERS: Tuple[str, ...]
DEFAULT_BUILDER: str
DTYPES: Tuple[np.dtype[Any], ...]
NODE_DTYPE: np.dtype[np.void]
HAVE_RENDER: bool
DEFAULT_SKIP: str
RENDER_TREE_PARAMS: Dict[str, int]

_Path = Union[str, "os.PathLike[str]"]
_Preset = Union[Dict[str, Any], List[Dict[str, Any]]]
_Table = Tuple[npt.ArrayLike, Tuple[float, float]]
_TFLike = Union[_Path, _Preset, _Table, "TransferFunction"]

class TransferFunction:
    """A transfer function: opacity (and colour) as a function of the value."""
    @staticmethod
    def from_points(opacity: Sequence[Sequence[float]],
                    colors: Sequence[Sequence[float]] = ...) -> TransferFunction: ...
    @staticmethod
    def alpha_range(lo: float, hi: float) -> TransferFunction: ...
    @staticmethod
    def parse_paraview(json: str, name: Optional[str] = None,
                       source: str = "transfer function") -> TransferFunction: ...
    @staticmethod
    def load_paraview(path: str, name: Optional[str] = None) -> TransferFunction: ...
    def alpha(self, value: float) -> float: ...
    def color(self, value: float) -> List[float]: ...
    def visible_at(self, value: float) -> bool: ...
    @property
    def visible(self) -> List[Tuple[float, float, bool, bool]]: ...
    @property
    def opacity_points(self) -> List[List[float]]: ...
    @property
    def color_points(self) -> List[List[float]]: ...
    @property
    def name(self) -> str: ...

def transfer_function(tf: Optional[_TFLike] = None, alpha_range: Optional[Sequence[float]] = None,
                      *, name: Optional[str] = None) -> TransferFunction: ...

class Tree:
    leaves: npt.NDArray[np.int64]
    nodes: npt.NDArray[np.void]
    root: Optional[Tuple[int, int, int, int, int, int]]
    occupied: int
    grid_dims: Tuple[int, int, int]
    timings_ms: Dict[str, float]
    aux_bytes: int
    params: Dict[str, int]
    tf: TransferFunction
    builder: Builder
    def __init__(self, raw: Dict[str, Any], builder: Builder, tf: TransferFunction,
                 params: Dict[str, int]) -> None: ...  # made by Builder.build
    @property
    def mode(self) -> str: ...
    @property
    def leaf_volume(self) -> int: ...
    @property
    def empty_space_removed(self) -> float: ...
    def rebuild(self, tf: Optional[_TFLike] = None, alpha_range: Optional[Sequence[float]] = None,
                dl: Optional[int] = None, leaf_div: Optional[int] = None,
                gain_div: Optional[int] = None) -> Tree: ...
    def as_dict(self) -> Dict[str, Any]: ...
    def __eq__(self, other: object) -> bool: ...

class Builder:
    def __init__(self, volume: npt.ArrayLike, mode: str = "voxel", builder: Optional[str] = None,
                 threads: Optional[int] = None) -> None: ...
    def build(self, tf: Optional[_TFLike] = None, alpha_range: Optional[Sequence[float]] = None,
              dl: int = 4, leaf_div: int = 10, gain_div: int = 20) -> Tree: ...
    @property
    def array(self) -> npt.NDArray[Any]: ...
    @property
    def name(self) -> str: ...
    @property
    def mode(self) -> str: ...
    @property
    def threads(self) -> int: ...
    @property
    def prepare_ms(self) -> float: ...
    @property
    def aux_bytes(self) -> int: ...
    @property
    def data_address(self) -> int: ...
    def shares_memory(self, array: npt.NDArray[Any]) -> bool: ...

def build(volume: npt.ArrayLike, tf: Optional[_TFLike] = None, alpha_range: Optional[Sequence[float]] = None,
          mode: str = "voxel", builder: Optional[str] = None, threads: Optional[int] = None,
          dl: int = 4, leaf_div: int = 10, gain_div: int = 20) -> Tree: ...

def load(path: _Path, dims: Optional[Sequence[int]] = None,
         dtype: Any = None) -> Tuple[npt.NDArray[Any], Tuple[float, float, float]]: ...

class Renderer:
    stats: Dict[str, Any]
    tf: Optional[TransferFunction]
    def __init__(self, volume: npt.ArrayLike, spacing: Sequence[float] = (1.0, 1.0, 1.0),
                 skip: Optional[str] = None, builder: Optional[str] = None,
                 threads: Optional[int] = None) -> None: ...
    def set_transfer_function(self, tf: Optional[_TFLike] = None, alpha_range: Optional[Sequence[float]] = None,
                              dl: Optional[int] = None, leaf_div: Optional[int] = None,
                              gain_div: Optional[int] = None) -> None: ...
    def render(self, size: Sequence[int] = (512, 512), camera: Sequence[float] = (30.0, 20.0),
               fov: float = 30.0, ortho: bool = False, step: float = 0.5, shading: bool = False,
               transparent: bool = False, draw_boxes: bool = False,
               count_occupied: bool = False) -> npt.NDArray[np.uint8]: ...
    @property
    def skip(self) -> str: ...
    @property
    def threads(self) -> int: ...
    @property
    def prepare_ms(self) -> float: ...
    @property
    def build_ms(self) -> float: ...
    @property
    def boxes(self) -> int: ...
    @property
    def data_address(self) -> int: ...

def render(volume: npt.ArrayLike, tf: Optional[_TFLike] = None, alpha_range: Optional[Sequence[float]] = None,
           size: Sequence[int] = (512, 512), camera: Sequence[float] = (30.0, 20.0),
           skip: Optional[str] = None, spacing: Sequence[float] = (1.0, 1.0, 1.0), fov: float = 30.0,
           ortho: bool = False, step: float = 0.5, shading: bool = False, transparent: bool = False,
           draw_boxes: bool = False, builder: Optional[str] = None,
           threads: Optional[int] = None) -> npt.NDArray[np.uint8]: ...
