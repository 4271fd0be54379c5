"""A Pinocchio geometry object as lit meshcat objects: shaded meshes with their materials, or primitives.

Mesh files (COLLADA ``.dae``, ``.obj``, ``.stl``) are read here with trimesh
(COLLADA through pycollada) and sent as triangle meshes *with vertex normals*
and one Phong material per COLLADA material: meshcat's own loaders either
arrive without normals (drawn black, unlit) or load COLLADA asynchronously
from megabytes of XML. Colours of mesh materials are linear RGB (COLLADA's
convention) and are converted to sRGB for display, so the UR5's grey and blue
look as they do in RViz rather than near black.

Geometric primitives (boxes, cylinders, spheres, capsules) are built by
Pinocchio's own meshcat visualizer, coloured by the URDF's ``<material>``.
"""

from __future__ import annotations

import functools
import logging
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import PinrobustError

__all__ = ["MeshPart", "load_mesh_parts", "vertex_normals", "linear_to_srgb", "hex_color", "meshcat_objects",
           "require_meshcat", "shaded_mesh", "phong"]

logger = logging.getLogger(__name__)

MESH_SUFFIXES = (".dae", ".obj", ".stl")


def require_meshcat():
    """The ``meshcat`` module, or a :class:`PinrobustError` saying how to install the ``viz`` extra."""
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.transformations  # noqa: F401
    except ImportError as err:
        raise PinrobustError(
            "the 3-D view needs meshcat, which is not installed; in this checkout: pip install -e \".[viz]\""
        ) from err
    return meshcat


def _require_trimesh():
    try:
        import trimesh
    except ImportError as err:
        raise PinrobustError(
            "drawing mesh files needs trimesh (and pycollada for .dae), which is not installed; "
            "in this checkout: pip install -e \".[viz]\""
        ) from err
    return trimesh


@dataclass(frozen=True)
class MeshPart:
    """The triangles of one material of a mesh file, in the file's frame (before the URDF's scale).

    Attributes:
        vertices: ``(n, 3)`` float32 positions [m].
        faces: ``(k, 3)`` uint32 vertex indices.
        normals: ``(n, 3)`` float32 unit vertex normals.
        rgba: Display colour (sRGB, each in [0, 1]), or None when the file gives none.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    rgba: Optional[tuple[float, float, float, float]]


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """Linear RGB in [0, 1] to sRGB in [0, 1] (IEC 61966-2-1 transfer function)."""
    c = np.clip(np.asarray(c, dtype=float), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals ``(n, 3)`` of a triangle mesh (``(0, 0, 1)`` for unused vertices)."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    n = np.zeros_like(v)
    if len(f):
        fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = 2 × area
        for i in range(3):
            np.add.at(n, f[:, i], fn)
    length = np.linalg.norm(n, axis=1)
    n[length == 0] = (0.0, 0.0, 1.0)
    length[length == 0] = 1.0
    return (n / length[:, None]).astype(np.float32)


def _material_rgba(mesh) -> Optional[tuple[float, float, float, float]]:
    """The display colour of a trimesh mesh's material (sRGB), or None if it has no material colour."""
    material = getattr(mesh.visual, "material", None)
    rgba = None
    if material is not None:
        rgba = getattr(material, "baseColorFactor", None)  # PBRMaterial (COLLADA, glTF)
        if rgba is None:
            rgba = getattr(material, "diffuse", None)  # SimpleMaterial (OBJ + MTL)
    if rgba is None:
        return None
    rgba = np.asarray(rgba, dtype=float).ravel()
    if rgba.max() > 1.0:
        rgba = rgba / 255.0
    if rgba.size == 3:
        rgba = np.append(rgba, 1.0)
    rgb = linear_to_srgb(rgba[:3])
    return (float(rgb[0]), float(rgb[1]), float(rgb[2]), float(rgba[3]))


