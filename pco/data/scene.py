"""Procedural streets around a drive: ground, curbs, buildings, cars, poles, trees.

The world is built around the sensor's path, so the same code lines a
procedural drive and a real KITTI trajectory (``--poses``). The path is
resampled every 0.5 m and extended 60 m past both ends, so that the first and
the last scans see a whole street and not the edge of the world. Along it runs
a road ribbon (lanes, markings, curbs, sidewalks) lying on the ground plane of
the car (so the road's slope and camber match the poses' pitch and roll);
beyond it a rough (3 cm) 1 m terrain grid reaches 90 m out. Then, on built-up stretches,
two rows of buildings with short gaps, set-backs, annexes and a second row
behind, parked cars, street lamps, trees and street clutter; on open
stretches (like the latter half of KITTI 04) only sparse trees, bushes and
poles. A few cars drive in the other lanes.

Why the variety: on a prototype, one sparse row of buildings let KISS-ICP drift
3.4 %, two rows with gaps, cars and poles and a street extended past the ends
1.4 %. Long flat walls and flat ground give a registration no grip along the road.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from pco.data.lidar import HEIGHT, Target, interpolate_poses

EXTENSION = 60.0  # m of street before the first and after the last pose
STEP = 0.5  # m between samples of the road's centre line
REACH = 90.0  # m of terrain either side of the road
CELL = 1.0  # m, terrain grid spacing
SIDEWALK = 2.0  # m
VERGE = 4.0  # m of ribbon beyond the sidewalk, overlapping the terrain grid (no seams)
# near-infrared (905 nm) albedo: dark asphalt, bright paint and vegetation
ROAD, PAINT, CURB, PAVEMENT, GRASS = 0.16, 0.75, 0.35, 0.3, 0.42
POLE, TRUNK, FOLIAGE, RAIL = 0.45, 0.3, 0.5, 0.6


@dataclass(frozen=True)
class Road:
    """The road's cross-section: offsets (m) from the sensor's path, positive to the left."""

    right: float = -4.0  # right curb: the car drives in the right lane
    left: float = 6.5  # left curb
    curb: float = 0.13  # m, curb height on built-up stretches (open land: 0.02)
    markings: tuple = ((-1.775, False), (1.75, True), (5.275, False))  # (offset, dashed)
    lanes: tuple = ((3.5, -1),)  # lanes of moving traffic: (offset, +1 with us / -1 oncoming)
    parking: tuple = (-3.0, 5.5)  # lines of parked cars
    rails: tuple = ()  # guard-rail lines (highway)


@dataclass(frozen=True)
class Street:
    """What lines one sequence's road (its character, like KITTI's drives)."""

    road: Road = field(default_factory=Road)
    open_from: float | None = None  # fraction of the drive after which the land is open
    open_parts: int = 1  # further open stretches, each 15-30 % of the drive
    buildings: float = 0.85  # chance that a lot holds a building
    setback: tuple = (0.5, 6.0)  # m behind the sidewalk
    height: tuple = (5.0, 22.0)  # m
    parked: float = 0.5  # chance that a parking slot is taken
    traffic: float = 6.0  # moving cars per km of road
    traffic_speed: tuple = (6.0, 13.0)  # m/s
    trees: float = 0.5  # chance of a street tree every ~12 m of sidewalk
    bare_open: bool = False  # open stretches hold nothing (no trees, bushes, poles): featureless


def road_under(poses: np.ndarray, window: int = 11) -> np.ndarray:
    """Poses of the road under a sensor's poses (e.g. KITTI's ground truth): the ground point
    ``HEIGHT`` below the sensor, the road's up axis the car's smoothed over ``window`` frames
    (so the body's sway on its suspension does not tilt the road)."""
    up = poses[:, :3, 2]
    pad = np.pad(up, ((window // 2, window // 2), (0, 0)), mode="edge")
    smooth = np.stack([np.convolve(pad[:, k], np.ones(window) / window, mode="valid")
                       for k in range(3)], axis=1)
    smooth /= np.linalg.norm(smooth, axis=1, keepdims=True)
    forward = poses[:, :3, 0] - np.einsum("ij,ij->i", poses[:, :3, 0], smooth)[:, None] * smooth
    forward /= np.linalg.norm(forward, axis=1, keepdims=True)
    road = np.tile(np.eye(4), (len(poses), 1, 1))
    road[:, :3, 0], road[:, :3, 1], road[:, :3, 2] = forward, np.cross(smooth, forward), smooth
    road[:, :3, 3] = poses[:, :3, 3] - HEIGHT * up
    return road


class RoadPath:
    """The road's centre line: ground point and road axes every ``STEP`` m of arc length,
    from the road's poses under the drive (``road_under`` or ``procedural_drive``)."""

    def __init__(self, road: np.ndarray):
        position = road[:, :3, 3]
        travelled = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(position, axis=0), axis=1))]
        travelled += np.arange(len(road)) * 1e-9  # strictly increasing through standstills
        self.drive = (0.0, float(travelled[-1]))
        self.s = np.arange(-EXTENSION, travelled[-1] + EXTENSION + STEP, STEP)
        frame = np.interp(self.s, travelled, np.arange(len(road)))
        samples = interpolate_poses(road, frame)
        for end, mask, past in ((0, self.s < 0, self.s), (-1, self.s > travelled[-1],
                                                          self.s - travelled[-1])):
            shift = np.tile(np.eye(4), (int(mask.sum()), 1, 1))  # straight on past the ends
            shift[:, 0, 3] = past[mask]
            samples[mask] = road[end] @ shift
        self.forward, self.left, self.up = (samples[:, :3, k] for k in range(3))
        self.ground = samples[:, :3, 3]
        self.heading = np.arctan2(self.forward[:, 1], self.forward[:, 0])
        self.tree = cKDTree(self.ground[:, :2])

    def index(self, s):
        return np.clip(np.round((np.asarray(s) - self.s[0]) / STEP).astype(int), 0,
                       len(self.s) - 1)

    def place(self, s, offset) -> tuple[np.ndarray, np.ndarray]:
        """Ground points at arc length ``s`` and lateral ``offset``, and the road's heading."""
        i = self.index(s)
        return self.ground[i] + np.asarray(offset, dtype=float)[..., None] * self.left[i], \
            self.heading[i]

    def lateral(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signed lateral offset, along-track distance and index of the nearest centre sample."""
        _, i = self.tree.query(xy)
        delta = xy - self.ground[i, :2]
        left, forward = self.left[i, :2], self.forward[i, :2]
        offset = np.einsum("ij,ij->i", delta, left) / np.linalg.norm(left, axis=1)
        along = np.einsum("ij,ij->i", delta, forward) / np.linalg.norm(forward, axis=1)
        return offset, along, i

    def height(self, xy: np.ndarray, k: int = 4) -> np.ndarray:
        """Ground height: inverse-distance blend of the car's ground planes at the k nearest
        samples (each extrapolated at most 15 m, so a camber does not become a cliff)."""
        d, i = self.tree.query(xy, k=k)
        g, n = self.ground[i], self.up[i]
        delta = xy[:, None, :] - g[..., :2]
        delta *= np.minimum(1.0, 15.0 / np.maximum(np.linalg.norm(delta, axis=-1), 1e-9))[..., None]
        z = g[..., 2] - (n[..., 0] * delta[..., 0] + n[..., 1] * delta[..., 1]) / n[..., 2]
        w = 1.0 / (d ** 2 + 0.25)
        return (w * z).sum(axis=1) / w.sum(axis=1)

    def outside(self, xy: np.ndarray, lo: float, hi: float) -> np.ndarray:
        """True where a point lies outside the corridor of offsets (lo, hi) along the road."""
        offset, along, _ = self.lateral(xy.reshape(-1, 2))
        inside = (offset > lo) & (offset < hi) & (np.abs(along) < 2.0)
        return ~inside.reshape(xy.shape[:-1])


def _template(mesh: trimesh.Trimesh, lift: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    return mesh.vertices + [0.0, 0.0, lift], mesh.faces


BOX = _template(trimesh.creation.box(extents=(1.0, 1.0, 1.0)))  # x, y in +-0.5, z in 0..1
CYLINDER = _template(trimesh.creation.cylinder(radius=1.0, height=1.0, sections=8))
SPHERE = _template(trimesh.creation.icosphere(subdivisions=1), lift=0.0)
CAR = (np.r_[BOX[0] * [1.0, 1.0, 0.52] + [0, 0, 0.13],  # body and cabin, 1 x 1 x 1 overall
             BOX[0] * [0.5, 0.9, 0.36] + [-0.05, 0, 0.64]], np.r_[BOX[1], BOX[1] + 8])


class Builder:
    """Collects triangles with one albedo each; instances of a template in one vectorized step."""

    def __init__(self, rng: np.random.Generator):
        self.rng, self.parts, self.count = rng, [], 0

    def add(self, vertices: np.ndarray, faces: np.ndarray, albedo) -> None:
        self.parts.append((vertices, faces + self.count, np.broadcast_to(albedo, len(faces))))
        self.count += len(vertices)

    def instances(self, template, position, yaw, scale, albedo) -> None:
        """Place a template scaled by (k, 3), turned by yaw about z, at (k, 3) base points."""
        position = np.asarray(position, dtype=float).reshape(-1, 3)
        if not len(position):
            return
        vertices, faces = template
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        v = vertices[None] * np.asarray(scale, dtype=float).reshape(-1, 1, 3)
        v = np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], -1)
        k = len(position)
        self.add((v + position[:, None]).reshape(-1, 3),
                 (faces[None] + (np.arange(k) * len(vertices))[:, None, None]).reshape(-1, 3),
                 np.repeat(np.broadcast_to(albedo, k), len(faces)))

    def build(self) -> Target:
        vertices, faces, albedo = (np.concatenate(p) for p in zip(*self.parts))
        albedo = np.clip(albedo * self.rng.uniform(0.85, 1.15, len(albedo)), 0.02, 1.0)
        return Target(trimesh.Trimesh(vertices, faces, process=False), albedo)


def build_world(road_poses: np.ndarray, street: Street, rng: np.random.Generator):
    """The static world (a ``Target``), its moving traffic and the road path of a drive,
    given the road's poses under it (see ``road_under``)."""
    path, road, b = RoadPath(road_poses), street.road, Builder(rng)
    length = path.drive[1] - path.drive[0]
    stretches = [(street.open_from * length, np.inf)] if street.open_from is not None else []
    for _ in range(street.open_parts):
        part = rng.uniform(0.15, 0.3) * length
        start = rng.uniform(0.0, max(length - part, 1e-9))
        stretches.append((start, start + part))

    def is_open(s):
        s = np.asarray(s)
        return np.any([(s >= a) & (s < z) for a, z in stretches], axis=0) if stretches else \
            np.zeros(s.shape, bool)

    curb = np.where(is_open(path.s), 0.02, road.curb)
    _ribbon(path, road, curb, b)
    _terrain(path, road, curb, b)
    _buildings(path, street, is_open, rng, b)
    _street_furniture(path, street, is_open, rng, b)
    _open_land(path, street, is_open, rng, b)
    return b.build(), Traffic(path, street, rng), path


def _ribbon(path: RoadPath, road: Road, curb: np.ndarray, b: Builder) -> None:
    """Road surface strips: verge, sidewalk, vertical curb, lanes with painted lines, ..."""
    r, l = road.right, road.left
    rows = [(r - SIDEWALK - VERGE, 1), (r - SIDEWALK, 1), (r, 1), (r, 0)]
    strips = [GRASS, PAVEMENT, CURB]
    for offset, dashed in road.markings:
        rows += [(offset - 0.075, 0), (offset + 0.075, 0)]
        strips += [ROAD, -PAINT if dashed else PAINT]
    rows += [(l, 0), (l, 1), (l + SIDEWALK, 1), (l + SIDEWALK + VERGE, 1)]
    strips += [ROAD, CURB, PAVEMENT, GRASS]
    offset, raised = (np.array(x, dtype=float) for x in zip(*rows))
    v = path.ground[:, None] + offset[None, :, None] * path.left[:, None]
    v[..., 2] += raised[None] * curb[:, None]
    m, n = len(path.s), len(rows)
    i = (np.arange(m - 1)[:, None] * n + np.arange(n - 1)[None]).ravel()
    faces = np.r_[np.c_[i, i + n, i + n + 1], np.c_[i, i + n + 1, i + 1]]
    albedo = np.tile(np.array(strips), m - 1)
    dash = np.repeat((path.s[:-1] % 12.0) < 3.0, n - 1)  # 3 m of paint every 12 m
    albedo = np.where(albedo < 0, np.where(dash, PAINT, ROAD), albedo)
    b.add(v.reshape(-1, 3), faces, np.r_[albedo, albedo])


def _terrain(path: RoadPath, road: Road, curb: np.ndarray, b: Builder) -> None:
    """1 m terrain grid within ``REACH`` of the road, left out where the ribbon lies."""
    lo, hi = path.ground[:, :2].min(0) - REACH, path.ground[:, :2].max(0) + REACH
    block = 10.0  # find the cells near the road in 10 m blocks first: a long drive's box is big
    bx, by = np.meshgrid(*(np.arange(a, z, block) for a, z in zip(lo, hi)), indexing="ij")
    blocks = np.c_[bx.ravel(), by.ravel()]
    blocks = blocks[path.tree.query(blocks + block / 2)[0] < REACH + block]
    cx, cy = np.meshgrid(np.arange(0, block, CELL), np.arange(0, block, CELL), indexing="ij")
    cells = np.round((blocks[:, None] + np.c_[cx.ravel(), cy.ravel()][None]).reshape(-1, 2)
                     / CELL).astype(np.int64)
    cells = cells[path.tree.query((cells + 0.5) * CELL)[0] < REACH]
    corners = (cells[:, None] + np.array([[0, 0], [1, 0], [1, 1], [0, 1]])[None]).reshape(-1, 2)
    low = corners.min(axis=0)  # non-negative indices, so one int64 key per corner
    keys, inverse = np.unique((corners[:, 0] - low[0]) * 2 ** 32 + corners[:, 1] - low[1],
                              return_inverse=True)
    xy = (np.c_[keys // 2 ** 32, keys % 2 ** 32] + low).astype(float) * CELL
    offset, along, nearest = path.lateral(xy)
    margin = VERGE - 1.5  # kept cells reach < 1.5 m into this zone: onto verge, never sidewalk
    under = (offset > road.right - SIDEWALK - margin) & (offset < road.left + SIDEWALK + margin)
    under &= np.abs(along) <= STEP
    quads = inverse.reshape(-1, 4)
    quads = quads[~under[quads].any(axis=1)]
    z = path.height(xy) + curb[nearest] + b.rng.normal(0.0, 0.03, len(xy))  # rough grass, soil
    b.add(np.c_[xy, z], np.r_[quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], GRASS)


def _boxes(path, s, offset, size, lift, albedo, b: Builder, clear=None) -> None:
    """Boxes (length along the road, depth, height) at arc length s and lateral offset, from
    ``lift`` above the ground up; standing ones (lift 0) sunk 1 m so slopes leave no gap.
    ``clear=(lo, hi)`` drops any box whose footprint reaches into that corridor of the road."""
    s = np.asarray(s, dtype=float)
    if not len(s):
        return
    size = np.asarray(size, dtype=float).reshape(-1, 3)
    lift = np.broadcast_to(np.asarray(lift, dtype=float), s.shape)
    albedo = np.broadcast_to(np.asarray(albedo, dtype=float), s.shape)
    base, yaw = path.place(s, np.broadcast_to(offset, s.shape))
    if clear is not None:
        u = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [0.0, 0.0]])
        local = u[None] * size[:, None, :2]
        c, si = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        xy = base[:, None, :2] + np.stack([c * local[..., 0] - si * local[..., 1],
                                           si * local[..., 0] + c * local[..., 1]], -1)
        ok = path.outside(xy, *clear).all(axis=1)
        base, yaw, size, lift, albedo = base[ok], yaw[ok], size[ok], lift[ok], albedo[ok]
    sink = np.where(lift > 0, 0.0, 1.0)
    base = base + np.stack([0 * lift, 0 * lift, lift - sink], -1)
    b.instances(BOX, base, yaw, size + np.stack([0 * sink, 0 * sink, sink], -1), albedo)


def _buildings(path, street: Street, is_open, rng, b: Builder) -> None:
    """Two rows of buildings with short gaps, varied set-backs and heights, annexes in front
    of some and a second row behind others (all walls and corners give along-road grip)."""
    road, rows = street.road, []
    for side, edge in ((-1.0, road.right), (1.0, road.left)):
        front, at = abs(edge) + SIDEWALK, path.s[0]
        while at < path.s[-1]:
            length = rng.uniform(8.0, 30.0)
            gap = rng.uniform(0.5, 4.0) if rng.random() < 0.75 else rng.uniform(6.0, 15.0)
            centre, at = at + length / 2, at + length + gap
            if is_open(centre) or rng.random() > street.buildings:
                continue
            setback, depth, height = rng.uniform(*street.setback), rng.uniform(8, 16), \
                rng.uniform(*street.height)
            shade = rng.uniform(0.2, 0.6)
            offset = side * (front + setback + depth / 2)
            rows.append((centre, offset, length, depth, height, shade))
            if setback > 1.0 and rng.random() < 0.35:  # a shop front, porch or bay
                deep, wide = rng.uniform(1.0, setback), rng.uniform(0.25, 0.6) * length
                along = centre + rng.uniform(-0.5, 0.5) * (length - wide)
                rows.append((along, side * (front + setback - deep / 2), wide, deep,
                             rng.uniform(3.0, 5.0), rng.uniform(0.2, 0.7)))
            if rng.random() < 0.5:  # a taller block behind, seen through gaps and above roofs
                back = rng.uniform(8.0, 20.0)
                rows.append((centre + rng.uniform(-5, 5), side * (front + setback + depth +
                             rng.uniform(3, 12) + back / 2), rng.uniform(10, 35), back,
                             height * rng.uniform(0.8, 1.8), rng.uniform(0.2, 0.6)))
    if rows:
        s, offset, length, depth, height, shade = np.array(rows).T
        _boxes(path, s, offset, np.c_[length, depth, height], 0.0, shade, b,
               clear=(road.right - SIDEWALK + 0.2, road.left + SIDEWALK - 0.2))


def _street_furniture(path, street: Street, is_open, rng, b: Builder) -> None:
    """Parked cars, street lamps, trees, guard rails and clutter on built-up stretches."""
    road, s0, s1 = street.road, path.s[0], path.s[-1]
    lanes = max([abs(o) for o, _ in road.lanes] + [0.0])

    def along(spacing, chance=1.0):  # arc lengths at random spacings, built-up only
        s = s0 + np.cumsum(rng.uniform(*spacing, int((s1 - s0) / spacing[0]) + 1))
        s = s[s < s1]
        return s[(rng.random(len(s)) < chance) & ~is_open(s)]

    for line in road.parking:  # parked cars, kerb-side
        s = along((5.6, 7.0), street.parked)
        base, yaw = path.place(s, line + rng.normal(0, 0.1, len(s)))
        yaw = yaw + np.radians(rng.normal(0, 2, len(s))) + np.pi * (rng.random(len(s)) < 0.2)
        ok = path.outside(base[:, None, :2], -1.9, lanes + 1.0)[:, 0]
        size = np.c_[rng.uniform(3.9, 4.9, len(s)), rng.uniform(1.7, 1.9, len(s)),
                     rng.uniform(1.4, 1.6, len(s))]
        b.instances(CAR, base[ok] - [0, 0, 0.05], yaw[ok], size[ok],
                    rng.uniform(0.08, 0.8, len(s))[ok])
    kerb = (road.right + 0.1, road.left - 0.1)
    for side, edge in ((-1.0, road.right), (1.0, road.left)):
        s = along((22.0, 40.0))  # street lamps, most with an arm over the road
        base, yaw = path.place(s, edge + side * 0.5)
        radius, height = rng.uniform(0.08, 0.14, len(s)), rng.uniform(5.0, 9.0, len(s))
        ok = path.outside(base[:, None, :2], *kerb)[:, 0]
        b.instances(CYLINDER, base[ok] - [0, 0, 0.5], yaw[ok],
                    np.c_[radius, radius, height + 0.5][ok], POLE)
        arm = ok & (rng.random(len(s)) < 0.6)
        _boxes(path, s[arm], edge - side * 0.4, [0.15, 1.9, 0.15] * np.ones((len(s[arm]), 3)),
               height[arm] - 0.15, POLE, b)
        s = along((8.0, 16.0), street.trees)  # street trees in the sidewalk
        _trees(path, s, edge + side * rng.uniform(1.2, 1.7, len(s)), rng, b, clear=kerb)
        s = along((6.0, 25.0), 0.6)  # bins, boxes, bollards, kiosks
        size = np.c_[rng.uniform(0.4, 1.6, len(s)), rng.uniform(0.4, 1.4, len(s)),
                     rng.uniform(0.5, 1.5, len(s))]
        _boxes(path, s, edge + side * rng.uniform(0.4, 1.6, len(s)), size, 0.0,
               rng.uniform(0.2, 0.7, len(s)), b, clear=kerb)
    for line in road.rails:  # 4 m guard-rail sections on posts, everywhere
        s = np.arange(s0, s1, 4.0)
        _boxes(path, s, line, [4.02, 0.1, 0.32] * np.ones((len(s), 3)), 0.45, RAIL, b)
        _boxes(path, s, line, [0.12, 0.12, 0.78] * np.ones((len(s), 3)), 0.0, RAIL, b)


def _trees(path, s, offset, rng, b: Builder, clear=(-np.inf, -np.inf)) -> None:
    """Trees: a trunk and a squashed icosphere crown."""
    base, yaw = path.place(s, offset)
    ok = path.outside(base[:, None, :2], *clear)[:, 0]
    base, yaw = base[ok], yaw[ok]
    trunk, tall, crown = (rng.uniform(lo, hi, len(base)) for lo, hi in
                          ((0.12, 0.3), (1.8, 3.5), (1.2, 3.2)))
    b.instances(CYLINDER, base - [0, 0, 0.5], yaw, np.c_[trunk, trunk, tall + 0.5 + crown], TRUNK)
    squash = rng.uniform(0.75, 1.25, (len(base), 3))
    b.instances(SPHERE, base + np.c_[0 * tall, 0 * tall, tall + crown * squash[:, 2]],
                yaw, crown[:, None] * squash, FOLIAGE)


def _open_land(path, street: Street, is_open, rng, b: Builder) -> None:
    """Open stretches: a few trees and bushes scattered back from the road, power poles."""
    if street.bare_open:
        return
    road = street.road
    s = path.s[0] + rng.uniform(0, path.s[-1] - path.s[0], int((path.s[-1] - path.s[0]) / 12))
    s = s[is_open(s)]
    side = np.where(rng.random(len(s)) < 0.5, -1.0, 1.0)
    edge = np.where(side < 0, abs(road.right), road.left) + SIDEWALK
    clear = (road.right - SIDEWALK, road.left + SIDEWALK)
    tree = rng.random(len(s)) < 0.5
    _trees(path, s[tree], side[tree] * (edge[tree] + rng.uniform(2, 45, int(tree.sum()))), rng,
           b, clear)
    bush = ~tree
    base, yaw = path.place(s[bush], side[bush] * (edge[bush] + rng.uniform(1, 30, int(bush.sum()))))
    ok = path.outside(base[:, None, :2], *clear)[:, 0]
    size = rng.uniform(0.4, 1.3, (len(base), 1)) * rng.uniform(0.8, 1.2, (len(base), 3))
    b.instances(SPHERE, base[ok], yaw[ok], size[ok], FOLIAGE)
    s = np.arange(path.s[0], path.s[-1], rng.uniform(45.0, 70.0))
    s = s[is_open(s)]
    base, yaw = path.place(s, road.left + SIDEWALK + 1.0)
    b.instances(CYLINDER, base - [0, 0, 0.5], yaw, np.c_[0.13 + 0 * s, 0.13 + 0 * s, 8.5 + 0 * s],
                POLE)


class Traffic:
    """Cars driving in the other lanes at constant speed along the road (a minority of points).

    ``at(t)`` gives the moving cars at time t (s since the first scan) as a ``Target``
    (``None`` when none is on the road); within one sweep they are frozen at the scan time.
    """

    def __init__(self, path: RoadPath, street: Street, rng: np.random.Generator):
        self.path, lanes = path, street.road.lanes
        n = int(rng.poisson(street.traffic * (path.s[-1] - path.s[0]) / 1000.0)) if lanes else 0
        lane = rng.integers(0, max(len(lanes), 1), n)
        self.offset = np.array([lanes[k][0] for k in lane])
        speed = rng.uniform(*street.traffic_speed, n)
        self.velocity = np.array([lanes[k][1] for k in lane]) * speed
        self.start = rng.uniform(path.s[0], path.s[-1], n)
        self.size = np.c_[rng.uniform(3.9, 4.9, n), rng.uniform(1.7, 1.9, n),
                          rng.uniform(1.4, 1.6, n)]
        self.albedo = rng.uniform(0.08, 0.8, n)

    def at(self, t: float) -> Target | None:
        s = self.start + self.velocity * t
        on = (s > self.path.s[0] + 5.0) & (s < self.path.s[-1] - 5.0)
        if not on.any():
            return None
        base, yaw = self.path.place(s[on], self.offset[on])
        b = Builder(np.random.default_rng(0))
        b.instances(CAR, base, yaw + np.where(self.velocity[on] < 0, np.pi, 0.0),
                    self.size[on], self.albedo[on])
        moving = b.build()
        moving.centres = base
        return moving
