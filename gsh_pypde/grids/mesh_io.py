"""Reading triangle meshes from files and writing fields for ParaView (through meshio).

Reading uses meshio (``pip install gsh-pypde[mesh]``), which knows OBJ, STL, PLY, OFF,
VTK/VTU, Gmsh and many more; only triangle cells are used (quads are split in two along
a diagonal), other cell types (lines, vertices, tetrahedra) are ignored. STL files store
every triangle's corners separately (a triangle soup): :meth:`~.mesh.MeshGrid.from_file`
welds them (:func:`~.mesh_geometry.weld_vertices`). Point data with one value per point
are read along (:func:`read_mesh_data`).

Writing: :func:`write_fields` stores the mesh with one value per vertex for each field,
as VTU (XML VTK, opened by ParaView and VisIt; with the field data ``H_sign``) or any
other format meshio writes with point data (PLY keeps vertex data too);
:func:`write_pvd` writes a ParaView time series of VTU files.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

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
    verts, faces, _ = read_mesh_data(path)
    return verts, faces


def read_mesh_data(path: str | Path):
    """``(vertices, faces, point_data)`` of a mesh file (unchecked); point data: the
    scalar arrays with one value per point (e.g. curvature ``H``, ``K``).

    Raises:
        ValueError: as :func:`read_mesh`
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
    data = {
        str(k): np.asarray(v, dtype=float).reshape(-1)
        for k, v in mesh.point_data.items()
        if np.size(v) == len(verts)
    }
    return verts, np.concatenate(tris), data


#: Field data of every VTU written here: the sign of this package's mean curvature H
#: (-1: H = -1/R on a sphere with outward normals; ParaView's and pyvista's curvature
#: filters give +1/R)
H_SIGN_FIELD = {"H_sign": np.array([-1.0])}


def write_mesh(
    path: str | Path,
    vertices,
    faces,
    point_data: dict[str, Any] | None = None,
    field_data: dict[str, Any] | None = None,
) -> None:
    """Write a triangle mesh (and optional per-vertex and field data) with meshio."""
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
    if field_data and path.suffix.lower() == ".vtu":
        _add_vtu_field_data(path, field_data)


def _add_vtu_field_data(path: Path, field_data: dict[str, Any]) -> None:
    """Insert ``<FieldData>`` (ASCII arrays) into a VTU file (meshio 5.3 reads but does
    not write VTU field data)."""
    arrays = "".join(
        f'<DataArray type="Float64" Name="{name}" NumberOfTuples="{np.size(v)}" '
        f'format="ascii">{" ".join(repr(float(x)) for x in np.ravel(v))}</DataArray>'
        for name, v in field_data.items()
    )
    text = path.read_bytes()
    tag = b"<UnstructuredGrid>"
    if tag not in text:
        raise ValueError(f"{str(path)!r} is no VTU UnstructuredGrid: cannot add field data")
    path.write_bytes(text.replace(tag, tag + f"<FieldData>{arrays}</FieldData>".encode(), 1))


def write_fields(path: str | Path, grid, fields, *, extra: dict[str, Any] | None = None) -> None:
    """Write fields on a :class:`~.mesh.MeshGrid` for ParaView (VTU) or other viewers.

    Args:
        path: output file; the suffix picks the format (``.vtu`` recommended; ``.ply``,
            ``.vtk``, ``.xdmf`` ... as meshio supports)
        grid: the mesh grid
        fields: a py-pde ScalarField, a list of them, or a dict name -> values per vertex
        extra: more vertex data written along (not overriding a field of the same name)

    VTU files carry :data:`H_SIGN_FIELD` as field data.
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
    for name, values in (extra or {}).items():
        data.setdefault(name, np.asarray(values, dtype=float))
    vtu = Path(path).suffix.lower() == ".vtu"
    write_mesh(path, grid.vertices, grid.faces, data, H_SIGN_FIELD if vtu else None)


def write_pvd(path: str | Path, entries: list[tuple[float, str]]) -> None:
    """A ParaView collection (``.pvd``): the time series of ``(t, file)`` entries, files
    relative to the collection's folder; written to a temporary name and renamed."""
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "<Collection>"]
    for t, name in entries:
        lines.append(f'<DataSet timestep="{float(t)!r}" part="0" file="{name}"/>')
    lines += ["</Collection>", "</VTKFile>", ""]
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text("\n".join(lines))
    tmp.replace(path)


def read_pvd(path: str | Path) -> list[tuple[float, str]]:
    """The ``(t, file)`` entries of a ``.pvd`` collection (empty if there is none)."""
    path = Path(path)
    if not path.is_file():
        return []
    root = ElementTree.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


__all__ = [
    "H_SIGN_FIELD",
    "file_checksum",
    "meshio_available",
    "read_mesh",
    "read_mesh_data",
    "read_pvd",
    "write_fields",
    "write_mesh",
    "write_pvd",
]
