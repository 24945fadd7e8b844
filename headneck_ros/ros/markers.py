"""`~/markers` MarkerArray: bones, muscles and ligaments coloured by force, the impact arrow.

Bones are the surface points of `data/meshes/<BODY>.csv` (body frame, m) shown as POINTS
markers posed at the body (their points never change: only the poses are rewritten); muscles and ligaments are LINE_LIST markers in `t1` whose vertex
colours go from blue (no force) to red (muscles at their maximum isometric force Fm0,
ligaments at LIGAMENT_COLOUR_FORCE); the impact is an ARROW ending at the impact point,
LENGTH_PER_NEWTON long per newton of applied force.
"""
from __future__ import annotations

import os

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .conversions import WORLD_FRAME

LIGAMENT_COLOUR_FORCE = 500.0     # N shown fully red
LENGTH_PER_NEWTON = 5.0e-6        # m of arrow per N (16 kN -> 8 cm)
MAX_BONE_POINTS = 150             # per body (the files hold more; this is plenty at the scale of a neck)
BONE_COLOUR = (0.93, 0.90, 0.80, 1.0)


def mesh_dir() -> str:
    from headneck_ros.model import default_data_dir
    return os.path.join(default_data_dir(), "meshes")


def load_bone_points(body: str, directory: str | None = None) -> np.ndarray | None:
    """(n,3) surface points of one bone in its body frame, or None when the file is absent."""
    from headneck_ros.model.tables import Column, read_table

    path = os.path.join(directory or mesh_dir(), f"{body}.csv")
    if not os.path.isfile(path):
        return None
    table = read_table(path, (Column("x_m"), Column("y_m"), Column("z_m")))
    points = np.array([[r["x_m"], r["y_m"], r["z_m"]] for r in table.rows], float)
    if len(points) > MAX_BONE_POINTS:
        points = points[np.linspace(0, len(points) - 1, MAX_BONE_POINTS).astype(int)]
    return points


def _colour(r, g, b, a=1.0) -> ColorRGBA:
    """ColorRGBA with the float32 values it is serialised as."""
    r, g, b, a = (float(x) for x in np.array([r, g, b, a], np.float32))
    return ColorRGBA(r=r, g=g, b=b, a=a)


_PALETTE_SIZE = 64
PALETTE = np.array([(f, 0.2 * (1.0 - f), 1.0 - f, 1.0)
                    for f in (i / (_PALETTE_SIZE - 1) for i in range(_PALETTE_SIZE))], np.float32)


def force_colours(fractions) -> np.ndarray:
    """(n, 4) RGBA: blue (0) to red (>= 1), from a fixed palette of 64 shades."""
    f = np.clip(np.nan_to_num(np.asarray(fractions, float), nan=0.0), 0.0, 1.0)
    return PALETTE[np.rint(f * (_PALETTE_SIZE - 1)).astype(int)]


def force_colour(fraction: float) -> ColorRGBA:
    return _colour(*force_colours([fraction])[0])


def _points(flat) -> list:
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(flat, float).reshape(-1, 3)]


def _colours(flat) -> list:
    return [_colour(*c) for c in np.asarray(flat, np.float32).reshape(-1, 4)]


