"""Settings of the procedural house generator, and the error raised when they are too tight.

:class:`GeneratorConfig` is ``settings.generator``: the small houses of ``generated:N``
(floor plan fields at the top level) and, in :attr:`GeneratorConfig.large`, the floor plan
of the HM3D-scale houses of ``generated-large:N``. Doors, windows and furnishing settings
are shared by both, so large houses are furnished as the small ones are.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

# ProcTHOR's room types (the only ones its placement annotations weigh), in the order of
# the ``extra_room_weights`` settings.
ROOM_TYPES: tuple[str, ...] = ("Bedroom", "Bathroom", "Kitchen", "LivingRoom")
# Rooms every small house of at least that many rooms has, in this order (n=2: LivingRoom and Bedroom, ...).
CORE_ROOM_TYPES: tuple[str, ...] = ("LivingRoom", "Bedroom", "Kitchen", "Bathroom")
# Corridor rooms of large houses. Not one of ProcTHOR-10k's four types: ProcTHOR's house
# JSON reads roomType as a free label (Holodeck houses use others), and naming corridors
# for what they are keeps them apart from living rooms for anything that reads room types.
HALLWAY = "Hallway"


class GenerationError(RuntimeError):
    """The generator found no valid layout within ``layout_attempts`` (settings too tight)."""


def _check_ranges(cfg: object) -> None:
    """ValueError naming the field unless every (low, high) pair is 0 <= low <= high and
    every float is >= 0."""
    name = type(cfg).__name__
    for f in fields(cfg):
        value = getattr(cfg, f.name)
        if isinstance(value, tuple) and len(value) == 2 and all(isinstance(v, (int, float)) for v in value):
            if not 0 <= value[0] <= value[1]:
                raise ValueError(f"{name}.{f.name}: expected a range 0 <= low <= high, got {value}")
        elif isinstance(value, float) and value < 0:
            raise ValueError(f"{name}.{f.name}: expected >= 0, got {value}")


def _check_room_mix(cfg: object) -> None:
    name = type(cfg).__name__
    if not 1 <= cfg.min_rooms <= cfg.max_rooms:
        raise ValueError(f"{name}: expected 1 <= min_rooms <= max_rooms, got {cfg.min_rooms}, {cfg.max_rooms}")
    w = cfg.extra_room_weights
    if len(w) != len(ROOM_TYPES) or min(w) < 0 or sum(w) <= 0:
        raise ValueError(f"{name}.extra_room_weights: expected {len(ROOM_TYPES)} weights >= 0 "
                         f"(for {', '.join(ROOM_TYPES)}) with a positive sum, got {w}")


def area_range(cfg: GeneratorConfig | LargeHouseConfig, room_type: str) -> tuple[float, float]:
    """(low, high) floor area in m^2 of a room of ProcTHOR type ``room_type`` under ``cfg``."""
    return {
        "Bedroom": cfg.area_bedroom_m2,
        "Bathroom": cfg.area_bathroom_m2,
        "Kitchen": cfg.area_kitchen_m2,
        "LivingRoom": cfg.area_livingroom_m2,
    }[room_type]


@dataclass(frozen=True)
class LargeHouseConfig:
    """Floor plan of ``generated-large`` houses (HM3D scale): a family home whose rooms open
    onto a hallway running the length of the house, and in houses of ``branch_min_rooms``
    rooms or more onto a second hallway branching off it. Lengths in metres, areas in m^2,
    ranges as (low, high); room counts include the hallways."""

    min_rooms: int = 8
    max_rooms: int = 14
    branch_min_rooms: int = 11
    # Rooms every large house has (beyond its hallways), then rooms drawn with
    # extra_room_weights (Bedroom, Bathroom, Kitchen, LivingRoom): a second living room
    # stands for a family room or a den, ProcTHOR having no type for those.
    core_room_types: tuple[str, ...] = ("LivingRoom", "Kitchen", "Bedroom", "Bedroom", "Bathroom", "Bedroom")
    extra_room_weights: tuple[float, float, float, float] = (0.45, 0.3, 0.0, 0.25)
    area_bedroom_m2: tuple[float, float] = (11.0, 20.0)
    area_bathroom_m2: tuple[float, float] = (5.0, 9.0)
    area_kitchen_m2: tuple[float, float] = (12.0, 22.0)
    area_livingroom_m2: tuple[float, float] = (24.0, 40.0)
    hallway_width_m: tuple[float, float] = (1.4, 1.8)
    max_house_aspect: float = 2.2  # of the house's bounding rectangle
    # Per goal category and house: none of its objects is placed. In a house of 8-14 rooms
    # nearly every category would otherwise be present, and an agent could count on it.
    omit_goal_probability: float = 0.15

    def __post_init__(self) -> None:
        _check_room_mix(self)
        _check_ranges(self)
        if set(self.core_room_types) - set(ROOM_TYPES):
            raise ValueError(f"LargeHouseConfig.core_room_types: expected types among {ROOM_TYPES}, "
                             f"got {self.core_room_types}")
        # Room counts include the hallways: one, or two from branch_min_rooms on.
        if self.min_rooms < len(self.core_room_types) + 1 or self.branch_min_rooms < len(self.core_room_types) + 2:
            raise ValueError(f"LargeHouseConfig: expected min_rooms >= {len(self.core_room_types) + 1} and "
                             f"branch_min_rooms >= {len(self.core_room_types) + 2} (the hallways and the core rooms), "
                             f"got {self.min_rooms}, {self.branch_min_rooms}")
        if not 0 <= self.omit_goal_probability <= 1:
            raise ValueError(f"LargeHouseConfig.omit_goal_probability: expected 0..1, got {self.omit_goal_probability}")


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
    # (floor-house-plant, sink-with-faucet) rather than through room weights, and for
    # hallways, which ProcTHOR's annotations do not weigh.
    extra_floor_weights: tuple[tuple[str, str, float], ...] = (
        ("Bedroom", "HousePlant", 1.0),
        ("LivingRoom", "HousePlant", 1.0),
        ("Kitchen", "HousePlant", 1.0),
        ("Bathroom", "HousePlant", 0.5),
        (HALLWAY, "HousePlant", 1.0),
        (HALLWAY, "SideTable", 0.5),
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
    large: LargeHouseConfig = field(default_factory=LargeHouseConfig)  # floor plan of generated-large houses

    def __post_init__(self) -> None:
        _check_room_mix(self)
        _check_ranges(self)
        for name in ("grid_m", "raster_m", "min_room_side_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"GeneratorConfig.{name}: expected > 0, got {getattr(self, name)}")
        door_wall_m = self.door_width_m[1] + 2 * self.door_corner_margin_m
        if door_wall_m > self.min_room_side_m:
            raise ValueError("GeneratorConfig: min_room_side_m must fit a door (door_width_m high + 2 door_corner_margin_m)")
        if door_wall_m > self.large.hallway_width_m[0]:
            # Two hallways meet across the branch's width: a door must fit there.
            raise ValueError("GeneratorConfig: large.hallway_width_m low must fit a door "
                             "(door_width_m high + 2 door_corner_margin_m)")
        if self.asset_split not in (None, "train", "val", "test"):
            raise ValueError(f"GeneratorConfig.asset_split: expected None, 'train', 'val' or 'test', got {self.asset_split!r}")
