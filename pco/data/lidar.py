"""The simulated Velodyne HDL-64E and the car-like drive that carries it.

KITTI's sensor (Geiger et al., "Vision meets robotics: the KITTI dataset",
IJRR 2013): an HDL-64E on the roof, 1.73 m above the road, turning at 10 Hz,
64 beams from +2.0 deg down to -24.9 deg in two blocks of 32, the upper block
denser. DeepPCO projects exactly these rows into its panoramic image
(Section III-A), so the beam layout here is KITTI's, not an even spread.

A sweep turns clockwise (seen from above) starting behind the car; its pose is
the one it has when it looks straight ahead, half-way through the sweep (when
KITTI's cameras are triggered). With ``motion_distortion`` every azimuth column
is cast from the pose interpolated to the moment it fires, as a real spinning
sensor does; the points are still given in the frame of the scan's pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pco.geometry import inverse

HEIGHT = 1.73  # m, sensor above the road (KITTI's setup)
BLOCK_RATIO = 1.5  # lower-block beam spacing / upper-block spacing (~1/2 deg vs ~1/3 deg)


# --- the sensor -------------------------------------------------------------------------


def beam_elevations(sensor) -> np.ndarray:
    """Elevation (deg) of every beam, top first: two blocks, the lower 1.5x sparser.

    With KITTI's 64 beams from +2.0 to -24.9 deg this gives 0.34 deg steps down
    to -8.6 deg and 0.51 deg steps below, as on the HDL-64E.
    """
    if sensor.beams == 1:
        return np.array([float(sensor.fov_up)])
    upper = (sensor.beams + 1) // 2
    steps = np.r_[np.ones(upper - 1), np.full(sensor.beams - upper, BLOCK_RATIO)]
    spacing = (sensor.fov_up - sensor.fov_down) / steps.sum()
    return sensor.fov_up - np.r_[0.0, np.cumsum(steps)] * spacing


def sweep_rays(sensor) -> tuple[np.ndarray, np.ndarray]:
    """Unit ray directions (beams, columns, 3) in the sensor frame, and each column's
    firing time relative to the scan's pose in frames (-0.5 at the start, 0 straight ahead)."""
    columns = np.arange(sensor.azimuth_steps) + 0.5
    azimuth = np.pi - 2.0 * np.pi * columns / sensor.azimuth_steps  # clockwise from behind
    elevation = np.radians(beam_elevations(sensor))[:, None]
    directions = np.stack(np.broadcast_arrays(
        np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
        np.sin(elevation)), axis=-1)
    return directions, columns / sensor.azimuth_steps - 0.5


