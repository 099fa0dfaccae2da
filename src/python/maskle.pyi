# Type stubs of the maskle extension module (src/python/module.cpp; docs/python.md).
import os
from typing import Any, Dict, List, Mapping, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]
Markers = Union[PathLike, Mapping[str, int], None]

class InputError(ValueError):
    """An input is missing, unreadable or invalid (the CLI's exit code 1 or 2)."""

class FitError(RuntimeError):
    """The Maskle could not be fitted to the face, or no face was found (exit code 3)."""

class OutputError(OSError):
    """An output could not be written (exit code 4)."""

class Rig:
    """A fitted face: the Maskle's joints and the skin weights, ready to save."""

    @property
    def joint_names(self) -> List[str]: ...
    @property
    def joint_parents(self) -> List[int]: ...
    @property
    def joint_positions(self) -> npt.NDArray[np.float64]:
        """(J, 3) world-space joint positions."""
    @property
    def fitted_maskle(self) -> npt.NDArray[np.float64]:
        """(M, 3) world-space positions of the fitted Maskle's vertices, the Maskle's order."""
    @property
    def weights(self) -> npt.NDArray[np.float32]:
        """(V, J) skin weights (read-only view), rows sum to 1, the face's vertex order."""
    @property
    def markers(self) -> Dict[str, int]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def report(self) -> Dict[str, Any]:
        """The `maskle fit --report` document."""
    def save(self, path: PathLike) -> None:
        """Writes the same bytes as `maskle fit -o path` with the same settings."""

def fit(
    face: PathLike,
    markers: Markers = None,
    maskle: Optional[PathLike] = None,
    method: str = "maskle",
    threads: int = 0,
    *,
    transfer: str = "rays",
    smooth: Optional[int] = None,
    mesh: Optional[str] = None,
    node: Optional[str] = None,
    force: bool = False,
    one_to_one: Optional[bool] = None,
) -> Rig: ...
def fit_arrays(
    positions: npt.ArrayLike,
    triangles: npt.ArrayLike,
    markers: Markers = None,
    maskle: Optional[PathLike] = None,
    method: str = "maskle",
    threads: int = 0,
    *,
    transfer: str = "rays",
    smooth: Optional[int] = None,
    force: bool = False,
    one_to_one: Optional[bool] = None,
) -> Rig: ...
def find_markers(
    face: PathLike,
    maskle: Optional[PathLike] = None,
    threads: int = 0,
    *,
    mesh: Optional[str] = None,
    node: Optional[str] = None,
) -> Dict[str, int]: ...
def marker_search(
    face: PathLike,
    maskle: Optional[PathLike] = None,
    threads: int = 0,
    *,
    mesh: Optional[str] = None,
    node: Optional[str] = None,
) -> Dict[str, Any]: ...
def compare(gold: PathLike, result: PathLike, gold_weights: Optional[PathLike] = None) -> Dict[str, Any]: ...