@functools.lru_cache(maxsize=64)
def load_mesh_parts(path: str) -> tuple[MeshPart, ...]:
    """The parts (one per material colour) of a ``.dae``/``.obj``/``.stl`` file, cached by path.

    Raises:
        PinrobustError: trimesh is not installed, or the file cannot be read or holds no triangles.
    """
    trimesh = _require_trimesh()
    try:
        scene = trimesh.load(path, force="scene")
    except Exception as err:  # trimesh raises many kinds (ValueError, ImportError for pycollada, XML errors)
        raise PinrobustError(f"could not read mesh file {path!r}: {err} (expected a .dae, .obj or .stl mesh)") from err
    groups: dict[Optional[tuple], list] = {}
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        mesh = scene.geometry[name]
        if not hasattr(mesh, "faces") or len(mesh.faces) == 0:
            continue
        v = np.asarray(mesh.vertices, dtype=float) @ transform[:3, :3].T + transform[:3, 3]
        n = np.asarray(mesh.vertex_normals, dtype=float) @ transform[:3, :3].T
        groups.setdefault(_material_rgba(mesh), []).append((v, np.asarray(mesh.faces), n))
    if not groups:
        raise PinrobustError(f"mesh file {path!r} holds no triangles (expected a .dae, .obj or .stl mesh)")
    parts = []
    for rgba, pieces in groups.items():
        offsets = np.cumsum([0] + [len(v) for v, _, _ in pieces[:-1]])
        vertices = np.concatenate([v for v, _, _ in pieces]).astype(np.float32)
        faces = np.concatenate([f + o for (_, f, _), o in zip(pieces, offsets)]).astype(np.uint32)
        normals = np.concatenate([n for _, _, n in pieces])
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(length > 0, normals / np.where(length > 0, length, 1), (0.0, 0.0, 1.0)).astype(np.float32)
        for a in (vertices, faces, normals):
            a.setflags(write=False)
        parts.append(MeshPart(vertices, faces, normals, rgba))
    logger.debug("%s: %d parts, %d triangles", path, len(parts), sum(len(p.faces) for p in parts))
    return tuple(parts)


def _packed(x: np.ndarray, normalized: bool = False) -> dict:
    """A ``(k, n)`` array as a three.js typed-array attribute (meshcat's msgpack extension codes)."""
    import umsgpack

    codes = {np.dtype(np.float32): ("Float32Array", 0x17), np.dtype(np.uint32): ("Uint32Array", 0x16),
             np.dtype(np.uint16): ("Uint16Array", 0x14), np.dtype(np.int8): ("Int8Array", 0x11)}
    name, code = codes[x.dtype]
    return {"itemSize": x.shape[0], "type": name, "array": umsgpack.Ext(code, x.tobytes("F")),
            "normalized": normalized}


@functools.lru_cache(maxsize=1)
def _shaded_mesh_class():
    g = require_meshcat().geometry

    class ShadedMesh(g.Geometry):
        """A triangle mesh with vertex normals (meshcat's ``TriangularMeshGeometry`` sends none).

        Sent compactly: normals as normalized int8, indices as uint16 when there are fewer than
        65 536 vertices (an HTML export of the UR5 and its ghost is then ~4 MB instead of ~9 MB).
        """

        def __init__(self, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray):
            super().__init__()
            self.vertices = np.asarray(vertices, dtype=np.float32)
            self.faces = np.asarray(faces, dtype=np.uint32)
            self.normals = np.asarray(normals, dtype=np.float32)

        def lower(self, object_data):
            index = self.faces.astype(np.uint16) if len(self.vertices) < 65536 else self.faces
            normals = np.clip(np.round(self.normals * 127.0), -127, 127).astype(np.int8)
            return {
                "uuid": self.uuid,
                "type": "BufferGeometry",
                "data": {
                    "attributes": {"position": _packed(self.vertices.T), "normal": _packed(normals.T, True)},
                    "index": _packed(index.ravel()[None, :]),
                },
            }

    return ShadedMesh