def interpolate_poses(poses: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Poses at fractional frame indices ``t`` (extrapolating past both ends).

    Between frames i and i+1 the motion ``inv(T_i) @ T_{i+1}`` is scaled: its
    rotation vector and translation times the fraction (constant-velocity screw).
    """
    poses, t = np.asarray(poses, dtype=np.float64), np.asarray(t, dtype=np.float64)
    if len(poses) == 1:
        return np.repeat(poses, len(t), axis=0)
    i = np.clip(np.floor(t).astype(int), 0, len(poses) - 2)
    fraction = (t - i)[:, None]
    relative = inverse(poses[i]) @ poses[i + 1]
    step = np.tile(np.eye(4), (len(t), 1, 1))
    rotvec = Rotation.from_matrix(relative[:, :3, :3]).as_rotvec()
    step[:, :3, :3] = Rotation.from_rotvec(rotvec * fraction).as_matrix()
    step[:, :3, 3] = relative[:, :3, 3] * fraction
    return poses[i] @ step


@dataclass
class Target:
    """Triangles a scan can hit: a trimesh ray intersector (Embree) and per-face albedo;
    ``centres`` of the objects, for moving ones (so a scan casts only rays toward them)."""

    mesh: object  # trimesh.Trimesh
    albedo: np.ndarray
    centres: np.ndarray | None = None

    def __post_init__(self):
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        triangles = self.mesh.vertices[self.mesh.faces]
        normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
        self.normals = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        self.corner = triangles[:, 0]
        self.intersector = RayMeshIntersector(self.mesh)

    def cast(self, origins: np.ndarray, directions: np.ndarray):
        """First hit of every ray: (ray index, face index, range in m, |cos incidence|)."""
        face, ray = self.intersector.intersects_id(origins, directions, multiple_hits=False)
        n, d = self.normals[face], directions[ray]
        cos = np.einsum("ij,ij->i", n, d)
        # exact float64 range on the hit triangle's plane (Embree works in float32)
        rng = np.einsum("ij,ij->i", n, self.corner[face] - origins[ray]) / np.where(
            np.abs(cos) > 1e-9, cos, np.nan)
        ok = np.isfinite(rng) & (rng > 0)
        return ray[ok], face[ok], rng[ok], np.abs(cos[ok])


class Lidar:
    """Casts one sweep into the static world (plus optional moving objects).

    ``scan(poses, i, rng)`` -> (N, 4) float32 x, y, z, reflectance in the frame
    of pose ``poses[i]``: hits within ``max_range``, Gaussian range noise along
    the ray, a random fraction ``dropout`` lost, reflectance = albedo of the
    surface x (0.25 + 0.75 |cos incidence|), quantized to 0.01 like KITTI's.
    """

    def __init__(self, sensor, world: Target):
        self.sensor, self.world = sensor, world
        self.directions, self.tau = sweep_rays(sensor)

    def scan(self, poses: np.ndarray, i: int, rng: np.random.Generator,
             moving: Target | None = None) -> np.ndarray:
        beams, columns = self.directions.shape[:2]
        if self.sensor.motion_distortion:
            column_poses = interpolate_poses(poses, i + self.tau)
            directions = _rotate(column_poses[:, :3, :3], self.directions).reshape(-1, 3)
            origins = np.broadcast_to(column_poses[None, :, :3, 3], (beams, columns, 3))
            origins = origins.reshape(-1, 3)
        else:
            directions = _rotate(poses[i][:3, :3], self.directions.reshape(-1, 3))
            origins = np.broadcast_to(poses[i][:3, 3], directions.shape)

        best = np.full(len(origins), np.inf)
        albedo, cos = np.zeros(len(origins)), np.zeros(len(origins))
        for target, rays in ((self.world, None), (moving, self._toward(moving, poses[i]))):
            if target is None or (rays is not None and not len(rays)):
                continue
            ray, face, r, c = target.cast(origins[rays] if rays is not None else origins,
                                          directions[rays] if rays is not None else directions)
            ray = rays[ray] if rays is not None else ray
            nearer = r < best[ray]
            ray = ray[nearer]
            best[ray], albedo[ray], cos[ray] = r[nearer], target.albedo[face[nearer]], c[nearer]

        keep = best <= self.sensor.max_range
        keep &= rng.random(len(best)) >= self.sensor.dropout
        ranges = best[keep] + rng.normal(0.0, self.sensor.range_noise, int(keep.sum()))
        if self.sensor.motion_distortion:  # hits in the world, then into the scan's frame
            world = origins[keep] + directions[keep] * ranges[:, None]
            to_scan = inverse(poses[i])
            local = _rotate(to_scan[:3, :3], world) + to_scan[:3, 3]
        else:  # every ray leaves from the scan's own pose
            local = self.directions.reshape(-1, 3)[keep] * ranges[:, None]
        reflectance = np.round(np.clip(albedo[keep] * (0.25 + 0.75 * cos[keep]), 0.0, 1.0), 2)
        return np.c_[local, reflectance].astype(np.float32)

    def _toward(self, moving: Target | None, pose: np.ndarray) -> np.ndarray | None:
        """Indices of the rays whose column looks toward a moving object within range (the
        rest cannot hit one: casting only these keeps traffic nearly free)."""
        if moving is None:
            return None
        centres = moving.centres - pose[:3, 3]
        distance = np.linalg.norm(centres[:, :2], axis=1)
        near = distance < self.sensor.max_range + 5.0
        if not near.any():
            return np.zeros(0, dtype=int)
        bearing = np.arctan2(centres[near, 1], centres[near, 0])
        width = np.arcsin(np.minimum(1.0, 3.5 / np.maximum(distance[near], 1e-9)))  # ~car radius
        yaw = np.arctan2(pose[1, 0], pose[0, 0])
        azimuth = np.arctan2(self.directions[0, :, 1], self.directions[0, :, 0]) + yaw
        gap = np.angle(np.exp(1j * (azimuth[:, None] - bearing[None])))
        hit = (np.abs(gap) < width[None] + 2 * np.pi / len(azimuth)).any(axis=1)
        beams = self.directions.shape[0]
        return (np.arange(beams)[:, None] * len(azimuth) + np.flatnonzero(hit)[None]).ravel()


def _rotate(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R @ v`` for (..., 3) vectors and a (3, 3) or per-column (C, 3, 3) rotation, written out:
    a (n, 3) @ (3, 3) product through BLAS spawns threads that only cost time here."""
    return v[..., 0, None] * R[..., 0] + v[..., 1, None] * R[..., 1] + v[..., 2, None] * R[..., 2]


# --- the drive --------------------------------------------------------------------------

A_LAT, A_ACC, A_DEC = 4.0, 1.5, 2.5  # m/s^2: cornering limit, gentle acceleration, braking
DS = 0.25  # m, arc-length step of the planned path
MIN_RADIUS = 9.0  # m, the tightest corner (KITTI's sharpest: ~4 deg/frame at ~0.6 m/frame)
SWAY = (0.08, 0.2)  # deg, amplitude of each suspension mode of the body
SQUAT, LEAN = 0.25, 0.3  # deg of body pitch / roll per m/s^2 of acceleration along / across


@dataclass(frozen=True)
class DriveStyle:
    """How one sequence drives (KITTI's per-sequence statistics, shared/kitti/README.md)."""

    speed: tuple[float, float]  # m/frame, the range cruise speeds are drawn from
    corners: float  # sharp turns (60-100 deg, radius 9-20 m) per km
    bends: float  # gentle curves per km
    bend_radius: tuple[float, float] = (60.0, 400.0)  # m
    hills: float = 0.03  # steepest road slope (rise / run)
    # how hard it is driven (the scenarios of notebook 07 change these)
    corner_radius: tuple[float, float] = (MIN_RADIUS, 20.0)  # m
    lateral: float = A_LAT  # m/s^2, the cornering limit
    accel: float = A_ACC  # m/s^2
    brake: float = A_DEC  # m/s^2
    hold: tuple[float, float] = (4.0, 10.0)  # s, how long each cruise speed is held


def procedural_drive(style: DriveStyle, frames: int, rng: np.random.Generator,
                     rate_hz: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """A car-like drive: (frames, 4, 4) sensor poses and the road's poses under them.

    Curvature is planned along the arc length (straights, bends and corners,
    smoothed into clothoid-like transitions); the speed is capped by the
    cornering limit ``A_LAT`` and then by acceleration and braking limits; the
    road's slope gives the pitch and a small camber the roll. The sensor poses
    add the body's motion on its suspension (sway, squat when accelerating, lean
    in corners): KITTI's ground truth changes pitch and roll by ~0.1-0.2 deg a
    frame, and without it the ground's rings look the same in every scan, which
    draws ICP to "no motion". World frame: z up, the road's start at the origin.
    """
    length = frames * style.speed[1] + 100.0
    s = np.arange(0.0, length + DS, DS)
    kappa = _curvature(style, s, rng)
    v = _speed_profile(style, s, kappa, rng, rate_hz)
    t = np.r_[0.0, np.cumsum(2.0 * DS / (v[1:] + v[:-1]))]
    time = np.arange(frames) / rate_hz
    at = np.interp(time, t, s)  # arc length of every frame

    yaw = np.r_[0.0, np.cumsum((kappa[1:] + kappa[:-1]) / 2.0 * DS)]
    x = np.r_[0.0, np.cumsum((np.cos(yaw[1:]) + np.cos(yaw[:-1])) / 2.0 * DS)]
    y = np.r_[0.0, np.cumsum((np.sin(yaw[1:]) + np.sin(yaw[:-1])) / 2.0 * DS)]
    z, slope = _waves(s, rng, 2, (200.0, 600.0), style.hills / 2.0)
    camber = 2.0 * np.pi / rng.uniform(100.0, 300.0)
    roll = np.radians(0.6) * np.sin(camber * s + rng.uniform(0.0, 2.0 * np.pi))

    road = np.tile(np.eye(4), (frames, 1, 1))
    road[:, :3, :3] = Rotation.from_euler("xyz", np.c_[
        np.interp(at, s, roll), -np.arctan(np.interp(at, s, slope)), np.interp(at, s, yaw)]
    ).as_matrix()
    road[:, :3, 3] = np.c_[np.interp(at, s, x), np.interp(at, s, y), np.interp(at, s, z)]

    forward = np.interp(at, s, v * np.gradient(v, s))  # m/s^2
    sideways = np.interp(at, s, v ** 2 * kappa)
    sway = np.c_[_sway(time, rng), _sway(time, rng)]
    body = np.tile(np.eye(4), (frames, 1, 1))
    body[:, :3, :3] = Rotation.from_euler("xyz", np.radians(np.c_[
        sway[:, 0] + LEAN * sideways, sway[:, 1] - SQUAT * forward, np.zeros(frames)])
    ).as_matrix()
    body[:, 2, 3] = HEIGHT  # the sensor sits on the car's up axis
    return road @ body, road


def _sway(time: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Suspension sway (deg): three modes of 0.3-1.5 Hz."""
    out = np.zeros_like(time)
    for _ in range(3):
        out += rng.uniform(*SWAY) * np.sin(2 * np.pi * rng.uniform(0.3, 1.5) * time
                                          + rng.uniform(0, 2 * np.pi))
    return out


def _curvature(style: DriveStyle, s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Signed curvature (1/m) along s: straights between bends and corners, smoothed over 8 m."""
    kappa = np.zeros_like(s)
    per_km = style.corners + style.bends
    at = rng.uniform(0.1, 0.6) * (1000.0 / per_km) if per_km else np.inf
    while at < s[-1]:
        if rng.random() < style.corners / per_km:
            radius, angle = rng.uniform(*style.corner_radius), np.radians(rng.uniform(60, 100))
        else:
            radius, angle = rng.uniform(*style.bend_radius), np.radians(rng.uniform(5, 35))
        arc = radius * angle
        kappa[(s >= at) & (s < at + arc)] = rng.choice([-1.0, 1.0]) / radius
        at += arc + max(15.0, rng.exponential(1000.0 / per_km))
    window = np.ones(int(8.0 / DS)) / int(8.0 / DS)
    smooth = np.convolve(np.pad(kappa, len(window), mode="edge"), window, mode="same")
    return np.clip(smooth[len(window):-len(window)], -1 / MIN_RADIUS, 1 / MIN_RADIUS)


def _speed_profile(style, s, kappa, rng, rate_hz) -> np.ndarray:
    """Speed (m/s) along s: cruise targets held 4-10 s each, capped in corners, then the
    acceleration limits applied forward and braking limits backward (v^2 <= v0^2 + 2 a ds)."""
    target = np.empty_like(s)
    at = 0.0
    while at <= s[-1]:
        speed = rng.uniform(*style.speed) * rate_hz
        hold = speed * rng.uniform(*style.hold)
        target[(s >= at) & (s < at + hold)] = speed
        at += hold
    cap = np.minimum(target, np.sqrt(style.lateral / np.maximum(np.abs(kappa), 1e-9))) ** 2
    cap = np.minimum.accumulate(cap - 2 * style.accel * s) + 2 * style.accel * s
    back, brake = s[-1] - s, style.brake
    cap = (np.minimum.accumulate((cap - 2 * brake * back)[::-1]) + 2 * brake * back[::-1])[::-1]
    return np.sqrt(cap)


def _waves(s, rng, n, wavelengths, max_slope) -> tuple[np.ndarray, np.ndarray]:
    """A smooth random profile along s as a sum of ``n`` sines, and its slope; each sine's
    slope stays below ``max_slope``."""
    value, slope = np.zeros_like(s), np.zeros_like(s)
    for _ in range(n):
        k = 2.0 * np.pi / rng.uniform(*wavelengths)
        amplitude, phase = max_slope * rng.uniform(0.3, 1.0) / k, rng.uniform(0, 2 * np.pi)
        value += amplitude * np.sin(k * s + phase)
        slope += amplitude * k * np.cos(k * s + phase)
    return value - value[0], slope