class MarkerBuilder:
    """Serialised MarkerArrays of snapshots (ros.packing: the layout is fixed per model).

    Moving bones contribute their pose, muscles and ligaments their vertices (float64) and
    vertex colours (float32); the impact arrow has two layouts, shown (ADD, two points) or
    deleted.
    """

    def __init__(self, model, mesh_directory: str | None = None):
        from .packing import FixedLayout

        self.model = model
        self.fm0 = np.asarray(getattr(model, "mus_fm0", np.zeros(0)), float)
        self.fm0 = np.where(self.fm0 > 0, self.fm0, 1.0)
        self.bone_points = []   # (body index, -1 = T1 which stays at the origin, points)
        for i, body in [(-1, "T1"), *enumerate(model.body_names)]:
            points = load_bone_points(body, mesh_directory)
            if points is not None:
                self.bone_points.append((i, points))
        self.moving = [i for i, _ in self.bone_points if i >= 0]
        starts = np.asarray(getattr(model, "mus_path_start", np.zeros(1, int)), int)
        self.segment_start = np.concatenate([np.arange(starts[k], starts[k + 1] - 1)
                                             for k in range(len(starts) - 1)] or [np.zeros(0, int)]).astype(int)
        self.segment_muscle = np.concatenate([np.full(starts[k + 1] - starts[k] - 1, k)
                                              for k in range(len(starts) - 1)] or [np.zeros(0, int)]).astype(int)
        self.n_ligaments = len(getattr(model, "lig_names", ()))
        n_seg = self.segment_start.size
        n64 = 7 * len(self.moving) + 6 * n_seg + 6 * self.n_ligaments
        n32 = 8 * n_seg + 8 * self.n_ligaments
        self.layouts = {shown: FixedLayout(lambda shown=shown: self._make(shown),
                                           lambda msg, v, v32, shown=shown: self._fill(msg, v, v32, shown),
                                           n64 + (6 if shown else 0), "MarkerArray", n_float32=n32,
                                           headers=lambda msg: [m.header for m in msg.markers])
                        for shown in (True, False)}

    # ---------------------------------------------------------------- layout
    def _make(self, arrow_shown: bool) -> MarkerArray:
        out = MarkerArray()
        for i, points in self.bone_points:
            m = Marker()
            m.header.frame_id = WORLD_FRAME
            m.ns, m.id, m.type, m.action = "bones", i + 1, Marker.POINTS, Marker.ADD
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = 0.0015
            m.color = _colour(*BONE_COLOUR)
            m.points = _points(points)
            out.markers.append(m)
        out.markers.append(self._lines("muscles", 0.0012))
        out.markers.append(self._lines("ligaments", 0.0008))
        arrow = Marker()
        arrow.header.frame_id = WORLD_FRAME
        arrow.ns, arrow.id, arrow.type = "impact", 0, Marker.ARROW
        if arrow_shown:
            arrow.action = Marker.ADD
            arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.004, 0.008, 0.01
            arrow.color = _colour(1.0, 0.6, 0.0)
            arrow.pose.orientation.w = 1.0
        else:
            arrow.action = Marker.DELETE
        out.markers.append(arrow)
        return out

    def _fill(self, msg: MarkerArray, v, v32, arrow_shown: bool) -> None:
        bones = {m.id - 1: m for m in msg.markers if m.ns == "bones"}
        k = 0
        for i in self.moving:
            pose = bones[i].pose
            pose.position = Point(x=float(v[k]), y=float(v[k + 1]), z=float(v[k + 2]))
            o = pose.orientation
            o.x, o.y, o.z, o.w = (float(x) for x in v[k + 3:k + 7])
            k += 7
        muscles, ligaments, arrow = msg.markers[-3:]
        n_seg, n_lig = self.segment_start.size, self.n_ligaments
        muscles.points = _points(v[k:k + 6 * n_seg])
        k += 6 * n_seg
        ligaments.points = _points(v[k:k + 6 * n_lig])
        k += 6 * n_lig
        if arrow_shown:
            arrow.points = _points(v[k:k + 6])
        muscles.colors = _colours(v32[:8 * n_seg])
        ligaments.colors = _colours(v32[8 * n_seg:])

    @staticmethod
    def _lines(ns: str, width: float) -> Marker:
        m = Marker()
        m.header.frame_id = WORLD_FRAME
        m.ns, m.id, m.type, m.action = ns, 0, Marker.LINE_LIST, Marker.ADD
        m.scale.x = width
        m.pose.orientation.w = 1.0
        m.color = _colour(1.0, 1.0, 1.0)
        return m

    # ---------------------------------------------------------------- per snapshot
    def _values(self, snapshot):
        position = np.asarray(snapshot.body_position, float)
        quat = np.asarray(snapshot.body_quaternion, float)
        parts = [np.hstack([position[self.moving], quat[self.moving]]).reshape(-1)]
        path = np.asarray(snapshot.muscle_path_points, float)
        parts.append(np.stack([path[self.segment_start], path[self.segment_start + 1]], axis=1).reshape(-1))
        parts.append(np.asarray(snapshot.ligament_world, float).reshape(-1))
        force = np.asarray(snapshot.impact_force_world, float)
        shown = bool(np.linalg.norm(force) > 0.0)
        if shown:
            tip = np.asarray(snapshot.impact_point_world, float)
            parts.append(np.concatenate([tip - force * LENGTH_PER_NEWTON, tip]))
        muscle = force_colours(np.asarray(snapshot.muscle_force, float) / self.fm0)[self.segment_muscle]
        ligament = force_colours(np.asarray(snapshot.ligament_force, float) / LIGAMENT_COLOUR_FORCE)
        colours = np.concatenate([np.repeat(muscle, 2, axis=0).reshape(-1),
                                  np.repeat(ligament, 2, axis=0).reshape(-1)])
        return shown, np.concatenate(parts), colours

    def serialize(self, snapshot, start_ns: int):
        """The snapshot's MarkerArray, stamped start_ns + t, serialised (a packing.Packed of one)."""
        from .conversions import stamps_ns
        shown, values, colours = self._values(snapshot)
        return self.layouts[shown].pack_batch(stamps_ns(start_ns, [snapshot.t]), values[None, :], colours[None, :])

    def build(self, snapshot, start_ns: int) -> MarkerArray:
        """The same MarkerArray as a message object."""
        from .conversions import stamps_ns
        shown, values, colours = self._values(snapshot)
        return self.layouts[shown].message(int(stamps_ns(start_ns, [snapshot.t])[0]), values, colours)
