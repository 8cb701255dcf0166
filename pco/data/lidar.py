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


def sweep_rays(sensor, calibration: "LaserCalibration | None" = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Unit ray directions (beams, columns, 3) in the sensor frame, and each column's
    firing time relative to the scan's pose in frames (-0.5 at the start, 0 straight ahead).

    The nominal rays (what the sensor believes it fires), or with ``calibration`` the
    rays each laser really fires: its elevation and azimuth off by its residuals."""
    columns = np.arange(sensor.azimuth_steps) + 0.5
    azimuth = np.pi - 2.0 * np.pi * columns / sensor.azimuth_steps  # clockwise from behind
    elevation = np.radians(beam_elevations(sensor))[:, None]
    if calibration is not None:
        azimuth = azimuth[None] + np.radians(calibration.azimuth)[:, None]
        elevation = elevation + np.radians(calibration.elevation)[:, None]
    directions = np.stack(np.broadcast_arrays(
        np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
        np.sin(elevation)), axis=-1)
    return directions, columns / sensor.azimuth_steps - 0.5


@dataclass(frozen=True)
class LaserCalibration:
    """What one factory-calibrated unit gets wrong, laser by laser (fixed for every sweep):
    elevation and azimuth (deg, true minus believed) and a range bias (m)."""

    elevation: np.ndarray
    azimuth: np.ndarray
    range_bias: np.ndarray


def laser_calibration(sensor) -> LaserCalibration:
    """The residuals of the unit ``sensor.unit_seed``: Gaussian, one draw per laser.

    A factory calibration fits one vertical, one rotational and one distance correction
    per laser (the HDL-64E manual's db.xml); Glennie & Lichti (Remote Sensing 2010, 2(6))
    found its planar misclosure three times that of a careful calibration, and range
    distortions that no correction of that form removes: what is left is this.
    """
    rng = np.random.default_rng([int(sensor.unit_seed), 64])
    beams = int(sensor.beams)
    return LaserCalibration(rng.normal(0.0, sensor.elevation_error, beams),
                            rng.normal(0.0, sensor.azimuth_error, beams),
                            rng.normal(0.0, sensor.range_bias, beams))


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
    of pose ``poses[i]``, as an HDL-64E S2 reports it (``SensorConfig``):

    - each laser fires along its true ray, off its believed one by the unit's
      calibration residuals (``laser_calibration``), and the point is reported along
      the believed ray at the measured range: true range + the laser's range bias +
      Gaussian noise (data sheet: < 2 cm, 1 sigma);
    - a return comes back only if enough light does: reflectance (albedo x (0.25 +
      0.75 |cos incidence|), quantized to 0.01 like KITTI's) over range squared above
      what 10 % reflective pavement gives at ``detection_range`` (data sheet: 50 m),
      with a 30 % speckle; so dark asphalt at grazing incidence fades beyond ~30 m;
    - a beam that straddles a depth edge returns a mixed range between the two surfaces
      (``mixed_pixels``), and a random ``dropout`` fraction is lost.

    KITTI's scans are motion-compensated, so the default casts every ray from the
    scan's pose; ``motion_distortion`` casts each column from the pose it fires at.
    """

    def __init__(self, sensor, world: Target):
        self.sensor, self.world = sensor, world
        self.calibration = laser_calibration(sensor)
        self.directions, self.tau = sweep_rays(sensor)  # what the sensor believes
        self.true_directions, _ = sweep_rays(sensor, self.calibration)

    def scan(self, poses: np.ndarray, i: int, rng: np.random.Generator,
             moving: Target | None = None) -> np.ndarray:
        sensor = self.sensor
        beams, columns = self.directions.shape[:2]
        # the firing clock is not locked to the motor: each sweep samples other azimuths
        phase = _yaw(rng.uniform(-np.pi, np.pi) / columns)
        believed_rays = _rotate(phase, self.directions)
        true_rays = _rotate(phase, self.true_directions)
        if sensor.motion_distortion:
            column_poses = interpolate_poses(poses, i + self.tau)
            directions = _rotate(column_poses[:, :3, :3], true_rays).reshape(-1, 3)
            origins = np.broadcast_to(column_poses[None, :, :3, 3], (beams, columns, 3))
            origins = origins.reshape(-1, 3)
        else:
            directions = _rotate(poses[i][:3, :3], true_rays.reshape(-1, 3))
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

        reflectance = np.round(np.clip(albedo * (0.25 + 0.75 * cos), 0.0, 1.0), 2)
        measured = _mixed_pixels(best.reshape(beams, columns), sensor, rng).ravel()
        measured += np.repeat(self.calibration.range_bias, columns)
        measured += rng.normal(0.0, sensor.range_noise, len(measured))
        keep = _detected(best, reflectance, sensor, rng) & (measured <= sensor.max_range)
        keep &= (measured > 0) & (rng.random(len(best)) >= sensor.dropout)
        ranges = measured[keep]
        if sensor.motion_distortion:  # reported along the believed rays, then into the scan
            believed = _rotate(column_poses[:, :3, :3], believed_rays).reshape(-1, 3)
            world = origins[keep] + believed[keep] * ranges[:, None]
            to_scan = inverse(poses[i])
            local = _rotate(to_scan[:3, :3], world) + to_scan[:3, 3]
        else:  # every ray leaves from the scan's own pose
            local = believed_rays.reshape(-1, 3)[keep] * ranges[:, None]
        return np.c_[local, reflectance[keep]].astype(np.float32)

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


def _detected(ranges: np.ndarray, reflectance: np.ndarray, sensor,
              rng: np.random.Generator) -> np.ndarray:
    """Which returns carry enough light: received power ~ reflectance / range^2 (a
    Lambertian target filling the beam), against the power of 10 % reflectance at
    ``detection_range``, each return's power scaled by a 30 % log-normal speckle.

    Without it the simulated road returned every ring out to 120 m: at 1.5 m voxels the far
    rings, the same circles in every scan, outvoted the street and held KISS-ICP at "no
    motion" for the first 9 frames of procedural drive 04 (t_rel 0.177 m, 0.1 m of range
    noise "improved" it to 0.033); with it 0.029 m, and the noise costs 0.007 m. On the nine
    training drives (first 60 scans, quick's sensor) it lowers KISS-ICP's t_rel on every one
    (03: 0.059 -> 0.030 m, 02: 0.050 -> 0.039, 01: 0.207 -> 0.180).
    """
    speckle = np.exp(rng.normal(0.0, 0.3, len(ranges)))
    with np.errstate(invalid="ignore", divide="ignore"):
        return reflectance * speckle / 0.1 >= (ranges / sensor.detection_range) ** 2


def _mixed_pixels(ranges: np.ndarray, sensor, rng: np.random.Generator) -> np.ndarray:
    """Ranges (beams, columns) with mixed returns at depth edges: where two neighbouring
    columns of a ring differ by more than ``edge_jump``, the farther one's beam partly lit
    the nearer surface, and with chance ``mixed_pixels`` it returns a range in between
    (uniform), as the HDL-64E's ~2 mrad beam does at the silhouette of a car or pole."""
    nxt = np.roll(ranges, -1, axis=1)
    with np.errstate(invalid="ignore"):
        edge = np.isfinite(ranges) & np.isfinite(nxt) & (np.abs(ranges - nxt) > sensor.edge_jump)
    mixed = edge & (rng.random(ranges.shape) < sensor.mixed_pixels)
    far = np.where(ranges >= nxt, 0, 1)  # 0: this column is the farther one, 1: the next
    out = ranges.copy()
    b, c = np.nonzero(mixed)
    c_far = (c + far[b, c]) % ranges.shape[1]
    near, farther = np.minimum(ranges[b, c], nxt[b, c]), np.maximum(ranges[b, c], nxt[b, c])
    out[b, c_far] = near + rng.random(len(b)) * (farther - near)
    return out


def _yaw(angle: float) -> np.ndarray:
    """The rotation by ``angle`` (rad) about the sensor's z axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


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
