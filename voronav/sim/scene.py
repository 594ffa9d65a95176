"""Triangle mesh of a :class:`~voronav.sim.house.House` for ray casting.

Floors and ceilings are the room polygons (at y = 0 and at the room's wall height),
walls are zero-thickness vertical rectangles with their door and window holes left
open, and objects are their oriented bounding boxes. Every triangle carries a semantic
label id (from a :class:`~voronav.sim.categories.LabelVocabulary`), an instance id and a
base colour, so one ray hit gives all three.

Instance ids: 0 for structure (floors, walls, ceilings); ``house.objects[k]`` is
instance ``k + 1``. Door and window holes are open (nothing is rendered in them), so the
``door`` and ``window`` labels are not produced by this mesh.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
from skimage.color import hsv2rgb

from voronav.sim.categories import LabelVocabulary
from voronav.sim.house import House, HouseObject, Room, Wall

# Base colours (RGB in [0, 1]) of the structure classes; object types get a colour
# hashed from their name (see category_colour).
STRUCTURE_COLOURS: dict[str, tuple[float, float, float]] = {
    "floor": (0.55, 0.42, 0.30),
    "wall": (0.85, 0.83, 0.78),
    "ceiling": (0.95, 0.95, 0.95),
    "door": (0.45, 0.30, 0.20),
    "window": (0.60, 0.75, 0.90),
}


@dataclass
class SceneMesh:
    """A house as triangles with per-triangle semantics.

    vertices : (V, 3) float32 world points (x, y up, z), metres.
    triangles : (T, 3) int32 vertex indices.
    label : (T,) int32 semantic label id of each triangle (LabelVocabulary ids).
    instance : (T,) int32 instance id: 0 structure, k + 1 for ``object_ids[k]``.
    colour : (T, 3) float32 base RGB colour in [0, 1].
    object_ids : house object id of each instance k + 1 (house.objects order).
    object_types : object type of each instance k + 1.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    label: np.ndarray
    instance: np.ndarray
    colour: np.ndarray
    object_ids: tuple[str, ...]
    object_types: tuple[str, ...]

    @property
    def num_triangles(self) -> int:
        return int(self.triangles.shape[0])

    def object_of_instance(self, instance: int) -> str | None:
        """House object id of an instance id, or None for structure (0)."""
        if instance == 0:
            return None
        if not 1 <= instance <= len(self.object_ids):
            raise ValueError(f"instance id {instance} out of range 0..{len(self.object_ids)}")
        return self.object_ids[instance - 1]


def category_colour(name: str) -> np.ndarray:
    """Deterministic base RGB colour (3,) in [0, 1] of a semantic class name.

    Structure classes use :data:`STRUCTURE_COLOURS`; any other name gets a hue from the
    CRC32 of the name (stable across runs and machines, unlike ``hash``).
    """
    if name in STRUCTURE_COLOURS:
        return np.array(STRUCTURE_COLOURS[name], dtype=np.float32)
    h = zlib.crc32(name.encode("utf-8"))
    hue = (h & 0xFFFF) / 0x10000
    sat = 0.45 + 0.4 * ((h >> 16) & 0xFF) / 0xFF
    val = 0.55 + 0.4 * ((h >> 24) & 0xFF) / 0xFF
    return hsv2rgb(np.array([hue, sat, val])).astype(np.float32)


