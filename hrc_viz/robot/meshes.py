"""The Panda's visual meshes (.dae through trimesh), loaded once per file and cached.

Each COLLADA file holds several coloured parts; they are merged into one
``trimesh.Trimesh`` per link with per-vertex colours from each part's
material, so a viewer adds one node per link once and afterwards only sets
its pose (``Panda.visual_poses``).  The full meshes have 400 k vertices, too
many for a browser without a GPU (WebGL in software stalls the page), so
:func:`cluster_vertices` merges the vertices within each ``cell``-sized cube
(vertex clustering); at 4 mm the arm keeps its shape with a tenth of the
triangles.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from hrc_viz.robot.panda import Panda, RobotModelError

DEFAULT_RGBA = np.array([200, 200, 200, 255], dtype=np.uint8)


@dataclass(frozen=True)
class LinkMesh:
    """One visual geometry: its name (``panda_link3_0``), the merged mesh in the link frame (m)."""

    name: str
    mesh: trimesh.Trimesh


def _part_color(part: trimesh.Trimesh) -> np.ndarray:
    material = getattr(part.visual, "material", None)
    color = getattr(material, "main_color", None)
    return DEFAULT_RGBA if color is None else np.asarray(color, dtype=np.uint8)


@functools.cache
def load_mesh(path: str, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> trimesh.Trimesh:
    """One merged, vertex-coloured mesh of the file at ``path``, scaled by ``scale`` (cached; do not modify)."""
    if not Path(path).is_file():
        raise RobotModelError(f"visual mesh not found: {path}")
    scene = trimesh.load(path, force="scene")
    parts = scene.dump()  # each part with the file's own scene-graph transform applied
    if not parts:
        raise RobotModelError(f"{path}: no triangles")
    coloured = []
    for part in parts:
        plain = trimesh.Trimesh(part.vertices, part.faces, process=False)
        plain.visual = trimesh.visual.ColorVisuals(
            plain, vertex_colors=np.tile(_part_color(part), (len(plain.vertices), 1))
        )
        coloured.append(plain)
    mesh = trimesh.util.concatenate(coloured)
    mesh.apply_scale(np.asarray(scale, float))
    return mesh


def cluster_vertices(mesh: trimesh.Trimesh, cell: float) -> trimesh.Trimesh:
    """Merge the vertices within each cube of edge ``cell`` (m) into their mean; drop faces that collapse."""
    if cell <= 0.0:
        return mesh
    keys = np.floor(mesh.vertices / cell).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    counts = np.bincount(inverse)
    vertices = np.stack(
        [np.bincount(inverse, weights=mesh.vertices[:, d]) / counts for d in range(3)], axis=1
    )
    faces = inverse[mesh.faces]
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    faces = np.unique(faces[keep], axis=0)
    colours = mesh.visual.vertex_colors[first]
    out = trimesh.Trimesh(vertices, faces, process=False)
    out.visual = trimesh.visual.ColorVisuals(out, vertex_colors=colours)
    return out


@functools.cache
def _display_mesh(path: str, scale: tuple[float, float, float], cell: float) -> trimesh.Trimesh:
    return cluster_vertices(load_mesh(path, scale), cell)


def link_meshes(panda: Panda, cell: float = 0.0) -> list[LinkMesh]:
    """The visual meshes of ``panda`` in the order of ``Panda.visual_poses`` rows; ``cell`` > 0 m simplifies them."""
    return [
        LinkMesh(g.name, _display_mesh(g.meshPath, tuple(float(s) for s in g.meshScale), cell))
        for g in panda.visual_model.geometryObjects
    ]
