"""Incremental (K+2) x M x M semantic map from depth, semantic labels and pose (paper 3.2).

Channels: K category counts, an obstacle count and an explored flag on a world-frame grid
centred where the map was created, plus the travelled trajectory.

One update, per frame:

1. Subsample the frame: keep pixel (k//2 + k*i, k//2 + k*j) for downscale k. Each kept
   sample is a real pixel with its exact ray, so depth 0 stays invalid and labels stay
   aligned with depth (SemExp subsamples the same way); surfaces thinner than k pixels
   can be missed far away.
2. Back-project valid depth (inside [min_depth_m, max_depth_m]) to the world. Heights
   split the points: below ``obstacle_min_m`` floor (explored), up to camera height +
   ``obstacle_above_camera_m`` obstacle (counted, explored), higher ignored (ceiling).
   Labelled pixels with valid depth add to their category channel, at any height; points of a
   ``walkable`` category (the stairs, for floor-aware agents) count as floor at any height,
   and with ``drop_m`` points far below the floor stand for the edge of a drop (MapConfig).
3. Carve the free space the rays crossed: the view is split into azimuth sectors; each
   sector is marked explored from the camera out to its nearest obstacle point, or to
   its farthest floor point where it has no obstacle. A pixel whose ray would meet the
   floor within range but has no valid depth saw something nearer than ``min_depth_m``
   and stops its sector at the camera. Views tilted so far up that no ray meets the
   floor within range carve nothing (their rays pass over low objects unseen). Without this the floor up to ~1.4 m ahead, which
   the camera never sees at tilt 0 (0.88 m high, 31.7 deg half vertical FoV), would stay
   unexplored and far floor (sparse points) would be full of holes.
4. Mark the agent's footprint explored and paint the trajectory since the last update.

Counts accumulate over frames (saturating uint16); a cell is obstacle / category once its
count reaches the configured threshold. All per-frame work is done in a window around
the touched cells, never over the whole map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from voronav.geometry.camera import CameraConfig, camera_axes, pixel_rays
from voronav.geometry.grid import GridFrame
from voronav.geometry.masks import box_slices, box_union, collision_patch, disk_offsets, grow_box, read_only
from voronav.geometry.pose import Pose
from voronav.mapping.config import MapConfig

_COUNT_MAX = np.iinfo(np.uint16).max
_CARVE_STEP = 0.7  # carve-ray spacing (angular at the farthest range, and radial), in cells
_VIEW_CACHE_SIZE = 8  # tilts whose ray geometry is kept (the agent uses a few discrete tilts)

Window = tuple[slice, slice]


@dataclass(frozen=True)
class _ViewGeometry:
    """Ray geometry of the subsampled frame at one tilt, in the agent's heading frame
    (right, up, horizontal forward), per metre of z-depth. H', W' = subsampled frame size."""

    right: np.ndarray  # (H' * W',) float32, right component of each pixel's ray (row-major)
    up: np.ndarray  # (H' * W',) float32, up component
    forward: np.ndarray  # (H' * W',) float32, horizontal forward component
    horizontal: np.ndarray  # (H' * W',) float32, horizontal length
    sector_bin: np.ndarray  # (H' * W',) int32, azimuth sector * n_rho: the sector's first (sector, distance) bin
    expects_floor: np.ndarray  # (H' * W',) bool, the ray meets the floor within max depth
    n_sectors: int
    n_rho: int  # horizontal-distance bins of one cell each
    ray_azimuth: np.ndarray  # (R,) carve-ray azimuths, radians right of the heading
    ray_sector: np.ndarray  # (R,) int, sector of each carve ray
    radii: np.ndarray  # (S,) float64 (float32 values), ascending radial sample distances along carve rays, metres
    radii_cells: np.ndarray  # (S,) float64, the same in cells (float32 quotients radii / cell_m)


def _bounds(rows: np.ndarray, cols: np.ndarray) -> tuple[int, int, int, int]:
    """Half-open (row0, row1, col0, col1) box of non-empty cell index arrays."""
    return int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1


def _saturating_add(counts: np.ndarray, add: np.ndarray) -> None:
    """uint16 counts += integer add (>= 0, same shape) in place, clipped at the uint16 maximum."""
    if int(counts.max()) + int(add.max()) <= _COUNT_MAX:  # the usual case: nothing saturates
        np.add(counts, add, out=counts, casting="unsafe")
    else:
        counts += np.minimum(add, _COUNT_MAX - counts.astype(np.int64)).astype(np.uint16)


@dataclass
class SemanticMap:
    """Semantic map state. M = ``grid.rows`` = ``grid.cols``, K = ``len(config.categories)``.

    obstacle_counts : (M, M) uint16, obstacle-band points seen per cell (plus collisions).
    explored : (M, M) bool, cells seen (points, carved free rays, the agent's footprint).
    category_counts : (K, M, M) uint16, labelled points per cell and category.
    walls : (M, M) bool, cells with an obstacle point at least ``wall_min_m`` high.
    collisions : (M, M) bool, patches marked where a forward step was blocked (part of the
        obstacle mask; cleared by :meth:`clear_collisions`, since a mark guesses where the
        unseen obstacle is and a wrong guess can seal a passage).
    visited : (M, M) bool, cells within ``agent_radius_m`` of the travelled trajectory.
    trail : (M, M) bool, cells the agent's centre passed through (the trajectory line).
    trajectory : agent (x, z) in metres at each update, in order.
    touched : half-open (row0, row1, col0, col1) box of every cell written so far, or None.
    """

    config: MapConfig
    camera: CameraConfig
    grid: GridFrame
    obstacle_counts: np.ndarray
    explored: np.ndarray
    category_counts: np.ndarray
    walls: np.ndarray
    collisions: np.ndarray
    visited: np.ndarray
    trail: np.ndarray
    trajectory: list[tuple[float, float]] = field(default_factory=list)
    touched: tuple[int, int, int, int] | None = None
    _views: dict[float, _ViewGeometry] = field(default_factory=dict, repr=False)
    # obstacle_mask() until the next write (_touch, clear_collisions): callers ask several times a step
    _obstacles: np.ndarray | None = field(default=None, repr=False)
    # (M, M) float32 highest point (world y, metres: the pose's y plus the height above it) of a
    # walkable category seen in each cell, -inf where none: the stairs' surface.
    walkable_height: np.ndarray | None = None
    # The elevation (world y, metres) that heights are measured from: a floor's, so that the
    # floor stays floor and its furniture obstacles when seen from a step below or above it (a
    # floor-aware agent stepping off the stairs); None: from the agent's feet in each frame.
    floor_y: float | None = None
    # Whether the walkable cells are free (True) or block like obstacles (False): floor-aware
    # agents open them while they climb only.
    _open_walkable: bool = field(default=False, repr=False)

    def open_walkable(self, flag: bool) -> None:
        """Let the planner onto the walkable cells (True), or not (False)."""
        if flag != self._open_walkable:
            self._open_walkable, self._obstacles = flag, None

    @property
    def _walkable(self) -> np.ndarray:
        """Category indices of ``config.walkable``."""
        return np.array([self.config.categories.index(c) for c in self.config.walkable], dtype=np.int64)

    @classmethod
    def create(cls, config: MapConfig, camera: CameraConfig, origin_x: float, origin_z: float,
               floor_y: float | None = None) -> "SemanticMap":
        """Empty map of ``config.size_m`` centred on world (origin_x, origin_z), metres, whose
        heights count from elevation ``floor_y`` (None: from the agent's feet)."""
        if camera.width % config.downscale or camera.height % config.downscale:
            raise ValueError(
                f"MapConfig.downscale {config.downscale} must divide the camera frame {camera.width}x{camera.height}"
            )
        m = config.cells
        half = m * config.cell_m / 2.0
        grid = GridFrame(origin_x - half, origin_z - half, config.cell_m, m, m)
        # np.zeros maps untouched pages lazily, so the large (K, M, M) array costs only what is written.
        return cls(
            config=config,
            camera=camera,
            grid=grid,
            obstacle_counts=np.zeros((m, m), np.uint16),
            explored=np.zeros((m, m), bool),
            category_counts=np.zeros((len(config.categories), m, m), np.uint16),
            walls=np.zeros((m, m), bool),
            collisions=np.zeros((m, m), bool),
            visited=np.zeros((m, m), bool),
            trail=np.zeros((m, m), bool),
            floor_y=floor_y,
        )

    # ------------------------------------------------------------------ update

    def update(self, depth: np.ndarray, pose: Pose, labels: np.ndarray | None = None) -> None:
        """Add one frame taken at ``pose``.

        Parameters
        ----------
        depth : (H, W) z-depth in metres, H x W = the camera's frame; 0, NaN and values
            outside [min_depth_m, max_depth_m] are invalid.
        pose : agent pose in the world frame (x, z metres; yaw, tilt radians).
        labels : optional (H, W) integer label image of map category indices
            (``config.categories`` order), -1 (any negative) = no category; read (and
            checked) only at the pixels the map keeps (``downscale``).
        """
        cam, cfg = self.camera, self.config
        depth = np.asarray(depth)
        if depth.shape != (cam.height, cam.width):
            raise ValueError(f"depth has shape {depth.shape}, the camera expects {(cam.height, cam.width)}")
        k = cfg.downscale
        lab = None
        if labels is not None:
            labels = np.asarray(labels)
            if labels.shape != depth.shape or not np.issubdtype(labels.dtype, np.integer):
                raise ValueError(
                    f"labels must be an integer image of shape {depth.shape}, got {labels.dtype} {labels.shape}"
                )
            lab = labels[k // 2 :: k, k // 2 :: k].ravel()  # only the pixels read are checked
            if lab.size and lab.max() >= len(cfg.categories):
                raise ValueError(
                    f"labels holds category index {lab.max()}, the map has {len(cfg.categories)} categories"
                )
        if not all(math.isfinite(v) for v in (pose.x, pose.z, pose.yaw, pose.tilt)):
            raise ValueError(f"pose must be finite, got {pose}")

        view = self._view(pose.tilt)
        d = depth[k // 2 :: k, k // 2 :: k].astype(np.float32).ravel()
        base_y = pose.y if self.floor_y is None else self.floor_y  # where heights count from
        camera_m = cam.height_m + pose.y - base_y  # the camera's height above that
        with np.errstate(invalid="ignore"):
            valid = (d >= cam.min_depth_m) & (d <= cam.max_depth_m)  # NaN fails both
            height = camera_m + d * view.up
        drop = np.zeros(d.shape, bool)
        if cfg.drop_m is not None:
            drop = valid & (height < -cfg.drop_m)
            if drop.any():  # seen over a drop's edge: the ray's crossing of the floor's plane instead
                d, height = d.copy(), height.copy()
                d[drop] *= camera_m / (camera_m - height[drop])
                height[drop] = -cfg.drop_slope * d[drop] * view.horizontal[drop]
                lab = np.full(d.shape, -1, np.int64) if lab is None else lab.astype(np.int64)
                lab[drop] = cfg.categories.index(cfg.drop_category)
        # Floor points lie below obstacle_min_m, obstacle points from there to the band's top.
        top = max(cfg.obstacle_min_m, camera_m + cfg.obstacle_above_camera_m)
        hits = np.flatnonzero(valid & (height < top))
        hit_depth, hit_height = d[hits], height[hits]
        hit_floor = hit_height < cfg.obstacle_min_m
        if cfg.walkable and lab is not None:  # walkable surface at any height (the stairs)
            hit_floor |= np.isin(lab[hits], self._walkable)
        hit_drop = drop[hits]
        rowf, colf = self._cells(view, pose, hits, hit_depth)
        self._add_points(rowf, colf, ~hit_floor & ~hit_drop)
        tall = ~hit_floor & (hit_height >= cfg.wall_min_m)
        if tall.any():
            self._mark(self.walls, rowf[tall].astype(np.int64), colf[tall].astype(np.int64))
        if lab is not None:
            px = np.flatnonzero(valid & (lab >= 0))
            self._add_categories(*self._cells(view, pose, px, d[px]), lab[px])
            if cfg.walkable:
                self._add_walkable_heights(view, pose, px[np.isin(lab[px], self._walkable)], d, height + base_y)
        self._carve(view, pose, hits, hit_depth, hit_floor, valid, hit_drop)
        self._paint_agent(pose.x, pose.z)

    def _cells(self, view: _ViewGeometry, pose: Pose, px: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional (row, col) cell coordinates of the hits of flat pixel indices ``px`` at ``depth`` metres."""
        cell = self.config.cell_m
        cos_y, sin_y = math.cos(pose.yaw) / cell, math.sin(pose.yaw) / cell
        right = view.right[px] * depth
        forward = view.forward[px] * depth
        colf = (pose.x - self.grid.x0) / cell + right * cos_y + forward * sin_y
        rowf = (pose.z - self.grid.z0) / cell + forward * cos_y - right * sin_y
        return rowf, colf

    def _on_map(
        self, rowf: np.ndarray, colf: np.ndarray, *extra: np.ndarray
    ) -> tuple[list[np.ndarray], tuple[int, int, int, int]] | None:
        """Integer rows and cols of the fractional cell coordinates on the map, with the matching
        ``extra`` items, and their half-open (row0, row1, col0, col1) box; None if none is on the map."""
        if not rowf.size:
            return None
        lo_r, hi_r, lo_c, hi_c = rowf.min(), rowf.max(), colf.min(), colf.max()
        if lo_r >= 0 and lo_c >= 0 and hi_r < self.grid.rows and hi_c < self.grid.cols:
            # Usually the whole view lies on the map: no selection, and the float extremes
            # truncate to the integer ones.
            return [rowf.astype(np.int32), colf.astype(np.int32), *extra], (int(lo_r), int(hi_r) + 1, int(lo_c), int(hi_c) + 1)
        inside = (colf >= 0) & (colf < self.grid.cols) & (rowf >= 0) & (rowf < self.grid.rows)
        if not inside.any():
            return None
        rows, cols = rowf[inside].astype(np.int32), colf[inside].astype(np.int32)
        return [rows, cols, *(e[inside] for e in extra)], _bounds(rows, cols)

    def _add_points(self, rowf: np.ndarray, colf: np.ndarray, is_obstacle: np.ndarray) -> None:
        """Explored flags for floor and obstacle points, obstacle counts for the latter."""
        on_map = self._on_map(rowf, colf, is_obstacle)
        if on_map is None:
            return
        (rows, cols, is_obstacle), (r0, r1, c0, c1) = on_map
        h, w = r1 - r0, c1 - c0
        key = (rows - r0) * w + (cols - c0) + is_obstacle * (h * w)
        counts = np.bincount(key, minlength=2 * h * w).reshape(2, h, w)
        win = np.s_[r0:r1, c0:c1]
        self.explored[win] |= (counts[0] + counts[1]) > 0
        _saturating_add(self.obstacle_counts[win], counts[1])
        self._touch(r0, r1, c0, c1)

    def _add_categories(self, rowf: np.ndarray, colf: np.ndarray, labels: np.ndarray) -> None:
        """Category counts of labelled points (``labels`` = their category indices)."""
        on_map = self._on_map(rowf, colf, labels)
        if on_map is None:
            return
        (rows, cols, labels), box = on_map
        # Few labelled points over K windows: count them sorted, per flat (category, row, col) index.
        g = self.grid
        cells, n = np.unique((labels.astype(np.int64) * g.rows + rows) * g.cols + cols, return_counts=True)
        flat = self.category_counts.reshape(-1)
        counts = flat[cells]
        _saturating_add(counts, n)
        flat[cells] = counts
        self._touch(*box)

    def _add_walkable_heights(self, view: _ViewGeometry, pose: Pose, px: np.ndarray, depth: np.ndarray,
                              height: np.ndarray) -> None:
        """Raise ``walkable_height`` to the world heights ``height`` of the walkable points of pixels ``px``."""
        if self.walkable_height is None:
            self.walkable_height = np.full(self.grid.shape, -np.inf, np.float32)
        on_map = self._on_map(*self._cells(view, pose, px, depth[px]), height[px])
        if on_map is None:
            return
        (rows, cols, h), _ = on_map
        np.maximum.at(self.walkable_height, (rows, cols), h.astype(np.float32))

    def _carve(
        self, view: _ViewGeometry, pose: Pose, hits: np.ndarray, depth: np.ndarray, is_floor: np.ndarray,
        valid: np.ndarray, is_drop: np.ndarray | None = None,
    ) -> None:
        """Mark explored the free space between the camera and what each azimuth sector hit.

        ``hits`` are the flat pixel indices of floor and obstacle points, ``depth`` their
        z-depths, ``valid`` the (H' * W',) valid-depth flags. A view whose rays all miss
        the floor within range (tilted up) carves nothing: its rays pass over low objects
        it cannot see. ``is_drop`` flags the hits that stand for a drop (``MapConfig.drop_m``):
        a sector with one ends at its last floor point nearer than the drop (the drop's edge),
        whatever it hit beyond, so that no free space is carved over the drop.
        """
        if not view.expects_floor.any():
            return
        cell = self.config.cell_m
        rho = np.minimum((depth * view.horizontal[hits] / cell).astype(np.int32), view.n_rho - 1)
        # Histogram over (kind, sector, distance bin); kind 0 = stops the ray, 1 = floor.
        plane = view.n_sectors * view.n_rho
        hist = np.zeros(2 * plane, bool)
        hist[view.sector_bin[hits] + rho + plane * is_floor] = True
        hist[view.sector_bin[view.expects_floor & ~valid]] = True  # saw something nearer than min depth
        stop, seen_floor = hist.reshape(2, view.n_sectors, view.n_rho)
        if is_drop is not None and is_drop.any():
            drops = np.zeros(plane, bool)
            drops[view.sector_bin[hits[is_drop]] + rho[is_drop]] = True
            drops = drops.reshape(view.n_sectors, view.n_rho)
            edge = np.where(drops.any(axis=1), np.argmax(drops, axis=1), view.n_rho)  # first drop bin per sector
            before = np.arange(view.n_rho)[None, :] < edge[:, None]
            stop = stop & before  # what lies beyond a drop's edge bounds no carve
            seen_floor = seen_floor & before
        # Reach the near edge of the distance bin of the stop or of the farthest floor point:
        # those points mark their own cells, and a carve ray must not cross a wall's base.
        last_floor = view.n_rho - 1 - np.argmax(seen_floor[:, ::-1], axis=1)
        reach_bins = np.where(stop.any(axis=1), np.argmax(stop, axis=1), np.where(seen_floor.any(axis=1), last_floor, 0))
        reach = reach_bins[view.ray_sector] * cell  # metres along each carve ray
        # Each carve ray samples the radii short of its reach, a prefix of the ascending radii;
        # the samples of all rays one after the other.
        count = np.searchsorted(view.radii, reach)
        total = int(count.sum())
        if total == 0:
            return
        r = view.radii_cells[np.arange(total) - np.repeat(np.cumsum(count) - count, count)]
        azimuth = pose.yaw + view.ray_azimuth
        cols = np.floor((pose.x - self.grid.x0) / cell + r * np.repeat(np.sin(azimuth), count)).astype(np.int64)
        rows = np.floor((pose.z - self.grid.z0) / cell + r * np.repeat(np.cos(azimuth), count)).astype(np.int64)
        self._mark(self.explored, rows, cols)

    def _paint_agent(self, x: float, z: float) -> None:
        """Footprint explored; trajectory segment from the previous update painted visited."""
        cell = self.config.cell_m
        disk = disk_offsets(self.config.agent_radius_m / cell)
        x_prev, z_prev = self.trajectory[-1] if self.trajectory else (x, z)
        steps = int(math.ceil(math.hypot(x - x_prev, z - z_prev) / (0.5 * cell))) + 1
        t = np.linspace(0.0, 1.0, steps)
        row, col = self.grid.to_cell(x_prev + t * (x - x_prev), z_prev + t * (z - z_prev))
        self._mark(self.trail, row, col)
        self._mark(self.visited, (row[:, None] + disk[None, :, 0]).ravel(), (col[:, None] + disk[None, :, 1]).ravel())
        row, col = self.grid.to_cell(x, z)
        self._mark(self.explored, row + disk[:, 0], col + disk[:, 1])
        self.trajectory.append((float(x), float(z)))

    def _mark(self, layer: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> None:
        """Set (M, M) ``layer`` (C-contiguous, as :meth:`create` makes it) at the cells
        (int arrays ``rows``, ``cols``) inside the map."""
        if not rows.size:
            return
        box = _bounds(rows, cols)
        if box[0] < 0 or box[2] < 0 or box[1] > self.grid.rows or box[3] > self.grid.cols:  # usually all inside
            inside = self.grid.contains(rows, cols)
            if not inside.any():
                return
            rows, cols = rows[inside], cols[inside]
            box = _bounds(rows, cols)
        layer.reshape(-1)[rows * self.grid.cols + cols] = True  # flat indices: faster than (rows, cols)
        self._touch(*box)

    def _touch(self, r0: int, r1: int, c0: int, c1: int) -> None:
        """Grow ``touched`` by a box just written (whoever writes the layers calls this)."""
        self._obstacles = None
        self.touched = box_union(self.touched, (r0, r1, c0, c1))

    def _view(self, tilt: float) -> _ViewGeometry:
        """Ray geometry for ``tilt`` (cached: the agent uses a few discrete tilts)."""
        key = round(float(tilt), 9)
        if key not in self._views:
            if len(self._views) >= _VIEW_CACHE_SIZE:
                del self._views[next(iter(self._views))]
            self._views[key] = self._make_view(key)
        return self._views[key]

    def _make_view(self, tilt: float) -> _ViewGeometry:
        cam, cfg = self.camera, self.config
        k = cfg.downscale
        # At yaw 0 the world x, y, z axes are the heading frame's right, up and horizontal forward.
        dirs = pixel_rays(cam)[k // 2 :: k, k // 2 :: k] @ camera_axes(0.0, tilt).T
        right, up, forward = dirs[..., 0], dirs[..., 1], dirs[..., 2]
        azimuth = np.arctan2(right, forward)
        horizontal = np.hypot(right, forward)
        a0, span = azimuth.min(), max(float(np.ptp(azimuth)), 1e-9)
        rho_max = cam.max_depth_m * float(horizontal.max())
        # Sectors about one cell wide at the farthest range, but no narrower than a pixel column.
        n_sectors = int(np.clip(math.ceil(span * rho_max / cfg.cell_m), 1, dirs.shape[1]))
        sector = np.minimum(((azimuth - a0) / span * n_sectors).astype(np.int32), n_sectors - 1)
        n_rays = int(math.ceil(span * rho_max / (_CARVE_STEP * cfg.cell_m))) + 1
        ray_azimuth = np.linspace(a0, a0 + span, n_rays)
        n_rho = int(math.ceil(rho_max / cfg.cell_m)) + 1
        radii = np.arange(0.0, rho_max, _CARVE_STEP * cfg.cell_m, dtype=np.float32)
        return _ViewGeometry(
            right=right.astype(np.float32).ravel(),
            up=up.astype(np.float32).ravel(),
            forward=forward.astype(np.float32).ravel(),
            horizontal=horizontal.astype(np.float32).ravel(),
            sector_bin=(sector * n_rho).ravel(),
            expects_floor=(-up * cam.max_depth_m >= cam.height_m).ravel(),
            n_sectors=n_sectors,
            n_rho=n_rho,
            ray_azimuth=ray_azimuth,
            ray_sector=np.minimum(((ray_azimuth - a0) / span * n_sectors).astype(np.int64), n_sectors - 1),
            radii=radii.astype(np.float64),
            radii_cells=(radii / cfg.cell_m).astype(np.float64),
        )

    # ------------------------------------------------------------------ queries

    def mark_collision(self, x: float, z: float, yaw: float) -> None:
        """Mark obstacle the patch just ahead of an agent at (x, z) metres facing ``yaw`` radians
        that failed to move: ``collision_depth_m`` deep from its rim, ``collision_width_m`` wide.
        The marks are part of :meth:`obstacle_mask`, so the planner, the RVG and the frontiers see them."""
        cfg, g = self.config, self.grid
        rows, cols = collision_patch((z - g.z0) / g.cell_m, (x - g.x0) / g.cell_m, yaw, cfg.agent_radius_m / g.cell_m,
                                     cfg.collision_depth_m / g.cell_m, cfg.collision_width_m / g.cell_m)
        self._mark(self.explored, rows, cols)
        self._mark(self.collisions, rows, cols)

    def clear_collisions(self) -> None:
        """Forget the collision marks (the escape does, when the marks seem to box the agent in)."""
        self.collisions[:] = False
        self._obstacles = None

    def world_to_cell(self, x, z):
        """(row, col) int cell indices of world points (metres); may lie outside the map."""
        return self.grid.to_cell(x, z)

    def explored_bbox(self, margin_cells: int = 0) -> Window:
        """(row slice, col slice) around every cell written so far, grown by ``margin_cells``
        and clipped to the map; empty slices before the first update."""
        if self.touched is None:
            return slice(0, 0), slice(0, 0)
        return box_slices(grow_box(self.touched, margin_cells, self.grid.shape))

    def explored_mask(self, window: Window | None = None) -> np.ndarray:
        """Read-only (M, M) bool view of the explored cells, or of ``window``."""
        return read_only(self.explored[window or np.s_[:, :]])

    def obstacle_mask(self, window: Window | None = None) -> np.ndarray:
        """Read-only (M, M) bool: cells with at least ``obstacle_threshold`` obstacle points or a
        collision mark (and cells of the walkable categories, unless :meth:`open_walkable`);
        or a new array of ``window`` of it."""
        if window is not None:
            out = (self.obstacle_counts[window] >= self.config.obstacle_threshold) | self.collisions[window]
            if self.config.walkable and not self._open_walkable:
                for name in self.config.walkable:
                    out |= self.category_mask(name, window)
            return out
        if self._obstacles is None:  # a new array: masks handed out before stay as they were
            out = np.zeros(self.explored.shape, bool)
            box = self.explored_bbox()  # nothing lies outside the written box: compute only that
            out[box] = self.obstacle_mask(box)
            self._obstacles = read_only(out)
        return self._obstacles

    def wall_mask(self, window: Window | None = None) -> np.ndarray:
        """Read-only (M, M) bool view of the cells with obstacle points at least ``wall_min_m`` high, or of ``window``."""
        return read_only(self.walls[window or np.s_[:, :]])

    def free_space(self, window: Window | None = None) -> np.ndarray:
        """(M, M) bool: explored and not obstacle (or ``window`` of it), the area the RVG is built on."""
        return self.explored_mask(window) & ~self.obstacle_mask(window)

    def visited_mask(self, window: Window | None = None) -> np.ndarray:
        """Read-only (M, M) bool view of the cells the agent's trajectory covered, or of ``window``."""
        return read_only(self.visited[window or np.s_[:, :]])

    def trail_mask(self, window: Window | None = None) -> np.ndarray:
        """Read-only (M, M) bool view of the cells the agent's centre passed through, or of ``window``."""
        return read_only(self.trail[window or np.s_[:, :]])

    def category_index(self, name: str) -> int:
        """Channel index of a category name; KeyError lists the map's categories."""
        try:
            return self.config.categories.index(name)
        except ValueError:
            raise KeyError(f"unknown map category {name!r}; the map has {list(self.config.categories)}") from None

    def category_mask(self, name: str, window: Window | None = None) -> np.ndarray:
        """(M, M) bool: cells with at least ``category_threshold`` points of category ``name``."""
        counts = self.category_counts[self.category_index(name)]
        return counts[window or np.s_[:, :]] >= self.config.category_threshold

    def channels(self, window: Window | None = None) -> np.ndarray:
        """The paper's (K + 2, M, M) bool map (or ``window`` of it): K categories, obstacle, explored."""
        win = window or np.s_[:, :]
        cats = self.category_counts[(slice(None), *win)] >= self.config.category_threshold
        return np.concatenate([cats, self.obstacle_mask(win)[None], self.explored[win][None]])

    def explored_area_m2(self) -> float:
        """Explored floor-plan area, square metres."""
        return float(np.count_nonzero(self.explored[self.explored_bbox()])) * self.config.cell_m**2
