"""The compiled step: all force elements, the impact load and the chain dynamics.

`evaluate` computes, for one state, every element force, the body wrenches, the
generalised accelerations and the muscle state rates. `integrate` advances the state by
symplectic Euler (rates first, then positions with the new rates) and records the head
signals of every step into a caller-owned buffer, so injury criteria see full-rate data.
Everything here is numba-compiled with nogil, so a worker thread can run it while the
ROS executor keeps serving.
"""
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from . import chain
from ..forces.contacts import contact_normal_force
from ..forces.discs import disc_axis_force
from ..forces.ligaments import ligament_tension_strain
from ..forces.muscles import muscle_law_inputs, muscle_rates_e, muscle_step_linearly_implicit

JIT = chain.JIT
# The step functions allocate nothing, so they run without numba's reference counting (NRT):
# with it every array passed to an inlined helper costs an atomic incref/decref pair, which
# made the force-element loops ~3x slower.
STEP_JIT = dict(JIT, _nrt=False, fastmath={'contract', 'arcp'})
# The step may fuse multiply-adds and use reciprocals (rounding-level changes only); no
# 'reassoc' (it would undo the exact range reduction of exp_kernel) and no 'nnan'/'ninf', so
# the finiteness checks stay. The muscle law is inlined so that
# it is compiled with these flags (the public muscle_derivatives_h keeps strict IEEE order).
_law_inputs = njit(inline="always", **JIT)(muscle_law_inputs.py_func)
_law_rates = njit(inline="always", **JIT)(muscle_rates_e.py_func)
_ligament_law = njit(inline="always", **JIT)(ligament_tension_strain.py_func)
_contact_law = njit(inline="always", **JIT)(contact_normal_force.py_func)

# Columns of the per-step record buffer.
REC_T = 0
REC_ACC = slice(1, 4)        # head CoM linear acceleration, world
REC_ALPHA = slice(4, 7)      # head angular acceleration, world
REC_VEL = slice(7, 10)       # head CoM velocity, world
REC_OMEGA = slice(10, 13)    # head angular velocity, world
REC_OMEGA_HEAD = slice(13, 16)  # head angular velocity in the head frame (BrIC)
REC_FORCE = slice(16, 19)    # applied impact force, world
REC_TORQUE = slice(19, 22)   # applied impact couple, world
REC_FLEX = slice(22, 30)     # phi_y of each joint (C7..C0)
REC_WIDTH = 30
REC_COLUMNS = ("t", *(f"{q}_{a}" for q in ("accel", "alpha", "velocity", "omega", "omega_head", "force",
                                          "torque") for a in "xyz"),
               *(f"phi_y_{b}" for b in ("C7", "C6", "C5", "C4", "C3", "C2", "C1", "C0")))

# Status codes of evaluate/integrate (group that produced a non-finite or runaway value).
OK, BAD_DISCS, BAD_LIGAMENTS, BAD_MUSCLES, BAD_CONTACTS, BAD_LOAD, BAD_DYNAMICS, RUNAWAY = range(8)
STATUS_GROUP = {BAD_DISCS: "discs", BAD_LIGAMENTS: "ligaments", BAD_MUSCLES: "muscles",
                BAD_CONTACTS: "contacts", BAD_LOAD: "impact load", BAD_DYNAMICS: "dynamics",
                RUNAWAY: "runaway motion (dynamics)"}
HEAD = 7
MAX_RATE = 5.0e3        # rad/s or m/s in any coordinate rate: no physical neck gets there
MAX_TRANSLATION = 0.05  # m of relative translation in one joint


# Phases of the step whose cycles the timed kernel accumulates (headneck bench).
PHASES = ("kinematics", "discs", "ligaments", "muscle paths", "muscle laws", "muscle forces",
          "contacts", "impact load", "dynamics solve", "integration")
(PH_KIN, PH_DISCS, PH_LIGS, PH_MUS_PATH, PH_MUS_LAW, PH_MUS_FORCE, PH_CONTACTS, PH_LOAD, PH_SOLVE,
 PH_INTEGRATE) = range(len(PHASES))


