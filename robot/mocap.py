"""OptiTrack Motive CSV exports: one rigid body's pose, and the robot's body-frame velocities from it.

Layout of a Motive export (what `parse_motive_csv` reads):

- row 1: key/value pairs (``Format Version,1.23,...,Capture Frame Rate,120,Export Frame Rate,120,
  Capture Start Time,2026-12-15 02.37.04.250 PM,...,Total Exported Frames,N,Rotation Type,Quaternion,
  Length Units,Meters,Coordinate Space,Global``);
- a blank row;
- header rows labelled in the second column ``Type`` (Rigid Body, Rigid Body Marker, Marker ...),
  ``Name``, ``ID``; then a row naming each column's quantity (Rotation, Position, Mean Marker Error ...)
  and the row ``Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,...``;
- one row per exported frame; an occluded frame leaves the rigid body's cells empty.

Motive's world is Y-up. The robot's body frame is x forward, z up (as in simulation); which axes of
the rigid body's own frame are the robot's forward and up is a setting (`RigidBodyAxes`), because it
depends on how the rigid body was created in Motive. Body-frame velocities do not depend on the
world's axes at all, only on the rigid body's, so nothing else needs to be told.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from laminate.errors import InputError

LENGTH_UNITS_M = {"meters": 1.0, "centimeters": 0.01, "millimeters": 0.001}
_AXES = {"+X": (1, 0, 0), "-X": (-1, 0, 0), "+Y": (0, 1, 0), "-Y": (0, -1, 0), "+Z": (0, 0, 1), "-Z": (0, 0, -1)}
# Motive writes the capture start as e.g. "2026-12-15 02.37.04.250 PM" (local time of the capture PC)
_START_FORMATS = ("%Y-%m-%d %I.%M.%S.%f %p", "%Y-%m-%d %H.%M.%S.%f", "%Y-%m-%d %I.%M.%S %p", "%Y-%m-%d %H:%M:%S.%f")


@dataclass(frozen=True)
class RigidBodyAxes:
    """Which axes of the Motive rigid body's own frame are the robot's forward (x) and up (z).

    Motive gives a new rigid body the world's axes at the moment it is created: with the robot
    standing level and facing Motive's +X then, forward is +X and up is +Y (the defaults).
    ``pivot_to_origin_m`` is the robot's body origin (the IMU) relative to the rigid body's pivot
    point, in the robot's body frame (m); the velocity is that of the body origin, as in simulation.
    """

    forward: str = "+X"
    up: str = "+Y"
    pivot_to_origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ("forward", "up"):
            if getattr(self, name) not in _AXES:
                raise InputError(f"mocap {name} axis: must be one of {', '.join(_AXES)}, got {getattr(self, name)!r}")
        if np.dot(_AXES[self.forward], _AXES[self.up]) != 0:
            raise InputError(f"mocap axes: forward {self.forward} and up {self.up} must be perpendicular")
        off = tuple(float(v) for v in self.pivot_to_origin_m)
        if len(off) != 3 or not all(math.isfinite(v) for v in off):
            raise InputError(f"mocap pivot offset: expected 3 finite numbers (m), got {self.pivot_to_origin_m!r}")
        object.__setattr__(self, "pivot_to_origin_m", off)

    def body_to_rigid(self) -> np.ndarray:
        """C (3, 3): a vector in the robot's body frame, expressed in the rigid body's frame (columns x, y, z)."""
        x = np.array(_AXES[self.forward], dtype=float)
        z = np.array(_AXES[self.up], dtype=float)
        return np.stack([x, np.cross(z, x), z], axis=1)


@dataclass(frozen=True)
class MocapTrack:
    """One rigid body over a take: times, position (m, Motive world) and orientation (x, y, z, w).

    ``valid`` is False on occluded frames (their position and quaternion are NaN).
    ``capture_start`` is the take's start (timezone-aware when an offset was known), or None.
    """

    source: str
    rigid_body: str
    time_s: np.ndarray
    position_m: np.ndarray
    quat_xyzw: np.ndarray
    valid: np.ndarray
    frame_rate_hz: float
    capture_start: datetime | None
    header: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0]) if self.time_s.size else 0.0

    def start_epoch_s(self) -> float | None:
        """Capture start as seconds since the Unix epoch (None when the export has no start time)."""
        return None if self.capture_start is None else self.capture_start.timestamp()


@dataclass(frozen=True)
class BodyVelocity:
    """Robot body-frame linear velocity of the body origin (m/s) and angular velocity (rad/s) per frame.

    NaN where a frame or its neighbours were occluded.
    """

    time_s: np.ndarray
    linear_mps: np.ndarray
    angular_radps: np.ndarray

    @property
    def v_x(self) -> np.ndarray:
        return self.linear_mps[:, 0]

    @property
    def w_z(self) -> np.ndarray:
        return self.angular_radps[:, 2]


def quat_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) from quaternions (N, 4) in Motive's order x, y, z, w (normalised here)."""
    q = np.asarray(quat_xyzw, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def _log_so3(r: np.ndarray) -> np.ndarray:
    """Rotation vectors (N, 3) of rotation matrices (N, 3, 3) (angles below π)."""
    cos = np.clip((np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    vee = np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], axis=-1)
    s = np.sin(angle)
    scale = np.where(s > 1e-9, angle / np.where(s > 1e-9, 2.0 * s, 1.0), 0.5)
    return vee * scale[..., None]


def body_velocity(track: MocapTrack, axes: RigidBodyAxes = RigidBodyAxes()) -> BodyVelocity:
    """Body-frame velocities of the robot at each frame, by central differences over the frame's neighbours.

    Linear: R_bodyᵀ·(p[k+1] − p[k−1])/(t[k+1] − t[k−1]), moved from the pivot to the body origin
    (+ ω × offset). Angular: log(R[k−1]ᵀ R[k+1])/(t[k+1] − t[k−1]), in the body frame (as MuJoCo's
    free-joint angular velocity, the simulator's w_z). At a gap or the take's ends the one-sided
    difference is used where the neighbour on that side is there; otherwise NaN.
    """
    n = track.time_s.size
    lin = np.full((n, 3), np.nan)
    ang = np.full((n, 3), np.nan)
    if n < 2:
        return BodyVelocity(track.time_s, lin, ang)
    c = axes.body_to_rigid()
    valid = track.valid
    q = np.where(valid[:, None], track.quat_xyzw, np.array([0.0, 0.0, 0.0, 1.0]))
    r_body = quat_to_matrix(q) @ c  # robot body frame -> Motive world
    pos = track.position_m
    t = track.time_s
    idx = np.arange(n)
    prev = np.clip(idx - 1, 0, n - 1)
    nxt = np.clip(idx + 1, 0, n - 1)
    prev_ok = (idx > 0) & valid[prev]
    next_ok = (idx < n - 1) & valid[nxt]
    lo = np.where(prev_ok, prev, idx)
    hi = np.where(next_ok, nxt, idx)
    ok = valid & (lo != hi)
    lo, hi = lo[ok], hi[ok]
    dt = (t[hi] - t[lo])[:, None]
    v_world = (pos[hi] - pos[lo]) / dt
    r_k = r_body[ok]
    v_pivot = np.einsum("nji,nj->ni", r_k, v_world)  # R^T v
    rel = np.einsum("nji,njk->nik", r_body[lo], r_body[hi])  # R_lo^T R_hi
    w_body = _log_so3(rel) / dt
    offset = np.asarray(axes.pivot_to_origin_m)
    lin[ok] = v_pivot + np.cross(w_body, offset)
    ang[ok] = w_body
    return BodyVelocity(t, lin, ang)


def _split_pairs(row: list[str]) -> dict:
    cells = [c.strip() for c in row]
    return {cells[i]: cells[i + 1] for i in range(0, len(cells) - 1, 2) if cells[i]}


def _parse_start(text: str, utc_offset_h: float | None) -> datetime | None:
    for fmt in _START_FORMATS:
        try:
            naive = datetime.strptime(text.strip(), fmt)
        except ValueError:
            continue
        if utc_offset_h is None:
            return naive.astimezone()  # the local time zone of this machine
        return naive.replace(tzinfo=timezone(timedelta(hours=utc_offset_h)))
    return None


def _float(text: str) -> float:
    text = text.strip()
    return float(text) if text else math.nan


def rigid_body_names(text: str) -> list[str]:
    """The rigid bodies an export holds (in column order)."""
    rows = list(csv.reader(io.StringIO(text)))
    labels = _label_rows(rows, "motive csv")
    types, names = rows[labels["Type"]], rows[labels["Name"]]
    seen: dict[str, None] = {}
    for ty, nm in zip(types, names):
        if ty.strip() == "Rigid Body":
            seen.setdefault(nm.strip(), None)
    return list(seen)


def _label_rows(rows: list[list[str]], source: str) -> dict:
    labels = {}
    for i, row in enumerate(rows[:20]):
        if len(row) > 1 and row[1].strip() in ("Type", "Name", "ID") and row[1].strip() not in labels:
            labels[row[1].strip()] = i
        if row and row[0].strip() == "Frame":
            labels["Frame"] = i
            break
    missing = [k for k in ("Type", "Name", "Frame") if k not in labels]
    if missing:
        raise InputError(f"{source}: not a Motive CSV export (no {'/'.join(missing)} header row; "
                         f"export from Motive with header information)")
    return labels


def parse_motive_csv(text: str, rigid_body: str | None = None, source: str = "mocap.csv",
                     utc_offset_h: float | None = None) -> MocapTrack:
    """One rigid body of a Motive export; `rigid_body` None takes the only one.

    Bad input (no header, no such rigid body, no quaternion columns, other rotation types or
    coordinate spaces, unknown length units, unreadable numbers) raises InputError in one line.
    `utc_offset_h` is the capture PC's offset from UTC (hours); None means this machine's time zone.
    """
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise InputError(f"{source}: empty file, expected a Motive CSV export")
    header = _split_pairs(rows[0])
    if "Format Version" not in header:
        raise InputError(f"{source}: not a Motive CSV export (row 1 has no 'Format Version' entry)")
    rot_type = header.get("Rotation Type", "Quaternion")
    if rot_type.lower() != "quaternion":
        raise InputError(f"{source}: Rotation Type must be Quaternion (export again with quaternions), got {rot_type!r}")
    space = header.get("Coordinate Space", "Global")
    if space.lower() != "global":
        raise InputError(f"{source}: Coordinate Space must be Global, got {space!r}")
    units = header.get("Length Units", "Meters")
    if units.lower() not in LENGTH_UNITS_M:
        raise InputError(f"{source}: Length Units must be one of Meters, Centimeters, Millimeters, got {units!r}")
    scale = LENGTH_UNITS_M[units.lower()]
    rate_text = header.get("Export Frame Rate", header.get("Capture Frame Rate", ""))
    try:
        rate = float(rate_text)
    except ValueError:
        raise InputError(f"{source}: Export Frame Rate must be a number, got {rate_text!r}") from None
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(f"{source}: Export Frame Rate must be > 0, got {rate_text!r}")

    labels = _label_rows(rows, source)
    types, names = rows[labels["Type"]], rows[labels["Name"]]
    frame_row = labels["Frame"]
    kinds, comps = rows[frame_row - 1], rows[frame_row]
    bodies = list(dict.fromkeys(nm.strip() for ty, nm in zip(types, names) if ty.strip() == "Rigid Body"))
    if rigid_body is None:
        if len(bodies) != 1:
            found = ", ".join(bodies) if bodies else "none"
            raise InputError(f"{source}: name the rigid body (--rigid-body); the export has {len(bodies)} "
                             f"rigid bodies ({found})")
        rigid_body = bodies[0]
    if rigid_body not in bodies:
        found = ", ".join(bodies) if bodies else "none"
        raise InputError(f"{source}: no rigid body named {rigid_body!r} in the export (rigid bodies: {found})")
    cols: dict[tuple[str, str], int] = {}
    for j in range(min(len(types), len(names), len(kinds), len(comps))):
        if types[j].strip() == "Rigid Body" and names[j].strip() == rigid_body:
            cols.setdefault((kinds[j].strip(), comps[j].strip()), j)
    need = [("Rotation", a) for a in "XYZW"] + [("Position", a) for a in "XYZ"]
    missing = [f"{k} {a}" for k, a in need if (k, a) not in cols]
    if missing:
        raise InputError(f"{source}: rigid body {rigid_body!r} lacks column(s) {', '.join(missing)}")
    time_col = next((j for j, c in enumerate(comps) if c.strip().startswith("Time")), None)

    data = [r for r in rows[frame_row + 1:] if r and any(c.strip() for c in r)]
    if not data:
        raise InputError(f"{source}: no frames after the header")
    n = len(data)
    width = max(cols.values()) + 1
    frame = np.empty(n)
    time = np.empty(n)
    vals = np.full((n, 7), np.nan)
    order = [cols[k] for k in need]
    for i, r in enumerate(data):
        line = frame_row + 2 + i
        try:
            frame[i] = float(r[0])
            time[i] = float(r[time_col]) if time_col is not None else frame[i] / rate
            if len(r) >= width:
                vals[i] = [_float(r[j]) for j in order]
        except (ValueError, IndexError):
            raise InputError(f"{source}: line {line}: unreadable number in frame {r[0]!r}") from None
    if np.any(np.diff(time) <= 0):
        bad = int(np.flatnonzero(np.diff(time) <= 0)[0])
        raise InputError(f"{source}: line {frame_row + 3 + bad}: Time must increase from frame to frame")
    valid = np.all(np.isfinite(vals), axis=1)
    quat = np.where(valid[:, None], vals[:, :4], np.nan)
    norm = np.linalg.norm(np.where(valid[:, None], quat, 1.0), axis=1)
    if np.any(valid & (np.abs(norm - 1.0) > 0.05)):
        bad = int(np.flatnonzero(valid & (np.abs(norm - 1.0) > 0.05))[0])
        raise InputError(f"{source}: line {frame_row + 2 + bad}: rotation of {rigid_body!r} is not a unit quaternion")
    pos = np.where(valid[:, None], vals[:, 4:] * scale, np.nan)
    start_text = header.get("Capture Start Time", "")
    start = _parse_start(start_text, utc_offset_h) if start_text else None
    return MocapTrack(source=source, rigid_body=rigid_body, time_s=time, position_m=pos, quat_xyzw=quat,
                      valid=valid, frame_rate_hz=rate, capture_start=start, header=header)


def read_motive_csv(path: str | Path, rigid_body: str | None = None, utc_offset_h: float | None = None) -> MocapTrack:
    """Read a Motive CSV export from a file (see `parse_motive_csv`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as e:
        raise InputError(f"{path}: cannot read ({e.strerror or e})") from None
    return parse_motive_csv(text, rigid_body=rigid_body, source=str(path), utc_offset_h=utc_offset_h)
