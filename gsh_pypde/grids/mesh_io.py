"""Reading triangle meshes from files and writing fields for ParaView (through meshio).

Reading uses meshio (``pip install gsh-pypde[mesh]``), which knows OBJ, STL, PLY, OFF,
VTK/VTU, Gmsh and many more; only triangle cells are used (quads are split in two along
a diagonal), other cell types (lines, vertices, tetrahedra) are ignored. STL files store
every triangle's corners separately; meshio merges corners with identical coordinates.

Writing: :func:`write_fields` stores the mesh with one value per vertex for each field,
as VTU (XML VTK, opened by ParaView and VisIt) or any other format meshio writes with
point data (PLY keeps vertex data too).
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import NDArray

_logger = logging.getLogger(__name__)


def _meshio():
    try:
        import meshio
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError(
            "reading and writing mesh files needs meshio: pip install meshio"
        ) from err
    return meshio


def meshio_available() -> bool:
    """Whether meshio can be imported (reading mesh files and writing VTU/PLY need it)."""
    return importlib.util.find_spec("meshio") is not None


def file_checksum(path: str | Path) -> str:
    """SHA-256 of the file's bytes (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as fp:
        for block in iter(lambda: fp.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_mesh(path: str | Path) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """``(vertices, faces)`` of the triangles in a mesh file (unchecked).

    Raises:
        ValueError: the file does not exist, meshio cannot read it, or it has no triangles
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"mesh file {str(path)!r} does not exist")
    meshio = _meshio()
    try:
        # meshio's format sniffing may overflow harmlessly on text files
        with np.errstate(over="ignore", invalid="ignore"):
            mesh = meshio.read(path)
    except Exception as err:  # meshio raises many types (ReadError, KeyError, ...)
        raise ValueError(f"cannot read mesh file {str(path)!r}: {err}") from err
    tris = []
    for block in mesh.cells:
        data = np.asarray(block.data, dtype=np.int64)
        if block.type == "triangle":
            tris.append(data)
        elif block.type == "quad":
            tris += [data[:, [0, 1, 2]], data[:, [0, 2, 3]]]
        else:
            _logger.info("%s: ignoring %d cells of type %s", path, len(data), block.type)
    if not tris:
        raise ValueError(f"mesh file {str(path)!r} contains no triangles")
    verts = np.asarray(mesh.points, dtype=float)
    if verts.ndim != 2 or verts.shape[1] not in (2, 3):
        raise ValueError(f"mesh file {str(path)!r}: points have shape {verts.shape}")
    if verts.shape[1] == 2:
        raise ValueError(f"mesh file {str(path)!r} is planar (2D points): need a closed surface")
    return verts, np.concatenate(tris)


def write_mesh(path: str | Path, vertices, faces, point_data: dict[str, Any] | None = None) -> None:
    """Write a triangle mesh (and optional per-vertex data) with meshio."""
    meshio = _meshio()
    data = {k: np.asarray(v, dtype=float) for k, v in (point_data or {}).items()}
    mesh = meshio.Mesh(
        np.asarray(vertices, float), [("triangle", np.asarray(faces))], point_data=data
    )
    path = Path(path)
    kwargs: dict[str, Any] = {}
    if path.suffix.lower() == ".ply":
        kwargs["binary"] = True
    meshio.write(path, mesh, **kwargs)


def write_fields(path: str | Path, grid, fields) -> None:
    """Write fields on a :class:`~.mesh.MeshGrid` for ParaView (VTU) or other viewers.

    Args:
        path: output file; the suffix picks the format (``.vtu`` recommended; ``.ply``,
            ``.vtk``, ``.xdmf`` ... as meshio supports)
        grid: the mesh grid
        fields: a py-pde ScalarField, a list of them, or a dict name -> values per vertex
    """
    if isinstance(fields, dict):
        items = fields.items()
    else:
        seq = fields if isinstance(fields, (list, tuple)) else [fields]
        items = [(f.label or f"field{i}", f.data) for i, f in enumerate(seq)]
    data = {}
    for name, values in items:
        arr = np.asarray(values, dtype=float)
        if arr.shape != (grid.num_vertices,):
            raise ValueError(
                f"field {name!r} has shape {arr.shape}, need one value per vertex "
                f"({grid.num_vertices},)"
            )
        data[str(name)] = arr
    write_mesh(path, grid.vertices, grid.faces, data)


__all__ = ["file_checksum", "meshio_available", "read_mesh", "write_fields", "write_mesh"]