def triangulate_polygon(polygon: np.ndarray) -> np.ndarray:
    """Triangles covering a simple polygon (convex or not), by vertical-slab decomposition.

    The polygon is cut at every vertex x into slabs; inside a slab the polygon's edges
    do not cross, so consecutive edge pairs (even-odd rule) bound trapezoids, each split
    into two triangles. Exact for any simple polygon, including rectilinear ones.

    Parameters
    ----------
    polygon : (N, 2) corners (x, z) in order, N >= 3, metres.

    Returns
    -------
    (M, 3, 2) triangles as corner coordinates; zero-area triangles are dropped.
    """
    poly = np.asarray(polygon, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
        raise ValueError(f"polygon must have shape (N>=3, 2), got {poly.shape}")
    a, b = poly, np.roll(poly, -1, axis=0)
    sloped = a[:, 0] != b[:, 0]  # vertical edges bound no slab
    a, b = a[sloped], b[sloped]
    xs = np.unique(poly[:, 0])
    tris = []
    for xa, xb in zip(xs[:-1], xs[1:]):
        xm = 0.5 * (xa + xb)
        spans = (np.minimum(a[:, 0], b[:, 0]) < xm) & (np.maximum(a[:, 0], b[:, 0]) > xm)
        ea, eb = a[spans], b[spans]
        slope = (eb[:, 1] - ea[:, 1]) / (eb[:, 0] - ea[:, 0])
        za = ea[:, 1] + slope * (xa - ea[:, 0])
        zb = ea[:, 1] + slope * (xb - ea[:, 0])
        order = np.argsort(za + zb)
        za, zb = za[order], zb[order]
        for lo, hi in zip(range(0, len(order) - 1, 2), range(1, len(order), 2)):
            quad = [(xa, za[lo]), (xb, zb[lo]), (xb, zb[hi]), (xa, za[hi])]
            tris.append([quad[0], quad[1], quad[2]])
            tris.append([quad[0], quad[2], quad[3]])
    if not tris:
        return np.zeros((0, 3, 2))
    out = np.array(tris)
    e1, e2 = out[:, 1] - out[:, 0], out[:, 2] - out[:, 0]
    area2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    return out[area2 > 1e-12]


def _flat_triangles(tris2d: np.ndarray, y: float) -> np.ndarray:
    """(M, 3, 2) (x, z) triangles at height ``y`` -> (M, 3, 3) world triangles."""
    out = np.empty(tris2d.shape[:2] + (3,))
    out[..., 0] = tris2d[..., 0]
    out[..., 1] = y
    out[..., 2] = tris2d[..., 1]
    return out


def _room_triangles(room: Room) -> np.ndarray:
    try:
        return triangulate_polygon(room.polygon)
    except ValueError as e:
        raise ValueError(f"room {room.id!r}: floor polygon: {e}") from None


def wall_rectangles(wall: Wall) -> list[tuple[float, float, float, float]]:
    """Solid parts of a wall as rectangles (s0, s1, y0, y1) in wall-local metres.

    ``s`` runs along the wall from ``p0``, ``y`` up from the floor. The wall rectangle
    [0, length] x [0, height] minus its holes (clipped to the wall) is split at the holes'
    ``x`` edges into columns; in each column the holes spanning it are removed from
    [0, height].
    """
    length, height = wall.length, float(wall.height)
    holes = []
    for h in wall.holes:
        if not (h.x1 > h.x0 and h.y1 > h.y0):
            raise ValueError(
                f"wall {wall.id!r}: hole {h.id!r} has x {h.x0}..{h.x1}, y {h.y0}..{h.y1}; expected x0 < x1 and y0 < y1"
            )
        x0, x1 = max(h.x0, 0.0), min(h.x1, length)
        y0, y1 = max(h.y0, 0.0), min(h.y1, height)
        if x1 > x0 and y1 > y0:
            holes.append((x0, x1, y0, y1))
    cuts = sorted({0.0, length, *(c for h in holes for c in h[:2])})
    rects = []
    for s0, s1 in zip(cuts[:-1], cuts[1:]):
        if s1 <= s0:
            continue
        gaps = sorted((y0, y1) for x0, x1, y0, y1 in holes if x0 <= s0 and x1 >= s1)
        y = 0.0
        for g0, g1 in gaps:
            if g0 > y:
                rects.append((s0, s1, y, g0))
            y = max(y, g1)
        if y < height:
            rects.append((s0, s1, y, height))
    return rects


def _wall_triangles(wall: Wall) -> np.ndarray:
    """(M, 3, 3) world triangles of a wall's solid parts."""
    p0, p1 = np.asarray(wall.p0, dtype=np.float64), np.asarray(wall.p1, dtype=np.float64)
    if wall.length <= 0 or wall.height <= 0:
        raise ValueError(f"wall {wall.id!r}: length {wall.length} and height {wall.height} must be > 0")
    u = (p1 - p0) / wall.length
    rects = np.array(wall_rectangles(wall), dtype=np.float64).reshape(-1, 4)
    # Corners in (s, y): (s0,y0) (s1,y0) (s1,y1) (s0,y1).
    s = rects[:, [0, 1, 1, 0]]
    y = rects[:, [2, 2, 3, 3]]
    quad = np.empty(s.shape + (3,))
    quad[..., 0] = p0[0] + s * u[0]
    quad[..., 1] = y
    quad[..., 2] = p0[1] + s * u[1]
    return np.concatenate([quad[:, [0, 1, 2]], quad[:, [0, 2, 3]]])


# Box faces as corner indices: corners 0-3 the bottom footprint, 4-7 the top.
_BOX_FACES = np.array(
    [[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6]]  # bottom, top
    + [[i, (i + 1) % 4, 4 + (i + 1) % 4] for i in range(4)]
    + [[i, 4 + (i + 1) % 4, 4 + i] for i in range(4)]  # sides
)


def _object_triangles(obj: HouseObject) -> np.ndarray:
    """(12, 3, 3) world triangles of an object's oriented bounding box."""
    fp = obj.footprint()
    y0 = float(obj.center[1] - obj.size[1] / 2.0)
    y1 = float(obj.center[1] + obj.size[1] / 2.0)
    corners = np.concatenate([_flat_triangles(fp[None], y0)[0], _flat_triangles(fp[None], y1)[0]])
    return corners[_BOX_FACES]


def build_scene_mesh(house: House, vocab: LabelVocabulary) -> SceneMesh:
    """Triangle mesh of a house with a semantic label, instance id and colour per triangle.

    Floors at y = 0; each room's ceiling at the greatest height of the room's walls (of
    all walls when the room has none). Walls between rooms appear once per room in the
    house model and are kept both times: the copies coincide and carry identical
    attributes, so which one a ray hits does not matter.

    Raises ValueError naming the room, wall, hole or object when its geometry is invalid
    or an object type is missing from ``vocab``.
    """
    parts: list[np.ndarray] = []  # (M, 3, 3) world triangles
    labels: list[int] = []  # one per part
    instances: list[int] = []
    default_height = max((w.height for w in house.walls), default=0.0)
    for room in house.rooms:
        tris = _room_triangles(room)
        height = max((w.height for w in house.walls if w.room_id == room.id), default=default_height)
        parts.append(_flat_triangles(tris, 0.0))
        labels.append(vocab.id("floor"))
        instances.append(0)
        if height > 0:
            parts.append(_flat_triangles(tris, height))
            labels.append(vocab.id("ceiling"))
            instances.append(0)
    for wall in house.walls:
        parts.append(_wall_triangles(wall))
        labels.append(vocab.id("wall"))
        instances.append(0)
    for k, obj in enumerate(house.objects):
        try:
            label = vocab.id(obj.object_type)
        except KeyError:
            raise ValueError(
                f"object {obj.id!r} has type {obj.object_type!r}, which is not in the label vocabulary"
            ) from None
        parts.append(_object_triangles(obj))
        labels.append(label)
        instances.append(k + 1)

    counts = np.array([p.shape[0] for p in parts], dtype=np.int64)
    tri_xyz = np.concatenate(parts) if parts else np.zeros((0, 3, 3))
    label = np.repeat(np.array(labels, dtype=np.int32), counts)
    palette = np.stack([category_colour(n) for n in vocab.names])
    return SceneMesh(
        vertices=tri_xyz.reshape(-1, 3).astype(np.float32),
        triangles=np.arange(3 * tri_xyz.shape[0], dtype=np.int32).reshape(-1, 3),
        label=label,
        instance=np.repeat(np.array(instances, dtype=np.int32), counts),
        colour=palette[label],
        object_ids=tuple(o.id for o in house.objects),
        object_types=tuple(o.object_type for o in house.objects),
    )