class Workspace:
    """Preallocated arrays the kernel writes into (no allocation inside the step).

    `timers`: empty (the default) or an int64 array of len(PHASES) to which the kernel adds
    the time-stamp-counter ticks spent in each phase (see `cycle_counter`).
    """

    def __init__(self, model):
        n = model.n_bodies
        self.R = np.zeros((n, 3, 3))
        self.r, self.w, self.v, self.c, self.vc = (np.zeros((n, 3)) for _ in range(5))
        self.force, self.torque = np.zeros((n, 3)), np.zeros((n, 3))
        self.acc, self.alpha = np.zeros((n, 3)), np.zeros((n, 3))
        self.tau = np.zeros(model.n_coords)
        self.qdd = np.zeros(model.n_coords)
        self.disc_force = np.zeros((len(model.disc_names), 6))
        self.lig_force = np.zeros(len(model.lig_names))
        self.mus_force = np.zeros(len(model.mus_names))
        self.mus_length = np.zeros(len(model.mus_names))
        self.dact = np.zeros(len(model.mus_names))
        self.dlm = np.zeros(len(model.mus_names))
        self.con_force = np.zeros(len(model.con_names))
        self.con_depth = np.zeros(len(model.con_names))
        self.load = np.zeros(6)   # applied force, couple (world)
        self.cursor = np.zeros(1, dtype=np.int64)
        # scratch of the step
        self.trig = np.zeros((n, 6))
        self.a_origin = np.zeros((n, 3))
        self.inv_inertia = np.zeros((n, 3, 3))
        # world positions of every muscle path point and ligament end at the last evaluated
        # state (for visualisation: no need to recompute them in Python)
        n_points = model.mus_path_point.shape[0]
        self.path_world = np.zeros((n_points, 3))
        self.lig_world = np.zeros((len(model.lig_names), 2, 3))
        self.lig_damp = np.zeros((len(model.lig_names), 4))   # line damping (N s/m), direction
        self.damp_idx = np.zeros(DAMP_MAX, dtype=np.int64)
        self.damp_mat = np.zeros((DAMP_MAX, DAMP_MAX + 1))
        self.damp_ends = np.zeros((DAMP_MAX + 1, 2, 10))
        self.path_segment = np.zeros(n_points)
        self.mus_h = np.zeros(len(model.mus_names))   # fibre thickness l0 sin(alpha0)
        self.mus_tmp = np.zeros((6, len(model.mus_names)))   # muscle-law inputs, exponentials
        self.mus_inv = np.zeros((2, len(model.mus_names)))   # 1/l0, 1/lts
        self.lig_inv_rest = np.zeros(len(model.lig_names))   # 1/rest length
        self.timers = np.zeros(0, dtype=np.int64)

    def args(self):
        return (self.R, self.r, self.w, self.v, self.c, self.vc, self.force, self.torque, self.acc,
                self.alpha, self.tau, self.qdd, self.disc_force, self.lig_force, self.mus_force,
                self.mus_length, self.dact, self.dlm, self.con_force, self.con_depth, self.load,
                self.cursor, self.trig, self.a_origin, self.inv_inertia, self.path_world,
                self.path_segment, self.mus_h, self.mus_tmp, self.mus_inv, self.lig_inv_rest, self.lig_world,
                self.lig_damp, self.damp_idx, self.damp_mat, self.damp_ends, self.timers)


