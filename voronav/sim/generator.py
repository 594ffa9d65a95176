"""Procedural houses written in the ProcTHOR house JSON format.

:func:`generate_house_dict` lays out 1-10 axis-aligned rectangular rooms by recursively
splitting a rectangle on a grid, joins adjacent rooms with doors along a random spanning
tree (plus a few extra doors) so every room is reachable, cuts windows into exterior
walls, and furnishes each room from ProcTHOR's placement annotations (which object types
go in which room type, against a wall, in a corner or in the middle) with asset sizes
from ProcTHOR's asset database; small objects (and televisions on TV stands) become
``children`` of surface receptacles, drawn from ProcTHOR's receptacle table.

Guarantees (checked in tests/sim/test_generator.py): the same seed gives the same dict;
floor objects lie inside their room, do not overlap each other, keep a clear zone in front
of every door and leave the room's doors joined by free floor wide enough for the agent;
``metadata.agent`` is a free spot. Objects stand at yaw 0/90/180/270 degrees with their
front (the asset's local +z) facing into the room.

Walls follow ProcTHOR: one per room polygon edge, room polygons carry the corners of
their neighbours (T-junctions), so a wall between two rooms is the same segment in both
rooms (listed in opposite directions); a hole's ``holePolygon`` x runs along ``wall0``
from its first corner. Windows name ``wall|exterior|...`` as ``wall1``; exterior walls
themselves are not written (the loader leaves them out anyway).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import networkx as nx
import numpy as np
from scipy import ndimage

from voronav.sim.assets import (
    AssetDatabase,
    AssetInfo,
    PlacementAnnotations,
    load_asset_database,
    load_placement_annotations,
    load_receptacle_table,
)

ROOM_TYPES: tuple[str, ...] = ("Bedroom", "Bathroom", "Kitchen", "LivingRoom")
# Rooms every house of at least that many rooms has, in this order (n=2: LivingRoom and Bedroom, ...).
CORE_ROOM_TYPES: tuple[str, ...] = ("LivingRoom", "Bedroom", "Kitchen", "Bathroom")
# Yaw (degrees) that turns an asset's front (local +z) into the room from each side of a
# rectangle, sides in polygon order x = x0, z = z1, x = x1, z = z0 (forward = (sin yaw, cos yaw)).
_SIDE_YAW: tuple[float, ...] = (90.0, 180.0, 270.0, 0.0)


@dataclass(frozen=True)
class GeneratorConfig:
    """Procedural house settings. Lengths in metres, areas in m^2, ranges as (low, high)."""

    min_rooms: int = 1
    max_rooms: int = 10
    grid_m: float = 0.25  # room corners lie on this grid
    min_room_side_m: float = 2.0
    max_room_aspect: float = 3.0  # longest / shortest side of a room
    max_house_aspect: float = 1.6  # of the house's bounding rectangle
    area_bedroom_m2: tuple[float, float] = (9.0, 18.0)
    area_bathroom_m2: tuple[float, float] = (4.0, 8.0)
    area_kitchen_m2: tuple[float, float] = (8.0, 16.0)
    area_livingroom_m2: tuple[float, float] = (14.0, 30.0)
    # Weights of Bedroom, Bathroom, Kitchen, LivingRoom for rooms beyond CORE_ROOM_TYPES
    # (and for the type of a one-room house).
    extra_room_weights: tuple[float, float, float, float] = (0.45, 0.3, 0.1, 0.15)
    wall_height_m: tuple[float, float] = (2.5, 3.0)
    door_width_m: tuple[float, float] = (0.9, 1.0)
    door_height_m: tuple[float, float] = (2.05, 2.15)
    door_corner_margin_m: float = 0.15  # wall left on each side of a door
    extra_door_probability: float = 0.2  # per adjacency beyond the spanning tree (not bathrooms)
    door_clearance_m: float = 1.0  # kept free of floor objects in front of each door, both sides
    door_side_padding_m: float = 0.15  # the clear zone extends this far past each door jamb
    window_probability: float = 0.4  # per exterior wall
    window_sill_m: tuple[float, float] = (0.6, 1.0)
    window_margin_m: float = 0.3  # wall left on each side of a window, and above it
    objects_per_m2: float = 0.3  # mean number of non-anchor floor objects per m^2 of floor
    max_objects_per_room: int = 10
    # (room type, object type, probability) placed first in each room of that type.
    anchor_objects: tuple[tuple[str, str, float], ...] = (
        ("Bedroom", "Bed", 0.95),
        ("Bathroom", "Toilet", 0.95),
        ("Bathroom", "Sink", 0.8),
        ("LivingRoom", "Sofa", 0.85),
        ("LivingRoom", "TVStand", 0.6),
        ("Kitchen", "Fridge", 0.9),
        ("Kitchen", "CounterTop", 0.9),
    )
    # (room type, object type, weight) for floor objects ProcTHOR places through asset groups
    # (floor-house-plant, sink-with-faucet) rather than through room weights.
    extra_floor_weights: tuple[tuple[str, str, float], ...] = (
        ("Bedroom", "HousePlant", 1.0),
        ("LivingRoom", "HousePlant", 1.0),
        ("Kitchen", "HousePlant", 1.0),
        ("Bathroom", "HousePlant", 0.5),
    )
    placement_tries: int = 15  # candidate poses per object
    wall_gap_m: float = 0.02  # between a wall and an object against it
    object_gap_m: float = 0.05  # between floor objects
    middle_wall_gap_m: float = 0.8  # objects placed in the middle stay this far from walls
    nav_clearance_m: float = 0.25  # free floor must be this far from walls/objects to count as passable
    raster_m: float = 0.1  # cell of the per-room free-floor check
    # Receptacles that get small objects on top (ProcTHOR's receptacle table gives the kinds).
    surface_receptacles: tuple[str, ...] = (
        "CoffeeTable", "CounterTop", "Desk", "DiningTable", "Dresser", "ShelvingUnit", "SideTable", "TVStand",
    )
    max_children_per_receptacle: int = 3
    tv_on_stand_probability: float = 0.9
    start_yaw_step_deg: float = 90.0  # start headings are multiples of this
    agent_y_m: float = 0.95  # ProcTHOR's stored agent y; voronav reads only x/z
    asset_split: str | None = None  # "train"/"val"/"test": only that ProcTHOR asset split (plus shared assets)
    layout_attempts: int = 50

    def __post_init__(self) -> None:
        if not 1 <= self.min_rooms <= self.max_rooms:
            raise ValueError(f"GeneratorConfig: expected 1 <= min_rooms <= max_rooms, got {self.min_rooms}, {self.max_rooms}")
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, tuple) and len(value) == 2 and all(isinstance(v, (int, float)) for v in value):
                if not 0 <= value[0] <= value[1]:
                    raise ValueError(f"GeneratorConfig.{f.name}: expected a range 0 <= low <= high, got {value}")
            elif isinstance(value, float) and value < 0:
                raise ValueError(f"GeneratorConfig.{f.name}: expected >= 0, got {value}")
        for name in ("grid_m", "raster_m", "min_room_side_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"GeneratorConfig.{name}: expected > 0, got {getattr(self, name)}")
        if self.door_width_m[1] + 2 * self.door_corner_margin_m > self.min_room_side_m:
            raise ValueError("GeneratorConfig: min_room_side_m must fit a door (door_width_m high + 2 door_corner_margin_m)")
        if len(self.extra_room_weights) != len(ROOM_TYPES) or min(self.extra_room_weights) < 0 or sum(self.extra_room_weights) <= 0:
            raise ValueError(f"GeneratorConfig.extra_room_weights: expected {len(ROOM_TYPES)} weights >= 0 "
                             f"(for {', '.join(ROOM_TYPES)}) with a positive sum, got {self.extra_room_weights}")
        if self.asset_split not in (None, "train", "val", "test"):
            raise ValueError(f"GeneratorConfig.asset_split: expected None, 'train', 'val' or 'test', got {self.asset_split!r}")

    def area_range(self, room_type: str) -> tuple[float, float]:
        return {
            "Bedroom": self.area_bedroom_m2,
            "Bathroom": self.area_bathroom_m2,
            "Kitchen": self.area_kitchen_m2,
            "LivingRoom": self.area_livingroom_m2,
        }[room_type]


class GenerationError(RuntimeError):
    """The generator found no valid layout within ``layout_attempts`` (settings too tight)."""


def generate_house_dict(seed: int, config: GeneratorConfig = GeneratorConfig()) -> dict:
    """A new house in ProcTHOR's JSON format, fully determined by ``seed`` and ``config``.

    Load it with :func:`voronav.sim.procthor_format.house_from_dict`.
    """
    rng = np.random.default_rng(seed)
    assets, ann = load_asset_database(), load_placement_annotations()
    n_rooms = int(rng.integers(config.min_rooms, config.max_rooms + 1))
    types = _room_types(rng, n_rooms, config)
    for _ in range(config.layout_attempts):
        layout = _layout(rng, types, config)
        if layout is None:
            continue
        rooms = _room_plans(layout, types, config)
        graph = _adjacency(rooms, config)
        if nx.is_connected(graph):
            break
    else:
        raise GenerationError(
            f"seed {seed}: no connected layout of {n_rooms} rooms in {config.layout_attempts} attempts; "
            "loosen min_room_side_m / max_room_aspect or widen the room areas"
        )
    wall_height = float(rng.uniform(*config.wall_height_m))
    doors = _doors(rng, rooms, graph, wall_height, config, assets)
    windows = _windows(rng, rooms, wall_height, config, assets)
    objects, start = _furnish(rng, rooms, doors, config, assets, ann)
    return {
        "rooms": [
            {"id": r.id, "roomType": r.room_type, "floorPolygon": [_xyz(x, 0.0, z) for x, z in r.polygon_m], "children": [], "ceilings": []}
            for r in rooms
        ],
        "walls": [
            {
                "id": w.id,
                "roomId": r.id,
                "polygon": [_xyz(p[0], y, p[1]) for y in (0.0, wall_height) for p in (w.p0, w.p1)],
            }
            for r in rooms
            for w in r.walls
        ],
        "doors": [d.record for d in doors],
        "windows": windows,
        "objects": objects,
        "metadata": {
            "agent": {
                "position": _xyz(start[0], config.agent_y_m, start[1]),
                "rotation": {"x": 0.0, "y": start[2], "z": 0.0},
                "horizon": 0.0,
                "standing": True,
            },
            "schema": "1.0.0",
            "generator": {"name": "voronav", "seed": int(seed)},
        },
    }


# --------------------------------------------------------------------------- layout


def _xyz(x: float, y: float, z: float) -> dict:
    return {"x": float(x), "y": float(y), "z": float(z)}


def _room_types(rng: np.random.Generator, n: int, cfg: GeneratorConfig) -> list[str]:
    w = np.asarray(cfg.extra_room_weights, dtype=float)
    core = list(CORE_ROOM_TYPES[: n if n >= 2 else 0])
    extra = [ROOM_TYPES[i] for i in rng.choice(len(ROOM_TYPES), size=n - len(core), p=w / w.sum())]
    return [(core + extra)[i] for i in rng.permutation(n)]


def _layout(rng: np.random.Generator, types: list[str], cfg: GeneratorConfig) -> list[tuple[int, int, int, int]] | None:
    """Room rectangles (x0, z0, x1, z1) in grid cells, one per room type, or None when the
    recursive split fails the size limits."""
    areas = np.array([rng.uniform(*cfg.area_range(t)) for t in types]) / cfg.grid_m**2
    min_side = math.ceil(cfg.min_room_side_m / cfg.grid_m - 1e-9)
    aspect = rng.uniform(1.0, cfg.max_house_aspect)
    w = max(min_side, round(math.sqrt(areas.sum() * aspect)))
    d = max(min_side, round(areas.sum() / w))
    if rng.random() < 0.5:
        w, d = d, w
    rects: list[tuple[int, int, int, int] | None] = [None] * len(types)
    if not _split(rng, (0, 0, w, d), list(range(len(types))), areas, min_side, rects):
        return None
    for x0, z0, x1, z1 in rects:
        if max(x1 - x0, z1 - z0) > cfg.max_room_aspect * min(x1 - x0, z1 - z0):
            return None
    return rects


def _split(rng, rect, members, areas, min_side, out) -> bool:
    """Assign rectangle ``rect`` to rooms ``members``: halve the group by area (largest
    first into the lighter half) and cut the rectangle across its longer side in proportion."""
    if len(members) == 1:
        out[members[0]] = rect
        return True
    groups: tuple[list[int], list[int]] = ([], [])
    sums = [0.0, 0.0]
    for m in sorted(members, key=lambda m: -areas[m]):
        g = int(sums[1] < sums[0]) if sums[0] != sums[1] else int(rng.integers(2))
        groups[g].append(m)
        sums[g] += areas[m]
    frac = sums[0] / (sums[0] + sums[1])
    x0, z0, x1, z1 = rect
    w, d = x1 - x0, z1 - z0
    axes = [0, 1] if w > d or (w == d and rng.random() < 0.5) else [1, 0]
    for axis in axes:
        length = w if axis == 0 else d
        if length < 2 * min_side:
            continue
        cut = int(np.clip(round(length * frac), min_side, length - min_side))
        if axis == 0:
            halves = (x0, z0, x0 + cut, z1), (x0 + cut, z0, x1, z1)
        else:
            halves = (x0, z0, x1, z0 + cut), (x0, z0 + cut, x1, z1)
        return all(_split(rng, h, g, areas, min_side, out) for h, g in zip(halves, groups))
    return False


@dataclass
class _WallPlan:
    id: str
    p0: np.ndarray  # (x, z) metres
    p1: np.ndarray
    neighbour: int | None  # index of the room across the wall, None for exterior walls
    position_id: str  # "minx|minz|maxx|maxz", shared by both copies of a wall

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))


@dataclass
class _RoomPlan:
    index: int
    id: str
    room_type: str
    rect_m: tuple[float, float, float, float]  # x0, z0, x1, z1
    polygon_m: list[tuple[float, float]]
    walls: list[_WallPlan] = field(default_factory=list)


def _room_plans(rects: list[tuple[int, int, int, int]], types: list[str], cfg: GeneratorConfig) -> list[_RoomPlan]:
    """Room polygons (clockwise seen with x right, z up, neighbours' corners inserted on
    the sides) and their walls, one per polygon edge, in metres."""
    corners = {(x, z) for x0, z0, x1, z1 in rects for x in (x0, x1) for z in (z0, z1)}
    plans = []
    for i, (x0, z0, x1, z1) in enumerate(rects):
        left = sorted(z for x, z in corners if x == x0 and z0 < z < z1)
        top = sorted(x for x, z in corners if z == z1 and x0 < x < x1)
        right = sorted((z for x, z in corners if x == x1 and z0 < z < z1), reverse=True)
        bottom = sorted((x for x, z in corners if z == z0 and x0 < x < x1), reverse=True)
        poly = (
            [(x0, z0)] + [(x0, z) for z in left] + [(x0, z1)] + [(x, z1) for x in top]
            + [(x1, z1)] + [(x1, z) for z in right] + [(x1, z0)] + [(x, z0) for x in bottom]
        )
        plan = _RoomPlan(i, f"room|{i}", types[i], tuple(v * cfg.grid_m for v in (x0, z0, x1, z1)),
                         [(x * cfg.grid_m, z * cfg.grid_m) for x, z in poly])
        for a, b in zip(poly, poly[1:] + poly[:1]):
            # Probe half a cell outside the edge's midpoint: outward normal of a clockwise
            # edge direction (dx, dz) is (-dz, dx).
            dx, dz = np.sign(b[0] - a[0]), np.sign(b[1] - a[1])
            px, pz = (a[0] + b[0]) / 2 - 0.5 * dz, (a[1] + b[1]) / 2 + 0.5 * dx
            neighbour = next((j for j, (u0, v0, u1, v1) in enumerate(rects) if u0 < px < u1 and v0 < pz < v1), None)
            pa, pb = np.array(a) * cfg.grid_m, np.array(b) * cfg.grid_m
            lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
            pos = f"{lo[0]:.2f}|{lo[1]:.2f}|{hi[0]:.2f}|{hi[1]:.2f}"
            plan.walls.append(_WallPlan(f"wall|{i}|{pos}", pa, pb, neighbour, pos))
        plans.append(plan)
    return plans


def _adjacency(rooms: list[_RoomPlan], cfg: GeneratorConfig) -> nx.Graph:
    """Rooms joined where they share a wall long enough for a door."""
    need = cfg.door_width_m[1] + 2 * cfg.door_corner_margin_m
    graph = nx.Graph()
    graph.add_nodes_from(range(len(rooms)))
    for r in rooms:
        for w in r.walls:
            if w.neighbour is not None and w.neighbour > r.index and w.length >= need - 1e-9:
                graph.add_edge(r.index, w.neighbour)
    return graph


# --------------------------------------------------------------------------- doors, windows


@dataclass
class _Door:
    record: dict  # the ProcTHOR door entry
    rooms: tuple[int, int]
    zone: tuple[float, float, float, float]  # clear box (x0, z0, x1, z1) spanning both sides
    seeds: tuple[tuple[float, float], tuple[float, float]]  # a free point in front of the door, per room


def _doors(rng, rooms: list[_RoomPlan], graph: nx.Graph, wall_height: float, cfg: GeneratorConfig, assets: AssetDatabase) -> list[_Door]:
    """A door on a random spanning tree of the adjacency graph plus a few extra edges."""
    for a, b in sorted(graph.edges):
        graph.edges[a, b]["weight"] = float(rng.random())
    tree = nx.minimum_spanning_tree(graph)
    pairs = sorted(tuple(sorted(e)) for e in tree.edges)
    for a, b in sorted(graph.edges):
        extra = rng.random() < cfg.extra_door_probability
        if extra and not tree.has_edge(a, b) and "Bathroom" not in (rooms[a].room_type, rooms[b].room_type):
            pairs.append((a, b))
    door_assets = [a for a in _assets(assets, "Doorway", cfg) if "Double" not in a.asset_id]
    doors = []
    for a, b in pairs:
        if rng.random() < 0.5:  # ProcTHOR randomises which room is room0
            a, b = b, a
        wall0 = next(w for w in rooms[a].walls if w.neighbour == b and w.length >= cfg.door_width_m[1] + 2 * cfg.door_corner_margin_m)
        wall1 = next(w for w in rooms[b].walls if w.position_id == wall0.position_id)
        width = float(rng.uniform(*cfg.door_width_m))
        height = min(float(rng.uniform(*cfg.door_height_m)), wall_height - cfg.wall_gap_m)
        x0 = float(rng.uniform(cfg.door_corner_margin_m, wall0.length - cfg.door_corner_margin_m - width))
        asset = door_assets[int(rng.integers(len(door_assets)))]
        u = (wall0.p1 - wall0.p0) / wall0.length
        n = np.array([-u[1], u[0]])
        c = wall0.p0 + u * (x0 + width / 2)
        ends = wall0.p0 + np.outer([x0 - cfg.door_side_padding_m, x0 + width + cfg.door_side_padding_m], u)
        pts = np.concatenate([ends + n * cfg.door_clearance_m, ends - n * cfg.door_clearance_m])
        seed_depth = cfg.nav_clearance_m + 1.5 * cfg.raster_m  # the first raster row past the wall band
        # Room a's side of wall0 is its inward side, -n (n points out of room a).
        seeds = (tuple(c - n * seed_depth), tuple(c + n * seed_depth))
        doors.append(
            _Door(
                record={
                    "id": f"door|{min(a, b)}|{max(a, b)}",
                    "room0": rooms[a].id,
                    "room1": rooms[b].id,
                    "wall0": wall0.id,
                    "wall1": wall1.id,
                    "assetId": asset.asset_id,
                    "assetPosition": {"x": x0 + width / 2, "y": height / 2, "z": 0.0},
                    "holePolygon": [{"x": x0, "y": 0.0, "z": 0.0}, {"x": x0 + width, "y": height, "z": 0.0}],
                    "openable": True,
                    "openness": 1,
                },
                rooms=(a, b),
                zone=(*pts.min(axis=0), *pts.max(axis=0)),
                seeds=seeds,
            )
        )
    return doors


def _windows(rng, rooms: list[_RoomPlan], wall_height: float, cfg: GeneratorConfig, assets: AssetDatabase) -> list[dict]:
    """Windows in exterior walls, each with probability ``window_probability``."""
    windows = []
    window_assets = _assets(assets, "Window", cfg)
    for r in rooms:
        for w in r.walls:
            if w.neighbour is not None or rng.random() >= cfg.window_probability:
                continue
            sill = float(rng.uniform(*cfg.window_sill_m))
            fits = [a for a in window_assets
                    if a.size[0] <= w.length - 2 * cfg.window_margin_m and sill + a.size[1] <= wall_height - cfg.window_margin_m]
            if not fits:
                continue
            asset = fits[int(rng.integers(len(fits)))]
            width, height = float(asset.size[0]), float(asset.size[1])
            x0 = float(rng.uniform(cfg.window_margin_m, w.length - cfg.window_margin_m - width))
            windows.append({
                "id": f"window|{r.index}|{len(windows)}",
                "assetId": asset.asset_id,
                "room0": r.id,
                "room1": r.id,
                "wall0": w.id,
                "wall1": f"wall|exterior|{w.position_id}",
                "holePolygon": [{"x": x0, "y": sill, "z": 0.0}, {"x": x0 + width, "y": sill + height, "z": 0.0}],
                "assetPosition": {"x": x0 + width / 2, "y": sill + height / 2, "z": 0.0},
            })
    return windows


# --------------------------------------------------------------------------- furniture


def _assets(assets: AssetDatabase, object_type: str, cfg: GeneratorConfig) -> list[AssetInfo]:
    return [a for a in assets.assets_of_type(object_type) if cfg.asset_split is None or a.split in (None, cfg.asset_split)]


class _RoomFloor:
    """Floor objects of one rectangular room: boxes (x0, z0, x1, z1) metres, and a raster
    of the floor that is passable for the agent (``raster_m`` cells, rows along z)."""

    def __init__(self, rect: tuple[float, float, float, float], doors: list[_Door], room_index: int, cfg: GeneratorConfig):
        self.rect, self.cfg = rect, cfg
        self.boxes: list[tuple[float, float, float, float]] = []
        self.zones = [d.zone for d in doors]
        x0, z0, x1, z1 = rect
        self.shape = (max(1, round((z1 - z0) / cfg.raster_m)), max(1, round((x1 - x0) / cfg.raster_m)))
        self.blocked = np.zeros(self.shape, dtype=bool)
        self._block((x0, z0, x1, z1), inside=False)
        self.seeds = [self._cell(*d.seeds[d.rooms.index(room_index)]) for d in doors]

    def _cell(self, x: float, z: float) -> tuple[int, int]:
        r = int((z - self.rect[1]) / self.cfg.raster_m)
        c = int((x - self.rect[0]) / self.cfg.raster_m)
        return min(max(r, 0), self.shape[0] - 1), min(max(c, 0), self.shape[1] - 1)

    def _span(self, lo: float, hi: float, origin: float, n: int) -> slice:
        return slice(max(0, math.floor((lo - origin) / self.cfg.raster_m)), min(n, math.ceil((hi - origin) / self.cfg.raster_m)))

    def _block(self, box, inside: bool = True, mask: np.ndarray | None = None) -> np.ndarray:
        """Mark cells within ``nav_clearance_m`` of ``box`` (inside=True) or of the room's
        walls (inside=False, ``box`` = the room) as blocked."""
        mask = self.blocked if mask is None else mask
        c = self.cfg.nav_clearance_m
        x0, z0, _, _ = self.rect
        if inside:
            mask[self._span(box[1] - c, box[3] + c, z0, self.shape[0]), self._span(box[0] - c, box[2] + c, x0, self.shape[1])] = True
        else:
            k = max(1, math.ceil(c / self.cfg.raster_m))
            mask[:k, :] = mask[-k:, :] = mask[:, :k] = mask[:, -k:] = True
        return mask

    def try_add(self, box: tuple[float, float, float, float]) -> bool:
        """Add a floor object's box if it lies inside the room, clear of other objects and
        door zones, and leaves the doors joined by passable floor."""
        x0, z0, x1, z1 = self.rect
        eps = 1e-9
        if box[0] < x0 - eps or box[1] < z0 - eps or box[2] > x1 + eps or box[3] > z1 + eps:
            return False
        g = self.cfg.object_gap_m
        if any(_overlap(box, b, g) for b in self.boxes) or any(_overlap(box, z, 0.0) for z in self.zones):
            return False
        blocked = self._block(box, mask=self.blocked.copy())
        labels, n = ndimage.label(~blocked)
        seed_labels = {int(labels[s]) for s in self.seeds}
        if self.seeds and (0 in seed_labels or len(seed_labels) > 1):
            return False
        if not self.seeds and n != 1:
            return False
        self.blocked = blocked
        self.boxes.append(box)
        return True

    def free_points(self) -> np.ndarray:
        """(K, 2) centres (x, z) of passable cells joined to the doors (or of the largest
        free region of a room without doors), metres."""
        labels, n = ndimage.label(~self.blocked)
        if n == 0:
            return np.zeros((0, 2))
        if self.seeds:
            keep = labels == labels[self.seeds[0]]
        else:
            keep = labels == 1 + int(np.argmax(ndimage.sum_labels(np.ones_like(labels), labels, range(1, n + 1))))
        rows, cols = np.nonzero(keep & (labels > 0))
        return np.stack([self.rect[0] + (cols + 0.5) * self.cfg.raster_m, self.rect[1] + (rows + 0.5) * self.cfg.raster_m], axis=1)


def _overlap(a, b, gap: float) -> bool:
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


def _extents(size: np.ndarray, yaw: float) -> tuple[float, float]:
    """World (x, z) extents of an asset turned by a multiple of 90 degrees."""
    return (float(size[2]), float(size[0])) if round(yaw) % 180 == 90 else (float(size[0]), float(size[2]))


def _candidate(rng, rect, size: np.ndarray, modes: list[str], cfg: GeneratorConfig) -> tuple[float, float, float] | None:
    """A pose (x, z, yaw degrees) for an asset: against a wall ("edge"), against a wall at
    one end ("corner") or away from the walls ("middle"); None when it cannot fit."""
    x0, z0, x1, z1 = rect
    mode = modes[int(rng.integers(len(modes)))]
    if mode == "middle":
        yaw = float(rng.integers(4) * 90)
        ex, ez = _extents(size, yaw)
        m = cfg.middle_wall_gap_m
        lo, hi = np.array([x0 + m + ex / 2, z0 + m + ez / 2]), np.array([x1 - m - ex / 2, z1 - m - ez / 2])
        if np.any(lo > hi):
            return None
        x, z = rng.uniform(lo, hi)
        return float(x), float(z), yaw
    side = int(rng.integers(4))
    yaw = _SIDE_YAW[side]
    ex, ez = _extents(size, yaw)
    g = cfg.wall_gap_m
    along_x = side in (1, 3)
    a0, a1 = (x0, x1) if along_x else (z0, z1)
    half = (ex if along_x else ez) / 2
    lo, hi = a0 + half + g, a1 - half - g
    if lo > hi:
        return None
    t = (lo if rng.random() < 0.5 else hi) if mode == "corner" else float(rng.uniform(lo, hi))
    depth = (ez if along_x else ex) / 2 + g
    if side == 0:
        return x0 + depth, t, yaw
    if side == 1:
        return t, z1 - depth, yaw
    if side == 2:
        return x1 - depth, t, yaw
    return t, z0 + depth, yaw


def _floor_types(room_type: str, cfg: GeneratorConfig, ann: PlacementAnnotations, assets: AssetDatabase) -> dict[str, float]:
    """Floor object types for a room type with their weights."""
    weights = {t: ann.room_weight(t, room_type) for t in ann.object_types() if ann.flag("onFloor", t)}
    weights.update({t: w for rt, t, w in cfg.extra_floor_weights if rt == room_type})
    return {t: w for t, w in weights.items() if w > 0 and _assets(assets, t, cfg)}


def _modes(object_type: str, ann: PlacementAnnotations) -> list[str]:
    modes = [m for m, key in (("corner", "inCorner"), ("edge", "onEdge"), ("middle", "inMiddle")) if ann.flag(key, object_type)]
    return modes or ["edge"]


def _furnish(rng, rooms: list[_RoomPlan], doors: list[_Door], cfg: GeneratorConfig, assets: AssetDatabase,
             ann: PlacementAnnotations) -> tuple[list[dict], tuple[float, float, float]]:
    """Objects of every room (ProcTHOR object entries with children) and a free start pose."""
    objects: list[dict] = []
    floors = []
    for room in rooms:
        floor = _RoomFloor(room.rect_m, [d for d in doors if room.index in d.rooms], room.index, cfg)
        floors.append(floor)
        x0, z0, x1, z1 = room.rect_m
        weights = _floor_types(room.room_type, cfg, ann, assets)
        wanted = [t for rt, t, p in cfg.anchor_objects if rt == room.room_type and rng.random() < p]
        n_more = min(cfg.max_objects_per_room, int(rng.poisson(cfg.objects_per_m2 * (x1 - x0) * (z1 - z0))))
        placed_types: list[str] = []
        for k in range(len(wanted) + n_more):
            if k < len(wanted):
                object_type = wanted[k]
            else:
                pool = {t: w for t, w in weights.items() if t not in placed_types or ann.flag("multiplePerRoom", t)}
                if not pool:
                    break
                names = list(pool)
                p = np.array([pool[t] for t in names])
                object_type = names[int(rng.choice(len(names), p=p / p.sum()))]
            candidates = _assets(assets, object_type, cfg)
            if not candidates:
                continue
            for _ in range(cfg.placement_tries):
                asset = candidates[int(rng.integers(len(candidates)))]
                pose = _candidate(rng, room.rect_m, asset.size, _modes(object_type, ann), cfg)
                if pose is None:
                    continue
                ex, ez = _extents(asset.size, pose[2])
                box = (pose[0] - ex / 2, pose[1] - ez / 2, pose[0] + ex / 2, pose[1] + ez / 2)
                if floor.try_add(box):
                    placed_types.append(object_type)
                    entry = _object_entry(f"{room.index}|{len(placed_types) - 1}", asset, pose, float(asset.size[1]) / 2)
                    entry["children"] = _children(rng, object_type, asset, pose, room.index, len(objects), cfg, assets)
                    objects.append(entry)
                    break
    return objects, _start(rng, floors, cfg)


def _object_entry(obj_id: str, asset: AssetInfo, pose: tuple[float, float, float], y: float) -> dict:
    return {
        "id": obj_id,
        "assetId": asset.asset_id,
        "position": {"x": float(pose[0]), "y": float(y), "z": float(pose[1])},
        "rotation": {"x": 0.0, "y": float(pose[2]), "z": 0.0},
        "kinematic": True,
    }


def _children(rng, parent_type: str, parent: AssetInfo, pose, room_index: int, serial: int,
              cfg: GeneratorConfig, assets: AssetDatabase) -> list[dict]:
    """Small objects standing on a surface receptacle (a Television first on a TVStand),
    inside its top and not overlapping each other."""
    if parent_type not in cfg.surface_receptacles:
        return []
    table = load_receptacle_table().get(parent_type, {})
    kinds = [t for t in table if _assets(assets, t, cfg)]
    px, pz, yaw = pose
    pex, pez = _extents(parent.size, yaw)
    top = float(parent.size[1])
    wanted = []
    if parent_type == "TVStand" and rng.random() < cfg.tv_on_stand_probability:
        wanted.append("Television")
    if kinds:
        p = np.array([table[t] for t in kinds])
        n = int(rng.integers(cfg.max_children_per_receptacle + 1))
        wanted += [kinds[i] for i in rng.choice(len(kinds), size=n, p=p / p.sum())]
    boxes: list[tuple[float, float, float, float]] = []
    children = []
    for object_type in wanted:
        fits = [a for a in _assets(assets, object_type, cfg)
                if _extents(a.size, yaw)[0] <= pex and _extents(a.size, yaw)[1] <= pez]
        if not fits:
            continue
        asset = fits[int(rng.integers(len(fits)))]
        ex, ez = _extents(asset.size, yaw)
        if object_type == "Television":
            x, z = px, pz  # centred on the stand, facing the same way
        else:
            x = float(rng.uniform(px - (pex - ex) / 2, px + (pex - ex) / 2))
            z = float(rng.uniform(pz - (pez - ez) / 2, pz + (pez - ez) / 2))
        box = (x - ex / 2, z - ez / 2, x + ex / 2, z + ez / 2)
        if any(_overlap(box, b, 0.0) for b in boxes):
            continue
        boxes.append(box)
        children.append(_object_entry(f"small|{room_index}|{serial}|{len(children)}", asset, (x, z, yaw), top + float(asset.size[1]) / 2))
    return children


def _start(rng, floors: list[_RoomFloor], cfg: GeneratorConfig) -> tuple[float, float, float]:
    """(x, z, yaw degrees) on passable floor of a random room."""
    for i in rng.permutation(len(floors)):
        pts = floors[i].free_points()
        if len(pts):
            x, z = pts[int(rng.integers(len(pts)))]
            steps = max(1, round(360.0 / cfg.start_yaw_step_deg)) if cfg.start_yaw_step_deg > 0 else 1
            return float(x), float(z), float(rng.integers(steps) * 360.0 / steps)
    raise GenerationError("no passable floor left for the agent's start (furniture too dense)")