def shaded_mesh(vertices: np.ndarray, faces: np.ndarray, normals: Optional[np.ndarray] = None):
    """A meshcat geometry of triangles with vertex normals (computed when not given), so that it is lit."""
    if normals is None:
        normals = vertex_normals(vertices, faces)
    return _shaded_mesh_class()(vertices, faces, normals)


def hex_color(rgba: Sequence[float]) -> int:
    """``0xRRGGBB`` of an RGB(A) colour with components in [0, 1]."""
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgba[:3])
    return r << 16 | g << 8 | b


def phong(rgba: Sequence[float], shininess: float = 30.0, behind: bool = False):
    """A Phong material of colour ``rgba`` (translucent when alpha < 1, then not writing depth).

    Args:
        rgba: Colour, components in [0, 1].
        shininess: Phong exponent.
        behind: Push the surface back in depth by a few depth-buffer steps (``polygonOffset``): where
            a ghost coincides with the robot, the robot is drawn, and the ghost shows where they differ.
    """
    g = require_meshcat().geometry
    alpha = float(rgba[3]) if len(rgba) > 3 else 1.0
    extra = dict(polygonOffset=True, polygonOffsetFactor=1.0, polygonOffsetUnits=4.0) if behind else {}
    if alpha < 1.0:
        extra["depthWrite"] = False  # a translucent surface must not hide what is behind or inside it
    return g.MeshPhongMaterial(color=hex_color(rgba), shininess=shininess, specular=0x222222, opacity=alpha,
                               transparent=alpha < 1.0, **extra)


@functools.lru_cache(maxsize=1)
def _primitive_loader():
    from pinocchio.visualize import MeshcatVisualizer

    return MeshcatVisualizer(pin.Model(), pin.GeometryModel(), pin.GeometryModel())


def meshcat_objects(go: pin.GeometryObject, color: Optional[Sequence[float]] = None,
                    behind: bool = False) -> list[tuple[object, object]]:
    """``(geometry, material)`` pairs that draw one geometry object in its own frame (mesh scale not applied).

    Args:
        go: The Pinocchio geometry object (a mesh file or a primitive).
        color: RGBA override of every material (a ghost), or None for the file's/URDF's colours.
        behind: Draw behind coincident surfaces (see :func:`phong`).

    Raises:
        PinrobustError: the mesh file cannot be read, or the geometry kind cannot be drawn.
    """
    mesh_path = str(go.meshPath)
    if Path(mesh_path).suffix.lower() in MESH_SUFFIXES:
        if not Path(mesh_path).is_file():
            raise PinrobustError(f"mesh file {mesh_path!r} of geometry {go.name!r} does not exist "
                                 "(expected the path Pinocchio resolved from the URDF's package://)")
        default = tuple(float(c) for c in go.meshColor)
        return [(shaded_mesh(p.vertices, p.faces, p.normals),
                 phong(color if color is not None else (p.rgba or default), behind=behind))
                for p in load_mesh_parts(mesh_path)]
    g = require_meshcat().geometry
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Pinocchio warns, then returns None: reported below instead
            obj = _primitive_loader().loadPrimitive(go)
    except Exception as err:  # coal shapes Pinocchio cannot draw
        raise PinrobustError(f"cannot draw geometry {go.name!r}: {err} (expected a mesh file or a primitive)") from err
    if obj is None:
        raise PinrobustError(f"cannot draw geometry {go.name!r} of type {type(go.geometry).__name__} "
                             "(expected a mesh file, box, cylinder, sphere or capsule)")
    if isinstance(obj, g.TriangularMeshGeometry):  # e.g. a capsule: meshcat sends it without normals
        obj = shaded_mesh(obj.vertices, obj.faces)
    return [(obj, phong(color if color is not None else tuple(float(c) for c in go.meshColor), behind=behind))]