@intrinsic
def _read_cycle_counter(typingctx):
    """llvm.readcyclecounter: rdtsc on x86-64 (constant-rate ticks), 0 where unsupported."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.int64(), codegen


@njit(**JIT)
def cycle_counter():
    """The CPU time-stamp counter (ticks; convert with a wall-clock calibration)."""
    return _read_cycle_counter()


@njit(inline="always", **JIT)
def _lap(timers, phase, start):
    """Add the ticks since `start` to timers[phase] (no-op when timers is empty); new start."""
    if timers.shape[0] == 0:
        return start
    now = _read_cycle_counter()
    timers[phase] += now - start
    return now


# The geometry helpers take and return scalars: passing row views of the model arrays
# would allocate an array header per call, and there are ~1000 such calls per step.
@njit(inline="always", **JIT)
def _world_point(R, r, b, px, py, pz):
    """World position of the point (px, py, pz) fixed in body b (b < 0: T1, already world)."""
    if b < 0:
        return px, py, pz
    return (r[b, 0] + R[b, 0, 0] * px + R[b, 0, 1] * py + R[b, 0, 2] * pz,
            r[b, 1] + R[b, 1, 0] * px + R[b, 1, 1] * py + R[b, 1, 2] * pz,
            r[b, 2] + R[b, 2, 0] * px + R[b, 2, 1] * py + R[b, 2, 2] * pz)


@njit(inline="always", **JIT)
def _point_velocity(w, v, r, b, x, y, z):
    """Velocity of the material point of body b at world position (x, y, z)."""
    if b < 0:
        return 0.0, 0.0, 0.0
    ax, ay, az = x - r[b, 0], y - r[b, 1], z - r[b, 2]
    return (v[b, 0] + w[b, 1] * az - w[b, 2] * ay,
            v[b, 1] + w[b, 2] * ax - w[b, 0] * az,
            v[b, 2] + w[b, 0] * ay - w[b, 1] * ax)


@njit(inline="always", **JIT)
def _apply_point_force(force, torque, c, b, x, y, z, fx, fy, fz):
    if b < 0:
        return
    ax, ay, az = x - c[b, 0], y - c[b, 1], z - c[b, 2]
    force[b, 0] += fx
    force[b, 1] += fy
    force[b, 2] += fz
    torque[b, 0] += ay * fz - az * fy
    torque[b, 1] += az * fx - ax * fz
    torque[b, 2] += ax * fy - ay * fx


@njit(inline="always", **JIT)
def _load_at(t, load_t, load_v, cursor, out):
    """Piecewise-linear load (6 components) at time t; zero outside the profile."""
    m = load_t.shape[0]
    for a in range(6):
        out[a] = 0.0
    if m == 0 or t < load_t[0] or t > load_t[m - 1]:
        return
    k = cursor[0]
    if k >= m - 1 or load_t[k] > t:
        k = 0
    while k < m - 2 and load_t[k + 1] < t:
        k += 1
    cursor[0] = k
    t0, t1 = load_t[k], load_t[k + 1] if m > 1 else load_t[k]
    s = 0.0 if t1 <= t0 else (t - t0) / (t1 - t0)
    for a in range(6):
        out[a] = (1.0 - s) * load_v[k, a] + s * load_v[min(k + 1, m - 1), a]


@njit(inline="always", **JIT)
def apply_muscle_tension(path_start, path_body, pts, m, f, R, r, c, force, torque):
    """Body wrenches of tension f along the path of muscle m.

    Takes the path arrays, not the kernel model: a call with the whole namedtuple copies
    every array header and costs ~0.5 µs, far more than the work done here.
    """
    for s in range(path_start[m], path_start[m + 1] - 1):
        ba, bb = path_body[s], path_body[s + 1]
        if ba == bb:
            continue  # a segment fixed in one body exerts no net wrench on it
        ax, ay, az = _world_point(R, r, ba, pts[s, 0], pts[s, 1], pts[s, 2])
        bx, by, bz = _world_point(R, r, bb, pts[s + 1, 0], pts[s + 1, 1], pts[s + 1, 2])
        dx, dy, dz = bx - ax, by - ay, bz - az
        scale = f / np.sqrt(dx * dx + dy * dy + dz * dz)
        _apply_point_force(force, torque, c, ba, ax, ay, az, scale * dx, scale * dy, scale * dz)
        _apply_point_force(force, torque, c, bb, bx, by, bz, -scale * dx, -scale * dy, -scale * dz)


@njit(**JIT)
def muscle_generalized_forces(km, q, out):
    """out[:, m] = generalised forces of a unit tension in muscle m at posture q (48 x nm)."""
    n = km.parent.shape[0]
    R = np.empty((n, 3, 3))
    r = np.empty((n, 3))
    w = np.empty((n, 3))
    v = np.empty((n, 3))
    c = np.empty((n, 3))
    vc = np.empty((n, 3))
    qd = np.zeros(q.shape[0])
    chain.forward_kinematics_into(km.parent, km.offset, km.com, q, qd, R, r, w, v, c, vc)
    force = np.empty((n, 3))
    torque = np.empty((n, 3))
    tau = np.empty(q.shape[0])
    for m in range(km.mus_fm0.shape[0]):
        force[:, :] = 0.0
        torque[:, :] = 0.0
        apply_muscle_tension(km.mus_path_start, km.mus_path_body, km.mus_path_point, m, 1.0, R, r, c,
                             force, torque)
        chain.joint_forces_from_body_wrenches(km.parent, R, r, c, q, force, torque, tau)
        out[:, m] = tau


_LN2_HI = 6.93147180369123816490e-01   # ln 2 with 32 trailing zero bits: k * _LN2_HI is exact
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e+00
_POW2 = np.ldexp(1.0, np.arange(-1022, 1024))


@njit(inline="always", **JIT)
def exp_kernel(x):
    """exp(x) without a libm call, so that a loop of them vectorises (glibc's exp does not):
    x = k ln2 + r with |r| <= ln2/2 (Cody-Waite), exp(r) by its Taylor polynomial of degree 13
    (truncation < 1e-17), times 2^k from a table. Arguments are clamped to [-708, 709], so the
    result stays finite and normal: every exponent of the muscle law is far inside that range
    except where its value is not used. Accuracy ~1 ulp (test_kernel_exp)."""
    x = min(max(x, -708.0), 709.0)
    k = np.floor(x * _INV_LN2 + 0.5)
    r = (x - k * _LN2_HI) - k * _LN2_LO
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    return p * _POW2[int(k) + 1022]


# Linearly implicit ligament damping (option). A short ligament under high tension has a
# line damping c = Fel C / l0 of up to ~1e6 N s/m; with the light upper vertebrae the explicit
# step then needs dt * c * G < 2 (G = J M^-1 J^T, the inverse effective mass along the line),
# which dt = 5 µs violates in the frontal and lateral runs. For the ligaments with
# dt c G > DAMP_SELECT (a quarter of that limit: explicit below it is stable and, measured
# against the converged run, as accurate; 0.1 made the 20 µs step ~25 % slower for nothing)
# the velocity update is made linearly implicit in their damping:
# (M + dt J^T C J) dV = dt W, solved in the free-body coordinates (M block diagonal) with the
# Woodbury identity: dA = -M^-1 J^T (1/(dt C) + J M^-1 J^T)^-1 J A.
DAMP_SELECT = 0.5
DAMP_MAX = 48


@njit(inline="always", **JIT)
def _minv_moment(R, inv_inertia, b, x, y, z):
    """I_world^-1 (x, y, z) of body b = R I^-1 R^T (x, y, z)."""
    u0, u1, u2 = chain.mat_t_vec(R, b, x, y, z)
    s0, s1, s2 = chain.mat_vec(inv_inertia, b, u0, u1, u2)
    return chain.mat_vec(R, b, s0, s1, s2)


@njit(inline="always", **JIT)
def _line_moment(c, lig_world, lig_damp, e, end, b):
    """(x - c_b) x u of ligament e's end `end` on body b."""
    rx = lig_world[e, end, 0] - c[b, 0]
    ry = lig_world[e, end, 1] - c[b, 1]
    rz = lig_world[e, end, 2] - c[b, 2]
    ux, uy, uz = lig_damp[e, 1], lig_damp[e, 2], lig_damp[e, 3]
    return ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux


@njit(**STEP_JIT)
def _implicit_ligament_damping(mass, lig_body, R, c, inv_inertia, lig_world, lig_damp, idx, mat, ends, dt,
                               acc, alpha):
    """Correct the body accelerations (acc, alpha) for a linearly implicit treatment of the
    damping of the stiffest ligaments (see DAMP_SELECT). Not inlined: it is optional, and a
    call with these few arrays (no reference counting) costs ~50 ns.
    ends[i, end] = (body, j_u (3), j_m (3), M^-1 j_m (3)): the row of J on that body."""
    k = 0
    for e in range(lig_damp.shape[0]):
        ce = lig_damp[e, 0]
        if ce <= 0.0 or k == idx.shape[0]:
            continue
        g = 0.0
        for end in range(2):
            b = lig_body[e, end]
            ends[k, end, 0] = b
            if b < 0:
                continue
            sign = 1.0 if end == 1 else -1.0
            m0, m1, m2 = _line_moment(c, lig_world, lig_damp, e, end, b)
            i0, i1, i2 = _minv_moment(R, inv_inertia, b, m0, m1, m2)
            g += 1.0 / mass[b] + m0 * i0 + m1 * i1 + m2 * i2
            ends[k, end, 1], ends[k, end, 2], ends[k, end, 3] = (sign * lig_damp[e, 1], sign * lig_damp[e, 2],
                                                                 sign * lig_damp[e, 3])
            ends[k, end, 4], ends[k, end, 5], ends[k, end, 6] = sign * m0, sign * m1, sign * m2
            ends[k, end, 7], ends[k, end, 8], ends[k, end, 9] = sign * i0, sign * i1, sign * i2
        if dt * ce * g > DAMP_SELECT:
            idx[k] = e
            k += 1
    if k == 0:
        return
    # A = 1/(dt C) + J M^-1 J^T (k x k, symmetric positive definite), y = J A_explicit
    for i in range(k):
        for j in range(k):
            mat[i, j] = 0.0
        mat[i, i] = 1.0 / (dt * lig_damp[idx[i], 0])
        y = 0.0
        for endi in range(2):
            b = int(ends[i, endi, 0])
            if b < 0:
                continue
            y += (ends[i, endi, 1] * acc[b, 0] + ends[i, endi, 2] * acc[b, 1] + ends[i, endi, 3] * acc[b, 2]
                  + ends[i, endi, 4] * alpha[b, 0] + ends[i, endi, 5] * alpha[b, 1] + ends[i, endi, 6] * alpha[b, 2])
            inv_m = 1.0 / mass[b]
            for j in range(i, k):
                for endj in range(2):
                    if int(ends[j, endj, 0]) != b:
                        continue
                    mat[i, j] += ((ends[i, endi, 1] * ends[j, endj, 1] + ends[i, endi, 2] * ends[j, endj, 2]
                                   + ends[i, endi, 3] * ends[j, endj, 3]) * inv_m
                                  + ends[i, endi, 7] * ends[j, endj, 4] + ends[i, endi, 8] * ends[j, endj, 5]
                                  + ends[i, endi, 9] * ends[j, endj, 6])
        mat[i, k] = y
    for i in range(k):
        for j in range(i):
            mat[i, j] = mat[j, i]
    # Gaussian elimination without pivoting (A is symmetric positive definite)
    for p in range(k):
        inv = 1.0 / mat[p, p]
        for i in range(p + 1, k):
            f = mat[i, p] * inv
            for j in range(p, k + 1):
                mat[i, j] -= f * mat[p, j]
    for i in range(k - 1, -1, -1):
        s = mat[i, k]
        for j in range(i + 1, k):
            s -= mat[i, j] * mat[j, k]
        mat[i, k] = s / mat[i, i]
    # dA = -M^-1 J^T z
    for i in range(k):
        z = mat[i, k]
        for endi in range(2):
            b = int(ends[i, endi, 0])
            if b < 0:
                continue
            f = z / mass[b]
            acc[b, 0] -= f * ends[i, endi, 1]
            acc[b, 1] -= f * ends[i, endi, 2]
            acc[b, 2] -= f * ends[i, endi, 3]
            alpha[b, 0] -= z * ends[i, endi, 7]
            alpha[b, 1] -= z * ends[i, endi, 8]
            alpha[b, 2] -= z * ends[i, endi, 9]


@njit(inline="always", **JIT)
def _run_constants(km, inv_inertia, mus_h, mus_inv, lig_inv_rest, path_world, path_segment):
    """Per-run constants of the step: body inverse inertias, muscle fibre thicknesses and
    reciprocal lengths (a division costs ~4x a multiplication), reciprocal ligament lengths,
    the muscle path points on T1 and the lengths of path segments within one body."""
    chain.inverse_inertia_into(km.inertia, inv_inertia)
    mp, pb = km.mus_path_point, km.mus_path_body
    for s in range(mp.shape[0]):
        if pb[s] < 0:
            path_world[s, 0], path_world[s, 1], path_world[s, 2] = mp[s, 0], mp[s, 1], mp[s, 2]
        if s + 1 < mp.shape[0] and pb[s + 1] == pb[s]:
            dx, dy, dz = mp[s + 1, 0] - mp[s, 0], mp[s + 1, 1] - mp[s, 1], mp[s + 1, 2] - mp[s, 2]
            path_segment[s] = np.sqrt(dx * dx + dy * dy + dz * dz)
    for m in range(mus_h.shape[0]):
        mus_h[m] = km.mus_l0[m] * np.sin(km.mus_alpha0[m])
        mus_inv[0, m] = 1.0 / km.mus_l0[m]
        mus_inv[1, m] = 1.0 / km.mus_lts[m]
    for e in range(lig_inv_rest.shape[0]):
        lig_inv_rest[e] = 1.0 / km.lig_rest_length[e]


@njit(inline="always", **JIT)
def _evaluate(km, q, qd, act, lm, exc, impact_speed, t, load_t, load_v, load_point, load_in_head, fiber_dt,
              damp_dt, ws):
    """The body of `evaluate`, inlined into `integrate`; inv_inertia and mus_h must be filled (_run_constants).

    fiber_dt = 0: dlm is the fibre velocity; fiber_dt > 0: dlm is the mean rate of a linearly
    implicit fibre step of that length (muscle_step_linearly_implicit), stable at any step.

    ws is the tuple of the Workspace.args() arrays (Python >= 3.11 turns a call with more than
    30 arguments into a *args call, which numba cannot inline).
    """
    (R, r, w, v, c, vc, force, torque, acc, alpha, tau, qdd, disc_force, lig_force, mus_force,
     mus_length, dact, dlm, con_force, con_depth, load, cursor, trig, a_origin, inv_inertia, path_world,
     path_segment, mus_h, mus_tmp, mus_inv, lig_inv_rest, lig_world, lig_damp, damp_idx, damp_mat, damp_ends, timers) = ws
    tick = _read_cycle_counter() if timers.shape[0] > 0 else 0
    n = km.parent.shape[0]
    chain.joint_trig_into(q, trig)
    chain.fk_trig(km.parent, km.offset, km.com, q, qd, trig, R, r, w, v, c, vc)
    for i in range(n):
        for a in range(3):
            force[i, a] = km.mass[i] * km.gravity[a]
            torque[i, a] = 0.0
    for j in range(tau.shape[0]):
        tau[j] = 0.0
    tick = _lap(timers, PH_KIN, tick)

    # discs: generalised forces on the joint coordinates of their upper vertebra
    bad = False
    for d in range(km.disc_body.shape[0]):
        k = 6 * km.disc_body[d]
        for j in range(6):
            f = disc_axis_force(j, q[k + j] - km.disc_q_natural[d, j], qd[k + j], km.disc_k_neg[d, j],
                                km.disc_k_pos[d, j], km.disc_a[d, 0], km.disc_a[d, 1], km.disc_b[d, 0],
                                km.disc_b[d, 1], km.disc_c[d, j])
            disc_force[d, j] = f
            tau[k + j] += f
            if not np.isfinite(f):
                bad = True
    if bad:
        return BAD_DISCS
    tick = _lap(timers, PH_DISCS, tick)

    # ligaments: tension-only lines between two bodies
    lp = km.lig_point
    for e in range(km.lig_body.shape[0]):
        ba, bb = km.lig_body[e, 0], km.lig_body[e, 1]
        ax, ay, az = _world_point(R, r, ba, lp[e, 0, 0], lp[e, 0, 1], lp[e, 0, 2])
        bx, by, bz = _world_point(R, r, bb, lp[e, 1, 0], lp[e, 1, 1], lp[e, 1, 2])
        lig_world[e, 0, 0], lig_world[e, 0, 1], lig_world[e, 0, 2] = ax, ay, az
        lig_world[e, 1, 0], lig_world[e, 1, 1], lig_world[e, 1, 2] = bx, by, bz
        dx, dy, dz = bx - ax, by - ay, bz - az
        length2 = dx * dx + dy * dy + dz * dz
        l0 = km.lig_rest_length[e]
        if length2 <= l0 * l0:
            lig_force[e] = 0.0   # slack: the tension is 0, skip the rate and the wrenches
            lig_damp[e, 0] = 0.0
            continue
        length = np.sqrt(length2)
        vax, vay, vaz = _point_velocity(w, v, r, ba, ax, ay, az)
        vbx, vby, vbz = _point_velocity(w, v, r, bb, bx, by, bz)
        ux, uy, uz = dx / length, dy / length, dz / length
        rate = ux * (vbx - vax) + uy * (vby - vay) + uz * (vbz - vaz)
        inv_l0 = lig_inv_rest[e]
        f = _ligament_law((length - l0) * inv_l0, rate * inv_l0, l0, km.lig_stiffness[e], km.lig_damping[e])
        if not np.isfinite(f):
            return BAD_LIGAMENTS
        lig_force[e] = f
        if damp_dt > 0.0:
            # line damping coefficient (N s/m) of the loading branch F = Fel (1 + C rate / l0)
            C = km.lig_damping[e]
            lig_damp[e, 0] = f / (1.0 + C * rate * inv_l0) * C * inv_l0 if rate >= 0.0 else 0.0
            lig_damp[e, 1], lig_damp[e, 2], lig_damp[e, 3] = ux, uy, uz
        _apply_point_force(force, torque, c, ba, ax, ay, az, f * ux, f * uy, f * uz)
        _apply_point_force(force, torque, c, bb, bx, by, bz, -f * ux, -f * uy, -f * uz)
    tick = _lap(timers, PH_LIGS, tick)

    # muscles: every path point to world once, then lengths, Hill dynamics, tensions
    mp, pb, ps = km.mus_path_point, km.mus_path_body, km.mus_path_start
    nm = km.mus_fm0.shape[0]
    for s in range(mp.shape[0]):
        b = pb[s]
        if b >= 0:   # points on T1 were set by _run_constants
            x, y, z = _world_point(R, r, b, mp[s, 0], mp[s, 1], mp[s, 2])
            path_world[s, 0], path_world[s, 1], path_world[s, 2] = x, y, z
    for m in range(nm):
        length = 0.0
        for s in range(ps[m], ps[m + 1] - 1):
            if pb[s] == pb[s + 1]:   # both ends in one body: constant, set by _run_constants
                length += path_segment[s]
                continue
            dx = path_world[s + 1, 0] - path_world[s, 0]
            dy = path_world[s + 1, 1] - path_world[s, 1]
            dz = path_world[s + 1, 2] - path_world[s, 2]
            seg = np.sqrt(dx * dx + dy * dy + dz * dz)
            path_segment[s] = seg
            length += seg
        mus_length[m] = length
    tick = _lap(timers, PH_MUS_PATH, tick)
    hill0, hill1 = km.hill[0], km.hill[1]
    if fiber_dt > 0.0:
        for m in range(nm):
            a1, l1, f = muscle_step_linearly_implicit(exc[m], act[m], lm[m], mus_length[m], fiber_dt,
                                                      km.mus_fm0[m], km.mus_l0[m], km.mus_lts[m],
                                                      km.mus_alpha0[m], km.mus_vmax[m], hill0, hill1)
            dact[m], dlm[m], mus_force[m] = (a1 - act[m]) / fiber_dt, (l1 - lm[m]) / fiber_dt, f
    else:
        # the law in three passes: inputs, all 3 * nm exponentials in one vectorised loop, rates
        for m in range(nm):
            ca, st, ln, xt, xa, xp = _law_inputs(lm[m], mus_length[m], mus_inv[0, m], km.mus_lts[m],
                                                 mus_inv[1, m], mus_h[m])
            mus_tmp[0, m], mus_tmp[1, m], mus_tmp[2, m] = ca, st, ln
            mus_tmp[3, m], mus_tmp[4, m], mus_tmp[5, m] = xt, xa, xp
        for j in range(3, 6):
            for m in range(nm):
                mus_tmp[j, m] = exp_kernel(mus_tmp[j, m])
        for m in range(nm):
            # the elastic tendon decouples fibre velocity from path velocity: no path rate needed
            dact[m], dlm[m], mus_force[m] = _law_rates(
                exc[m], act[m], lm[m], km.mus_fm0[m], km.mus_l0[m], mus_tmp[0, m], mus_tmp[1, m],
                mus_tmp[2, m], km.mus_vmax[m], hill0, hill1, mus_tmp[3, m], mus_tmp[4, m], mus_tmp[5, m])
    for m in range(nm):
        if not (np.isfinite(mus_force[m]) and np.isfinite(dact[m]) and np.isfinite(dlm[m])):
            return BAD_MUSCLES
    tick = _lap(timers, PH_MUS_LAW, tick)
    for m in range(nm):
        f = mus_force[m]
        if f == 0.0:
            continue   # slack tendon
        for s in range(ps[m], ps[m + 1] - 1):
            ba, bb = pb[s], pb[s + 1]
            if ba == bb:
                continue  # a segment fixed in one body exerts no net wrench on it
            ax, ay, az = path_world[s, 0], path_world[s, 1], path_world[s, 2]
            bx, by, bz = path_world[s + 1, 0], path_world[s + 1, 1], path_world[s + 1, 2]
            scale = f / path_segment[s]
            dx, dy, dz = scale * (bx - ax), scale * (by - ay), scale * (bz - az)
            _apply_point_force(force, torque, c, ba, ax, ay, az, dx, dy, dz)
            _apply_point_force(force, torque, c, bb, bx, by, bz, -dx, -dy, -dz)
    tick = _lap(timers, PH_MUS_FORCE, tick)

    # contacts: sphere on one body against a plane on another (Lankarani-Nikravesh)
    sc, pp, pn = km.con_sphere_center, km.con_plane_point, km.con_plane_normal
    for k in range(km.con_radius.shape[0]):
        bs, bp = km.con_sphere_body[k], km.con_plane_body[k]
        ax, ay, az = _world_point(R, r, bs, sc[k, 0], sc[k, 1], sc[k, 2])
        bx, by, bz = _world_point(R, r, bp, pp[k, 0], pp[k, 1], pp[k, 2])
        nx, ny, nz = pn[k, 0], pn[k, 1], pn[k, 2]
        if bp >= 0:
            nx, ny, nz = (R[bp, 0, 0] * pn[k, 0] + R[bp, 0, 1] * pn[k, 1] + R[bp, 0, 2] * pn[k, 2],
                          R[bp, 1, 0] * pn[k, 0] + R[bp, 1, 1] * pn[k, 1] + R[bp, 1, 2] * pn[k, 2],
                          R[bp, 2, 0] * pn[k, 0] + R[bp, 2, 1] * pn[k, 1] + R[bp, 2, 2] * pn[k, 2])
        dist = (ax - bx) * nx + (ay - by) * ny + (az - bz) * nz
        depth = km.con_radius[k] - dist
        con_depth[k] = depth
        if depth <= 0.0:
            con_force[k] = 0.0
            impact_speed[k] = 0.0
            continue
        vax, vay, vaz = _point_velocity(w, v, r, bs, ax, ay, az)
        vbx, vby, vbz = _point_velocity(w, v, r, bp, ax, ay, az)
        depth_rate = -((vax - vbx) * nx + (vay - vby) * ny + (vaz - vbz) * nz)
        if impact_speed[k] <= 0.0:
            impact_speed[k] = max(depth_rate, 1e-12)
        f = _contact_law(depth, depth_rate, impact_speed[k], km.con_stiffness[k],
                                 km.con_exponent[k], km.con_restitution[k])
        if not np.isfinite(f):
            return BAD_CONTACTS
        con_force[k] = f
        # force on the common line of action through the sphere centre's projection on the plane
        px, py, pz = ax - dist * nx, ay - dist * ny, az - dist * nz
        _apply_point_force(force, torque, c, bs, px, py, pz, f * nx, f * ny, f * nz)
        _apply_point_force(force, torque, c, bp, px, py, pz, -f * nx, -f * ny, -f * nz)
    tick = _lap(timers, PH_CONTACTS, tick)

    # the impact load on the head (load[:6] first holds the profile value, then the world wrench)
    _load_at(t, load_t, load_v, cursor, load)
    if load_in_head:
        f0, f1, f2, m0, m1, m2 = load[0], load[1], load[2], load[3], load[4], load[5]
        for a in range(3):
            load[a] = R[HEAD, a, 0] * f0 + R[HEAD, a, 1] * f1 + R[HEAD, a, 2] * f2
            load[3 + a] = R[HEAD, a, 0] * m0 + R[HEAD, a, 1] * m1 + R[HEAD, a, 2] * m2
    for a in range(6):
        if not np.isfinite(load[a]):
            return BAD_LOAD
    ax, ay, az = _world_point(R, r, HEAD, load_point[0], load_point[1], load_point[2])
    _apply_point_force(force, torque, c, HEAD, ax, ay, az, load[0], load[1], load[2])
    for a in range(3):
        torque[HEAD, a] += load[3 + a]
    tick = _lap(timers, PH_LOAD, tick)

    for i in range(n):
        chain.generalized_force_wrench_trig(km.parent, R, r, c, trig, tau, i, force, torque)
    chain.body_accelerations_inv(km.mass, km.inertia, inv_inertia, R, w, force, torque, acc, alpha)
    if damp_dt > 0.0:
        _implicit_ligament_damping(km.mass, km.lig_body, R, c, inv_inertia, lig_world, lig_damp, damp_idx,
                                   damp_mat, damp_ends, damp_dt, acc, alpha)
    chain.relative_accelerations_trig(km.parent, R, r, w, c, trig, qd, acc, alpha, a_origin, qdd)
    for j in range(qdd.shape[0]):
        if not np.isfinite(qdd[j]):
            return BAD_DYNAMICS
    _lap(timers, PH_SOLVE, tick)
    return OK


_NO_RECORD = np.zeros((0, REC_WIDTH))


def evaluate(km, q, qd, act, lm, exc, impact_speed, t, load_t, load_v, load_point, load_in_head, *ws):
    """All forces and accelerations at one state (the workspace holds them). Returns a status
    code (OK = 0). It is integrate() with n_steps = 0: one compiled copy of the step, half the
    compilation time."""
    return integrate(km, q, qd, act, lm, exc, impact_speed, t, 1.0, 0, load_t, load_v, load_point,
                     load_in_head, False, False, _NO_RECORD, *ws)[0]


@njit(**STEP_JIT)
def integrate(km, q, qd, act, lm, exc, impact_speed, t0, dt, n_steps, load_t, load_v, load_point,
              load_in_head, fiber_implicit, damping_implicit, record, R, r, w, v, c, vc, force, torque, acc, alpha, tau, qdd, disc_force,
              lig_force, mus_force, mus_length, dact, dlm, con_force, con_depth, load, cursor, trig,
              a_origin, inv_inertia, path_world, path_segment, mus_h, mus_tmp, mus_inv, lig_inv_rest, lig_world,
              lig_damp, damp_idx, damp_mat, damp_ends, timers):
    """Advance n_steps of symplectic Euler. Returns (status, steps done).

    n_steps = 0 evaluates the state once without advancing it (see evaluate).

    fiber_implicit: the fibre lengths take linearly implicit steps (stable for any dt)
    instead of explicit Euler ones (stable only below ~6.4 µs, see forces/muscles.py).
    damping_implicit: the damping of the stiffest ligaments is treated linearly implicitly
    (see DAMP_SELECT); off, the step is plain symplectic Euler.

    record (n_steps, REC_WIDTH) receives the head signals at the start of every step.
    """
    ncoord = q.shape[0]
    nm = act.shape[0]
    _run_constants(km, inv_inertia, mus_h, mus_inv, lig_inv_rest, path_world, path_segment)
    ws = (R, r, w, v, c, vc, force, torque, acc, alpha, tau, qdd, disc_force, lig_force, mus_force,
          mus_length, dact, dlm, con_force, con_depth, load, cursor, trig, a_origin, inv_inertia, path_world,
          path_segment, mus_h, mus_tmp, mus_inv, lig_inv_rest, lig_world, lig_damp, damp_idx, damp_mat, damp_ends, timers)
    for s in range(max(n_steps, 1)):
        t = t0 + s * dt
        status = _evaluate(km, q, qd, act, lm, exc, impact_speed, t, load_t, load_v, load_point,
                           load_in_head, dt if fiber_implicit else 0.0, dt if damping_implicit else 0.0, ws)
        if status != OK:
            return status, s
        if n_steps == 0:
            break
        tick = _read_cycle_counter() if timers.shape[0] > 0 else 0
        record[s, 0] = t
        for a in range(3):
            record[s, 1 + a] = acc[HEAD, a]
            record[s, 4 + a] = alpha[HEAD, a]
            record[s, 7 + a] = vc[HEAD, a]
            record[s, 10 + a] = w[HEAD, a]
            record[s, 13 + a] = R[HEAD, 0, a] * w[HEAD, 0] + R[HEAD, 1, a] * w[HEAD, 1] + R[HEAD, 2, a] * w[HEAD, 2]
            record[s, 16 + a] = load[a]
            record[s, 19 + a] = load[3 + a]
        for i in range(8):
            record[s, 22 + i] = q[6 * i + 4]
        for j in range(ncoord):
            qd[j] += dt * qdd[j]
            if abs(qd[j]) > MAX_RATE:
                return RUNAWAY, s
        for j in range(ncoord):
            q[j] += dt * qd[j]
        for j in range(0, ncoord, 6):
            if abs(q[j]) > MAX_TRANSLATION or abs(q[j + 1]) > MAX_TRANSLATION or abs(q[j + 2]) > MAX_TRANSLATION:
                return RUNAWAY, s
        for m in range(nm):
            act[m] += dt * dact[m]
            lm[m] += dt * dlm[m]
        _lap(timers, PH_INTEGRATE, tick)
    return OK, n_steps
